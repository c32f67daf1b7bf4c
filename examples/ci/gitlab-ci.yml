# adcs-mc in GitLab CI: build with a cache, validate the campaign, gate on it, compare run
# by run with the last green pipeline on the default branch, keep the results and the
# reports. Copy to .gitlab-ci.yml (or `include:` it); set CAMPAIGN to your gate campaign.
#
# GitLab has no workflow commands: merge requests show the test cases of the JUnit
# reports (artifacts:reports:junit), and the job log gets a section with the verdict
# (`--annotations auto` under GITLAB_CI=true). Exit 3 (requirement failed, or a
# regression) fails the job; the comparison runs either way.
# tests/campaign/ci_examples.rs runs the gate job's script locally.
variables:
  ADCS_MC: target/release/adcs-mc
  CAMPAIGN: campaigns/ci_gate.json
  CARGO_HOME: $CI_PROJECT_DIR/.cargo
  CARGO_TERM_COLOR: never

stages: [build, gate]

build:
  stage: build
  image: rust:1.95
  cache:
    key:
      files: [Cargo.lock]
    paths: [.cargo/registry/, .cargo/git/, target/]
  script:
    - cargo build --release --locked
  artifacts:
    paths: [target/release/adcs-mc]
    expire_in: 1 day

gate:
  stage: gate
  image: rust:1.95 # any image with bash, curl and unzip: the binary needs only glibc
  needs: [build]
  script:
    - status=0
    - $ADCS_MC validate "$CAMPAIGN"
    - mkdir -p reports
    - $ADCS_MC run "$CAMPAIGN" --out results --force --junit reports/gate.xml --summary reports/gate.md || status=$?
    - curl --fail --silent --location --output base.zip --header "JOB-TOKEN:$CI_JOB_TOKEN" "$CI_API_V4_URL/projects/$CI_PROJECT_ID/jobs/artifacts/$CI_DEFAULT_BRANCH/download?job=gate" && unzip -q -o base.zip -d base || echo "no results of a green $CI_DEFAULT_BRANCH pipeline to compare with"
    - if [ -f base/results/manifest.json ] && [ -f results/manifest.json ]; then $ADCS_MC compare base/results results --junit reports/compare.xml --out-md reports/compare.md || status=$?; fi
    - exit $status
  artifacts:
    when: always
    paths: [results/, reports/]
    reports:
      junit: reports/*.xml
    expire_in: 30 days
