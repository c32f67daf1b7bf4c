/* FMU `bdot`: adcs-mc's built-in normalised B-dot law (control.detumble.law = "bdot"),
 * m = -(k / |b|) d(b_hat)/dt from the magnetometer alone, with the same first-order
 * low-pass on the difference quotient of successive field directions. Operation for
 * operation, so that it matches the built-in law bit for bit (compile with
 * -ffp-contract=off, no -ffast-math; see ../rate_feedback/rate_feedback_law.h).
 *
 * Mirrors (adcs-mc at commit 0892d0b):
 *   src/fsw/control.rs:63-81   BdotFilter::update: skip a zero field and a sample no newer
 *                              than the last; u = (b_hat - b_hat_last) / dt;
 *                              y = y + (u - y) * (dt / (tau + dt)), the first u sets y
 *   src/fsw/control.rs:88-100  bdot_dipole: n = |b|, m = (-(k / n)) * y (zero for n == 0)
 *   src/fsw/builtin.rs:602-608 the filter follows every sample from the first on, also
 *                              while control waits
 *   src/fsw/builtin.rs:619-623 zero dipole until the filter has a rate (two samples)
 * The saturation inside bdot_dipole (control.rs:99) and the actuator model are applied by
 * the simulator to the FMU's output (contract, Timing step 3), as for rate_feedback.
 *
 * The sample time is t_k - mag_age_s. The host computes mag_age_s = t_k - t_s; for a
 * sample at least one magnetometer period after t = 0, t_s >= t_k / 2, so that
 * subtraction is exact (Sterbenz) and t_k - mag_age_s gives t_s back exactly (and
 * trivially for t_s = 0): the filter sees the built-in law's sample times bit for bit. */
#include <math.h>
#include <string.h>

#include "fsw_fmu.h"
#include "rate_feedback_law.h" /* rate_feedback_control_on: the same wait rule */

enum {
    MAG_X, MAG_Y, MAG_Z, MAG_AGE,
    M_X, M_Y, M_Z,
    GAIN, WAIT, TAU,
    N_REALS
};

const char MODEL_GUID[] = "{5b1f0c52-0d6e-4d1e-9a51-7a3c2f0e1a02}";
const size_t MODEL_N_REALS = N_REALS;
const fmi2Real MODEL_REAL_START[N_REALS] = {0, 0, 0, 0, 0, 0, 0, 1.6246e-4, 30.0, 0.5};
const Causality MODEL_REAL_CAUSALITY[N_REALS] = {
    CAUS_INPUT, CAUS_INPUT, CAUS_INPUT, CAUS_INPUT, CAUS_OUTPUT, CAUS_OUTPUT, CAUS_OUTPUT,
    CAUS_PARAMETER, CAUS_PARAMETER, CAUS_PARAMETER};

/* BdotFilter: the last sample's direction and time, and the filtered d(b_hat)/dt. */
typedef struct {
    int have_last;
    double last_bh[3];
    double last_t;
    int have_rate;
    double rate[3];
} Filter;

const size_t MODEL_STATE_SIZE = sizeof(Filter);

void model_reset_state(void *state) { memset(state, 0, sizeof(Filter)); }

/* |b| as nalgebra's norm(): sqrt((x*x + y*y) + z*z). */
static double norm3(const double b[3]) { return sqrt(b[0] * b[0] + b[1] * b[1] + b[2] * b[2]); }

static void filter_update(Filter *f, const double b[3], double t, double tau) {
    double n = norm3(b);
    if (n == 0.0) {
        return;
    }
    double bh[3] = {b[0] / n, b[1] / n, b[2] / n};
    if (f->have_last) {
        if (t <= f->last_t) {
            return;
        }
        double dt = t - f->last_t;
        double u[3];
        for (int i = 0; i < 3; i++) {
            u[i] = (bh[i] - f->last_bh[i]) / dt;
        }
        if (f->have_rate) {
            double c = dt / (tau + dt);
            for (int i = 0; i < 3; i++) {
                f->rate[i] = f->rate[i] + (u[i] - f->rate[i]) * c;
            }
        } else {
            memcpy(f->rate, u, sizeof u);
            f->have_rate = 1;
        }
    }
    memcpy(f->last_bh, bh, sizeof bh);
    f->last_t = t;
    f->have_last = 1;
}

fmi2Status model_do_step(Instance *inst, fmi2Real *r, void *state, fmi2Real t, fmi2Real h) {
    (void)inst;
    Filter *f = state;
    double t_sample = t - r[MAG_AGE];
    /* No sample yet: the host sends a zero field (and possibly an infinite age). */
    if (isfinite(t_sample)) {
        filter_update(f, &r[MAG_X], t_sample, r[TAU]);
    }
    double n = norm3(&r[MAG_X]);
    if (rate_feedback_control_on(t, h, r[WAIT]) && f->have_rate && n != 0.0) {
        double s = -(r[GAIN] / n);
        for (int i = 0; i < 3; i++) {
            r[M_X + i] = f->rate[i] * s;
        }
    } else {
        r[M_X] = r[M_Y] = r[M_Z] = 0.0;
    }
    return fmi2OK;
}
