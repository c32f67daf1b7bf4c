#!/usr/bin/env bash
# Regenerates reports/<campaign>/ from scratch: runs the campaign (release build) into a
# temporary directory, draws its report there with `adcs-mc report`, and keeps the
# report (figures, index.md, index.html) with the campaign's small tables beside it.
# Usage: scripts/campaign-report.sh [CAMPAIGN_JSON [R]]   (default: campaigns/detumble_rates.json)
# With R, the campaign is searched for x_R (`adcs-mc search --reliability R`) instead of
# run, into reports/<campaign>_x<R without its "0.">/ (0.9 -> _x9, 0.99 -> _x99).
set -euo pipefail
cd "$(dirname "$0")/.."
campaign="${1:-campaigns/detumble_rates.json}"
name="$(basename "$campaign" .json)"
reliability="${2:-}"
if [ -n "$reliability" ]; then name="${name}_x${reliability#0.}"; fi
dest="reports/$name"
cargo build --release --quiet
bin="${CARGO_TARGET_DIR:-target}/release/adcs-mc"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
if [ -n "$reliability" ]; then
  "$bin" search "$campaign" --out "$work/$name" --reliability "$reliability" >/dev/null
else
  "$bin" run "$campaign" --out "$work/$name"
fi
"$bin" report "$work/$name" --format png >/dev/null
rm -rf "$dest"
mkdir -p "$dest"
cp "$work/$name"/report/* "$dest/"
cp "$work/$name"/{manifest.json,campaign.json,robustness.md,summary.parquet} "$dest/"
# The fitted curve, when the campaign sweeps the rate.
if [ -f "$work/$name/fit.json" ]; then cp "$work/$name/fit.json" "$dest/"; fi
if [ -f "$work/$name/search.json" ]; then cp "$work/$name/search.json" "$dest/"; fi
# The paired comparison of designs, when the campaign is paired.
if [ -f "$work/$name/comparison.parquet" ]; then cp "$work/$name/comparison.parquet" "$dest/"; fi
echo "report: $dest/index.md ($dest/index.html is self-contained)" >&2
