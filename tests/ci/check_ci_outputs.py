#!/usr/bin/env python3
"""The CI-native results of adcs-mc read by readers that are not ours (issue 32 item 2).

    tests/ci/check_ci_outputs.py VENV_DIR [--bin ADCS_MC] [--manifests DIR]

1. creates a virtual environment in VENV_DIR (kept for the next run) and pip installs
   junitparser and jsonschema into it; exit 77 (skipped) only when pip cannot reach the
   package index;
2. runs a tiny campaign (one grid point passes, one fails), the same campaign gated where
   it passes, `compare` of the two folders and a short `search`, each with --junit,
   --summary and --json, with the binary ADCS_MC (default:
   $CARGO_TARGET_DIR/release/adcs-mc);
3. parses every JUnit file with junitparser: one suite, the cases' names and outcomes
   and the counts on <testsuites>/<testsuite> as the --json verdict says, a failure's
   message with its numbers, name/classname/time attributes present; and checks each
   --json line's exit_code against the process's;
4. validates docs/manifest.schema.json as a JSON Schema (draft 2020-12) and every
   manifest.json written here and under --manifests DIR (default $CARGO_TARGET_DIR/tmp,
   where the test suite writes its folders) that a build of the tool wrote (it carries
   `tool_build`; the tests' hand-made fixtures do not) against it.

Exit 0: all checks pass; 1: a check failed; 77: skipped.
"""
import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1].parent
sys.path.insert(0, str(ROOT / "tests" / "fmu"))
from check_fmpy import SKIP, pip_install  # noqa: E402  (one definition of the venv setup)

CAMPAIGN = {
    "name": "tiny", "seed": 7,
    "base": {"set": {"simulation.duration_s": 300}},
    "criteria": {"final_rate_deg_s": 2.5},
    "grid": [{"field": "initial.rate_deg_s", "values": [2, 6]}],
    "runs_per_point": 16,
    "chunk_size": 16,
    "dispersions": [{"field": "initial.axis", "dist": "unit_vector"}],
    "requirement": {"min_pass_rate": 0.8, "statistic": "observed"},
}
FAILURES = []


def check(ok, what):
    if not ok:
        FAILURES.append(what)
        print(f"FAILED: {what}")


def outer(args):
    venv_dir = Path(args.venv_dir).resolve()
    py = venv_dir / "bin" / "python"
    if not py.exists():
        print(f"creating the virtual environment {venv_dir}")
        subprocess.run([sys.executable, "-m", "venv", str(venv_dir)], check=True)
    for module, package in [("junitparser", "junitparser"), ("jsonschema", "jsonschema")]:
        code = pip_install(py, module, package)
        if code is not None:
            return code
    cmd = [str(py), str(Path(__file__).resolve()), str(venv_dir), "--inside", "--bin", args.bin]
    if args.manifests:
        cmd += ["--manifests", args.manifests]
    code = subprocess.run(cmd).returncode
    print("PASSED" if code == 0 else "FAILED")
    return code


def adcs(bin_, work, *args):
    env = {k: v for k, v in os.environ.items()
           if k not in ("GITHUB_ACTIONS", "GITLAB_CI", "GITHUB_STEP_SUMMARY")}
    p = subprocess.run([bin_, *args], cwd=work, capture_output=True, text=True, env=env)
    lines = p.stdout.splitlines()
    check(len(lines) == 1, f"{args[0]} --json: one line on stdout, got {len(lines)}")
    verdict = json.loads(lines[0]) if lines else {}
    check(verdict.get("exit_code") == p.returncode,
          f"{args[0]}: exit_code {verdict.get('exit_code')} in the JSON, {p.returncode} the process's")
    return verdict


def check_junit(path, verdict):
    import junitparser
    xml = junitparser.JUnitXml.fromfile(str(path))
    suites = list(xml) if isinstance(xml, junitparser.JUnitXml) else [xml]
    check(len(suites) == 1, f"{path}: one <testsuite>, got {len(suites)}")
    suite = suites[0]
    cases = list(suite)
    want = verdict["cases"]
    check([c.name for c in cases] == [c["name"] for c in want], f"{path}: the cases' names")
    for c, w in zip(cases, want):
        kinds = [type(r).__name__ for r in c.result]
        expect = {"passed": [], "failed": ["Failure"], "errored": ["Error"], "skipped": ["Skipped"]}
        check(kinds == expect[w["outcome"]], f"{path}: {c.name}: {kinds} for {w['outcome']}")
        check(bool(c.classname), f"{path}: {c.name} has a classname")
        check(c.time is not None, f"{path}: {c.name} has a time")
        for r in c.result:
            check(r.message == w["message"], f"{path}: {c.name}: the message is the JSON's")
            check(any(ch.isdigit() for ch in (r.message or "")), f"{path}: {c.name}: numbers in the message")
    for node, what in [(xml, "testsuites"), (suite, "testsuite")]:
        check(node.tests == verdict["tests"], f"{path}: {what} tests={node.tests}")
        check(node.failures == verdict["failed"], f"{path}: {what} failures={node.failures}")
        check(node.errors == verdict["errored"], f"{path}: {what} errors={node.errors}")
        check(node.skipped == verdict["skipped"], f"{path}: {what} skipped={node.skipped}")
        check(node.time is not None and node.time >= 0, f"{path}: {what} time")
    props = {p.name: p.value for p in suite.properties()}
    check(props.get("verdict") == verdict["verdict"], f"{path}: the verdict property")
    print(f"{path.name}: {len(cases)} cases read by junitparser, verdict {verdict['verdict']}")


def inside(args):
    import jsonschema
    bin_ = str(Path(args.bin).resolve())
    work = Path(args.venv_dir) / "work"
    work.mkdir(parents=True, exist_ok=True)
    failing = work / "tiny.json"
    failing.write_text(json.dumps(CAMPAIGN))
    passing = work / "tiny_up_to.json"
    req = dict(CAMPAIGN["requirement"], up_to={"field": "initial.rate_deg_s", "value": 2})
    passing.write_text(json.dumps(dict(CAMPAIGN, requirement=req)))
    searched = work / "tiny_search.json"
    searched.write_text(json.dumps({k: v for k, v in CAMPAIGN.items() if k != "requirement"}
                                   | {"grid": [{"field": "initial.rate_deg_s", "values": [1, 8]}],
                                      "runs_per_point": 1, "chunk_size": 16}))
    q = ["--quiet", "--force", "--json"]
    runs = [
        ("fail", adcs(bin_, work, "run", str(failing), "--out", "a", *q, "--junit", "a.xml", "--summary", "a.md")),
        ("pass", adcs(bin_, work, "run", str(passing), "--out", "b", *q, "--junit", "b.xml", "--summary", "b.md")),
        ("pass", adcs(bin_, work, "compare", "a", "b", "--json", "--junit", "c.xml", "--summary", "c.md")),
        (None, adcs(bin_, work, "search", str(searched), "--out", "s", "--reliability", "0.9",
                    "--budget", "64", *q, "--junit", "s.xml", "--summary", "s.md")),
    ]
    for (want, v), name in zip(runs, "abcs"):
        if want is not None:
            check(v.get("verdict") == want, f"{name}: verdict {v.get('verdict')}, expected {want}")
        if v:
            check_junit(work / f"{name}.xml", v)
            md = (work / f"{name}.md").read_text()
            check(md.startswith(f"### adcs-mc {v['command']} "), f"{name}.md: its heading")
            check(f"**Verdict: {v['verdict']}** (exit code {v['exit_code']})" in md, f"{name}.md: the verdict line")

    schema = json.loads((ROOT / "docs" / "manifest.schema.json").read_text())
    jsonschema.Draft202012Validator.check_schema(schema)
    validator = jsonschema.Draft202012Validator(schema)
    found = [work / d / "manifest.json" for d in "abs"]
    tmp = Path(args.manifests) if args.manifests else (
        Path(os.environ["CARGO_TARGET_DIR"]) / "tmp" if "CARGO_TARGET_DIR" in os.environ else None)
    if tmp and tmp.is_dir():
        found += sorted(tmp.rglob("manifest.json"))
    checked = 0
    for f in found:
        try:
            m = json.loads(f.read_text())
        except (OSError, ValueError):
            continue  # a folder a test left mid-write on purpose
        if not isinstance(m, dict) or "tool_build" not in m:
            continue
        checked += 1
        for e in validator.iter_errors(m):
            check(False, f"{f}: {e.json_path}: {e.message}")
    check(checked >= 3, f"manifests validated: {checked}")
    print(f"{checked} manifests valid against docs/manifest.schema.json")
    return 1 if FAILURES else 0


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("venv_dir")
    default_bin = os.path.join(os.environ.get("CARGO_TARGET_DIR", str(ROOT / "target")), "release", "adcs-mc")
    ap.add_argument("--bin", default=default_bin)
    ap.add_argument("--manifests")
    ap.add_argument("--inside", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args()
    sys.exit(inside(args) if args.inside else outer(args))


if __name__ == "__main__":
    main()
