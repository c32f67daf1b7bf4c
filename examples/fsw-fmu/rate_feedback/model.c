/* FMU `rate_feedback`: the built-in rate-feedback detumbling law (docs/fsw-fmu.md,
 * "Example"). Variables in value-reference order, as in modelDescription.xml. */
#include "fsw_fmu.h"
#include "rate_feedback_law.h"

enum {
    GYRO_X, GYRO_Y, GYRO_Z,
    MAG_X, MAG_Y, MAG_Z,
    M_X, M_Y, M_Z,
    GAIN, WAIT,
    N_REALS
};

const char MODEL_GUID[] = "{5b1f0c52-0d6e-4d1e-9a51-7a3c2f0e1a01}";
const size_t MODEL_N_REALS = N_REALS;
/* gain_Nms: the reference scenario's default-rule gain to 5 digits (control.rs's contract
 * test); a campaign sets it to the built-in law's exact gain for a bit-for-bit match. */
const fmi2Real MODEL_REAL_START[N_REALS] = {0, 0, 0, 0, 0, 0, 0, 0, 0, 1.6246e-4, 30.0};
const Causality MODEL_REAL_CAUSALITY[N_REALS] = {
    CAUS_INPUT, CAUS_INPUT, CAUS_INPUT, CAUS_INPUT, CAUS_INPUT, CAUS_INPUT,
    CAUS_OUTPUT, CAUS_OUTPUT, CAUS_OUTPUT, CAUS_PARAMETER, CAUS_PARAMETER};
const size_t MODEL_STATE_SIZE = 0;

void model_reset_state(void *state) { (void)state; }

fmi2Status model_do_step(Instance *inst, fmi2Real *r, void *state, fmi2Real t, fmi2Real h) {
    (void)inst;
    (void)state;
    if (rate_feedback_control_on(t, h, r[WAIT])) {
        rate_feedback_dipole(r[GAIN], &r[GYRO_X], &r[MAG_X], &r[M_X]);
    } else {
        r[M_X] = r[M_Y] = r[M_Z] = 0.0;
    }
    return fmi2OK;
}
