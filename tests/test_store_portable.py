"""The package without ``fcntl`` (as on Windows): every module imports and a tiny study runs,
resumes and is read back, in a subprocess where ``import fcntl`` fails. The study directory's
lock is ``filelock``'s (on Windows a ``msvcrt`` lock; here, without ``fcntl``, its soft lock)."""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap

SCRIPT = textwrap.dedent("""
    import sys
    sys.modules["fcntl"] = None  # `import fcntl` now raises ImportError, as on Windows
    import importlib, json, pkgutil, warnings
    warnings.simplefilter("ignore")
    import frozenlab
    names = sorted(m.name for m in pkgutil.walk_packages(frozenlab.__path__, "frozenlab."))
    for name in names:
        importlib.import_module(name)
    assert sys.modules["fcntl"] is None
    from frozenlab.study.config import parse_study
    from frozenlab.study.runner import run_study
    study = parse_study('''
    name = "portable"
    seeds = 2
    algorithms = ["sarsa", "q_learning"]
    [[lakes]]
    map = "4x4"
    episodes = 60
    ''')
    out = sys.argv[1]
    first = run_study(study, out, workers=1, notice=print)
    again = run_study(study, out, workers=1, notice=print)
    frame = frozenlab.load_results(out)
    print(json.dumps({"modules": names, "computed": first.computed, "skipped": again.skipped,
                      "rows": len(frame)}))
""")


def test_every_module_imports_and_a_study_runs_without_fcntl(tmp_path):
    proc = subprocess.run([sys.executable, "-c", SCRIPT, str(tmp_path / "out")],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    result = json.loads(proc.stdout.strip().splitlines()[-1])
    assert {"frozenlab.study.store", "frozenlab.study.runner", "frozenlab.cli.study",
            "frozenlab.report.source"} <= set(result["modules"])
    assert result["computed"] == 4 and result["skipped"] == 4 and result["rows"] == 4
    assert not list((tmp_path / "out").rglob("*.tmp"))
