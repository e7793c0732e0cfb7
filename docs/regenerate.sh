#!/usr/bin/env bash
# Regenerate every number and picture the README shows, from scratch:
#   bash docs/regenerate.sh [OUT]
# Runs the built-in study (`frozenlab reproduce`, 360 runs), copies its tables and key figures
# into docs/study/, draws the lakes and a training run's path, runs the benchmarks, and rewrites
# the README's generated blocks (docs/update_readme.py). Run it on an otherwise idle machine.
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-$(mktemp -d)}        # the study goes to $out/study, what the README quotes to $out
if [ -e "$out/study" ]; then  # the timing quoted must be of a study computed from scratch
  echo "regenerate.sh: $out/study exists; give a new or empty folder" >&2
  exit 1
fi
mkdir -p "$out"
# The README quotes --json output only; the wall time of the whole command gives the report's.
SECONDS=0
frozenlab reproduce --out "$out/study" --json > "$out/reproduce.json"
printf '{"seconds": %d}\n' "$SECONDS" > "$out/reproduce_wall.json"
report="$out/study/report"
mkdir -p docs/study
cp "$report/tables.md" docs/study/tables.md
cp "$report/claims.json" docs/study/claims.json
for f in paths_10x10_original paths_10x10_reshaped curves_10x10_reshaped fig11_mc_4x4_original \
         episodes_to_correct_10x10 values_10x10_reshaped; do
  cp "$report/figures/$f.png" "docs/study/$f.png"
done
frozenlab show --map 4x4 --out docs/lake-4x4.png >/dev/null
frozenlab show --map 10x10 --out docs/lake-10x10.png >/dev/null
frozenlab train --algorithm q-learning --map 10x10 --episodes 20000 --seed 1 \
  --save "$out/q10.npz" --json > "$out/train.json"
frozenlab show --policy "$out/q10.npz" --out docs/q-learning-10x10-path.png \
  --gif docs/q-learning-10x10.gif >/dev/null
frozenlab bench --json > "$out/bench.json"
python benchmarks/bench_scale.py --sizes 50 100 200 300 | tee "$out/scale.txt"
python docs/update_readme.py "$out"
echo "study results in $out/study (report: $report/report.html)"
