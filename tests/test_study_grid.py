"""Grids in study files: hyperparameter and lake arrays as axes, settings and their ids, run ids
that ignore the setting label, random lakes, and the refusals of bad grids (one line each, with
its key path, nothing built, nothing written)."""

from __future__ import annotations

import hashlib
import itertools
import json
import os
import subprocess
import sys
import textwrap
import tracemalloc
from pathlib import Path

import pytest

from frozenlab.defaults import Q_INIT
from frozenlab.maps import LakeMap
from frozenlab.study import builtin_study_path
from frozenlab.study.config import (
    MAX_RUNS,
    Study,
    StudyError,
    parse_study,
    read_study,
    run_id,
    setting_label,
    train_kwargs,
)
from helpers import one_line_error

CORPUS = Path(__file__).parent / "corpus" / "studies"


def study(text: str, **kw) -> Study:
    return parse_study(textwrap.dedent(text), **kw)


def errors(text: str, **kw) -> list[str]:
    with pytest.raises(StudyError) as info:
        study(text, **kw)
    return info.value.errors


def without_setting(config: dict) -> dict:
    return {k: v for k, v in config.items() if k != "setting"}


# --------------------------------------------------------------------------- nothing moved
# Digests of the run ids (in order) and fingerprints of every valid study that existed before
# grids, computed with the code of commit 20fbc5e: sha256(",".join(run ids))[:16]. The built-in
# common.toml is the old report.toml under the name "common": the same runs, and a fingerprint
# of its own (the study's name is in it).
GOLDEN = {
    "common.toml": ("1d14d433503c6330", "41208a242948bc46", 360),
    "ok_aliases.toml": ("873eff26c70cf4d6", "65d055f916f33137", 2),
    "ok_all_algorithms.toml": ("429d30c46f4b1800", "d70663807a9a9876", 5),
    "ok_comments_unicode.toml": ("432d059d2860f93b", "af7bd28d23a72f12", 1),
    "ok_custom_rewards.toml": ("103da50cea4049a4", "c74f9f2b0ddeb595", 1),
    "ok_env_grid.toml": ("433b622f236d1642", "fbc54a16fbefa67a", 4),
    "ok_lake_hyperparameters.toml": ("64d768df387fecac", "d3e3b9a32def014b", 2),
    "ok_lake_strings.toml": ("8eb3a879fe5fdcd6", "27f6d1e55de5da30", 2),
    "ok_minimal.toml": ("432d059d2860f93b", "402d0f1e9dc39871", 1),
    "ok_rows_map.toml": ("62e965e836239e1a", "22cec71c08dc50cc", 1),
    "ok_schedules.toml": ("01a929e1a0da3f66", "28dbb9a226325be7", 1),
    "ok_seed_list.toml": ("19bb6ddc51a38a3a", "50152039497d488a", 3),
    # its slippery run: check_every null (the exact check's budget, issue 19) where it was 1,
    # a new id (its deterministic run keeps its id, 9762012ca92465c8): a directory holding
    # the old run, checked by the old iteration, is refused rather than mixed with new runs
    "ok_slippery.toml": ("c91fc39235102bba", "73fbb2bfcbac2a56", 2),
    "ok_top_level_lake_table.toml": ("b25116e45082c2e8", "626ad7cc9ac016d8", 1),
}


@pytest.mark.parametrize("name", sorted(GOLDEN))
def test_existing_studies_keep_their_run_ids_and_fingerprints(name):
    path = Path(builtin_study_path("common")) if name == "common.toml" else CORPUS / name
    s = read_study(path)
    ids = [run_id(r) for r in s.runs]
    digest, fingerprint, n = GOLDEN[name]
    assert len(ids) == n
    assert hashlib.sha256(",".join(ids).encode()).hexdigest()[:16] == digest
    assert s.fingerprint == fingerprint
    assert {c["setting"] for c in s.cells} == {"default"}  # no axis: one setting each
    assert all(e["axes"] == [] and [x["setting"] for x in e["settings"]] == ["default"]
               for e in s.settings)


def test_traces_is_a_storage_option_not_part_of_any_run():
    text = Path(builtin_study_path("common")).read_text()
    assert '\ntraces = "full"' in text
    base = parse_study(text.replace('\ntraces = "full"', "\n", 1))
    assert base.traces == "binned"
    full = parse_study(text)
    assert full.traces == "full"
    assert [run_id(r) for r in full.runs] == [run_id(r) for r in base.runs]
    assert full.fingerprint == base.fingerprint
    assert full.to_dict()["traces"] == "full"
    assert Study.from_dict(json.loads(json.dumps(full.to_dict()))).traces == "full"


# --------------------------------------------------------------------------- sizes and order
MULTI = """
    seeds = 3
    algorithms = ["mc", "sarsa", "q_learning"]
    episodes = [100, 200]                    # every lake without its own: an axis of 2
    [[lakes]]
    map = "4x4"
    [[lakes]]
    map = "10x10"
    episodes = 300                           # no episodes axis on 10x10
    max_steps = [150, 200]
    [environments]
    original = {}
    reshaped = { rewards = "reshaped" }
    [hyperparameters.default]
    gamma = [0.9, 0.95, 0.99]
    [hyperparameters.mc]
    alpha = ["visit_count", "0.1"]
    [hyperparameters.sarsa]
    gamma = 0.99                             # a single value replaces the default layer's array
    [hyperparameters.10x10.q_learning]
    epsilon = [{ kind = "constant", start = 0.1 }, { kind = "constant", start = 0.2 }]
    q_init = [0.0, 1.0]
"""


def test_grid_sizes_multiply_across_axes_and_layers():
    s = study(MULTI)
    per = {(e["lake"], e["algorithm"]): e for e in s.settings}
    # 4x4: episodes 2; mc × gamma 3 × alpha 2, sarsa × 1, q_learning × gamma 3
    # 10x10: max_steps 2; mc × 3 × 2, sarsa × 1, q_learning × gamma 3 × epsilon 2 × q_init 2
    expected = {("4x4", "mc"): 12, ("4x4", "sarsa"): 2, ("4x4", "q_learning"): 6,
                ("10x10", "mc"): 12, ("10x10", "sarsa"): 2, ("10x10", "q_learning"): 24}
    assert {k: len(v["settings"]) for k, v in per.items()} == expected
    assert list(per) == [(lake, a) for lake in ("4x4", "10x10")
                         for a in ("mc", "sarsa", "q_learning")]
    assert per["4x4", "mc"]["axes"] == ["episodes", "alpha", "gamma"]
    assert per["10x10", "q_learning"]["axes"] == ["max_steps", "epsilon", "gamma", "q_init"]
    assert per["10x10", "sarsa"]["axes"] == ["max_steps"]
    n_cells = 2 * (12 + 2 + 6) + 2 * (12 + 2 + 24)  # 2 environments on each lake
    assert len(s.cells) == n_cells == 116
    assert len(s.runs) == n_cells * 3
    assert len({run_id(r) for r in s.runs}) == len(s.runs)  # every run distinct
    assert s.lakes[0]["episodes"] == [100, 200] and s.lakes[1]["max_steps"] == [150, 200]
    assert s.lakes[1]["episodes"] == 300


def test_cells_are_ordered_lake_environment_algorithm_setting_and_runs_are_paired():
    s = study(MULTI)
    lakes = ["4x4", "10x10"]
    envs = ["original", "reshaped"]
    algos = ["mc", "sarsa", "q_learning"]
    keys = [(lakes.index(c["lake"]), envs.index(c["environment"]), algos.index(c["algorithm"]))
            for c in s.cells]
    assert keys == sorted(keys)
    for (lake, env, algo), group in itertools.groupby(
            s.cells, key=lambda c: (c["lake"], c["environment"], c["algorithm"])):
        ids = [c["setting"] for c in group]
        assert ids == [x["setting"] for x in s.settings_of(lake, algo)], (lake, env, algo)
    runs = s.runs
    assert [r["seed"] for r in runs[:6]] == [0, 1, 2, 0, 1, 2]  # seeds innermost
    for i, cell in enumerate(s.cells):  # seed k is seed k in every setting
        assert [r["seed"] for r in runs[3 * i:3 * i + 3]] == [0, 1, 2]
        assert all(without_setting(r) == {**without_setting(cell), "seed": r["seed"]}
                   for r in runs[3 * i:3 * i + 3])


def test_grid_order_is_the_product_of_the_axes_last_fastest():
    s = study(MULTI)
    ids = [x["setting"] for x in s.settings_of("4x4", "mc")]
    assert ids[:4] == ["episodes=100,alpha=visit_count,gamma=0.9",
                       "episodes=100,alpha=visit_count,gamma=0.95",
                       "episodes=100,alpha=visit_count,gamma=0.99",
                       "episodes=100,alpha=0.1,gamma=0.9"]
    assert ids[-1] == "episodes=200,alpha=0.1,gamma=0.99"
    assert s.settings_of("4x4", "q-learning")[0]["setting"] == "episodes=100,gamma=0.9"
    with pytest.raises(KeyError):
        s.settings_of("8x8", "mc")


def test_precedence_higher_layer_replaces_lower_list_or_not():
    s = study(MULTI)
    sarsa = [c for c in s.cells if c["algorithm"] == "sarsa"]
    assert {c["gamma"] for c in sarsa} == {0.99}
    q10 = [c for c in s.cells if (c["lake"], c["algorithm"]) == ("10x10", "q_learning")]
    assert {c["epsilon"]["start"] for c in q10} == {0.1, 0.2}
    q4 = [c for c in s.cells if (c["lake"], c["algorithm"]) == ("4x4", "q_learning")]
    assert {json.dumps(c["epsilon"]) for c in q4} == {  # train()'s default on each length
        json.dumps({"kind": "linear", "start": 1.0, "end": 0.01, "episodes": 50}),
        json.dumps({"kind": "linear", "start": 1.0, "end": 0.01, "episodes": 100})}
    # a lake's array replaces a global single value
    t = study("""
        seeds = 1
        algorithms = ["sarsa"]
        lakes = ["4x4", "10x10"]
        episodes = 10
        [hyperparameters.sarsa]
        alpha = 0.3
        [hyperparameters.4x4.default]
        alpha = [0.1, 0.2]
    """)
    assert [c["alpha"]["start"] for c in t.cells] == [0.1, 0.2, 0.3]
    assert [c["setting"] for c in t.cells] == ["alpha=0.1", "alpha=0.2", "default"]


# --------------------------------------------------------------------------- setting ids
@pytest.mark.parametrize("value, label", [
    (0.1, "0.1"), (1.0, "1"), (1, "1"), (0.99, "0.99"), (1e-05, "1e-05"), (-2.5, "-2.5"),
    (1e20, "1e+20"), (0.30000000000000004, "0.30000000000000004"), (True, "true"),
    (False, "false"), ("visit_count", "visit_count"),
    (" linear:1:0.01:5000 ", "linear:1:0.01:5000"),
    ({"kind": "linear", "start": 1.0, "end": 0.01, "episodes": "50%"}, "linear:1:0.01:50%"),
    ({"episodes": " 50 %", "end": 0.05, "start": 0.5, "kind": "linear"}, "linear:0.5:0.05:50%"),
    ({"kind": "linear", "start": 1, "end": 0, "episodes": 5000}, "linear:1:0:5000"),
    ({"kind": "exponential", "start": 1.0, "decay": 0.999}, "exponential:1:0.999:0"),
    ({"kind": "exponential", "start": 1.0, "decay": 0.999, "floor": 0.01},
     "exponential:1:0.999:0.01"),
    ({"kind": "visit_count"}, "visit_count:1"), ({"kind": "visit-count", "power": 0.75},
                                                 "visit_count:0.75"),
    ({"start": 0.2}, "constant:0.2"), ({"kind": "constant", "value": 0.3}, "constant:0.3"),
])
def test_setting_label(value, label):
    assert setting_label(value) == label


def test_setting_ids_exactly():
    s = study("""
        seeds = 1
        algorithms = ["mc", "q_learning"]
        [[lakes]]
        map = "4x4"
        episodes = [40]
        max_steps = [20, 30]
        [hyperparameters.default]
        gamma = [0.99]                        # written before alpha and epsilon: order is fixed
        alpha = [0.1]
        epsilon = [{ kind = "linear", start = 1.0, end = 0.01, episodes = "50%" }]
        [hyperparameters.mc]
        first_visit = [false]
        q_init = [1e-05]
        check_every = [3]
        learn_truncated = [true]
    """)
    assert [x["setting"] for x in s.settings_of("4x4", "q_learning")] == [
        "episodes=40,max_steps=20,epsilon=linear:1:0.01:50%,alpha=0.1,gamma=0.99",
        "episodes=40,max_steps=30,epsilon=linear:1:0.01:50%,alpha=0.1,gamma=0.99"]
    assert s.settings_of("4x4", "mc")[0]["setting"] == (
        "episodes=40,max_steps=20,epsilon=linear:1:0.01:50%,alpha=0.1,gamma=0.99,q_init=1e-05,"
        "check_every=3,first_visit=false,learn_truncated=true")
    first = s.settings_of("4x4", "mc")[0]
    assert first["values"]["epsilon"] == {"kind": "linear", "start": 1.0, "end": 0.01,
                                          "episodes": "50%"}  # as written
    assert first["labels"]["q_init"] == "1e-05" and first["values"]["q_init"] == 1e-05
    assert s.cells[0]["epsilon"]["episodes"] == 20  # resolved in the cell
    assert study("""
        seeds = 1
        algorithms = "sarsa"
        lakes = ["4x4"]
        episodes = 10
        [hyperparameters.default]
        alpha = ["visit_count", "linear:0.5:0.05:3000", { kind = "visit_count", power = 0.8 }]
    """).cells[2]["setting"] == "alpha=visit_count:0.8"


STABLE = """
seeds = 2
algorithms = ["mc", "sarsa"]
[[lakes]]
map = { random = "6x7", holes = 0.2, seeds = [2, 5] }
episodes = [30, 60]
[hyperparameters.default]
gamma = [0.9, 0.99, 1.0]
epsilon = [{ kind = "linear", start = 1.0, end = 0.01, episodes = "50%" }, "0.1",
           { kind = "exponential", start = 1, decay = 0.95, floor = 0.05 }]
q_init = [0.1, 1e-07, -3]
[hyperparameters.mc]
first_visit = [true, false]
"""

CHILD = """
import json, locale, sys
try:
    locale.setlocale(locale.LC_ALL, "")
except locale.Error:
    pass
from frozenlab.study.config import parse_study, run_id
s = parse_study(sys.stdin.read())
print(json.dumps([[r["setting"], run_id(r)] for r in s.runs]))
"""


def test_setting_ids_and_run_ids_are_the_same_in_other_processes():
    here = [[r["setting"], run_id(r)] for r in parse_study(STABLE).runs]
    assert len(here) == 2 * 2 * (2 * 3 * 3 * 3 * 2 + 2 * 3 * 3 * 3)  # lakes × seeds × settings
    for hashseed, lang in (("1", "C"), ("4242", "C.UTF-8")):
        env = {"PYTHONHASHSEED": hashseed, "LC_ALL": lang, "PATH": os.environ.get("PATH", ""),
               **{k: os.environ[k] for k in ("PYTHONPATH", "NUMBA_CACHE_DIR") if k in os.environ}}
        out = subprocess.run([sys.executable, "-c", CHILD], input=STABLE, env=env,
                             capture_output=True, text=True, check=True, timeout=120)
        assert json.loads(out.stdout) == here


# --------------------------------------------------------------------------- run configs
GRID = """
seeds = [0, 7]
algorithms = ["sarsa"]
[[lakes]]
map = "4x4"
episodes = [40, 80]
[hyperparameters.default]
gamma = [0.9, 0.99]
epsilon = [{ kind = "linear", start = 1.0, end = 0.01, episodes = "50%" }, "0.1"]
"""

SINGLE = """
seeds = [0, 7]
algorithms = ["sarsa"]
[[lakes]]
map = "4x4"
episodes = {episodes}
[hyperparameters.default]
gamma = {gamma}
epsilon = {epsilon}
"""


def test_each_grid_run_is_the_single_value_study_of_its_setting():
    grid = parse_study(GRID)
    by_setting = {}
    for r in grid.runs:
        by_setting.setdefault(r["setting"], []).append(r)
    epsilons = {'{ kind = "linear", start = 1.0, end = 0.01, episodes = "50%" }':
                "linear:1:0.01:50%", '"0.1"': "0.1"}
    seen = 0
    for episodes, (eps_text, eps_label), gamma in itertools.product(
            (40, 80), epsilons.items(), ("0.9", "0.99")):
        single = parse_study(SINGLE.format(episodes=episodes, gamma=gamma, epsilon=eps_text))
        assert [c["setting"] for c in single.cells] == ["default"]
        sid = f"episodes={episodes},epsilon={eps_label},gamma={gamma}"
        runs = by_setting[sid]
        assert len(runs) == len(single.runs) == 2
        for a, b in zip(runs, single.runs, strict=True):
            assert run_id(a) == run_id(b)
            assert without_setting(a) == without_setting(b)
            assert train_kwargs(a) == train_kwargs(b)
            assert "setting" not in train_kwargs(a)
        seen += 1
    assert seen == len(by_setting) == 8


def test_a_grid_run_trains_as_its_single_value_study():
    from frozenlab import train

    grid = parse_study(GRID)
    run = next(r for r in grid.runs if r["setting"] == "episodes=80,epsilon=0.1,gamma=0.9"
               and r["seed"] == 7)
    single = parse_study(SINGLE.format(episodes=80, gamma=0.9, epsilon=0.1)).runs[1]
    a, b = train(**train_kwargs(run)), train(**train_kwargs(single))
    assert a.config == b.config and (a.q == b.q).all() and (a.outcomes == b.outcomes).all()
    assert a.config["epsilon"] == {"kind": "constant", "start": 0.1}


def test_run_id_ignores_the_setting_label():
    s = parse_study(GRID)
    config = s.runs[3]
    rid = run_id(config)
    assert run_id({**config, "setting": "something else"}) == rid
    assert run_id(without_setting(config)) == rid
    assert run_id({**config, "gamma": 0.5}) != rid  # still sensitive to the run itself
    # adding an axis (relabelling every setting) keeps the ids of the runs already there
    one = parse_study(SINGLE.format(episodes=40, gamma=0.9, epsilon=0.1))
    more = parse_study(SINGLE.format(episodes="[40, 80]", gamma="[0.9, 0.5]", epsilon=0.1))
    assert {run_id(r) for r in one.runs} < {run_id(r) for r in more.runs}
    assert [r["setting"] for r in more.runs[:2]] == ["episodes=40,gamma=0.9"] * 2


def test_study_dict_round_trip_keeps_settings_and_old_dicts_get_default():
    s = parse_study(GRID)
    data = json.loads(json.dumps(s.to_dict()))
    assert [r["run_id"] for r in data["runs"]] == [run_id(r) for r in s.runs]
    back = Study.from_dict(data)
    assert back.cells == s.cells and back.settings == s.settings and back.traces == "binned"
    assert back.fingerprint == s.fingerprint
    assert back.with_seeds([9]).settings == s.settings
    # a study.json written before settings existed: no "setting", "settings" or "traces"
    old = parse_study(SINGLE.format(episodes=40, gamma=0.9, epsilon=0.1)).to_dict()
    for key in ("settings", "traces"):
        del old[key]
    for cell in old["cells"]:
        del cell["setting"]
    restored = Study.from_dict(old)
    assert [c["setting"] for c in restored.cells] == ["default"]
    assert restored.settings == ({"lake": "4x4", "algorithm": "sarsa", "axes": [],
                                  "settings": [{"setting": "default", "values": {},
                                                "labels": {}}]},)
    assert restored.fingerprint == old["fingerprint"]


# --------------------------------------------------------------------------- refusals
HEAD = """
seeds = 1
algorithms = ["mc", "sarsa"]
[[lakes]]
map = "4x4"
episodes = 20
"""


@pytest.mark.parametrize("extra, expected", [
    ("[hyperparameters.default]\ngamma = []",
     ["hyperparameters.default.gamma: expected at least one value, got an empty list"]),
    ("[hyperparameters.sarsa]\nalpha = [0.1, 0.5, 1.5]",
     ["hyperparameters.sarsa.alpha[2]: value = 1.5 is outside (0, 1]"]),
    ("[hyperparameters.default]\ngamma = [0.9, 'high']",
     ['hyperparameters.default.gamma: expected values of one kind, got numbers and strings '
      '[0.9, "high"]']),
    ("[hyperparameters.sarsa]\nalpha = [0.1, 'visit_count']",
     ['hyperparameters.sarsa.alpha: expected values of one kind, got numbers and strings '
      '[0.1, "visit_count"] (write every schedule as a string or a table: "0.1", '
      '"visit_count", { kind = ... })']),
    ("[hyperparameters.sarsa]\nepsilon = [0.1, { kind = 'constant', start = 0.2 }]",
     ['hyperparameters.sarsa.epsilon: expected values of one kind, got numbers and tables '
      '[0.1, {"kind": "constant", "start": 0.2}] (write every schedule as a string or a table: '
      '"0.1", "visit_count", { kind = ... })']),
    ("[hyperparameters.mc]\nfirst_visit = [true, 1]",
     ["hyperparameters.mc.first_visit: expected values of one kind, got booleans and numbers "
      "[true, 1]"]),
    ("[hyperparameters.default]\ngamma = [0.9, [0.99]]",
     ["hyperparameters.default.gamma[1]: expected one value, got a list [0.99]; a grid is one "
      "flat list of values"]),
    ("[hyperparameters.default]\ngamma = [0.9, 0.99, 0.9]",
     ["hyperparameters.default.gamma[2]: value 0.9 given twice (also at [0]); each value of a "
      "grid must differ"]),
    ("[hyperparameters.default]\nq_init = [1, 1.0]",
     ["hyperparameters.default.q_init[1]: value 1 given twice (also at [0]); each value of a "
      "grid must differ"]),
    ("[hyperparameters.default]\nepsilon = ['0.1', { kind = 'constant', start = 0.1 }]",
     ["hyperparameters.default.epsilon[1]: the same schedule as [0] (0.1); each value of a grid "
      "must differ"]),
    ("[hyperparameters.default]\nepsilon = [{ kind = 'linear', start = 1, end = 0, episodes = "
     "'50%' }, 'linear:1:0:10']",
     ["hyperparameters.default.epsilon[1]: the same schedule as [0] on lake '4x4' with 20 "
      "episodes (linear 1→0 over 10); each value of a grid must differ"]),
    ("[hyperparameters.sarsa]\ncheck_every = [2, 0]",
     ["hyperparameters.sarsa.check_every[1]: expected an integer >= 1, got 0"]),
    ("[hyperparameters.sarsa]\nfirst_visit = [true, false]",
     ["hyperparameters.sarsa.first_visit: applies to Monte Carlo (mc) only"]),
    ("[hyperparameters.mc]\nlearn_truncated = [true, 'no']",
     ['hyperparameters.mc.learn_truncated: expected values of one kind, got booleans and strings '
      '[true, "no"]']),
    ("[hyperparameters.4x4.mc]\nq_init = [0, nan]",
     ["hyperparameters.4x4.mc.q_init[1]: expected a finite number, got nan"]),
    ("[hyperparameters.4x4.sarsa]\nepsilon = ['linear:1:0.01:5000', 'cosine:1']",
     ["hyperparameters.4x4.sarsa.epsilon[1]: unknown schedule kind 'cosine', expected one of "
      "constant, linear, exponential, visit_count"]),
    ("traces = 'all'",
     ["traces: expected 'binned' (learning curves) or 'full' (every episode), got 'all'"]),
])
def test_bad_grid_is_refused_with_its_key_path(extra, expected):
    # a top-level key must come before the first table
    text = extra + "\n" + HEAD if extra.startswith("traces") else HEAD + extra + "\n"
    assert errors(text) == expected


@pytest.mark.parametrize("text, expected", [
    ("seeds = 1\nalgorithms = 'mc'\nlakes = ['4x4']\nepisodes = []\n",
     ["episodes: expected at least one value, got an empty list"]),
    ("seeds = 1\nalgorithms = 'mc'\nlakes = ['4x4']\nepisodes = [10, 0]\n",
     ["episodes[1]: expected an integer from 1 to 100000000, got 0"]),
    ("seeds = 1\nalgorithms = 'mc'\n[[lakes]]\nmap = '4x4'\nepisodes = [10, 20, 10]\n",
     ["lakes[0].episodes[2]: value 10 given twice (also at [0]); each value of a grid must "
      "differ"]),
    ("seeds = 1\nalgorithms = 'mc'\nepisodes = 5\n[[lakes]]\nmap = '4x4'\nmax_steps = [10, 2.5]\n",
     ["lakes[0].max_steps[1]: expected an integer from 1 to 10000000 or \"none\" (no step "
      "limit), got 2.5"]),
    ("seeds = 1\nalgorithms = 'mc'\nepisodes = 5\n[[lakes]]\nmap = '4x4'\nmax_steps = [[10]]\n",
     ["lakes[0].max_steps[0]: expected one value, got a list [10]; a grid is one flat list of "
      "values"]),
])
def test_bad_lake_axis_is_refused(text, expected):
    assert errors(text) == expected


def test_every_grid_mistake_is_collected_at_once():
    found = errors(HEAD + """
        [hyperparameters.default]
        gamma = []
        [hyperparameters.sarsa]
        alpha = [0.5, 2]
        [hyperparameters.mc]
        epsilon = [0.1, "0.1x"]
    """)
    assert [e.split(":")[0] for e in found] == [
        "hyperparameters.default.gamma", "hyperparameters.mc.epsilon",
        "hyperparameters.sarsa.alpha[1]"], found


TOO_LARGE = """
seeds = {seeds}
algorithms = ["mc", "sarsa", "q_learning", "expected_sarsa", "double_q"]
[[lakes]]
map = "4x4"
episodes = [10, 20, 30, 40, 50, 60, 70, 80, 90, 100]
[hyperparameters.default]
gamma = [0.90, 0.91, 0.92, 0.93, 0.94, 0.95, 0.96, 0.97, 0.98, 0.99]
alpha = ["0.1", "0.2", "0.3", "0.4"]
[environments]
a = {{}}
b = {{ rewards = "reshaped" }}
"""


def _peak_bytes(text: str) -> tuple[int, Study | list[str]]:
    """The peak memory that reading ``text`` allocates, and the study (or its errors)."""
    tracemalloc.start()
    try:
        got: Study | list[str] = parse_study(text)
    except StudyError as exc:
        got = exc.errors
    finally:
        peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
    return peak, got


def test_too_large_grid_is_refused_without_building_a_cell():
    # 5 algorithms × 2 environments × 10 episodes × 10 gamma × 4 alpha = 4000 cells
    built_peak, built = _peak_bytes(TOO_LARGE.format(seeds=1))  # 4000 runs: built
    assert isinstance(built, Study) and len(built.cells) == 4000
    refused_peak, refused = _peak_bytes(TOO_LARGE.format(seeds=1000))  # 4 × 10**6 runs
    assert refused == [
        f"too many runs: the grid gives 4000000 (4000 cells × 1000 seeds), more than the "
        f"limit of {MAX_RUNS}; use fewer grid values, lakes or seeds"]
    # the same grid, counted but not built: a small part of what building its cells takes
    assert refused_peak < built_peak / 10, (refused_peak, built_peak)


def test_the_run_limit_is_exact():
    base = """
        seeds = {seeds}
        algorithms = "q_learning"
        lakes = ["4x4"]
        episodes = 10
        [hyperparameters.default]
        gamma = [0.9, 0.99]
    """
    assert len(study(base.format(seeds=MAX_RUNS // 2)).cells) == 2  # exactly the limit
    found = errors(base.format(seeds=MAX_RUNS // 2 + 1))
    assert found == [f"too many runs: the grid gives {MAX_RUNS + 2} (2 cells × "
                     f"{MAX_RUNS // 2 + 1} seeds), more than the limit of {MAX_RUNS}; use fewer "
                     "grid values, lakes or seeds"]


BAD_FOR_CLI = {
    "empty.toml": (HEAD + "[hyperparameters.default]\ngamma = []\n",
                   "hyperparameters.default.gamma: expected at least one value, got an empty "
                   "list"),
    "mixed.toml": (HEAD + "[hyperparameters.sarsa]\nalpha = [0.1, 'visit_count']\n",
                   "hyperparameters.sarsa.alpha: expected values of one kind, got numbers and "
                   "strings"),
    "value.toml": (HEAD + "[hyperparameters.sarsa]\nalpha = [0.1, 0.5, 1.5]\n",
                   "hyperparameters.sarsa.alpha[2]: value = 1.5 is outside (0, 1]"),
    "large.toml": (TOO_LARGE.format(seeds=1000), "too many runs: the grid gives 4000000 "),
    "random.toml": ("seeds = 1\nalgorithms = 'mc'\nepisodes = 5\n[[lakes]]\nmap = { random = "
                    "'10x10', holes = 1.5, seeds = 3 }\n",
                    "lakes[0].map.holes: expected a number in [0, 1), got 1.5"),
}


@pytest.mark.parametrize("name", sorted(BAD_FOR_CLI))
def test_bad_grid_on_the_command_line(name, tmp_path, capsys):
    from frozenlab.cli import main

    text, message = BAD_FOR_CLI[name]
    path = tmp_path / name
    path.write_text(textwrap.dedent(text))
    out = tmp_path / "out"
    code = main(["run", str(path), "--out", str(out)])
    captured = capsys.readouterr()
    assert code != 0
    line = one_line_error(captured.err)
    assert message in line, line
    assert captured.out == "" and "Traceback" not in captured.err
    assert not out.exists()


# --------------------------------------------------------------------------- random lakes
RANDOM = """
seeds = 2
algorithms = ["mc", "sarsa"]
episodes = 50
[[lakes]]
map = "4x4"
[[lakes]]
map = { random = "10x10", holes = 0.25, seeds = 3 }
max_steps = 120
hyperparameters = { sarsa = { alpha = 0.3 } }
[[lakes]]
map = { random = "8x12", holes = 0.1, seeds = [4, 11] }
name = "wide"
episodes = [60, 70]
[[lakes]]
map = { random = 5, seeds = [2] }
[hyperparameters.random10x10.mc]
gamma = 0.8
[hyperparameters.random10x10-2.default]
q_init = 0.5
[hyperparameters.wide.default]
gamma = [0.9, 0.95]
"""


def test_random_lakes_names_maps_and_hyperparameters():
    s = study(RANDOM)
    names = [lake["name"] for lake in s.lakes]
    assert names == ["4x4", "random10x10-0", "random10x10-1", "random10x10-2", "wide-4",
                     "wide-11", "random5x5-2"]
    maps = {lake["name"]: lake["map"] for lake in s.lakes}
    for seed in range(3):
        expected = LakeMap.random(10, hole_fraction=0.25, seed=seed)
        assert maps[f"random10x10-{seed}"] == list(expected.rows)
        assert expected.shortest_path_length() >= 18  # a path exists (LakeMap checks it)
        assert expected.n_holes == 25
    for seed in (4, 11):
        assert maps[f"wide-{seed}"] == list(LakeMap.random((8, 12), hole_fraction=0.1,
                                                           seed=seed).rows)
    assert maps["random5x5-2"] == list(LakeMap.random(5, hole_fraction=0.25, seed=2).rows)
    assert len({tuple(m) for m in maps.values()}) == len(maps)  # all different lakes
    info = {lake["name"]: lake.get("random") for lake in s.lakes}
    assert info["4x4"] is None
    assert info["wide-11"] == {"group": "wide", "size": "8x12", "holes": 0.1, "seed": 11}

    cells = {(c["lake"], c["algorithm"], c["setting"]): c for c in s.cells}
    for seed in range(3):
        lake = f"random10x10-{seed}"
        mc, sarsa = cells[lake, "mc", "default"], cells[lake, "sarsa", "default"]
        assert mc["max_steps"] == sarsa["max_steps"] == 120 and mc["episodes"] == 50
        assert mc["gamma"] == 0.8 and sarsa["gamma"] == 0.99        # [hyperparameters.<base>]
        assert sarsa["alpha"] == {"kind": "constant", "start": 0.3}  # the item's own table
        assert mc["q_init"] == sarsa["q_init"] == (0.5 if seed == 2 else Q_INIT)  # one lake only
        assert mc["map"] == maps[lake]
    wide = [c for c in s.cells if c["lake"].startswith("wide-")]
    assert len(wide) == 2 * 2 * 2 * 2  # lakes × algorithms × episodes × gamma
    assert [c["setting"] for c in wide[:4]] == [
        "episodes=60,gamma=0.9", "episodes=60,gamma=0.95", "episodes=70,gamma=0.9",
        "episodes=70,gamma=0.95"]
    assert cells["random5x5-2", "mc", "default"]["max_steps"] == 100  # train()'s default
    assert len(s.runs) == 2 * (2 + 3 * 2 + 2 * 2 * 4 + 2)


def test_random_lakes_runs_use_the_study_seeds():
    s = study(RANDOM)
    lake_runs = [r for r in s.runs if r["lake"] == "wide-11"]
    assert {r["seed"] for r in lake_runs} == {0, 1}


@pytest.mark.parametrize("spec, expected", [
    ("{ random = '10x10', holes = 1.5, seeds = 3 }",
     ["lakes[0].map.holes: expected a number in [0, 1), got 1.5"]),
    ("{ random = '10x10', holes = true, seeds = 3 }",
     ["lakes[0].map.holes: expected a number in [0, 1), got True"]),
    ("{ random = '10 by 10', seeds = 3 }",
     ["lakes[0].map.random: expected a size such as \"10x10\" (rows x cols) or an integer, each "
      "side from 2 to 1000, got '10 by 10'"]),
    ("{ random = 1, seeds = 3 }",
     ["lakes[0].map.random: expected a size such as \"10x10\" (rows x cols) or an integer, each "
      "side from 2 to 1000, got 1"]),
    ("{ random = '3x3', holes = 0.9, seeds = 2 }",
     ["lakes[0].map.holes: 0.9 gives 8 holes on a 3x3 lake, but at most 4 leave room for a path "
      "from S to G"]),
    ("{ random = '4x4', seeds = 0 }",
     ["lakes[0].map.seeds: expected a count N from 1 to 10000 (seeds 0..N-1) or a list of "
      "integers >= 0, got 0"]),
    ("{ random = '4x4', seeds = [1, -1] }",
     ["lakes[0].map.seeds[1]: expected an integer from 0 to 9223372036854775807, got -1"]),
    ("{ random = '4x4', seeds = [1, 1] }", ["lakes[0].map.seeds[1]: seed 1 given twice"]),
    ("{ random = '4x4' }",
     ["lakes[0].map.seeds: missing (required): a count N (seeds 0..N-1) or a list of seeds"]),
    ("{ seeds = 2, shape = '4x4' }",
     ["lakes[0].map.shape: unknown key, expected one of random, holes, seeds",
      "lakes[0].map.random: missing (required): the size, such as \"10x10\" (rows x cols) or 10"]),
])
def test_bad_random_lakes_are_refused_with_their_key_paths(spec, expected):
    text = f"seeds = 1\nalgorithms = 'mc'\nepisodes = 5\n[[lakes]]\nmap = {spec}\n"
    assert errors(text) == expected


def test_random_lake_names_must_not_clash():
    text = "seeds = 1\nalgorithms = 'mc'\nepisodes = 5\n"
    assert errors(text + "[[lakes]]\nmap = { random = 4, seeds = 2 }\n" * 2) == [
        "lakes[1].map: lake name 'random4x4' used twice; give each lake a distinct name"]
    assert errors(text + "[[lakes]]\nmap = { random = 4, seeds = 2 }\n[[lakes]]\nmap = '4x4'\n"
                  "name = 'random4x4-1'\n") == [
        "lakes[1].name: lake name 'random4x4-1' used twice; give each lake a distinct name"]
    assert errors(text + "[[lakes]]\nmap = { random = 4, seeds = 2 }\nname = 'sarsa'\n") == [
        "lakes[0].name: lake name 'sarsa' is reserved (default and the algorithm names); set "
        "another name"]
    assert errors(text + "[[lakes]]\nmap = { random = 4, seeds = 2 }\nhyperparameters = "
                  "{ mc = { gamma = 0.5 } }\n[hyperparameters.random4x4.mc]\ngamma = 0.6\n") == [
        "lakes[0].hyperparameters.mc.gamma: also given at hyperparameters.random4x4.mc.gamma; "
        "give it once"]


# --------------------------------------------------------------------------- the examples
def test_example_sweep_file():
    path = Path(__file__).parents[1] / "src" / "frozenlab" / "examples" / "sweep.toml"
    s = read_study(path)
    assert len(s.cells) == 480 and len(s.runs) == 2400  # the counts its comments give
    assert len({run_id(r) for r in s.runs}) == len(s.runs)
    assert [len(s.settings_of("10x10", a)) for a in s.algorithms] == [16, 16, 8]
    assert [len(s.settings_of("random10x10-7", a)) for a in s.algorithms] == [4, 4, 2]
    assert s.settings_of("10x10", "mc")[0]["setting"] == (
        "episodes=5000,epsilon=constant:0.1,alpha=visit_count,gamma=0.9")
    assert sum("random" in lake for lake in s.lakes) == 20


def test_docs_grid_example():
    doc = (Path(__file__).parents[1] / "docs" / "studies.md").read_text()
    block = doc.split("<!-- grid example: tests/test_study_grid.py parses this block -->\n"
                      "```toml\n", 1)[1].split("```", 1)[0]
    s = study(HEAD + block)
    assert len(s.settings_of("4x4", "mc")) == 8 and len(s.settings_of("4x4", "sarsa")) == 2


# --------------------------------------------------------------------------- episodes per algorithm
def test_episodes_in_a_hyperparameter_table_replaces_the_lakes():
    s = study("""
        seeds = 1
        algorithms = ["mc", "sarsa", "q_learning"]
        [[lakes]]
        map = "4x4"
        episodes = 300
        [hyperparameters.default]
        epsilon = { kind = "linear", start = 1.0, end = 0.01, episodes = "50%" }
        [hyperparameters.mc]
        episodes = [500, 1000]
        [hyperparameters."4x4".sarsa]
        episodes = 700
    """)
    got = [(c["algorithm"], c["setting"], c["episodes"], c["epsilon"]["episodes"])
           for c in s.cells]
    # the share "50%" is of each run's own episodes
    assert got == [("mc", "episodes=500", 500, 250), ("mc", "episodes=1000", 1000, 500),
                   ("sarsa", "default", 700, 350), ("q_learning", "default", 300, 150)]
    # a run is the same run whichever layer gave its training length
    plain = study("""
        seeds = 1
        algorithms = "sarsa"
        [[lakes]]
        map = "4x4"
        episodes = 700
        [hyperparameters.default]
        epsilon = { kind = "linear", start = 1.0, end = 0.01, episodes = "50%" }
    """)
    assert [run_id(r) for r in plain.runs] == [run_id(r) for r in s.runs
                                               if r["algorithm"] == "sarsa"]


@pytest.mark.parametrize("table, expected", [
    ("[hyperparameters.mc]\nepisodes = -3",
     "hyperparameters.mc.episodes: expected an integer from 1 to 100000000, got -3"),
    ("[hyperparameters.mc]\nepisodes = [5, 5]",
     "hyperparameters.mc.episodes[1]: value 5 given twice (also at [0]); each value of a grid "
     "must differ"),
    ("[hyperparameters.4x4.mc]\nepisodes = 'x'",
     "hyperparameters.4x4.mc.episodes: expected an integer from 1 to 100000000, got 'x'"),
])
def test_bad_episodes_in_a_hyperparameter_table(table, expected):
    head = "seeds = 1\nalgorithms = 'mc'\n[[lakes]]\nmap = '4x4'\nepisodes = 10\n"
    assert errors(head + table + "\n") == [expected]
