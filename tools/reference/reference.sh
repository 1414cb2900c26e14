#!/bin/sh
# Train the authors' Java PSL on a psl_repro log's 12 demonstrations, run their covert loop on
# the log's covert start scans, and compare both (tools/reference/README.md).
#   usage: tools/reference/reference.sh CHECKOUT LOG.duckdb OUT_DIR [harness options, e.g. --skip 20 --reps 20]
#   CHECKOUT: a clone of the authors' repository (the paper's footnote 1; mirrored as billingo/PSL)
set -eu
[ $# -ge 3 ] || { echo "usage: $0 CHECKOUT LOG.duckdb OUT_DIR [harness options]" >&2; exit 2; }
HERE=$(cd "$(dirname "$0")" && pwd)
CHECKOUT=$(cd "$1" && pwd); LOG=$2; OUT=$3; shift 3
[ -f "$LOG" ] || { echo "$LOG: no such log" >&2; exit 2; }
command -v javac >/dev/null || { echo "javac not found: install a JDK (17 or newer)" >&2; exit 2; }
mkdir -p "$OUT"; OUT=$(cd "$OUT" && pwd)
case "$OUT/" in "$(cd "$HERE/../.." && pwd)/"*) echo "OUT_DIR must lie outside the repository" >&2; exit 2;; esac
export BUILD="$OUT/build"
python3 "$HERE/export_csv.py" "$LOG" "$OUT/data"
if [ -d "$CHECKOUT/.git" ] || [ -f "$CHECKOUT/HEAD" ]; then
  SRC="$OUT/reference-src" MIRROR="$CHECKOUT" sh "$HERE/build.sh"
else
  SRC="$CHECKOUT" sh "$HERE/build.sh"
fi
sh "$HERE/run.sh" "$OUT/data" "$OUT/java" --seed 0 --epochs 8 --reps 20 --steps 1000 --threads 2 "$@"
python3 "$HERE/analyze.py" "$OUT/data" "$OUT/java" --db "$LOG" --jump 0.5 --out "$OUT/report" | tee "$OUT/report.txt"
