/* FMI 2.0 co-simulation skeleton (see fsw_fmu.h): the instance, its state machine, the
 * Real get/set functions and doStep, around the model's own model_do_step. The optional
 * capabilities (FMU state get/set, directional derivatives, input derivatives,
 * asynchronous steps) are declared false in every modelDescription.xml and refused here
 * with fmi2Error and a logged reason, as the standard asks of an FMU without them. */
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

#include "fsw_fmu.h"

typedef enum { ST_INSTANTIATED, ST_INIT, ST_STEP, ST_TERMINATED, ST_ERROR } Phase;

struct Instance {
    char name[128];
    fmi2CallbackFunctions cb;
    fmi2Boolean logging_on;
    Phase phase;
    fmi2Real time;
    fmi2Real *r;
    void *state;
};

void fsw_log(const Instance *inst, fmi2Status status, const char *category,
             const char *fmt, ...) {
    if (inst == NULL || inst->cb.logger == NULL) {
        return;
    }
    if (!inst->logging_on && status != fmi2Error && status != fmi2Fatal &&
        status != fmi2Warning) {
        return;
    }
    char msg[512];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    inst->cb.logger(inst->cb.componentEnvironment, inst->name, status, category, msg);
}

/* The phases a call is allowed in; anything else is the host's error. */
static int allowed(Instance *inst, const char *fn, unsigned phases) {
    if (inst == NULL) {
        return 0;
    }
    if (phases & (1u << inst->phase)) {
        return 1;
    }
    fsw_log(inst, fmi2Error, "logStatusError", "%s called in the wrong state (%d)", fn,
            (int)inst->phase);
    return 0;
}

#define P(x) (1u << (x))

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }

const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[]) {
    Instance *inst = c;
    (void)nCategories;
    (void)categories;
    if (inst == NULL) {
        return fmi2Error;
    }
    inst->logging_on = loggingOn;
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation,
                              const fmi2CallbackFunctions *functions, fmi2Boolean visible,
                              fmi2Boolean loggingOn) {
    (void)fmuResourceLocation;
    (void)visible;
    if (functions == NULL || functions->allocateMemory == NULL ||
        functions->freeMemory == NULL) {
        return NULL;
    }
    Instance tmp;
    memset(&tmp, 0, sizeof tmp);
    snprintf(tmp.name, sizeof tmp.name, "%s", instanceName ? instanceName : "fmu");
    tmp.cb = *functions;
    tmp.logging_on = loggingOn;
    if (fmuType != fmi2CoSimulation) {
        fsw_log(&tmp, fmi2Error, "logStatusError", "only co-simulation is supported");
        return NULL;
    }
    if (fmuGUID == NULL || strcmp(fmuGUID, MODEL_GUID) != 0) {
        fsw_log(&tmp, fmi2Error, "logStatusError", "GUID %s does not match %s",
                fmuGUID ? fmuGUID : "(null)", MODEL_GUID);
        return NULL;
    }
    Instance *inst = functions->allocateMemory(1, sizeof(Instance));
    fmi2Real *r = functions->allocateMemory(MODEL_N_REALS, sizeof(fmi2Real));
    /* At least one byte, so that a stateless model still gets a distinct non-null block. */
    void *state = functions->allocateMemory(1, MODEL_STATE_SIZE ? MODEL_STATE_SIZE : 1);
    if (inst == NULL || r == NULL || state == NULL) {
        fsw_log(&tmp, fmi2Fatal, "logStatusError", "out of memory");
        functions->freeMemory(inst);
        functions->freeMemory(r);
        functions->freeMemory(state);
        return NULL;
    }
    *inst = tmp;
    inst->r = r;
    inst->state = state;
    memcpy(r, MODEL_REAL_START, MODEL_N_REALS * sizeof(fmi2Real));
    model_reset_state(state);
    inst->phase = ST_INSTANTIATED;
    return inst;
}

void fmi2FreeInstance(fmi2Component c) {
    Instance *inst = c;
    if (inst == NULL) {
        return;
    }
    fmi2CallbackFreeMemory free_memory = inst->cb.freeMemory;
    free_memory(inst->r);
    free_memory(inst->state);
    free_memory(inst);
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined,
                               fmi2Real tolerance, fmi2Real startTime,
                               fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    Instance *inst = c;
    (void)toleranceDefined;
    (void)tolerance;
    (void)stopTimeDefined;
    (void)stopTime;
    if (!allowed(inst, "fmi2SetupExperiment", P(ST_INSTANTIATED))) {
        return fmi2Error;
    }
    inst->time = startTime;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    Instance *inst = c;
    if (!allowed(inst, "fmi2EnterInitializationMode", P(ST_INSTANTIATED))) {
        return fmi2Error;
    }
    inst->phase = ST_INIT;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    Instance *inst = c;
    if (!allowed(inst, "fmi2ExitInitializationMode", P(ST_INIT))) {
        return fmi2Error;
    }
    inst->phase = ST_STEP;
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component c) {
    Instance *inst = c;
    if (!allowed(inst, "fmi2Terminate", P(ST_STEP) | P(ST_ERROR))) {
        return fmi2Error;
    }
    inst->phase = ST_TERMINATED;
    return fmi2OK;
}

/* Back to the state right after fmi2Instantiate: start values and a fresh model state, so
 * a host may reuse one instance for the next run. */
fmi2Status fmi2Reset(fmi2Component c) {
    Instance *inst = c;
    if (inst == NULL) {
        return fmi2Error;
    }
    memcpy(inst->r, MODEL_REAL_START, MODEL_N_REALS * sizeof(fmi2Real));
    model_reset_state(inst->state);
    inst->time = 0.0;
    inst->phase = ST_INSTANTIATED;
    return fmi2OK;
}

static int check_vrs(Instance *inst, const char *fn, const fmi2ValueReference vr[], size_t nvr) {
    for (size_t i = 0; i < nvr; i++) {
        if (vr[i] >= MODEL_N_REALS) {
            fsw_log(inst, fmi2Error, "logStatusError", "%s: no Real variable with value reference %u",
                    fn, (unsigned)vr[i]);
            return 0;
        }
    }
    return 1;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       fmi2Real value[]) {
    Instance *inst = c;
    if (!allowed(inst, "fmi2GetReal", P(ST_INIT) | P(ST_STEP) | P(ST_TERMINATED) | P(ST_ERROR)) ||
        !check_vrs(inst, "fmi2GetReal", vr, nvr)) {
        return fmi2Error;
    }
    for (size_t i = 0; i < nvr; i++) {
        value[i] = inst->r[vr[i]];
    }
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       const fmi2Real value[]) {
    Instance *inst = c;
    if (!allowed(inst, "fmi2SetReal", P(ST_INSTANTIATED) | P(ST_INIT) | P(ST_STEP)) ||
        !check_vrs(inst, "fmi2SetReal", vr, nvr)) {
        return fmi2Error;
    }
    for (size_t i = 0; i < nvr; i++) {
        Causality k = MODEL_REAL_CAUSALITY[vr[i]];
        /* Parameters are "fixed": settable only before initialisation ends. */
        if (k == CAUS_OUTPUT || (k == CAUS_PARAMETER && inst->phase == ST_STEP)) {
            fsw_log(inst, fmi2Error, "logStatusError",
                    "fmi2SetReal: value reference %u cannot be set now", (unsigned)vr[i]);
            return fmi2Error;
        }
    }
    for (size_t i = 0; i < nvr; i++) {
        inst->r[vr[i]] = value[i];
    }
    return fmi2OK;
}

/* No Integer, Boolean or String variables: any value reference is an error, none is OK. */
static fmi2Status no_such_type(Instance *inst, const char *fn, size_t nvr) {
    if (inst == NULL) {
        return fmi2Error;
    }
    if (nvr == 0) {
        return fmi2OK;
    }
    fsw_log(inst, fmi2Error, "logStatusError", "%s: this FMU has no variables of that type", fn);
    return fmi2Error;
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Integer value[]) {
    (void)vr;
    (void)value;
    return no_such_type(c, "fmi2GetInteger", nvr);
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Boolean value[]) {
    (void)vr;
    (void)value;
    return no_such_type(c, "fmi2GetBoolean", nvr);
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                         fmi2String value[]) {
    (void)vr;
    (void)value;
    return no_such_type(c, "fmi2GetString", nvr);
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Integer value[]) {
    (void)vr;
    (void)value;
    return no_such_type(c, "fmi2SetInteger", nvr);
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Boolean value[]) {
    (void)vr;
    (void)value;
    return no_such_type(c, "fmi2SetBoolean", nvr);
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                         const fmi2String value[]) {
    (void)vr;
    (void)value;
    return no_such_type(c, "fmi2SetString", nvr);
}

static fmi2Status unsupported(fmi2Component c, const char *fn) {
    fsw_log(c, fmi2Error, "logStatusError",
            "%s: not supported (the capability is false in modelDescription.xml)", fn);
    return fmi2Error;
}

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    (void)FMUstate;
    return unsupported(c, "fmi2GetFMUstate");
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate) {
    (void)FMUstate;
    return unsupported(c, "fmi2SetFMUstate");
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    (void)FMUstate;
    return unsupported(c, "fmi2FreeFMUstate");
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size) {
    (void)FMUstate;
    (void)size;
    return unsupported(c, "fmi2SerializedFMUstateSize");
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate, fmi2Byte serializedState[],
                                 size_t size) {
    (void)FMUstate;
    (void)serializedState;
    (void)size;
    return unsupported(c, "fmi2SerializeFMUstate");
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[], size_t size,
                                   fmi2FMUstate *FMUstate) {
    (void)serializedState;
    (void)size;
    (void)FMUstate;
    return unsupported(c, "fmi2DeSerializeFMUstate");
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[],
                                        size_t nUnknown, const fmi2ValueReference vKnown_ref[],
                                        size_t nKnown, const fmi2Real dvKnown[],
                                        fmi2Real dvUnknown[]) {
    (void)vUnknown_ref;
    (void)nUnknown;
    (void)vKnown_ref;
    (void)nKnown;
    (void)dvKnown;
    (void)dvUnknown;
    return unsupported(c, "fmi2GetDirectionalDerivative");
}

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[]) {
    (void)vr;
    (void)nvr;
    (void)order;
    (void)value;
    return unsupported(c, "fmi2SetRealInputDerivatives");
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[]) {
    (void)vr;
    (void)nvr;
    (void)order;
    (void)value;
    return unsupported(c, "fmi2GetRealOutputDerivatives");
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint,
                      fmi2Real communicationStepSize, fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    Instance *inst = c;
    (void)noSetFMUStatePriorToCurrentPoint;
    if (!allowed(inst, "fmi2DoStep", P(ST_STEP))) {
        return fmi2Error;
    }
    if (!(communicationStepSize > 0.0)) {
        fsw_log(inst, fmi2Error, "logStatusError", "fmi2DoStep: step size %g is not positive",
                communicationStepSize);
        return fmi2Error;
    }
    fmi2Status s = model_do_step(inst, inst->r, inst->state, currentCommunicationPoint,
                                 communicationStepSize);
    if (s == fmi2Error || s == fmi2Fatal) {
        inst->phase = ST_ERROR;
        return s;
    }
    inst->time = currentCommunicationPoint + communicationStepSize;
    return s;
}

fmi2Status fmi2CancelStep(fmi2Component c) {
    return unsupported(c, "fmi2CancelStep");
}

/* Steps always complete synchronously: there is no pending status to ask about. */
fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value) {
    (void)s;
    (void)value;
    return unsupported(c, "fmi2GetStatus");
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value) {
    Instance *inst = c;
    if (inst != NULL && s == fmi2LastSuccessfulTime) {
        *value = inst->time;
        return fmi2OK;
    }
    return unsupported(c, "fmi2GetRealStatus");
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value) {
    (void)s;
    (void)value;
    return unsupported(c, "fmi2GetIntegerStatus");
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value) {
    (void)s;
    (void)value;
    return unsupported(c, "fmi2GetBooleanStatus");
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value) {
    (void)s;
    (void)value;
    return unsupported(c, "fmi2GetStringStatus");
}
