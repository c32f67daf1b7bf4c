/* The built-in rate-feedback detumbling law in C, operation for operation, so that the FMU
 * reproduces adcs-mc's built-in law bit for bit. Compile without -ffast-math and with
 * -ffp-contract=off: a fused multiply-add rounds once where Rust rounds twice (rustc never
 * contracts a * b + c), and -ffast-math would let the compiler reorder the sums.
 *
 * Mirrors (adcs-mc at commit 0892d0b):
 *   src/fsw/control.rs:168-181  detumble_dipole: b2 = |b|^2, u = -k w, m = (b x u) / b2
 *   src/fsw/builtin.rs:109-113  the gain the law gets (gain_scale applied by the simulator)
 *   src/fsw/builtin.rs:114,138  control starts at the first cycle with t_k >= wait_s
 *   src/fsw/builtin.rs:610-618  zero dipole before that cycle
 * and nalgebra 0.35.0's order of operations for those lines:
 *   norm_squared (base/norm.rs:238, base/blas.rs:58): 0 + ((x*x + y*y) + z*z)
 *   cross (base/matrix.rs:2101-2106): (ay*bz - az*by, az*bx - ax*bz, ax*by - ay*bx)
 *   scalar * vector and vector / scalar: per component (base/ops.rs:458-545)
 *
 * What the FMU does NOT do: the saturation at the end of detumble_dipole
 * (control.rs:180, saturate() at control.rs:123: per-axis clamp or scaling to the rods'
 * limits, per control.detumble.saturation) and the actuator model (actuators.rs
 * Magnetorquers::apply: rod limits, duty cycle). By the contract's Timing step 3 the
 * simulator applies both to the FMU's output exactly as to the built-in law's unsaturated
 * dipole, so the FMU outputs the unsaturated dipole and the applied dipole is the same. */
#ifndef RATE_FEEDBACK_LAW_H
#define RATE_FEEDBACK_LAW_H

/* m = (b x (-k w)) / |b|^2, zero for a zero field (no magnetometer sample yet). */
static inline void rate_feedback_dipole(double gain, const double w[3], const double b[3],
                                        double m[3]) {
    /* nalgebra adds the squares left to right; 0.0 + s == s for s >= 0. */
    double b2 = b[0] * b[0] + b[1] * b[1] + b[2] * b[2];
    if (b2 == 0.0) {
        m[0] = m[1] = m[2] = 0.0;
        return;
    }
    /* Rust's `-gain * w_m` is (-gain) * w_m: negation binds tighter than '*'. */
    double ng = -gain;
    double u[3] = {w[0] * ng, w[1] * ng, w[2] * ng};
    m[0] = (b[1] * u[2] - b[2] * u[1]) / b2;
    m[1] = (b[2] * u[0] - b[0] * u[2]) / b2;
    m[2] = (b[0] * u[1] - b[1] * u[0]) / b2;
}

/* Whether detumbling control is on at t_k. The built-in law compares whole simulation
 * steps (builtin.rs:114: ceil(wait_s / dt - 1e-9), then whole cycles); the FMU sees only
 * t_k and h, so it compares times with a tolerance of 1e-9 h, far above the rounding of
 * t_k = k dt (about 1e-16 t_k) and far below a cycle. The two differ only for a wait_s
 * within 1e-9 h below a cycle time without being on it. */
static inline int rate_feedback_control_on(double t, double h, double wait_s) {
    return t >= wait_s - 1e-9 * h;
}

#endif
