# adcs-mc in GitHub Actions: build with a cache, validate the campaign, gate on it, compare
# run by run with the last green run on main, upload the results and the reports.
# Copy to .github/workflows/adcs-mc.yml; set CAMPAIGN to your gate campaign.
#
# The gate writes a job summary (appended to $GITHUB_STEP_SUMMARY), annotations
# (`::error` on each failed grid point, a `::notice` with the verdict) and a JUnit file;
# exit 3 fails the job when the requirement fails, `compare` exits 3 on a regression.
# tests/campaign/ci_examples.rs runs the steps that call $ADCS_MC locally.
name: adcs-mc

on:
  push:
    branches: [main]
  pull_request:

permissions:
  contents: read
  actions: read # to find and download the last green main run's results

env:
  ADCS_MC: target/release/adcs-mc
  CAMPAIGN: campaigns/ci_gate.json
  CARGO_TERM_COLOR: never

jobs:
  gate:
    runs-on: ubuntu-latest
    steps:
      - uses: actions/checkout@v4

      - uses: actions/cache@v4
        with:
          path: |
            ~/.cargo/registry
            ~/.cargo/git
            target
          key: cargo-${{ runner.os }}-${{ hashFiles('Cargo.lock') }}
          restore-keys: cargo-${{ runner.os }}-

      - name: Build
        run: cargo build --release --locked

      - name: Validate the campaign
        run: |
          "$ADCS_MC" validate "$CAMPAIGN"

      - name: Gate
        run: |
          mkdir -p reports
          "$ADCS_MC" run "$CAMPAIGN" --out results --force --junit reports/gate.xml --json > reports/gate.json

      - name: Find the last green run on main
        id: base
        if: ${{ !cancelled() }}
        env:
          GH_TOKEN: ${{ github.token }}
        run: |
          id=$(gh run list --repo "$GITHUB_REPOSITORY" --workflow adcs-mc.yml --branch main \
            --status success --limit 1 --json databaseId --jq '.[0].databaseId // empty')
          echo "run_id=$id" >> "$GITHUB_OUTPUT"

      - uses: actions/download-artifact@v4
        if: ${{ !cancelled() && steps.base.outputs.run_id != '' }}
        continue-on-error: true # an expired artifact: nothing to compare with
        with:
          name: adcs-mc-results
          path: base-results
          run-id: ${{ steps.base.outputs.run_id }}
          github-token: ${{ github.token }}

      - name: Compare with the last green main
        if: ${{ !cancelled() }}
        run: |
          if [ -f base-results/manifest.json ] && [ -f results/manifest.json ]; then
            "$ADCS_MC" compare base-results results --junit reports/compare.xml --out-md reports/compare.md
          else
            echo "no results of a green main run to compare with (the first run, or an expired artifact)"
          fi

      - name: Upload the results
        if: ${{ !cancelled() }}
        uses: actions/upload-artifact@v4
        with:
          name: adcs-mc-results
          path: results/
          if-no-files-found: ignore

      - name: Upload the reports
        if: ${{ !cancelled() }}
        uses: actions/upload-artifact@v4
        with:
          name: adcs-mc-reports
          path: reports/
          if-no-files-found: ignore
