"""The Ray backend against a local Ray instance: the same runs as Ray tasks give bit-identical
traces and Q tables to the local backend. Skipped when Ray is not installed, unless ``$CI`` is
set (then a missing Ray is a failure). Slow: each test starts a Ray instance."""

from __future__ import annotations

import json
import textwrap

import pytest

from frozenlab.cli import main
from frozenlab.study.config import parse_study, run_id
from frozenlab.study.runner import run_study
from frozenlab.study.store import load_run

pytestmark = [pytest.mark.ray, pytest.mark.slow]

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
def ray(skip_or_fail):
    try:
        import ray
    except ModuleNotFoundError:
        skip_or_fail("ray is not installed")
    return ray


def test_ray_backend_is_bit_identical_to_local(ray, tmp_path, capsys, write_study,
                                               assert_same_runs):
    path = write_study(tmp_path, STUDY, "ray.toml")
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
    assert_same_runs(tmp_path / "ray", tmp_path / "local", [run_id(c) for c in study.runs])
    for config in study.runs:
        assert load_run(tmp_path / "ray", run_id(config))["config"] == config
    # resuming with Ray skips everything, without needing to start it
    again = run_study(study, tmp_path / "ray", backend="ray", workers=2,
                      notice=lambda line: None)
    assert again.computed == 0 and again.skipped == 12


def test_ray_already_initialized_is_used_and_left_running(ray, tmp_path, assert_same_runs):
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
    assert_same_runs(tmp_path / "out", tmp_path / "local", [run_id(c) for c in study.runs])
