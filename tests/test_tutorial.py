"""docs/tutorial.ipynb runs from top to bottom, in a temporary directory with a notebook's
matplotlib backend (inline), and its key cells find what they say: the lake's shortest path,
every learner's 6-move path, value iteration's optimum (checked by hand: γ⁵ for a 6-move
path), Q-learning's greedy policy at that optimum, the study's runs, the figures, the plain
box's bits. It is committed without outputs, and its prose types no result."""

from __future__ import annotations

import json
import re
from pathlib import Path

import nbclient
import nbformat
import numpy as np
import pytest

import frozenlab

NOTEBOOK = Path(__file__).resolve().parents[1] / "docs" / "tutorial.ipynb"

# What the test reads from the kernel once every cell has run: the notebook's own variables.
READ_BACK = """
import json, os
print(json.dumps({
    "cwd": os.getcwd(), "study_folder": str(folder),
    "shortest": lake.shortest_path_length(),
    "final_paths": {n: r.summary()["final_path_length"] for n, r in results.items()},
    "episodes": {n: r.episodes for n, r in results.items()},
    "v_star_start": float(solution.v[start]),
    "optimal_policy_value": float(optimal_evaluation.value_start),
    "greedy_value": float(evaluation.value_start),
    "greedy_success": float(evaluation.success_start),
    "runs": len(results_table), "computed": report.computed,
    "alphas": sorted(results_table["alpha.start"].unique().tolist()),
    "plain_same": bool(np.array_equal(slow.q, results["sarsa"].q)),
    "slip": SLIP,
    "slippery": {n: {"policy": r.greedy_policy().tolist(),
                     "pct": r.summary()["pct_of_optimal_value"],
                     "success": r.summary()["success_probability"]}
                 for n, r in slippery.items()},
}))
"""


def _code_cells(nb):
    return [c for c in nb.cells if c.cell_type == "code"]


def test_the_notebook_is_committed_clean():
    nb = nbformat.read(NOTEBOOK, as_version=4)
    nbformat.validate(nb)
    for cell in _code_cells(nb):
        assert cell.outputs == [] and cell.execution_count is None
    # only the public API: no private name of the package
    code = "\n".join(c.source for c in _code_cells(nb))
    assert not re.search(r"frozenlab(\.\w+)*\._", code)
    assert not re.search(r"from frozenlab(\.\w+)* import _", code)


def test_the_prose_types_no_result():
    # Results (a decimal, a percentage) are printed by cells, never typed in a Markdown cell.
    nb = nbformat.read(NOTEBOOK, as_version=4)
    prose = "\n".join(c.source for c in nb.cells if c.cell_type == "markdown")
    prose = re.sub(r"Figure \d+\.\d+", "", prose)  # the book's figure numbers
    assert re.findall(r"\d+\.\d+|\d+ ?%", prose) == []


@pytest.mark.slow
def test_the_tutorial_runs_and_its_cells_find_the_optimum(tmp_path, monkeypatch):
    # the backend a notebook has (a kernel under MPLBACKEND=Agg, as CI sets it, would warn at
    # plt.show() that Agg cannot show)
    monkeypatch.setenv("MPLBACKEND", "module://matplotlib_inline.backend_inline")
    monkeypatch.setenv("TMPDIR", str(tmp_path))  # the study's folder, from tempfile
    nb = nbformat.read(NOTEBOOK, as_version=4)
    nb.cells.append(nbformat.v4.new_code_cell(READ_BACK))
    nbclient.NotebookClient(nb, timeout=600, kernel_name="python3",
                            resources={"metadata": {"path": str(tmp_path)}}).execute()
    for cell in _code_cells(nb):  # execute() raises on an error; no cell wrote to stderr
        assert not [o for o in cell.outputs if o.get("name") == "stderr"], cell.source
    got = json.loads(nb.cells[-1].outputs[-1]["text"])

    assert Path(got["cwd"]) == tmp_path and Path(got["study_folder"]).parent == tmp_path
    lake = frozenlab.LakeMap.builtin("4x4")
    assert got["shortest"] == lake.shortest_path_length() == 6
    assert got["final_paths"] == dict.fromkeys(got["episodes"], 6)
    assert sorted(got["episodes"]) == sorted(["mc", "sarsa", "q_learning", "expected_sarsa",
                                              "double_q"])
    # V*(start) with the +1 at the sixth move, discounted five times
    model = frozenlab.TabularModel.from_lake("4x4")
    v_star = frozenlab.value_iteration(model, 0.99).v[model.start_state]
    assert got["v_star_start"] == pytest.approx(0.99 ** 5, abs=1e-12) == v_star
    assert got["optimal_policy_value"] == pytest.approx(got["v_star_start"], abs=1e-12)
    assert got["greedy_value"] == pytest.approx(got["v_star_start"], abs=1e-12)
    assert got["greedy_success"] == 1.0
    # 2 algorithms x 5 step sizes x 4 seeds, all computed now
    assert got["runs"] == got["computed"] == 2 * 5 * 4
    assert got["alphas"] == [0.02, 0.05, 0.1, 0.2, 0.5]
    # the lakes, the walk, the learning curves, the optimum, the sensitivity plot, the
    # slippery lake's success curves
    # the figures the cells showed (the inline backend shows each as a PNG, then closes it)
    shown = [o for c in _code_cells(nb) for o in c.outputs if "image/png" in o.get("data", {})]
    assert len(shown) == 6
    assert got["plain_same"]
    # the slippery lake: the cell's numbers are the exact evaluation of each final policy, and
    # the prose after it holds: SARSA's policy moves into the wall at the start and is worth
    # (almost) nothing, Q-learning's is near the optimum
    model = frozenlab.TabularModel.from_lake("8x8", slip=got["slip"])
    best = float(model.start @ frozenlab.value_iteration(model, 0.99).v)
    for name, run in got["slippery"].items():
        evaluation = frozenlab.evaluate_policy(model, np.array(run["policy"]), 0.99)
        assert run["pct"] == pytest.approx(100 * evaluation.value_start / best, abs=1e-6), name
        assert run["success"] == pytest.approx(evaluation.success_start, abs=1e-9), name
    start = model.start_state
    action = got["slippery"]["sarsa"]["policy"][start]
    ice = frozenlab.TabularModel.from_lake("8x8")  # the move intended, without the slip
    assert ice.next_state[start, action, 0] == start  # into the wall
    assert got["slippery"]["sarsa"]["pct"] < 1 and got["slippery"]["q_learning"]["pct"] > 90
