/* Test FMU `fault_error`: at t >= fault_at_s doStep logs why through the logger callback
 * and returns fmi2Error, as flight software that detects its own failure would. The host
 * must end that run with status `error` and a reason carrying this message and the time. */
#include "fault_model.h"

const char MODEL_GUID[] = "{5b1f0c52-0d6e-4d1e-9a51-7a3c2f0e1b01}";

static fmi2Status fault(Instance *inst, fmi2Real *r, fmi2Real t) {
    (void)r;
    fsw_log(inst, fmi2Error, "logStatusError",
            "fault_error: simulated flight-software failure at t = %.17g s", t);
    return fmi2Error;
}
