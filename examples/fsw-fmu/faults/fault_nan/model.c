/* Test FMU `fault_nan`: at t >= fault_at_s the output m_cmd_y_Am2 becomes NaN while
 * doStep still returns fmi2OK, so only the host's check of its outputs can catch it. */
#include <math.h>

#include "fault_model.h"

const char MODEL_GUID[] = "{5b1f0c52-0d6e-4d1e-9a51-7a3c2f0e1b02}";

static fmi2Status fault(Instance *inst, fmi2Real *r, fmi2Real t) {
    (void)inst;
    (void)t;
    r[M_X] = 0.0;
    r[M_Y] = NAN;
    r[M_Z] = 0.0;
    return fmi2OK;
}
