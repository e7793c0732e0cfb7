#!/usr/bin/env bash
# Regenerate every number and picture the README shows, from scratch:
#   bash docs/regenerate.sh [OUT]
# Runs the built-in studies: `frozenlab reproduce` (the report's 360 runs at the fitted
# settings), the common study (one setting for every method), the calibration sweep the settings were fitted on (8352 runs, tens of minutes on 2
# cores; an OUT/calibration left by an earlier call is resumed, so only missing runs are
# computed) and the lakes study (the fitted settings on 20 random 10x10 lakes). Copies their
# tables, claims and key figures into docs/study/, draws the lakes and a training run's path,
# runs the benchmarks, and rewrites the README's generated blocks (docs/update_readme.py). Run it
# on an otherwise idle machine.
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-$(mktemp -d)}        # the study goes to $out/study, what the README quotes to $out
if [ -e "$out/study" ]; then  # the timing quoted must be of a study computed from scratch
  echo "regenerate.sh: $out/study exists; give a folder without it (a calibration/ in it is resumed)" >&2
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
cp "$report/tables.csv" docs/study/tables.csv
cp "$report/claims.json" docs/study/claims.json
# the headline object (measurements.json's "headline"), which the README's headline is made of
python -c 'import json, sys; json.dump(json.load(open(sys.argv[1]))["headline"], open(sys.argv[2], "w"), indent=1); open(sys.argv[2], "a").write("\n")' \
  "$report/measurements.json" docs/study/headline.json
for f in paths_10x10_original paths_10x10_reshaped curves_10x10_reshaped fig11_mc_4x4_original \
         episodes_to_correct_10x10 values_10x10_reshaped pit_histogram; do
  cp "$report/figures/$f.png" "docs/study/$f.png"
done
# The calibration sweep (resumed if OUT/calibration holds part of it) and its grid report:
# sensitivity figures, best settings, the claims across settings.
frozenlab run calibration --out "$out/calibration" --quiet
frozenlab report "$out/calibration" > /dev/null
cp "$out/calibration/report/claims.json" docs/study/claims_calibration.json
cp "$out/calibration/report/figures/sensitivity_10x10_reshaped.png" docs/study/
# The fitted settings on other maps: the claims across random lakes.
frozenlab reproduce --study lakes --out "$out/lakes" --quiet
cp "$out/lakes/report/claims.json" docs/study/claims_lakes.json
# The common setting (one setting for every method): its claims, and with the sweep's and the
# lakes' the shipped summary the built-in report shows beside its own claims; the report study
# is reported again to show it.
frozenlab reproduce --study common --out "$out/common" --quiet
python docs/claims_summary.py "$out"
frozenlab report "$out/study" > /dev/null
cp "$report/tables.md" docs/study/tables.md
cp "$report/claims.json" docs/study/claims.json
frozenlab show --map 4x4 --out docs/lake-4x4.png >/dev/null
frozenlab show --map 10x10 --out docs/lake-10x10.png >/dev/null
frozenlab train --algorithm q-learning --map 10x10 --episodes 20000 --seed 1 \
  --save "$out/q10.npz" --json > "$out/train.json"
# the README shows this command as a user runs it, in the folder of q10.npz
(cd "$out" && frozenlab show --policy q10.npz --out q-learning-10x10-path.png \
  --gif q-learning-10x10.gif >/dev/null)
cp "$out/q-learning-10x10-path.png" "$out/q-learning-10x10.gif" docs/
frozenlab bench --json > "$out/bench.json"
python benchmarks/bench_sweep.py --workers 2 --json | tee "$out/sweep_2.json"
python benchmarks/bench_sweep.py --workers 1 --json | tee "$out/sweep_1.json"
python benchmarks/bench_store.py | tee "$out/store.md"
python benchmarks/bench_c_loop.py | tee "$out/c_loop.md"
python benchmarks/bench_compile.py | tee "$out/compile.txt"
python benchmarks/bench_scale.py --sizes 50 100 200 300 | tee "$out/scale.txt"
python docs/update_readme.py "$out"
echo "study results in $out/study (report: $report/report.html)"
