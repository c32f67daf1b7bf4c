/* Test FMU `fault_segv`: at t >= fault_at_s doStep writes through a null pointer (SIGSEGV
 * on Linux), the crash a host must contain to the one run. The pointer is read from a
 * volatile object so the compiler cannot see it is null and replace the write by a trap
 * instruction (which would raise SIGILL instead). */
#include <stddef.h>

#include "fault_model.h"

const char MODEL_GUID[] = "{5b1f0c52-0d6e-4d1e-9a51-7a3c2f0e1b03}";

static int *volatile null_target = NULL;

static fmi2Status fault(Instance *inst, fmi2Real *r, fmi2Real t) {
    (void)inst;
    (void)r;
    *null_target = (int)t;
    return fmi2OK;
}
