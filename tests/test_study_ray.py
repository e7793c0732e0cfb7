"""The Ray backend against a local Ray instance: the same runs as Ray tasks give bit-identical
traces and Q tables to the local backend. Skipped when Ray is not installed, unless ``$CI`` is
set (then a missing Ray is a failure)."""

from __future__ import annotations

import json
import os
import textwrap

import pytest

from frozenlab.cli import main
from frozenlab.study.config import parse_study, run_id
from frozenlab.study.runner import run_study
from frozenlab.study.store import load_q, load_run, load_trace

pytestmark = pytest.mark.ray

STUDY = textwrap.dedent("""
    name = "ray"
    seeds = [0, 7]
    algorithms = ["mc", "sarsa", "q_learning"]
    [[lakes]]
    map = "4x4"
    episodes = 200
    [environments]
    original = {}
    slippery = { slip = 0.3, actions = "valid" }
    [hyperparameters.mc]
    alpha = "visit_count"
""")


@pytest.fixture(scope="module")
def ray():
    try:
        import ray
    except ModuleNotFoundError:
        if os.environ.get("CI"):
            pytest.fail("ray is not installed (CI is set, so the Ray tests must run)")
        pytest.skip("ray is not installed")
    return ray


def test_ray_backend_is_bit_identical_to_local(ray, tmp_path, capsys):
    path = tmp_path / "ray.toml"
    path.write_text(STUDY)
    study = parse_study(STUDY)
    local = run_study(study, tmp_path / "local", workers=1, notice=lambda line: None)
    # through the command line: starts a local Ray with 2 CPUs and stops it afterwards
    code = main(["run", str(path), "--out", str(tmp_path / "ray"), "--backend", "ray",
                 "--workers", "2", "--json"])
    captured = capsys.readouterr()
    assert code == 0, captured.err
    result = json.loads(captured.out.strip().splitlines()[-1])
    assert result["backend"] == "ray" and result["computed"] == local.computed == 12
    assert not ray.is_initialized()  # the Ray it started is shut down
    for config in study.runs:
        rid = run_id(config)
        assert load_trace(tmp_path / "ray", rid).equals(load_trace(tmp_path / "local", rid))
        assert load_q(tmp_path / "ray", rid).tobytes() == load_q(tmp_path / "local", rid).tobytes()
        assert load_run(tmp_path / "ray", rid)["config"] == config
    # resuming with Ray skips everything, without needing to start it
    again = run_study(study, tmp_path / "ray", backend="ray", workers=2,
                      notice=lambda line: None)
    assert again.computed == 0 and again.skipped == 12


def test_ray_already_initialized_is_used_and_left_running(ray, tmp_path):
    study = parse_study(STUDY.replace("seeds = [0, 7]", "seeds = [7]"))
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        report = run_study(study, tmp_path / "out", backend="ray", notice=lambda line: None)
        assert report.computed == 6
        assert ray.is_initialized()  # not ours to stop
    finally:
        ray.shutdown()
    local = run_study(study, tmp_path / "local", workers=1, notice=lambda line: None)
    assert local.computed == 6
    for config in study.runs:
        rid = run_id(config)
        assert load_trace(tmp_path / "out", rid).equals(load_trace(tmp_path / "local", rid))
