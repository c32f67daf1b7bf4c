/* Test FMU `missing_output`: a valid FMI 2.0 co-simulation FMU (it passes FMPy's
 * validation) that declares m_cmd_x_Am2 and m_cmd_y_Am2 but not the contract's required
 * output m_cmd_z_Am2: the host's validation must refuse it naming m_cmd_z_Am2 (exit 2). */
#include "fsw_fmu.h"
#include "rate_feedback_law.h"

enum {
    GYRO_X, GYRO_Y, GYRO_Z,
    MAG_X, MAG_Y, MAG_Z,
    M_X, M_Y,
    GAIN, WAIT,
    N_REALS
};

const char MODEL_GUID[] = "{5b1f0c52-0d6e-4d1e-9a51-7a3c2f0e1b05}";
const size_t MODEL_N_REALS = N_REALS;
const fmi2Real MODEL_REAL_START[N_REALS] = {0, 0, 0, 0, 0, 0, 0, 0, 1.6246e-4, 30.0};
const Causality MODEL_REAL_CAUSALITY[N_REALS] = {
    CAUS_INPUT, CAUS_INPUT, CAUS_INPUT, CAUS_INPUT, CAUS_INPUT, CAUS_INPUT,
    CAUS_OUTPUT, CAUS_OUTPUT, CAUS_PARAMETER, CAUS_PARAMETER};
const size_t MODEL_STATE_SIZE = 0;

void model_reset_state(void *state) { (void)state; }

fmi2Status model_do_step(Instance *inst, fmi2Real *r, void *state, fmi2Real t, fmi2Real h) {
    (void)inst;
    (void)state;
    double m[3] = {0.0, 0.0, 0.0};
    if (rate_feedback_control_on(t, h, r[WAIT])) {
        rate_feedback_dipole(r[GAIN], &r[GYRO_X], &r[MAG_X], m);
    }
    r[M_X] = m[0];
    r[M_Y] = m[1];
    return fmi2OK;
}
