/* Test FMU `fault_hang`: at t >= fault_at_s doStep never returns (a busy loop), the hang a
 * host must cut with its per-run wall-clock limit (fsw.fmu.timeout_s). The loop's
 * volatile counter keeps it from being optimised away. */
#include "fault_model.h"

const char MODEL_GUID[] = "{5b1f0c52-0d6e-4d1e-9a51-7a3c2f0e1b04}";

static volatile unsigned long spins;

static fmi2Status fault(Instance *inst, fmi2Real *r, fmi2Real t) {
    (void)inst;
    (void)r;
    (void)t;
    for (;;) {
        spins++;
    }
    return fmi2Error; /* not reached */
}
