"""Study files: schema, grid expansion, hyperparameter precedence, run ids, and validation that
collects every mistake with its key path before anything runs."""

from __future__ import annotations

import datetime
import json
import textwrap
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from frozenlab.study import BUILTIN_STUDIES, builtin_study_path, store
from frozenlab.study.checker import kind, kind_phrase
from frozenlab.study.config import (
    STUDY_FORMAT,
    TOP_KEYS,
    TRACES,
    StudyError,
    parse_setting_id,
    parse_study,
    read_study,
    run_id,
    setting_id,
    train_kwargs,
)
from frozenlab.study.grid import TABLE_KEYS
from frozenlab.study.lakes import ENV_KEYS, LAKE_KEYS, RANDOM_KEYS

TINY = """
name = "tiny"
seeds = 2
algorithms = ["mc", "sarsa", "q_learning"]
[[lakes]]
map = "4x4"
episodes = 200
"""


def study(text: str, **kw):
    return parse_study(textwrap.dedent(text), **kw)


def errors(text: str, **kw) -> list[str]:
    with pytest.raises(StudyError) as info:
        study(text, **kw)
    return info.value.errors


# --------------------------------------------------------------------------- the built-in study
def test_builtin_common_study_is_the_report_grid_with_one_setting():
    s = read_study(builtin_study_path("common"))
    assert s.name == "common"
    assert s.algorithms == ("mc", "sarsa", "q_learning")
    assert [lake["name"] for lake in s.lakes] == ["4x4", "10x10"]
    assert [e["name"] for e in s.environments] == ["original", "reshaped", "valid"]
    assert len(s.cells) == 18 and len(s.seeds) == 20 and len(s.runs) == 360
    by_lake = {c["lake"]: c for c in s.cells if c["algorithm"] == "sarsa"}
    for lake in s.lakes:  # ε over half, α over all of each lake's episodes
        cell = by_lake[lake["name"]]
        assert cell["epsilon"] == {"kind": "linear", "start": 1.0, "end": 0.01,
                                   "episodes": lake["episodes"] // 2}
        assert cell["alpha"]["episodes"] == lake["episodes"]
    # a fair test: on each lake every method gets the same γ, ε and α
    for lake in s.lakes:
        cells = [c for c in s.cells if c["lake"] == lake["name"]]
        assert len({(c["gamma"], str(c["epsilon"]), str(c["alpha"])) for c in cells}) == 1
    assert len({run_id(r) for r in s.runs}) == 360


def test_seeds_override():
    s = read_study(builtin_study_path("common"), seeds=3)
    assert s.seeds == (0, 1, 2) and len(s.runs) == 54
    assert s.fingerprint == read_study(builtin_study_path("common")).fingerprint  # seeds not in it


# --------------------------------------------------------------------------- grid expansion
def test_grid_counts_and_order():
    s = study("""
        seeds = [3, 1, 4]
        algorithms = "q-learning"
        lakes = ["4x4", "10x10"]
        episodes = 50
        [environments]
        base = {}
        grid = { rewards = ["original", [5, -2, -0.1]], actions = ["all", "valid"], slip = 0.2 }
    """)
    assert s.seeds == (3, 1, 4) and s.algorithms == ("q_learning",)
    names = [e["name"] for e in s.environments]
    assert names == ["base", "grid[rewards=original,actions=all]",
                     "grid[rewards=original,actions=valid]",
                     "grid[rewards=(5,-2,-0.1),actions=all]",
                     "grid[rewards=(5,-2,-0.1),actions=valid]"]
    assert len(s.cells) == 2 * 5 and len(s.runs) == 2 * 5 * 3
    assert [c["lake"] for c in s.cells[:5]] == ["4x4"] * 5
    assert s.cells[3]["rewards"] == [5.0, -2.0, -0.1] and s.cells[3]["slip"] == 0.2
    assert s.cells[0]["max_steps"] == 100 and s.cells[5]["max_steps"] == 200  # train()'s default
    # a stochastic lake gets train()'s default check, null (the checks' budget), a
    # deterministic one its check after every episode, 1
    assert s.cells[1]["check_every"] is None and s.cells[0]["check_every"] == 1


def test_reward_triple_is_one_scheme_not_a_grid():
    s = study(TINY + '[environments]\ncustom = { rewards = [10, -1, -0.01] }\n')
    assert [e["name"] for e in s.environments] == ["custom"]


def test_lake_forms(tmp_path):
    (tmp_path / "maps").mkdir()
    (tmp_path / "maps" / "mine.txt").write_text("SFF\nFHF\nFFG\n")
    text = """
        seeds = 1
        algorithms = ["sarsa"]
        episodes = 10
        lakes = ["4x4", "maps/mine.txt", { map = ["SF", "FG"], max_steps = 7 },
                 { map = "4x4", name = "again", episodes = 20 }]
    """
    s = study(text, base=tmp_path)
    assert [lake["name"] for lake in s.lakes] == ["4x4", "mine", "lake2", "again"]
    assert s.lakes[1]["map"] == ["SFF", "FHF", "FFG"]
    assert s.lakes[2]["max_steps"] == 7 and s.lakes[3]["episodes"] == 20


# --------------------------------------------------------------------------- hyperparameters
def test_hyperparameter_precedence():
    s = study("""
        seeds = 1
        algorithms = ["mc", "sarsa"]
        [[lakes]]
        map = "4x4"
        episodes = 1000
        hyperparameters = { sarsa = { gamma = 0.5 } }
        [[lakes]]
        map = "10x10"
        episodes = 2000
        [hyperparameters.default]
        gamma = 0.9
        epsilon = { kind = "linear", start = 1, end = 0, episodes = "25%" }
        q_init = 0.5
        [hyperparameters.sarsa]
        gamma = 0.8
        alpha = 0.3
        [hyperparameters.10x10.default]
        gamma = 0.99
        [hyperparameters.10x10.mc]
        alpha = 0.05
        first_visit = false
    """)
    cells = {(c["lake"], c["algorithm"]): c for c in s.cells}
    assert cells["4x4", "mc"]["gamma"] == 0.9
    assert cells["4x4", "sarsa"]["gamma"] == 0.5            # lake.algorithm over algorithm
    assert cells["10x10", "sarsa"]["gamma"] == 0.99         # lake.default over algorithm
    assert cells["10x10", "mc"]["alpha"] == {"kind": "constant", "start": 0.05}
    assert cells["10x10", "mc"]["first_visit"] is False
    assert cells["4x4", "mc"]["first_visit"] is True and "first_visit" not in cells["4x4", "sarsa"]
    assert cells["4x4", "sarsa"]["epsilon"]["episodes"] == 250
    assert cells["10x10", "sarsa"]["epsilon"]["episodes"] == 500
    assert all(c["q_init"] == 0.5 for c in s.cells)


def test_train_kwargs_are_accepted_by_train():
    from frozenlab import train

    s = study(TINY)
    for config in s.runs[:3]:
        result = train(**train_kwargs(config))
        assert result.episodes == 200 and result.config["seed"] == config["seed"]


# --------------------------------------------------------------------------- run ids
def test_run_id_is_stable_and_sensitive():
    s = study("defaults = 1\n" + TINY)  # the rule GOLDEN_RUN_ID was made with
    config = s.runs[0]
    rid = run_id(config)
    assert len(rid) == 16 and int(rid, 16) >= 0
    assert run_id(dict(reversed(list(config.items())))) == rid  # key order does not matter
    same = TINY.replace('name = "tiny"', 'name = "tiny"  # same')
    assert run_id(study("defaults = 1\n" + same).runs[0]) == rid
    for key, value in (("seed", 7), ("gamma", 0.5), ("episodes", 201), ("environment", "x")):
        assert run_id({**config, key: value}) != rid
    # golden value: the id is part of the store's layout, so it must not drift silently
    assert rid == GOLDEN_RUN_ID, rid


GOLDEN_RUN_ID = "20c52dce8717161d"


# --------------------------------------------------------------------------- validation
@pytest.mark.parametrize("text, expected", [
    ("seeds = 1\nalgorithms = ['mc']\nlakes = ['4x4']\nepisodes = -5",
     ["episodes: expected an integer from 1 to 100000000, got -5"]),
    (TINY + "[[lakes]]\nmap = '10x10'\nepisodes = -5\n",
     ["lakes[1].episodes: expected an integer from 1 to 100000000, got -5"]),
    ("colour = 'blue'\n" + TINY, ["colour: unknown key"]),
    (TINY + "colour = 'blue'\n", ["lakes[0].colour: unknown key"]),
    (TINY.replace("seeds = 2", "seeds = '2'"), ["seeds: expected a count N"]),
    (TINY.replace("seeds = 2", "seeds = [1, 1]"), ["seeds[1]: seed 1 given twice"]),
    (TINY.replace('"mc", ', '"mcx", '), ["algorithms[0]: unknown algorithm 'mcx'"]),
    (TINY.replace('"4x4"', '"5x5"'), ["lakes[0].map: '5x5' is neither a built-in map"]),
    (TINY.replace('map = "4x4"', 'map = ["SFH", "FG"]'), ["lakes[0].map: "]),
    (TINY + "[environments]\nx = { rewards = 'big' }\n",
     ["environments.x.rewards: expected 'original', 'reshaped'"]),
    (TINY + "[environments]\nx = { slip = 1.5 }\n",
     ["environments.x.slip: expected a probability in [0, 1], got 1.5"]),
    (TINY + "[environments]\nx = { actions = ['all', 'some'] }\n",
     ["environments.x.actions[1]: expected 'all' or 'valid'"]),
    (TINY + "[hyperparameters.default]\ngamma = 1.5\n",
     ["hyperparameters.default.gamma: expected a number in [0, 1], got 1.5"]),
    (TINY + "[hyperparameters.sarsa]\nalpha = 0\n",
     ["hyperparameters.sarsa.alpha: value = 0 is outside (0, 1]"]),
    (TINY + "[hyperparameters.sarsa]\nepsilon = { kind = 'cosine', start = 1 }\n",
     ["hyperparameters.sarsa.epsilon: unknown schedule kind 'cosine'"]),
    (TINY + "[hyperparameters.sarsa]\nepsilon = 'visit_count'\n",
     ["hyperparameters.sarsa.epsilon: a visit_count schedule is for alpha only"]),
    (TINY + "[hyperparameters.sarsa]\nfirst_visit = false\n",
     ["hyperparameters.sarsa.first_visit: applies to Monte Carlo (mc) only"]),
    (TINY + "[hyperparameters.mc]\nlambda = 0.9\n",
     ["hyperparameters.mc.lambda: unknown hyperparameter"]),
    (TINY + "[hyperparameters.5x5]\n", ["hyperparameters.5x5: unknown key"]),
    (TINY + "[hyperparameters.q]\n", ["hyperparameters.q: unknown key"]),
    (TINY + "[hyperparameters.mc]\nepsilon = { kind = 'linear', start = 1, end = 0, "
     "episodes = '150%' }\n", ["hyperparameters.mc.epsilon: linear episodes share"]),
    ("seeds = 1\n", ["algorithms: missing (required)", "lakes: missing (required)"]),
    ("seeds = 1\nalgorithms = ['mc']\nlakes = ['4x4']\n",
     ["lakes[0].episodes: missing (give it here or at the top level)"]),
    ("seeds = [", ["malformed TOML"]),
])
def test_each_mistake_is_reported_with_its_key_path(text, expected):
    found = errors(text)
    assert len(found) == len(expected), found
    for message, want in zip(found, expected, strict=True):
        assert message.startswith(want), (message, want)


def test_every_mistake_is_collected_at_once():
    found = errors("""
        seeds = 0
        algorithms = ["sarsa", "dqn"]
        colour = 1
        [[lakes]]
        map = "4x4"
        episodes = 0
        [[lakes]]
        map = "nowhere.txt"
        episodes = 10
        max_steps = 1.5
        [environments]
        bad = { rewards = "huge", slip = -1 }
        [hyperparameters.default]
        gamma = "high"
        alpha = { kind = "linear", start = 1, end = 0 }
    """)
    paths = [e.split(":")[0] for e in found]
    assert paths == ["colour", "seeds", "algorithms[1]", "lakes[0].episodes", "lakes[1].map",
                     "lakes[1].max_steps", "environments.bad.rewards", "environments.bad.slip",
                     "hyperparameters.default.gamma", "hyperparameters.default.alpha"], found
    with pytest.raises(StudyError) as info:
        study("seeds = 0\nalgorithms = 'dqn'\nlakes = []\n")
    assert str(info.value).startswith("study file: 3 errors: ")
    assert "\n" not in str(info.value)


def test_hyperparameter_errors_found_once_per_source():
    found = errors(TINY + '[[lakes]]\nmap = "10x10"\nepisodes = 300\n'
                   "[hyperparameters.default]\ngamma = 2\n")
    assert found == ["hyperparameters.default.gamma: expected a number in [0, 1], got 2"]


def test_duplicate_key_in_lake_and_top_level_table():
    found = errors(TINY.replace('episodes = 200', 'episodes = 200\nhyperparameters = '
                                '{ mc = { gamma = 0.5 } }') + '[hyperparameters.4x4.mc]\n'
                   'gamma = 0.6\n')
    assert len(found) == 1 and "also given at" in found[0]


def test_missing_and_unreadable_files(tmp_path):
    with pytest.raises(StudyError, match="no such file"):
        read_study(tmp_path / "none.toml")
    with pytest.raises(StudyError, match="is a directory"):
        read_study(tmp_path)
    bad = tmp_path / "bad.toml"
    bad.write_bytes(b"name = '\xff'\n")
    with pytest.raises(StudyError, match="not UTF-8"):
        read_study(bad)


# --------------------------------------------------------------------------- fuzz
BASE = textwrap.dedent("""
    name = "fuzz"
    seeds = [0, 1]
    algorithms = ["mc", "sarsa"]
    [[lakes]]
    map = "4x4"
    episodes = 20
    max_steps = 30
    [environments]
    original = { rewards = "original", actions = "all" }
    valid = { actions = ["valid", "all"], slip = 0.1 }
    [hyperparameters.default]
    gamma = 0.9
    epsilon = { kind = "linear", start = 1.0, end = 0.01, episodes = "50%" }
    [hyperparameters.mc]
    alpha = "visit_count"
""")


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.data())
def test_mutated_study_text_is_valid_or_one_study_error(data):
    """Random edits of a valid file: either a valid study or a StudyError, never anything else."""
    text = BASE
    for _ in range(data.draw(st.integers(1, 4))):
        i = data.draw(st.integers(0, len(text)))
        j = data.draw(st.integers(i, min(len(text), i + 8)))
        repl = data.draw(st.sampled_from(["", "-", "0", "1e9", "\"", "'x'", "[", "]", "{", "}",
                                          "=", "\n", ".", "true", "[]", "{}", "-1", "nan",
                                          "inf", "1.5", "\"10x10\"", "\"%\"", "q_learning"]))
        text = text[:i] + repl + text[j:]
    try:
        s = parse_study(text)
    except StudyError as exc:
        assert exc.errors and all("\n" not in e for e in exc.errors)
    else:
        assert s.runs and all(len(run_id(r)) == 16 for r in s.runs)


def test_builtin_report_study_runs_the_calibration_sweeps_fitted_settings():
    """report.toml is written by `frozenlab calibrate ... --write-study`: each (lake, algorithm)
    runs one setting of the calibration sweep (its hyperparameters exactly; the safety cap may be
    longer) in the three environments, under the report's protocol, on seeds none of which the
    sweep ran: no run that chose a setting is counted."""
    report = read_study(builtin_study_path("report"))
    sweep = read_study(builtin_study_path("calibration"))
    assert report.name == "report" and len(report.seeds) == 20 and report.traces == "full"
    assert len(report.cells) == 18 and len(report.runs) == 360
    assert set(report.seeds).isdisjoint(sweep.seeds)

    def key(cell):
        return json.dumps({k: v for k, v in cell.items() if k not in ("step_cap", "setting")},
                          sort_keys=True)

    sweep_cells = {key(c): c for c in sweep.cells}
    settings: dict[tuple[str, str], set[str]] = {}
    for cell in report.cells:
        assert cell["max_steps"] is None and cell["step_cap"] >= 1000  # no step limit
        twin = sweep_cells[key(cell)]  # the sweep's cell of that setting
        settings.setdefault((twin["lake"], twin["algorithm"]), set()).add(twin["setting"])
    assert len(settings) == 6 and all(len(s) == 1 for s in settings.values())
    # the file names each fitted setting above its table
    text = builtin_study_path("report").read_text()
    for (lake, alg), (setting,) in settings.items():
        assert f"# setting {setting}" in text
        assert f"[hyperparameters.{lake}.{alg}]" in text


def test_builtin_calibration_sweep():
    s = read_study(builtin_study_path("calibration"))
    assert s.name == "calibration" and len(s.seeds) == 4 and len(s.runs) == 8352
    assert all(c["max_steps"] is None for c in s.cells)
    per = {(e["lake"], e["algorithm"]): e for e in s.settings}
    # ε 6 (5 for Monte Carlo on 10x10) x α 3 (Monte Carlo 4) x γ 3 x training length 2
    assert len(per["4x4", "mc"]["settings"]) == 144 and len(per["10x10", "mc"]["settings"]) == 120
    assert len(per["10x10", "sarsa"]["settings"]) == 108
    assert per["10x10", "mc"]["axes"] == ["episodes", "epsilon", "alpha", "gamma"]


def test_builtin_lakes_study_trains_the_fitted_10x10_settings_on_random_lakes():
    report = read_study(builtin_study_path("report"))
    lakes = read_study(builtin_study_path("lakes"))
    # 20 random lakes; the built-in 10x10 map is the random lake of seed 2, so seed 2 is skipped
    assert [lake["name"] for lake in lakes.lakes] == ["4x4", "10x10"] + [
        f"random10x10-{k}" for k in (0, 1, *range(3, 21))]

    def hyper(cell):
        return {k: v for k, v in cell.items() if k not in ("lake", "map")}

    fitted = {(c["lake"], c["algorithm"], c["environment"]): hyper(c) for c in report.cells}
    assert len(lakes.cells) == 22 * 9 and lakes.traces == "binned"
    for cell in lakes.cells:
        lake = "4x4" if cell["lake"] == "4x4" else "10x10"
        assert hyper(cell) == fitted[lake, cell["algorithm"], cell["environment"]]
    for lake in lakes.lakes[2:]:
        assert sum(row.count("H") for row in lake["map"]) == 25
    assert len({tuple(lake["map"]) for lake in lakes.lakes}) == 22  # 22 different maps


# --------------------------------------------------------------------------- the manual
DOCS = Path(__file__).parents[1] / "docs" / "studies.md"


def test_the_manual_lists_every_key_with_its_type_and_default():
    text = DOCS.read_text()
    rows = {line.split("|")[1].strip().strip("`") for line in text.splitlines()
            if line.startswith("| `")}
    for keys in (TOP_KEYS, LAKE_KEYS, RANDOM_KEYS, ENV_KEYS, TABLE_KEYS):
        assert set(keys) <= rows, set(keys) - rows
    assert "../" not in text  # it names files from the repository's root


def test_the_manuals_example_study_is_what_it_says():
    block = DOCS.read_text().split("## An example\n\n```toml\n", 1)[1].split("```", 1)[0]
    s = parse_study(block)
    assert (len(s.cells), len(s.runs)) == (24, 240)  # the counts the page gives
    assert [x["setting"] for x in s.settings_of("big", "q-learning")] == ["gamma=0.9",
                                                                            "gamma=0.99"]
    cell = next(c for c in s.cells if c["lake"] == "big")
    assert cell["max_steps"] is None and cell["step_cap"] == 1000


# --------------------------------------------------------------------------- names and formats
def test_setting_ids_read_back_into_their_labels():
    paths = [Path(str(builtin_study_path(n))) for n in BUILTIN_STUDIES]
    paths.append(Path(__file__).parents[1] / "src" / "frozenlab" / "examples" / "sweep.toml")
    seen = 0
    for path in paths:
        for entry in read_study(path).settings:
            for point in entry["settings"]:
                labels = parse_setting_id(point["setting"])
                assert labels == point["labels"] and list(labels) == entry["axes"]
                assert setting_id(labels) == point["setting"]
                seen += 1
    assert seen > 100
    assert parse_setting_id("default") == {} and setting_id({}) == "default"


@pytest.mark.parametrize("sid", ["", "  ", None, "alpha", "alpha=", "=0.1", "alpha=0.1=2",
                                 "alpha=0.1,alpha=0.2", "alpha=0.1,"])
def test_a_malformed_setting_id_is_one_line(sid):
    with pytest.raises(ValueError) as info:
        parse_setting_id(sid)
    assert str(info.value).startswith("setting: ") and "\n" not in str(info.value)


def test_study_json_format_is_the_stores():
    assert parse_study(TINY).to_dict()["format"] == STUDY_FORMAT == store.STUDY_FORMAT
    assert TRACES == store.TRACES and TRACES[0] == parse_study(TINY).traces == "binned"


@pytest.mark.parametrize("value, name, phrase", [
    (True, "boolean", "a boolean"), (3, "integer", "an integer"), (0.5, "number", "a number"),
    ("x", "string", "a string"), ([1], "list", "a list"), ({"a": 1}, "table", "a table"),
    (datetime.date(2024, 1, 1), "date", "date"),
])
def test_one_kind_ladder(value, name, phrase):
    assert (kind(value), kind_phrase(value)) == (name, phrase)


def test_type_mistakes_name_the_kind_and_grid_kinds_merge_numbers():
    assert errors("seeds = 1\nalgorithms = 'sarsa'\nepisodes = 5\nlakes = [5]\n") == [
        "lakes[0]: expected a map name, a map file or a table, got an integer 5"]
    # integers and floats are one kind in a grid; numbers and strings are not
    assert len(study(TINY + "[hyperparameters.default]\ngamma = [1, 0.9]\n").cells) == 6
    assert errors(TINY + "[hyperparameters.default]\nq_init = [1, 'a']\n") == [
        "hyperparameters.default.q_init: expected values of one kind, got numbers and strings "
        '[1, "a"]']
