"""Time ``make_report`` on a study directory: the report's tables, claims, 38 figures, 18 GIFs,
report.md and report.html.

    python benchmarks/bench_report.py [--dir DIR] [--repeats 3] [--warmup 1] [--workers W]
                                      [--baseline SRC [--baseline-dir DIR]] [--cli] [--json]

``--dir`` is a study directory (``frozenlab run``/``reproduce`` output). Without it, or if it
does not exist yet, the built-in study is run into it first (``frozenlab reproduce --no-report
--out DIR``; a temporary directory without ``--dir``), which takes half a minute or so.

Each repeat is a new Python process (as ``frozenlab report DIR`` is): it imports
``frozenlab.report``, then times ``make_report(DIR, <fresh temporary directory>)``, so the
time includes starting the worker processes and everything they draw. Printed per repeat:
``make_report``'s wall time, the whole process's wall time (imports too), and CPU seconds:
this process's (in ``make_report``), and its report workers' (the child processes it waited
for; for a tree whose workers came from a fork server, read from the fork server's ``/proc``
entry). On a machine where others take the cores, wall time exceeds what two free cores would
give; the CPU seconds say how much work there was.

``--cli`` times the command instead, ``frozenlab report DIR --out OUT`` (the console script
next to this interpreter, with the tree on ``PYTHONPATH``): its wall time, and the CPU seconds
of it and of the processes it waited for (``make_report`` is then the same wall time; a fork
server's workers, reaped by the fork server, are not counted).

One untimed run of each tree comes first (``--warmup``). ``--baseline SRC``, the ``src``
directory of another checkout (``git worktree add /tmp/old <commit>``: ``/tmp/old/src``),
alternates runs of that tree and this one on the same study directory (or the baseline on
``--baseline-dir``: the same study as the baseline's own store format wrote it) and prints both
medians and their ratio. ``--workers`` is passed to ``make_report`` (a baseline that predates
the option gets none; without ``--workers``, None: one per available core, as ``frozenlab
report`` draws). A measurement, not a test.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

#: Runs in a new interpreter: argv = study directory, output directory, make_report's kwargs.
CHILD = r"""
import json, os, sys, time
t0 = time.perf_counter()
from frozenlab.report import make_report
t1 = time.perf_counter()
kwargs = json.loads(sys.argv[3])
import inspect
if "workers" not in inspect.signature(make_report).parameters:
    kwargs.pop("workers", None)
c0 = time.process_time()
make_report(sys.argv[1], sys.argv[2], **kwargs)
t2 = time.perf_counter()
main_cpu = time.process_time() - c0


def forkserver_cpu():
    # utime + stime of the fork server and of the workers it has reaped (clock ticks), or
    # else of the worker processes this one waited for
    try:
        from multiprocessing import forkserver
        pid = forkserver._forkserver._forkserver_pid
        if pid is None:
            import resource
            usage = resource.getrusage(resource.RUSAGE_CHILDREN)
            return usage.ru_utime + usage.ru_stime
        for _ in range(50):  # the workers have exited; give the server time to reap them
            fields = open(f"/proc/{pid}/stat").read().rsplit(")", 1)[1].split()
            ticks = sum(int(x) for x in fields[11:15])
            time.sleep(0.02)
            again = open(f"/proc/{pid}/stat").read().rsplit(")", 1)[1].split()
            if sum(int(x) for x in again[11:15]) == ticks:
                break
        return ticks / os.sysconf("SC_CLK_TCK")
    except Exception:
        return None


print(json.dumps({"import": t1 - t0, "make_report": t2 - t1, "main_cpu": main_cpu,
                  "workers_cpu": forkserver_cpu()}))
"""


def ensure_study(directory: Path | None) -> tuple[Path, Path | None]:
    """The study directory to time, made with ``frozenlab reproduce`` if needed; and a
    temporary directory to delete afterwards, if one was made."""
    made = None
    if directory is None:
        made = Path(tempfile.mkdtemp(prefix="bench-report-"))
        directory = made / "study"
    if not (directory / "study.json").is_file():
        print(f"running the built-in study into {directory} (frozenlab reproduce --no-report)",
              file=sys.stderr, flush=True)
        subprocess.run([sys.executable, "-m", "frozenlab", "reproduce", "--no-report", "-q",
                        "--out", str(directory)], check=True)
    return directory, made


def frozenlab_script() -> Path:
    """The ``frozenlab`` console script of this interpreter's environment."""
    for folder in (Path(sys.executable).parent, Path(sys.prefix) / "bin",
                   Path(sys.prefix) / "Scripts"):
        for name in ("frozenlab", "frozenlab.exe"):
            if (folder / name).is_file():
                return folder / name
    found = shutil.which("frozenlab")
    if found is None:
        raise SystemExit("--cli: no frozenlab console script next to this interpreter")
    return Path(found)


def run_cli(directory: Path, env: dict, out: Path) -> dict:
    """One ``frozenlab report DIR --out OUT``: wall time, and CPU seconds of the command and
    of the processes it waited for."""
    import resource

    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    subprocess.run([str(frozenlab_script()), "report", str(directory), "--out", str(out)],
                   env=env, check=True, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return {"import": None, "make_report": wall, "main_cpu": cpu, "workers_cpu": None,
            "process": wall}


def run_once(directory: Path, pythonpath: str | None, kwargs: dict, cli: bool = False) -> dict:
    env = dict(os.environ, MPLBACKEND="Agg")
    if pythonpath:
        env["PYTHONPATH"] = pythonpath + os.pathsep + env.get("PYTHONPATH", "")
    out = Path(tempfile.mkdtemp(prefix="bench-report-out-"))
    try:
        if cli:
            result = run_cli(directory, env, out)
            result["files"] = sum(1 for p in out.rglob("*") if p.is_file())
            return result
        t0 = time.perf_counter()
        done = subprocess.run([sys.executable, "-c", CHILD, str(directory), str(out),
                               json.dumps(kwargs)], env=env, check=True, capture_output=True,
                              text=True)
        result = json.loads(done.stdout.strip().splitlines()[-1])
        result["process"] = time.perf_counter() - t0
        result["files"] = sum(1 for p in out.rglob("*") if p.is_file())
        return result
    finally:
        shutil.rmtree(out, ignore_errors=True)


def _line(label: str, r: dict) -> str:
    if r["workers_cpu"] is None and r["import"] is None:  # --cli
        return (f"{label:9s} frozenlab report {r['process']:6.2f} s   CPU (command and "
                f"the processes it waited for) {r['main_cpu']:5.2f} s   ({r['files']} files)")
    workers = "n/a" if r["workers_cpu"] is None else f"{r['workers_cpu']:.2f}"
    return (f"{label:9s} make_report {r['make_report']:6.2f} s   process {r['process']:6.2f} s"
            f"   CPU: main {r['main_cpu']:5.2f} s, workers {workers} s   ({r['files']} files)")


def median(runs: list[dict], key: str) -> float | None:
    values = [r[key] for r in runs if r[key] is not None]
    return statistics.median(values) if values else None


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--dir", type=Path, default=None, help="study directory")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--warmup", type=int, default=1,
                        help="untimed runs of each tree first (numba's cache, the page cache)")
    parser.add_argument("--workers", type=int, default=None,
                        help="make_report's drawing processes (default: one per core)")
    parser.add_argument("--baseline", default=None,
                        help="src directory of another checkout, run alternately")
    parser.add_argument("--baseline-dir", type=Path, default=None,
                        help="the study directory the baseline reads (default: --dir), e.g. "
                             "the same study written by the baseline's store format")
    parser.add_argument("--cli", action="store_true",
                        help="time 'frozenlab report DIR --out OUT' instead")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    if args.cli and args.workers is not None:
        parser.error("--cli: the command takes no --workers (it uses one per core)")
    directory, made = ensure_study(args.dir)
    kwargs = {"workers": args.workers}  # None: one per available core
    if args.baseline_dir is not None and not args.baseline:
        parser.error("--baseline-dir: needs --baseline")
    if args.baseline_dir is not None and not (args.baseline_dir / "study.json").is_file():
        parser.error(f"--baseline-dir: {str(args.baseline_dir)!r} holds no study")
    trees = [("baseline", args.baseline, args.baseline_dir or directory),
             ("current", str(ROOT / "src"), directory)] if args.baseline \
        else [("current", str(ROOT / "src"), directory)]
    runs: dict[str, list[dict]] = {label: [] for label, _, _ in trees}
    try:
        for _ in range(args.warmup):
            for _label, src, study in trees:
                run_once(study, src, kwargs, args.cli)
        for i in range(args.repeats):
            for label, src, study in trees:
                r = run_once(study, src, kwargs, args.cli)
                runs[label].append(r)
                if not args.json:
                    print(_line(f"{label} {i + 1}", r), flush=True)
    finally:
        if made is not None:
            shutil.rmtree(made, ignore_errors=True)
    summary = {label: {key: median(rs, key) for key in
                       ("make_report", "process", "main_cpu", "workers_cpu", "import")}
               for label, rs in runs.items()}
    if args.baseline:
        summary["ratio"] = summary["baseline"]["make_report"] / summary["current"]["make_report"]
    if args.json:
        print(json.dumps({"dir": str(directory), "cores": len(os.sched_getaffinity(0))
                          if hasattr(os, "sched_getaffinity") else os.cpu_count(),
                          "runs": runs, "medians": summary}))
        return 0
    for label, m in summary.items():
        if label == "ratio":
            continue
        if args.cli:
            print(f"median {label}: frozenlab report {m['process']:.2f} s, CPU "
                  f"{m['main_cpu']:.2f} s ({args.repeats} runs)")
            continue
        workers = "n/a" if m["workers_cpu"] is None else f"{m['workers_cpu']:.2f}"
        print(f"median {label}: make_report {m['make_report']:.2f} s, process "
              f"{m['process']:.2f} s, CPU main {m['main_cpu']:.2f} s + workers {workers} s "
              f"({args.repeats} runs)")
    if args.baseline:
        what = "frozenlab report" if args.cli else "make_report"
        print(f"baseline / current ({what}): {summary['ratio']:.2f}x")
    return 0


if __name__ == "__main__":
    sys.exit(main())
