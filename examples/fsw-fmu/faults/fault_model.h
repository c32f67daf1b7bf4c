/* The part the fault-test FMUs share: the rate_feedback FMU's variables plus a parameter
 * fault_at_s, and its law until the fault. Each fault FMU's model.c defines FAULT_GUID
 * and fault(), which runs in place of the law at every doStep with t >= fault_at_s; before
 * that, a fault FMU's runs are exactly the rate_feedback FMU's (so tests can check that
 * the campaign's other runs keep their normal results). */
#ifndef FAULT_MODEL_H
#define FAULT_MODEL_H

#include "fsw_fmu.h"
#include "rate_feedback_law.h"

enum {
    GYRO_X, GYRO_Y, GYRO_Z,
    MAG_X, MAG_Y, MAG_Z,
    M_X, M_Y, M_Z,
    GAIN, WAIT, FAULT_AT,
    N_REALS
};

const size_t MODEL_N_REALS = N_REALS;
const fmi2Real MODEL_REAL_START[N_REALS] = {0, 0, 0, 0, 0, 0, 0, 0, 0, 1.6246e-4, 30.0, 100.0};
const Causality MODEL_REAL_CAUSALITY[N_REALS] = {
    CAUS_INPUT, CAUS_INPUT, CAUS_INPUT, CAUS_INPUT, CAUS_INPUT, CAUS_INPUT,
    CAUS_OUTPUT, CAUS_OUTPUT, CAUS_OUTPUT, CAUS_PARAMETER, CAUS_PARAMETER, CAUS_PARAMETER};
const size_t MODEL_STATE_SIZE = 0;

void model_reset_state(void *state) { (void)state; }

static fmi2Status fault(Instance *inst, fmi2Real *r, fmi2Real t);

fmi2Status model_do_step(Instance *inst, fmi2Real *r, void *state, fmi2Real t, fmi2Real h) {
    (void)state;
    if (t >= r[FAULT_AT]) {
        return fault(inst, r, t);
    }
    if (rate_feedback_control_on(t, h, r[WAIT])) {
        rate_feedback_dipole(r[GAIN], &r[GYRO_X], &r[MAG_X], &r[M_X]);
    } else {
        r[M_X] = r[M_Y] = r[M_Z] = 0.0;
    }
    return fmi2OK;
}

#endif
