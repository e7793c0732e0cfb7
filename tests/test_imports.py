"""What importing the package costs: numba and SciPy come with the first kernel or solve that
needs them, not with ``import frozenlab`` (about 0.4 s on every command); pandas and pyarrow
with the first results read or report imported; matplotlib with the first figure."""

from __future__ import annotations

import json
import subprocess
import sys

HEAVY = ("numba", "scipy", "matplotlib", "pandas", "pyarrow")


def _loaded(code: str) -> dict:
    report = f"import json, sys\nprint(json.dumps({{m: m in sys.modules for m in {HEAVY!r}}}))"
    out = subprocess.run([sys.executable, "-c", code + "\n" + report],
                         check=True, capture_output=True, text=True).stdout
    return json.loads(out.strip().splitlines()[-1])


def test_package_and_command_line_import_without_the_heavy_libraries():
    """The command line imports the report only when a command needs it; the report imports
    pandas (its tables) but not matplotlib, which comes with the first figure."""
    assert _loaded("import frozenlab, frozenlab.cli, frozenlab.study") == \
        dict.fromkeys(HEAVY, False)
    loaded = _loaded("import frozenlab.report, frozenlab.report.figures")
    assert loaded["pandas"] and not loaded["matplotlib"]


def test_schedules_are_evaluated_without_numba_and_give_the_kernels_values():
    loaded = _loaded(
        "import sys\n"
        "import frozenlab\n"
        "from frozenlab.schedules import Schedule\n"
        "v = Schedule.linear(1.0, 0.0, 4).values(6)\n"
        "assert v.tolist() == [1.0, 0.75, 0.5, 0.25, 0.0, 0.0], v\n"
        "assert 'numba' not in sys.modules\n"
        "r = frozenlab.train('q_learning', '4x4', episodes=50, seed=0)\n"
        "hand = [1.0 + (0.01 - 1.0) * (k / 25) if k < 25 else 0.01 for k in range(50)]\n"
        "assert r.epsilons.tolist() == hand, r.epsilons\n")
    assert loaded["numba"]
