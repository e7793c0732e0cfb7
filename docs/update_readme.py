"""Fill the README's generated blocks from the outputs of `docs/regenerate.sh`.

Each block sits between ``<!-- BEGIN name -->`` and ``<!-- END name -->`` in README.md and is
replaced whole; nothing in it is written by hand.

    python docs/update_readme.py OUT   # OUT: the folder regenerate.sh wrote
"""

from __future__ import annotations

import json
import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def replace_block(text: str, name: str, body: str) -> str:
    pattern = re.compile(rf"(<!-- BEGIN {name} -->\n).*?(<!-- END {name} -->)", re.S)
    if not pattern.search(text):
        raise SystemExit(f"README.md has no block {name!r}")
    return pattern.sub(lambda m: m.group(1) + body.rstrip() + "\n" + m.group(2), text)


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


def claims_list(claims: list[dict]) -> str:
    out = []
    for c in claims:
        out.append(f"{c['number']}. *{c['text']}* — **{c['verdict']}**")
        for d in c.get("details", []):
            out.append(f"   - {d}")
    return "\n".join(out)


def bench_table(bench: dict) -> str:
    lake = bench["maps"]["10x10"]
    base = lake["baseline"]["steps_per_second"]
    rows = ["| learner (10x10, trace on) | M steps/s | × Gymnasium loop |", "| --- | ---: | ---: |"]
    for res in lake["learners"].values():
        rows.append(f"| {res['label']} | {res['steps_per_second'] / 1e6:.1f} | "
                    f"{res['ratio']:,.0f}× |")
    rows.append(f"| {lake['baseline']['label']} | {base / 1e6:.3f} | 1× |")
    p = bench["platform"]
    rows.append("")
    rows.append(f"{bench['episodes']:,} episodes a run, medians of {bench['repeats']}; "
                f"{p['processor']}, Python {p['python']}, numba {p['numba']}.")
    return "\n".join(rows)


def main(out_dir: str) -> None:
    out = Path(out_dir)
    readme = ROOT / "README.md"
    text = readme.read_text()
    train = (out / "train.txt").read_text()
    table = train[: train.index("└")]
    table = table + train[train.index("└") :].split("\n", 1)[0]
    text = replace_block(text, "train-table", "\n".join([
        "```console",
        "$ frozenlab train --algorithm q-learning --map 10x10 --episodes 20000 --seed 1 "
        "--save q10.npz", table,
        "$ frozenlab show --policy q10.npz --out docs/q-learning-10x10-path.png "
        "--gif docs/q-learning-10x10.gif", "```"]))
    timing = next(ln for ln in (out / "reproduce.txt").read_text().splitlines()
                  if "runs of study" in ln)
    m = re.search(r"^(\d+) runs.*?; ([\d,]+) env steps in ([\d.]+) s \(([\d,]+) steps/s\)", timing)
    runs, steps, secs, rate = m.groups()
    text = replace_block(text, "study-timing", (
        f"Measured: {runs} runs, {steps} environment steps in {secs} s of wall time on 2 cores "
        f"({int(rate.replace(',', '')) / 1e6:.1f} M steps/s; `frozenlab reproduce`, kernels "
        "already compiled), plus about 15 s for the report."))
    text = replace_block(text, "study-tables", report_layout_tables(
        (ROOT / "docs/study/tables.md").read_text()))
    text = replace_block(text, "study-claims", claims_list(
        json.loads((ROOT / "docs/study/claims.json").read_text())))
    text = replace_block(text, "bench-table", bench_table(
        json.loads((out / "bench.json").read_text())))
    scale = (out / "scale.txt").read_text().rstrip()
    text = replace_block(text, "scale-table", "```\n" + scale + "\n```")
    readme.write_text(text)
    print(f"README.md updated from {out}")


if __name__ == "__main__":
    if len(sys.argv) != 2:
        raise SystemExit(__doc__)
    main(sys.argv[1])
