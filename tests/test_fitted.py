"""``frozenlab calibrate DIR --write-study FILE``: the study of fitted settings runs exactly the
chosen settings of the grid (the same run configs and run ids, so growing it reuses the grid's
runs), on every environment, under the grid's protocol; bad choices and bad paths refused."""

from __future__ import annotations

import json

import pytest

from frozenlab.calibrate import calibrate, shipped_target
from frozenlab.cli import main
from frozenlab.study.config import parse_study, read_study, run_id
from frozenlab.study.fitted import fitted_study_toml, toml_value
from frozenlab.study.store import load_results, load_study
from helpers import finished_study, one_line_error

STUDY = """\
    seeds = 2
    algorithms = ["mc", "sarsa", "q_learning"]
    max_steps = "none"
    step_cap = 300
    [[lakes]]
    map = "4x4"
    episodes = 200
    [[lakes]]
    map = ["SFFF", "FFFF", "FHFF", "FFFG"]
    name = "mine"
    episodes = 150
    [environments]
    original = {}
    reshaped = { rewards = "reshaped" }
    valid = { actions = "valid" }
    [hyperparameters.default]
    epsilon = ["0.05", { kind = "linear", start = 1.0, end = 0.01, episodes = "50%" }]
    alpha = 0.3
    [hyperparameters.mc]
    episodes = [200, 400]
    alpha = ["0.3", "visit_count"]
"""


@pytest.fixture(scope="module")
def grid(tmp_path_factory):
    return finished_study(tmp_path_factory.mktemp("fitted"), STUDY)


def _choices(study: dict) -> list[dict]:
    # the last setting of each (lake, algorithm), so nothing is a default by accident
    return [{"lake": e["lake"], "algorithm": e["algorithm"],
             "setting": e["settings"][-1]["setting"], "distance": 1.5}
            for e in study["settings"]]


def test_the_fitted_study_runs_the_chosen_settings_exactly(grid):
    study = load_study(grid)
    text = fitted_study_toml(study, _choices(study), name="fitted", seeds=5)
    fitted = parse_study(text)
    assert fitted.name == "fitted" and fitted.seeds == (0, 1, 2, 3, 4)
    assert fitted.traces == "full"
    grid_runs = {r["run_id"]: r for r in study["runs"]}
    chosen = {(c["lake"], c["algorithm"], c["setting"]) for c in _choices(study)}
    expected = {rid for rid, r in grid_runs.items()
                if (r["lake"], r["algorithm"], r["setting"]) in chosen}
    fitted_ids = [run_id(r) for r in fitted.runs]
    # seeds 0 and 1 are the grid's own runs; 2..4 are new
    assert expected == {rid for rid, r in zip(fitted_ids, fitted.runs, strict=True)
                        if r["seed"] < 2}
    assert len(fitted.runs) == 2 * 3 * 3 * 5
    # the protocol, the lakes and the environments are the grid's
    assert all(r["max_steps"] is None and r["step_cap"] == 300 for r in fitted.runs)
    assert [lake["map"] for lake in fitted.lakes] == [lake["map"] for lake in study["lakes"]]
    assert [e["name"] for e in fitted.environments] == ["original", "reshaped", "valid"]
    mc = [r for r in fitted.runs if r["algorithm"] == "mc"]
    assert {r["episodes"] for r in mc} == {400}
    assert all(r["alpha"]["kind"] == "visit_count" for r in mc)


def test_the_command_writes_a_study_that_grows_the_grids_runs(grid, tmp_path, capsys):
    path = tmp_path / "fitted.toml"
    assert main(["calibrate", str(grid), "--write-study", str(path), "--seeds", "3",
                 "--name", "mine-fitted"]) == 0
    printed = capsys.readouterr().out
    assert f"study file: {path}" in printed
    fitted = read_study(path)
    cal = calibrate(load_results(grid), shipped_target())
    picked = {(c.lake, c.algorithm): c.setting for c in cal.choices}
    assert fitted.name == "mine-fitted" and len(fitted.seeds) == 3
    assert {c["lake"] for c in fitted.cells} == {"4x4"}  # the report's tables have no "mine"
    study = load_study(grid)
    by_id = {r["run_id"]: r for r in study["runs"]}
    for r in fitted.runs:
        if r["seed"] < 2:
            twin = by_id[run_id(r)]
            assert picked[twin["lake"], twin["algorithm"]] == twin["setting"]
    text = path.read_text()
    assert text.startswith("# A study of fitted settings: each (lake, algorithm) runs")
    assert f"#     frozenlab run {study['name']} --out {grid}" in text
    assert "--write-study fitted.toml --seeds 3 --name mine-fitted" in text


def test_bad_choices_and_paths_are_refused(grid, tmp_path, capsys):
    study = load_study(grid)
    choices = _choices(study)
    with pytest.raises(ValueError, match="has no setting 'nope'"):
        fitted_study_toml(study, [{**choices[0], "setting": "nope"}, *choices[1:]])
    with pytest.raises(ValueError, match="given twice"):
        fitted_study_toml(study, [choices[0], *choices])
    with pytest.raises(ValueError, match="no chosen setting for sarsa on lake '4x4'"):
        fitted_study_toml(study, [c for c in choices
                                  if (c["lake"], c["algorithm"]) != ("4x4", "sarsa")])
    with pytest.raises(ValueError, match="no chosen settings"):
        fitted_study_toml(study, [])
    for argv, message in [
        (["--write-study", str(tmp_path)], "is a directory"),
        (["--write-study", str(tmp_path / "no" / "x.toml")], "does not exist"),
        (["--write-study", str(tmp_path / "x.toml"), "--seeds", "0"], "--seeds 0"),
    ]:
        assert main(["calibrate", str(grid), *argv]) != 0
        assert message in one_line_error(capsys.readouterr().err)
    assert not (tmp_path / "x.toml").exists()


@pytest.mark.parametrize("value, text", [
    (True, "true"), (3, "3"), (0.1, "0.1"), (1e-05, "1e-05"), ("a\"b", '"a\\"b"'),
    ([1, "x"], '[1, "x"]'), ({"kind": "linear", "start": 1.0}, '{ kind = "linear", start = 1.0 }'),
])
def test_toml_values_read_back(value, text):
    assert toml_value(value) == text
    import tomllib

    assert tomllib.loads(f"v = {text}")["v"] == value


def test_toml_value_refuses_what_toml_cannot_hold():
    for bad in (None, float("nan"), float("inf"), object()):
        with pytest.raises(ValueError, match="cannot write"):
            toml_value(bad)
    assert json.dumps(toml_value({"a b": 1})) and toml_value({"a b": 1}) == '{ "a b" = 1 }'


def test_random_lakes_take_the_settings_of_their_lake(grid, tmp_path, capsys):
    study = load_study(grid)
    text = fitted_study_toml(study, _choices(study), seeds=2, lakes=["4x4"], random_lakes=3,
                             traces="binned")
    fitted = parse_study(text)
    names = [lake["name"] for lake in fitted.lakes]
    assert names == ["4x4", "random4x4-0", "random4x4-1", "random4x4-2"]
    assert fitted.traces == "binned"
    for lake in fitted.lakes[1:]:  # 4 of 16 cells are holes, as on the 4x4 lake
        assert sum(row.count("H") for row in lake["map"]) == 4
    base = {(c["algorithm"], c["environment"]): {k: v for k, v in c.items()
                                                 if k not in ("lake", "map")}
            for c in fitted.cells if c["lake"] == "4x4"}
    for c in fitted.cells:
        assert {k: v for k, v in c.items() if k not in ("lake", "map")} == base[
            c["algorithm"], c["environment"]]
    only = parse_study(fitted_study_toml(study, _choices(study), random_lakes=2,
                                         random_of=["mine"]))
    # two lakes of one size: the random ones are named after their lake
    assert [lake["name"] for lake in only.lakes] == ["4x4", "mine", "random-mine-0",
                                                     "random-mine-1"]
    with pytest.raises(ValueError, match="random lakes of 'mine': not a lake written"):
        fitted_study_toml(study, _choices(study), lakes=["4x4"], random_lakes=2,
                          random_of=["mine"])
    with pytest.raises(ValueError, match="lake 'nope': not in the study"):
        fitted_study_toml(study, _choices(study), lakes=["nope"])
    with pytest.raises(ValueError, match="random lakes: expected an integer from 0 to 10000"):
        fitted_study_toml(study, _choices(study), random_lakes=-1)
    path = tmp_path / "lakes.toml"
    assert main(["calibrate", str(grid), "--write-study", str(path), "--lake", "4x4",
                 "--random-lakes", "2", "--traces", "binned", "--json"]) == 0
    capsys.readouterr()
    assert [lake["name"] for lake in read_study(path).lakes] == ["4x4", "random4x4-0",
                                                                 "random4x4-1"]
    assert "--lake 4x4 --random-lakes 2 --traces binned" in path.read_text()
