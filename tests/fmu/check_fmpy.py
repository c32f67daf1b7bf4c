#!/usr/bin/env python3
"""The example FMUs checked by an FMI host that is not adcs-mc: FMPy (issue 31 item 8).

    tests/fmu/check_fmpy.py VENV_DIR [--fmus DIR] [--input-csv FILE]

1. creates a virtual environment in VENV_DIR (kept for the next run) and pip installs
   fmpy into it; exit 77 (skipped) only when pip cannot reach the package index;
2. builds the FMUs with scripts/build-fmus into VENV_DIR/fmus (or takes them from --fmus);
3. runs FMPy's validation (fmpy.validation.validate_fmu) on every .fmu: any problem fails;
4. simulates rate_feedback.fmu and bdot.fmu in FMPy on an input table (a hand-made 1 Hz,
   200 s table of gyro and magnetometer samples written to VENV_DIR/inputs.csv, or the
   table given by --input-csv with columns time, gyro_*_rad_s, mag_*_T) and compares every
   output sample with the law computed here in Python in the FMU's order of operations.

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
GAIN, WAIT, TAU = 2.3456789e-4, 30.0, 0.5


def outer(args):
    venv_dir = Path(args.venv_dir).resolve()
    py = venv_dir / "bin" / "python"
    if not py.exists():
        print(f"creating the virtual environment {venv_dir}")
        subprocess.run([sys.executable, "-m", "venv", str(venv_dir)], check=True)
    if subprocess.run([str(py), "-c", "import fmpy"], capture_output=True).returncode != 0:
        print("pip install fmpy")
        p = subprocess.run(
            [str(py), "-m", "pip", "install", "--disable-pip-version-check", "--timeout", "20",
             "--retries", "1", "fmpy"], capture_output=True, text=True)
        if p.returncode != 0:
            text = p.stdout + p.stderr
            if any(s in text for s in NETWORK_SIGNS):
                print("SKIPPED: pip cannot reach the package index to install fmpy:")
                print("\n".join(line for line in text.splitlines() if line.strip())[-1500:])
                return SKIP
            print(text)
            print("FAILED: pip install fmpy failed (not a network problem)")
            return 1
    fmus = Path(args.fmus).resolve() if args.fmus else venv_dir / "fmus"
    if not args.fmus:
        subprocess.run([str(ROOT / "scripts" / "build-fmus"), str(fmus)], check=True)
    cmd = [str(py), str(Path(__file__).resolve()), str(venv_dir), "--inside", "--fmus", str(fmus)]
    if args.input_csv:
        cmd += ["--input-csv", str(Path(args.input_csv).resolve())]
    return subprocess.run(cmd).returncode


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
                    print(f"  {name}: doStep at t = {row['time'] - 1.0:g} s: {o} = {g!r}, "
                          f"expected {e!r} (differ by {g - e:.3e})")
                bad += 1
    n = len(expect) * len(OUT)
    status = "bit-identical" if bad == 0 else f"{bad} differ"
    print(f"simulate {name}: {len(expect)} steps, {n} output samples, {status} to the Python formula")
    return bad == 0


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
    if not np.all(np.diff(t) == h):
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
    print(f"  (FMPy wall time {wall * 1e3:.1f} ms for {n_steps} doSteps, "
          f"{wall / n_steps * 1e6:.0f} us per step with FMPy's Python loop)")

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
    print("PASSED" if ok else "FAILED")
    return 0 if ok else 1


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("venv_dir")
    ap.add_argument("--fmus", help="a folder of built .fmu files (default: build them)")
    ap.add_argument("--input-csv", help="input table: time, gyro_*_rad_s, mag_*_T")
    ap.add_argument("--inside", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args()
    return inside(args) if args.inside else outer(args)


if __name__ == "__main__":
    sys.exit(main())
