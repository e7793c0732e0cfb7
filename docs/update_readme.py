"""Fill the README's generated blocks from the outputs of `docs/regenerate.sh`.

Each block sits between ``<!-- BEGIN name -->`` and ``<!-- END name -->`` in README.md and is
replaced whole; nothing in it is written by hand. Every number comes from a command's ``--json``
output (``frozenlab train``, ``frozenlab reproduce``, ``frozenlab bench``) or from a file the
report wrote (``tables.md``, ``claims.json``); the store, C-loop, compile and scale tables are the
text ``benchmarks/bench_store.py``, ``bench_c_loop.py``, ``bench_compile.py`` and
``bench_scale.py`` print, pasted as it is, and the sweep table is ``bench_sweep.py --json`` on 2
workers and on 1.

    python docs/update_readme.py OUT [--readme PATH]   # OUT: the folder regenerate.sh wrote

Inputs in OUT: ``train.json``, ``reproduce.json``, ``reproduce_wall.json`` (``{"seconds": N}``, the
wall time of the whole ``frozenlab reproduce``), ``bench.json``, ``store.md``, ``c_loop.md``,
``compile.txt``, ``scale.txt``, ``sweep_2.json``, ``sweep_1.json`` and the calibration sweep's
results ``calibration/`` (for the best settings). The fitted settings come from
``src/frozenlab/data/calibration.json``, and from ``docs/study/`` (next to this script) come
``tables.md``, ``claims.json`` (the fitted reproduction), ``claims_calibration.json`` (the sweep's
report: the claims across settings) and ``claims_lakes.json`` (the lakes study's: the claims across
random lakes).
"""

from __future__ import annotations

import argparse
import json
import re
from pathlib import Path

from frozenlab.cli.train import SUMMARY_ROWS, value_text

ROOT = Path(__file__).resolve().parents[1]
TRAIN_COMMAND = ("frozenlab train --algorithm q-learning --map 10x10 --episodes 20000 --seed 1 "
                 "--save q10.npz")
SHOW_COMMAND = ("frozenlab show --policy q10.npz --out q-learning-10x10-path.png "
                "--gif q-learning-10x10.gif")


def replace_block(text: str, name: str, body: str) -> str:
    pattern = re.compile(rf"(<!-- BEGIN {name} -->\n).*?(<!-- END {name} -->)", re.S)
    if not pattern.search(text):
        raise SystemExit(f"README.md has no block {name!r}")
    return pattern.sub(lambda m: m.group(1) + body.rstrip() + "\n" + m.group(2), text)


def read_json(path: Path):
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError) as exc:
        raise SystemExit(f"{path}: cannot read JSON ({exc})") from None


def train_block(summary: dict) -> str:
    """The training run's summary (``frozenlab train --json``) as a Markdown table."""
    rows = ["```console", f"$ {TRAIN_COMMAND}", f"$ {SHOW_COMMAND}", "```", "",
            f"{summary['label']} on {summary['model']}, {summary['episodes']:,} episodes, "
            f"seed {summary['seed']}, default hyperparameters (`--json` gives every key):", "",
            "| metric | value |", "| --- | ---: |"]
    for key, label in SUMMARY_ROWS:
        rows.append(f"| {label} | {value_text(summary.get(key))} |")
    return "\n".join(rows)


def timing_sentence(run: dict, wall: dict) -> str:
    """The study's timing from ``frozenlab reproduce --json`` and the command's wall time."""
    if run["computed"] != run["runs"]:
        raise SystemExit(f"reproduce.json: {run['skipped']} of {run['runs']} runs were already "
                         "done; time a fresh study directory")
    report = max(1, round(wall["seconds"] - run["seconds"]))
    return (f"Measured: {run['runs']} runs, {run['steps']:,} environment steps in "
            f"{run['seconds']:.1f} s of wall time with {run['workers']} worker processes "
            f"({run['steps_per_second'] / 1e6:.1f} M steps/s; `frozenlab reproduce`, kernels "
            f"already compiled), plus about {report} s for the report.")


def sweep_table(sweeps: list[dict]) -> str:
    """``benchmarks/bench_sweep.py --json`` of each worker count, as a table with a sentence on
    the kernel and the store."""
    first = sweeps[0]
    rows = [f"| {first['runs']} runs, 4x4 | wall time | runs/s | effective M steps/s "
            "| × one kernel |", "| --- | ---: | ---: | ---: | ---: |"]
    for sweep in sweeps:
        who = f"{sweep['workers']} workers" if sweep["workers"] > 1 else "1 process"
        rows.append(f"| {who} | {sweep['seconds']:.2f} s | {sweep['runs_per_second']:,.0f} | "
                    f"{sweep['steps_per_second'] / 1e6:.1f} | {sweep['ratio']:.2f}× |")
    kernels = [sweep["kernel_steps_per_second"] / 1e6 for sweep in sweeps]
    overhead = sweeps[-1]["per_run_overhead_ms"]
    rows += ["", f"One kernel ran at {min(kernels):.1f}–{max(kernels):.1f} M steps/s; one "
             f"process spends {overhead:.2f} ms a run beside its kernel. The store holds "
             f"{first['files']} files ({first['bytes'] / 1e6:.1f} MB) for the "
             f"{first['runs']} runs."]
    return "\n".join(rows)


def report_layout_tables(tables_md: str) -> str:
    """The first table under each '### Table N' heading: the report's layout."""
    out, lines, i = [], tables_md.splitlines(), 0
    while i < len(lines):
        if lines[i].startswith("### Table") and int(lines[i].split()[2].rstrip(":")) <= 6:
            out.append("**" + lines[i][4:] + "**\n")
            i += 1
            while i < len(lines) and not lines[i].startswith("|"):
                i += 1
            while i < len(lines) and lines[i].startswith("|"):
                out.append(lines[i])
                i += 1
            out.append("")
        else:
            i += 1
    return "\n".join(out)


def headline(docs_study: Path) -> str:
    """The report's headline, the count with its null, from the headline object the report
    wrote (docs/study/headline.json, measurements.json's "headline"), and the link to it."""
    from frozenlab.calibration.headline import sentence

    return (f"**{sentence(read_json(docs_study / 'headline.json'))}** (✓ and ✗ below mark "
            "each number, on 20 seeds none of which chose a setting; every number with its "
            "marks, the null and the rank histogram: [the study's tables]"
            "(docs/study/tables.md))")


def reading_block(tables_csv: Path) -> str:
    """The reading of the tables, as bullets, every number from tables.csv and the shipped
    calibration (frozenlab.report.reading), with the random-setting baseline first."""
    import pandas as pd

    from frozenlab.report.calibration_file import load_calibration
    from frozenlab.report.reading import reading
    from frozenlab.report.tables import headline_context

    calibration = load_calibration()
    lines = [headline_context(calibration)] if calibration else []
    lines += reading(pd.read_csv(tables_csv), calibration)
    return "\n".join(f"- {line}" for line in lines if line)


def fitted_table(calibration: dict) -> str:
    """The fitted setting of each (lake, algorithm) and how firmly the data choose it, from
    ``frozenlab calibrate --json``."""
    rows = ["| lake | algorithm | fitted setting (of the calibration sweep) | score | "
            "runner-up | chosen in resamples |", "| --- | --- | --- | ---: | ---: | ---: |"]
    for c in calibration["choices"]:
        ru = c.get("runner_up") or {}
        if c["setting"] is None:
            rows.append(f"| {c['lake']} | {c['algorithm']} | none compatible with the "
                        f"protocol (runs `{c['fallback']}`) | | | |")
            continue
        rows.append(f"| {c['lake']} | {c['algorithm']} | `{c['setting']}` | "
                    f"{c['score']:.2f} | {ru.get('score', float('nan')):.2f} | "
                    f"{100 * c['chosen_share']:.0f}% |")
    n = {c["compatible_settings"] for c in calibration["choices"]}
    rows += ["", f"Scores over the three environments, in one unit (0 at the median of our "
             f"single runs, 1 beyond them all, per number; {min(n)} to {max(n)} compatible "
             "settings compared per row; `frozenlab calibrate` prints the definition). "
             "Chosen in resamples: the share of resamples of the sweep's seeds that choose "
             "the same setting."]
    return "\n".join(rows)


def best_table(calibration_dir: Path) -> str:
    """The best setting per (lake, environment, algorithm) of the calibration sweep."""
    from frozenlab.report.best import best_settings
    from frozenlab.report.tables import best_settings_markdown
    from frozenlab.study.store import load_results

    return best_settings_markdown(best_settings(load_results(calibration_dir)))


def _across_line(name: str, entry: dict | None, count: str) -> str | None:
    if not entry or not entry.get(count):
        return None
    text = (f"{name}: holds in {entry['holds']} of {entry[count]}, reversed in "
            f"{entry['reversed']}")
    if entry.get("robustness"):
        text += f" (**{entry['robustness']}**)"
    if entry.get("incompetent"):
        text += (f" [{entry['incompetent']} left out: a compared method correct in under 50% "
                 "of seeds]")
    best = entry.get("best_settings")
    if best:
        text += "; at each algorithm's best setting: " + (
            "no data" if best["holds"] is None else "holds" if best["holds"]
            else "reversed" if best["reversed"] else "does not hold")
    return text


def claims_list(claims: list[dict], grid: list[dict] | None = None,
                lakes: list[dict] | None = None) -> str:
    """The claims at the fitted settings, each with its verdict across the calibration sweep's
    settings (``grid``) and across random lakes (``lakes``), when given."""
    grid_by = {c["number"]: c for c in grid or []}
    lakes_by = {c["number"]: c for c in lakes or []}
    out = []
    for c in claims:
        out.append(f"{c['number']}. *{c['text']}* — **{c['verdict']}**")
        details = c.get("details", [])
        for d in details:
            out.append(f"   - {d}")
        if any(d.endswith("(shipped summary)") for d in details):
            continue  # the report study's own claims carry the lines below already
        extra = [_across_line("across the calibration sweep's settings",
                              grid_by.get(c["number"], {}).get("across_settings"), "settings"),
                 _across_line("across 20 random 10x10 lakes (fitted settings)",
                              lakes_by.get(c["number"], {}).get("across_lakes"), "lakes")]
        out += [f"   - {e}" for e in extra if e]
    return "\n".join(out)


def bench_table(bench: dict) -> str:
    """The 10x10 rows of ``frozenlab bench --json``, and its slippery lake's (8x8, slip 0.2) in
    a table of their own when it has them."""
    rows = []
    for key, head in (("10x10", "learner (10x10, trace on)"),
                      ("8x8 slip 0.2", "learner (8x8, slip 0.2, trace and exact greedy check "
                                       "on)")):
        lake = bench["maps"].get(key)
        if lake is None:
            continue
        base = lake["baseline"]["steps_per_second"]
        rows += [""] if rows else []
        rows += [f"| {head} | M steps/s | × Gymnasium loop |", "| --- | ---: | ---: |"]
        for res in lake["learners"].values():
            rows.append(f"| {res['label']} | {res['steps_per_second'] / 1e6:.1f} | "
                        f"{res['ratio']:,.0f}× |")
        rows.append(f"| {lake['baseline']['label']} | {base / 1e6:.3f} | 1× |")
    p = bench["platform"]
    rows.append("")
    rows.append(f"{bench['episodes']:,} episodes a run, medians of {bench['repeats']}; "
                f"{p['processor']}, Python {p['python']}, numba {p['numba']}."
                + _baseline_spread(bench["maps"].get("10x10")))
    return "\n".join(rows)


def _baseline_spread(lake: dict | None) -> str:
    """The sentence on how far the 10x10 Python loop moved over the repeats, and Q-learning's
    ratio with it ("" for a bench file without the range)."""
    if lake is None or "steps_per_second_range" not in lake["baseline"]:
        return ""
    low, high = lake["baseline"]["steps_per_second_range"]
    text = f" On 10x10 the Python loop ran at {low / 1e6:.3f}–{high / 1e6:.3f} M steps/s"
    q = lake["learners"].get("q_learning")
    if q is not None:
        text += (f" from one repeat to the next (Q-learning: {q['steps_per_second'] / high:,.0f}"
                 f"–{q['steps_per_second'] / low:,.0f}×)")
    return text + "."


def update(text: str, out: Path, docs_study: Path) -> str:
    """``text`` (the README) with every generated block refilled from ``out``."""
    text = replace_block(text, "train-table", train_block(read_json(out / "train.json")))
    text = replace_block(text, "study-timing", timing_sentence(
        read_json(out / "reproduce.json"), read_json(out / "reproduce_wall.json")))
    text = replace_block(text, "study-tables", report_layout_tables(
        (docs_study / "tables.md").read_text()))
    text = replace_block(text, "study-headline", headline(docs_study))
    text = replace_block(text, "study-reading", reading_block(docs_study / "tables.csv"))
    text = replace_block(text, "study-fitted", fitted_table(
        read_json(ROOT / "src" / "frozenlab" / "data" / "calibration.json")))
    text = replace_block(text, "study-best", best_table(out / "calibration"))
    text = replace_block(text, "study-claims", claims_list(
        read_json(docs_study / "claims.json"), read_json(docs_study / "claims_calibration.json"),
        read_json(docs_study / "claims_lakes.json")))
    text = replace_block(text, "bench-table", bench_table(read_json(out / "bench.json")))
    text = replace_block(text, "sweep-table", sweep_table(
        [read_json(out / "sweep_2.json"), read_json(out / "sweep_1.json")]))
    text = replace_block(text, "store-table", (out / "store.md").read_text())
    text = replace_block(text, "c-loop-table", (out / "c_loop.md").read_text())
    compile_times = (out / "compile.txt").read_text().rstrip()
    text = replace_block(text, "compile-table", "```\n" + compile_times + "\n```")
    scale = (out / "scale.txt").read_text().rstrip()
    return replace_block(text, "scale-table", "```\n" + scale + "\n```")


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out", type=Path, help="the folder docs/regenerate.sh wrote")
    parser.add_argument("--readme", type=Path, default=ROOT / "README.md",
                        help="the README to rewrite (default: the repository's)")
    args = parser.parse_args(argv)
    readme = args.readme
    readme.write_text(update(readme.read_text(), args.out, ROOT / "docs" / "study"))
    print(f"{readme} updated from {args.out}")


if __name__ == "__main__":
    main()
