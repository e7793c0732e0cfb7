"""Write frozenlab/data/claims_summary.json, the claims of the common study, of the calibration
sweep (across its settings) and of the random lakes that the built-in report study's report
shows beside its own (frozenlab.report.shipped_claims):

    python docs/claims_summary.py OUT

OUT is the folder docs/regenerate.sh wrote: OUT/common, OUT/calibration and OUT/lakes, each
with its report."""

from __future__ import annotations

import json
import sys
from pathlib import Path

from frozenlab.report.shipped_claims import summary

ROOT = Path(__file__).resolve().parents[1]


def main(argv: list[str]) -> None:
    out = Path(argv[0])
    read = [json.loads((out / study / "report" / "claims.json").read_text("utf-8"))
            for study in ("common", "calibration", "lakes")]
    path = ROOT / "src" / "frozenlab" / "data" / "claims_summary.json"
    path.write_text(json.dumps(summary(*read), indent=1, ensure_ascii=False) + "\n",
                    encoding="utf-8")
    print(f"wrote {path.relative_to(ROOT)}")


if __name__ == "__main__":
    main(sys.argv[1:])
