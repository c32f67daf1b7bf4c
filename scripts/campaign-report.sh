#!/usr/bin/env bash
# Regenerates reports/<campaign>/ from scratch: runs the campaign (release build) into a
# temporary directory, draws its report there with `adcs-mc report`, and keeps the
# report (figures, index.md, index.html) with the campaign's small tables beside it.
# Usage: scripts/campaign-report.sh [CAMPAIGN_JSON]   (default: campaigns/detumble_rates.json)
set -euo pipefail
cd "$(dirname "$0")/.."
campaign="${1:-campaigns/detumble_rates.json}"
name="$(basename "$campaign" .json)"
dest="reports/$name"
cargo build --release --quiet
bin="${CARGO_TARGET_DIR:-target}/release/adcs-mc"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
"$bin" run "$campaign" --out "$work/$name"
"$bin" report "$work/$name" --format png >/dev/null
rm -rf "$dest"
mkdir -p "$dest"
cp "$work/$name"/report/* "$dest/"
cp "$work/$name"/{manifest.json,campaign.json,robustness.md,summary.parquet} "$dest/"
# The fitted curve, when the campaign sweeps the rate.
if [ -f "$work/$name/fit.json" ]; then cp "$work/$name/fit.json" "$dest/"; fi
echo "report: $dest/index.md ($dest/index.html is self-contained)" >&2
