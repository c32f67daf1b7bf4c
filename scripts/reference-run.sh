#!/usr/bin/env bash
# Runs the built-in reference scenario (10 deg/s about (1,1,1), noise off, one orbit)
# and writes its time history, as the independent reference in tests/data was made.
# Usage: scripts/reference-run.sh [OUT_DIR]
set -euo pipefail
cd "$(dirname "$0")/.."
out="${1:-results/reference}"
mkdir -p "$out"
cargo run --release --quiet -- sim --no-noise --sample-s 10 --out "$out/reference_detumble_10deg_111.parquet" \
  | tee "$out/outcome.json"
echo "time history: $out/reference_detumble_10deg_111.parquet" >&2
