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


def _imports_of_the_package() -> dict[str, set[str]]:
    """Every module of the package and the package modules it imports, at the top or inside a
    function (``from .x import y``, ``from . import y``, ``import frozenlab.x``), read from the
    sources."""
    import ast
    from pathlib import Path

    import frozenlab

    root = Path(frozenlab.__file__).parent
    modules = {}
    for path in root.rglob("*.py"):
        parts = list(path.relative_to(root.parent).with_suffix("").parts)
        package = parts[-1] == "__init__"
        modules[".".join(parts[:-1] if package else parts)] = (path, package)
    graph: dict[str, set[str]] = {}
    for name, (path, package) in modules.items():
        here = name.split(".") if package else name.split(".")[:-1]
        targets = set()
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.ImportFrom):
                base = (".".join(here[:len(here) - node.level + 1] + [node.module or ""])
                        .rstrip(".") if node.level else node.module or "")
                for alias in node.names:
                    sub = f"{base}.{alias.name}"
                    targets.add(sub if sub in modules else base)
            elif isinstance(node, ast.Import):
                targets.update(a.name for a in node.names)
        graph[name] = {t for t in targets if t in modules and t != name}
    return graph


def _circle(graph: dict[str, set[str]]) -> list[str] | None:
    """One circle of ``graph`` (its modules in order), or None."""
    state: dict[str, int] = {}  # 1: on the current path, 2: done
    path: list[str] = []

    def visit(node: str) -> list[str] | None:
        state[node] = 1
        path.append(node)
        for nxt in sorted(graph[node]):
            if state.get(nxt) == 1:
                return path[path.index(nxt):] + [nxt]
            if nxt not in state and (found := visit(nxt)):
                return found
        state[node] = 2
        path.pop()
        return None

    for node in sorted(graph):
        if node not in state and (found := visit(node)):
            return found
    return None


def test_the_package_has_no_import_circle():
    """docs/design.md: imports point down the layers, never up, also those inside functions
    (which are there for start-up time, not to hide a circle)."""
    graph = _imports_of_the_package()
    assert {"frozenlab.env", "frozenlab.render", "frozenlab.study.runner"} <= set(graph)
    assert "frozenlab.render" in graph["frozenlab.env"]
    assert _circle(graph) is None, " -> ".join(_circle(graph) or [])
    # the check can fail: an import of env inside render would close env -> render -> env
    assert _circle({**graph, "frozenlab.render": graph["frozenlab.render"] | {"frozenlab.env"}})
