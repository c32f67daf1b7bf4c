/* The FMI 2.0 co-simulation skeleton shared by the example and test FMUs
 * (common/fmi2_cs.c): it implements every fmi2* function once, so that a model file only
 * declares its Real variables and its doStep. A team copying an example needs this file,
 * fmi2_cs.c, the headers in ../include and its own model.c.
 *
 * Only Real variables are handled (value references 0 .. MODEL_N_REALS - 1, in the order
 * of modelDescription.xml): the contract's required inputs, outputs and parameters are all
 * Real. */
#ifndef FSW_FMU_H
#define FSW_FMU_H

#include <stddef.h>
#include "fmi2Functions.h"

typedef enum { CAUS_PARAMETER, CAUS_INPUT, CAUS_OUTPUT } Causality;

typedef struct Instance Instance;

/* Provided by each model (model.c). */
extern const char MODEL_GUID[];            /* = modelDescription.xml's guid */
extern const size_t MODEL_N_REALS;
extern const fmi2Real MODEL_REAL_START[];  /* start values; outputs: value before doStep */
extern const Causality MODEL_REAL_CAUSALITY[];
extern const size_t MODEL_STATE_SIZE;      /* bytes of the model's own state (may be 0) */
/* Puts the state of a fresh (or reset) instance in `state`. */
void model_reset_state(void *state);
/* One step from t over h: reads inputs and parameters from r, writes outputs to r. */
fmi2Status model_do_step(Instance *inst, fmi2Real *r, void *state, fmi2Real t, fmi2Real h);

/* Provided by the skeleton: a message through the host's logger callback. Errors and
 * warnings are always passed on (the host needs them to name the fault); other statuses
 * only with debug logging on. The message is formatted here and handed to the logger
 * with no further format arguments, so it must not contain '%' after formatting (FMI
 * hosts differ in whether they format the logger's message again). */
void fsw_log(const Instance *inst, fmi2Status status, const char *category,
             const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 4, 5)))
#endif
    ;

#endif
