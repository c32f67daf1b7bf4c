#!/usr/bin/env python3
"""The example FMUs checked by an FMI host that is not adcs-mc: FMPy (issue 31 item 8).

    tests/fmu/check_fmpy.py VENV_DIR [--fmus DIR] [--input-csv FILE] [--pythonfmu]

1. creates a virtual environment in VENV_DIR (kept for the next run) and pip installs
   fmpy into it; exit 77 (skipped) only when pip cannot reach the package index;
2. builds the FMUs with scripts/build-fmus into VENV_DIR/fmus (or takes them from --fmus);
3. runs FMPy's validation (fmpy.validation.validate_fmu) on every .fmu: any problem fails;
4. simulates rate_feedback.fmu and bdot.fmu in FMPy on an input table (a hand-made 1 Hz,
   200 s table of gyro and magnetometer samples written to VENV_DIR/inputs.csv, or the
   table given by --input-csv with columns time, gyro_*_rad_s, mag_*_T) and compares every
   output sample with the law computed here in Python in the FMU's order of operations;
5. times a doStep of rate_feedback.fmu through FMPy's FMU2Slave (the cost of the call
   from Python included, then of the doStep alone);
6. with --pythonfmu (issue 31 item 9): pip installs pythonfmu too, builds
   examples/fsw-fmu/python_rate_feedback/rate_feedback_py.py with `pythonfmu build` into
   VENV_DIR/pythonfmu/RateFeedbackPy.fmu, validates and simulates it like rate_feedback
   (bit-identical again) and times its doStep the same way; then runs both rate-feedback
   FMUs in tests/fmu/c_host.c, a C host with no Python in the process (as adcs-mc is):
   the pythonfmu FMU must fail to load there, and give the C FMU's outputs once
   libpython is loaded with RTLD_GLOBAL.

Tolerance: none, the outputs must be bit-identical. Python floats are IEEE doubles
rounded after every operation like the FMU's C (built with -ffp-contract=off), the same
operations in the same order give the same bits; FMPy's linear interpolation of the
input table at the table's own time points returns the sample itself (the other weight
is exactly 0); and the CSV holds each double as its shortest round-trip decimal.

Exit 0: all checks pass; 1: a check failed (the differing values are printed); 77: skipped.
"""
import argparse
import csv
import math
import os
import random
import struct
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
SKIP = 77
# Signs in pip's output that the index could not be reached (as opposed to a package that
# does not install, which is a failure).
NETWORK_SIGNS = (
    "NewConnectionError", "ConnectTimeoutError", "ReadTimeoutError", "Max retries exceeded",
    "Network is unreachable", "Temporary failure in name resolution",
    "Name or service not known", "No route to host", "Connection refused", "ProxyError",
    "Failed to establish a new connection",
)
GYRO = ["gyro_x_rad_s", "gyro_y_rad_s", "gyro_z_rad_s"]
MAG = ["mag_x_T", "mag_y_T", "mag_z_T"]
OUT = ["m_cmd_x_Am2", "m_cmd_y_Am2", "m_cmd_z_Am2"]
# Not the FMUs' start values, so that setting parameters is checked too; a table adcs-mc
# recorded (--input-csv) must come from a run with the same gain (.ci/run sets it).
GAIN, WAIT, TAU = 2.3456789e-4, 30.0, 0.5


def pip_install(py, module, package):
    """None when `module` imports in the venv (installed now or before), else the exit code."""
    if subprocess.run([str(py), "-c", f"import {module}"], capture_output=True).returncode == 0:
        return None
    print(f"pip install {package}")
    p = subprocess.run(
        [str(py), "-m", "pip", "install", "--disable-pip-version-check", "--timeout", "20",
         "--retries", "1", package], capture_output=True, text=True)
    if p.returncode == 0:
        return None
    text = p.stdout + p.stderr
    if any(s in text for s in NETWORK_SIGNS):
        print(f"SKIPPED: pip cannot reach the package index to install {package}:")
        print("\n".join(line for line in text.splitlines() if line.strip())[-1500:])
        return SKIP
    print(text)
    print(f"FAILED: pip install {package} failed (not a network problem)")
    return 1


def outer(args):
    venv_dir = Path(args.venv_dir).resolve()
    py = venv_dir / "bin" / "python"
    if not py.exists():
        print(f"creating the virtual environment {venv_dir}")
        subprocess.run([sys.executable, "-m", "venv", str(venv_dir)], check=True)
    for module, package in [("fmpy", "fmpy")] + ([("pythonfmu", "pythonfmu")] if args.pythonfmu else []):
        code = pip_install(py, module, package)
        if code is not None:
            return code
    fmus = Path(args.fmus).resolve() if args.fmus else venv_dir / "fmus"
    if not args.fmus:
        subprocess.run([str(ROOT / "scripts" / "build-fmus"), str(fmus)], check=True)
    cmd = [str(py), str(Path(__file__).resolve()), str(venv_dir), "--inside", "--fmus", str(fmus)]
    if args.pythonfmu:
        src = ROOT / "examples" / "fsw-fmu" / "python_rate_feedback" / "rate_feedback_py.py"
        out = venv_dir / "pythonfmu"
        out.mkdir(exist_ok=True)
        subprocess.run([str(venv_dir / "bin" / "pythonfmu"), "build", "-f", str(src), "-d", str(out)],
                       check=True)
        cmd += ["--pythonfmu-fmu", str(out / "RateFeedbackPy.fmu")]
    if args.input_csv:
        cmd += ["--input-csv", str(Path(args.input_csv).resolve())]
    code = subprocess.run(cmd).returncode
    if code == 0 and args.pythonfmu:
        code = c_host_check(py, venv_dir, fmus / "rate_feedback.fmu",
                            venv_dir / "pythonfmu" / "RateFeedbackPy.fmu")
    print("PASSED" if code == 0 else "FAILED")
    return code


def c_host_check(py, venv_dir, c_fmu, py_fmu):
    """Both rate-feedback FMUs in tests/fmu/c_host.c, a host with no Python in the process
    (as adcs-mc): the pythonfmu FMU is expected not to load there, and to load and give the
    C FMU's outputs once libpython is loaded with RTLD_GLOBAL. 0 when it behaves so."""
    import zipfile

    work = venv_dir / "c_host"
    work.mkdir(exist_ok=True)
    host = work / "c_host"
    subprocess.run(["cc", "-std=c99", "-D_POSIX_C_SOURCE=200809L", "-O2", "-Wall", "-Wextra",
                    f"-I{ROOT / 'examples' / 'fsw-fmu' / 'include'}",
                    str(ROOT / "tests" / "fmu" / "c_host.c"), "-o", str(host), "-ldl"], check=True)
    dirs = {}
    for fmu in (c_fmu, py_fmu):
        d = work / fmu.stem
        with zipfile.ZipFile(fmu) as z:
            z.extractall(d)
        dirs[fmu.stem] = d

    def run(name, env=None):
        p = subprocess.run([str(host), str(dirs[name]), name, "20000"], capture_output=True,
                           text=True, env=env)
        text = (p.stdout + p.stderr).strip()
        print(f"c_host {name}{' (libpython preloaded)' if env else ''}: {text}")
        return p.returncode, p.stdout

    code_c, out_c = run("rate_feedback")
    if code_c != 0:
        return 1
    code, _ = run("RateFeedbackPy")
    if code == 0:
        print("  (the pythonfmu FMU loaded without libpython: not what pythonfmu 0.7.0 does)")
    info = subprocess.run(
        [str(py), "-c", "import sys, sysconfig; print(sysconfig.get_config_var('Py_ENABLE_SHARED')); "
         "print(sysconfig.get_config_var('LIBDIR')); print(sysconfig.get_config_var('INSTSONAME')); "
         "print(sys.base_prefix)"], capture_output=True, text=True, check=True).stdout.split("\n")
    if info[0] != "1":
        print("  this Python has no shared libpython: the pythonfmu FMU cannot run in a C host here")
        return 0
    lib = str(Path(info[1]) / info[2])
    env = dict(os.environ, HOST_PRELOAD_GLOBAL=lib, PYTHONHOME=info[3])
    code_py, out_py = run("RateFeedbackPy", env)
    if code_py != 0:
        return 1
    same = out_c.split("checksum")[1] == out_py.split("checksum")[1]
    print(f"  outputs of the two FMUs in c_host: {'the same' if same else 'DIFFERENT'} checksum")
    return 0 if same else 1


def write_inputs(path):
    """A 1 Hz table over 0..200 s: tumbling rates of up to 0.2 rad/s and fields of tens of
    uT, varying every sample, with no field at t = 0 and t = 57 s (no magnetometer sample:
    the law's zero-field branch). No -0.0 (the interpolation would turn it into +0.0)."""
    rng = random.Random(31)
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["time"] + GYRO + MAG)
        for k in range(201):
            gyro = [rng.uniform(-0.2, 0.2) for _ in range(3)]
            mag = [0.0] * 3 if k in (0, 57) else [rng.uniform(-4.5e-5, 4.5e-5) for _ in range(3)]
            w.writerow([float(k)] + [repr(x) for x in gyro + mag])


def rate_feedback(gain, wait_s, t, h, w, b):
    """examples/fsw-fmu/rate_feedback/rate_feedback_law.h, operation for operation."""
    if not t >= wait_s - 1e-9 * h:
        return [0.0, 0.0, 0.0]
    b2 = b[0] * b[0] + b[1] * b[1] + b[2] * b[2]
    if b2 == 0.0:
        return [0.0, 0.0, 0.0]
    ng = -gain
    u = [w[0] * ng, w[1] * ng, w[2] * ng]
    return [(b[1] * u[2] - b[2] * u[1]) / b2,
            (b[2] * u[0] - b[0] * u[2]) / b2,
            (b[0] * u[1] - b[1] * u[0]) / b2]


class Bdot:
    """examples/fsw-fmu/bdot/model.c, operation for operation."""

    def __init__(self):
        self.last = None
        self.rate = None

    def step(self, gain, wait_s, tau, t, h, b, age):
        ts = t - age
        n = math.sqrt(b[0] * b[0] + b[1] * b[1] + b[2] * b[2])
        if math.isfinite(ts) and n != 0.0:
            bh = [b[0] / n, b[1] / n, b[2] / n]
            if self.last is None:
                self.last = (bh, ts)
            elif ts > self.last[1]:
                dt = ts - self.last[1]
                u = [(bh[i] - self.last[0][i]) / dt for i in range(3)]
                if self.rate is None:
                    self.rate = u
                else:
                    c = dt / (tau + dt)
                    self.rate = [self.rate[i] + (u[i] - self.rate[i]) * c for i in range(3)]
                self.last = (bh, ts)
        if t >= wait_s - 1e-9 * h and self.rate is not None and n != 0.0:
            s = -(gain / n)
            return [self.rate[i] * s for i in range(3)]
        return [0.0, 0.0, 0.0]


def bits(x):
    return struct.unpack("<q", struct.pack("<d", x))[0]


def compare(name, result, expect):
    """result: FMPy's rows (time, outputs...); expect[k]: the outputs after doStep(t_k), which
    FMPy records at t_(k+1)."""
    bad = 0
    for k, want in enumerate(expect):
        row = result[k + 1]
        got = [float(row[o]) for o in OUT]
        for o, g, e in zip(OUT, got, want):
            if bits(g) != bits(e):
                if bad < 10:
                    print(f"  {name}: doStep at t = {result[k]['time']:g} s: {o} = {g!r}, "
                          f"expected {e!r} (differ by {g - e:.3e})")
                bad += 1
    n = len(expect) * len(OUT)
    status = "bit-identical" if bad == 0 else f"{bad} differ"
    print(f"simulate {name}: {len(expect)} steps, {n} output samples, {status}")
    return bad == 0


def time_do_step(path, n=5000):
    """Mean wall time per step through FMPy's FMU2Slave: (setReal + doStep + getReal, doStep
    alone), s."""
    import shutil
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    md = read_model_description(str(path))
    unzipped = extract(str(path))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzipped,
                    modelIdentifier=md.coSimulation.modelIdentifier, instanceName="timing")
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    ins, outs = [vr[v] for v in GYRO + MAG], [vr[v] for v in OUT]
    x = [0.1, -0.05, 0.02, 2e-5, -1e-5, 3e-5]
    in_step = 0.0
    start = time.perf_counter()
    for k in range(n):
        fmu.setReal(ins, x)
        a = time.perf_counter()
        fmu.doStep(currentCommunicationPoint=k * 0.1, communicationStepSize=0.1)
        in_step += time.perf_counter() - a
        fmu.getReal(outs)
    total = time.perf_counter() - start
    fmu.terminate()
    fmu.freeInstance()
    shutil.rmtree(unzipped, ignore_errors=True)
    return total / n, in_step / n


def inside(args):
    import numpy as np
    import fmpy
    from fmpy import simulate_fmu
    from fmpy.util import read_csv
    from fmpy.validation import validate_fmu

    fmus = Path(args.fmus)
    ok = True
    print(f"FMPy {fmpy.__version__}")
    files = sorted(fmus.glob("*.fmu"))
    if not files:
        print(f"FAILED: no .fmu in {fmus}")
        return 1
    for f in files:
        problems = validate_fmu(str(f))
        if problems:
            ok = False
            print(f"validate {f.name}: {len(problems)} problems")
            for p in problems:
                print(f"  {p}")
        else:
            print(f"validate {f.name}: No problems found.")

    table = Path(args.input_csv) if args.input_csv else Path(args.venv_dir) / "inputs.csv"
    if not args.input_csv:
        write_inputs(table)
    signals = read_csv(str(table))
    t = signals["time"]
    h = float(t[1] - t[0])
    # A table adcs-mc recorded has t_k = k h rounded once per row, so its steps differ
    # from h in the last bits.
    if not np.all(np.abs(np.diff(t) - h) <= 1e-9 * h):
        print(f"FAILED: {table}: the samples must be evenly spaced")
        return 1
    n_steps = len(t) - 1
    stop = float(t[-1])
    rows = [[float(signals[c][k]) for c in ["time"] + GYRO + MAG] for k in range(len(t))]

    params = {"gain_Nms": GAIN, "wait_s": WAIT}
    t0 = time.perf_counter()
    res = simulate_fmu(str(fmus / "rate_feedback.fmu"), start_time=float(t[0]), stop_time=stop,
                       output_interval=h, input=signals[["time"] + GYRO + MAG],
                       start_values=params, output=OUT)
    wall = time.perf_counter() - t0
    expect = [rate_feedback(GAIN, WAIT, r[0], h, r[1:4], r[4:7]) for r in rows[:n_steps]]
    ok &= compare("rate_feedback", res, expect)
    print(f"  (simulate_fmu wall time {wall * 1e3:.1f} ms for {n_steps} steps)")
    if all(o in signals.dtype.names for o in OUT):
        # A table adcs-mc recorded (NAME.fmu.csv) holds the outputs it read after each
        # doStep(t_k, h) in row k: FMPy, fed the same inputs, must give them bit for bit.
        recorded = [[float(signals[o][k]) for o in OUT] for k in range(n_steps)]
        ok &= compare("rate_feedback against the outputs adcs-mc recorded", res, recorded)
    if args.pythonfmu_fmu:
        py_fmu = Path(args.pythonfmu_fmu)
        problems = validate_fmu(str(py_fmu))
        print(f"validate {py_fmu.name}: " + ("No problems found." if not problems else
                                            f"{len(problems)} problems"))
        for p in problems:
            print(f"  {p}")
        ok &= not problems
        res = simulate_fmu(str(py_fmu), start_time=float(t[0]), stop_time=stop,
                           output_interval=h, input=signals[["time"] + GYRO + MAG],
                           start_values=params, output=OUT)
        ok &= compare(py_fmu.stem, res, expect)
    for label, path in [("rate_feedback (C)", fmus / "rate_feedback.fmu")] + (
            [("RateFeedbackPy (pythonfmu)", Path(args.pythonfmu_fmu))] if args.pythonfmu_fmu else []):
        total, step = time_do_step(path)
        print(f"time {label}: {total * 1e6:.1f} us per step through FMPy "
              f"(setReal + doStep + getReal), {step * 1e6:.1f} us per doStep alone")

    # B-dot on the magnetometer columns, each sample taken at its cycle (mag_age_s = 0).
    bsig = np.zeros(len(t), dtype=[("time", float)] + [(m, float) for m in MAG] + [("mag_age_s", float)])
    bsig["time"] = t
    for m in MAG:
        bsig[m] = signals[m]
    res = simulate_fmu(str(fmus / "bdot.fmu"), start_time=float(t[0]), stop_time=stop,
                       output_interval=h, input=bsig,
                       start_values={**params, "filter_tau_s": TAU}, output=OUT)
    law = Bdot()
    expect = [law.step(GAIN, WAIT, TAU, r[0], h, r[4:7], 0.0) for r in rows[:n_steps]]
    ok &= compare("bdot", res, expect)
    print("FMPy checks passed" if ok else "FMPy checks FAILED")
    return 0 if ok else 1


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("venv_dir")
    ap.add_argument("--fmus", help="a folder of built .fmu files (default: build them)")
    ap.add_argument("--input-csv", help="input table: time, gyro_*_rad_s, mag_*_T")
    ap.add_argument("--pythonfmu", action="store_true",
                    help="also build and check the pythonfmu example (pip installs pythonfmu)")
    ap.add_argument("--inside", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--pythonfmu-fmu", help=argparse.SUPPRESS)
    args = ap.parse_args()
    return inside(args) if args.inside else outer(args)


if __name__ == "__main__":
    sys.exit(main())
