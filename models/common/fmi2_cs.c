/*
 * Generic FMI 2.0 co-simulation wrapper around a model that implements model_api.h.
 * Every fmi2 function is exported; the model-exchange ones return fmi2Error because the FMUs
 * built with it declare co-simulation only.
 * Built with -DMODEL_NO_FMU_STATE (for an FMU declaring canGetAndSetFMUstate="false"), the FMU-state
 * functions refuse with fmi2Error; without it the build is unchanged.
 * Built with -DMODEL_RESET_KEEPS_STATE, fmi2Reset only rewinds the wrapper's state machine: the model
 * keeps its variables and the next initialization does not recompute them, so the plant starts the
 * next simulation where the last one ended (as the fmi2Reset of some exporters does).
 */
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "model_api.h"
#ifndef MODEL_NO_FMU_STATE
#include "saved_state.h"
#endif

#ifndef MODEL_GUID
#error "MODEL_GUID must be defined by the build (it is read from modelDescription.xml)"
#endif

typedef enum { ST_INSTANTIATED, ST_INITIALIZATION, ST_STEPPING, ST_TERMINATED, ST_ERROR } State;

typedef struct {
    void *model;
    double startTime;
    State state;
    int keptState;   /* MODEL_RESET_KEEPS_STATE: reset without restoring the model's variables */
    int loggingOn;
    char *instanceName;
    fmi2CallbackFunctions functions;
} Instance;

static void logmsg(Instance *inst, fmi2Status status, const char *category, const char *fmt, ...) {
    char buf[1024];
    va_list args;
    if (!inst || !inst->functions.logger) return;
    if (!inst->loggingOn && status == fmi2OK) return;
    va_start(args, fmt);
    vsnprintf(buf, sizeof(buf), fmt, args);
    va_end(args);
    /* The message is passed pre-formatted as the format string (no varargs), as most hosts
       (fmpy included) do not expand varargs; '%' is replaced so printf-style hosts stay safe. */
    for (char *p = buf; *p; p++) {
        if (*p == '%') *p = '#';
    }
    inst->functions.logger(inst->functions.componentEnvironment, inst->instanceName, status, category, buf);
}

#define INST ((Instance *)c)
#define REQUIRE_INSTANCE() do { if (!c) return fmi2Error; } while (0)

static fmi2Status fail(Instance *inst, const char *fmt, const char *what) {
    logmsg(inst, fmi2Error, "logStatusError", fmt, what);
    return fmi2Error;
}

static int initialized(const Instance *inst) {
    return inst->state == ST_STEPPING || inst->state == ST_TERMINATED || inst->state == ST_ERROR;
}

static fmi2Status check(Instance *inst, int rc, const char *func, unsigned vr) {
    switch (rc) {
    case MODEL_OK: return fmi2OK;
    case MODEL_UNKNOWN_VR:
        logmsg(inst, fmi2Error, "logStatusError", "%s: unknown value reference %u", func, vr);
        return fmi2Error;
    case MODEL_NOT_SETTABLE:
        logmsg(inst, fmi2Error, "logStatusError", "%s: value reference %u cannot be set now", func, vr);
        return fmi2Error;
    default:
        logmsg(inst, fmi2Error, "logStatusError", "%s: invalid value for value reference %u", func, vr);
        return fmi2Error;
    }
}

/* ---------------------------------------------------------------- common */

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[]) {
    (void)nCategories; (void)categories;
    REQUIRE_INSTANCE();
    INST->loggingOn = loggingOn;
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn) {
    Instance *inst;
    (void)fmuResourceLocation; (void)visible;
    if (!functions || !instanceName) return NULL;
    if (fmuType != fmi2CoSimulation) {
        if (functions->logger)
            functions->logger(functions->componentEnvironment, instanceName, fmi2Error, "logStatusError",
                              "This FMU supports co-simulation only.");
        return NULL;
    }
    if (!fmuGUID || strcmp(fmuGUID, MODEL_GUID) != 0) {
        if (functions->logger)
            functions->logger(functions->componentEnvironment, instanceName, fmi2Error, "logStatusError",
                              "GUID mismatch: expected " MODEL_GUID);
        return NULL;
    }
    inst = (Instance *)calloc(1, sizeof(Instance));
    if (!inst) return NULL;
    inst->model = calloc(1, model_state_size());
    inst->instanceName = (char *)malloc(strlen(instanceName) + 1);
    if (!inst->instanceName || !inst->model) {
        free(inst->model); free(inst->instanceName); free(inst);
        return NULL;
    }
    strcpy(inst->instanceName, instanceName);
    inst->functions = *functions;
    inst->loggingOn = loggingOn;
    model_defaults(inst->model);
    inst->state = ST_INSTANTIATED;
    return inst;
}

void fmi2FreeInstance(fmi2Component c) {
    if (!c) return;
    free(INST->instanceName);
    free(INST->model);
    free(c);
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    (void)toleranceDefined; (void)tolerance; (void)stopTimeDefined; (void)stopTime;
    REQUIRE_INSTANCE();
    if (INST->state != ST_INSTANTIATED) return fail(INST, "%s called in the wrong state", "fmi2SetupExperiment");
    INST->startTime = startTime;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    REQUIRE_INSTANCE();
    if (INST->state != ST_INSTANTIATED) return fail(INST, "%s called in the wrong state", "fmi2EnterInitializationMode");
    INST->state = ST_INITIALIZATION;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    REQUIRE_INSTANCE();
    if (INST->state != ST_INITIALIZATION) return fail(INST, "%s called in the wrong state", "fmi2ExitInitializationMode");
    if (!INST->keptState && model_init(INST->model, INST->startTime) != MODEL_OK) {
        char buf[512];
        model_describe(INST->model, buf, sizeof(buf));
        return fail(INST, "invalid parameters: %s", buf);
    }
    INST->state = ST_STEPPING;
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component c) {
    REQUIRE_INSTANCE();
    INST->state = ST_TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c) {
    REQUIRE_INSTANCE();
#ifdef MODEL_RESET_KEEPS_STATE
    INST->keptState = 1;
#else
    model_defaults(INST->model);
#endif
    INST->startTime = 0.0;
    INST->state = ST_INSTANTIATED;
    return fmi2OK;
}

/* ---------------------------------------------------------------- variables */

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[]) {
    size_t i;
    REQUIRE_INSTANCE();
    for (i = 0; i < nvr; i++) {
        fmi2Status st = check(INST, model_get_float(INST->model, initialized(INST), vr[i], &value[i]), "fmi2GetReal", vr[i]);
        if (st != fmi2OK) return st;
    }
    return fmi2OK;
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[]) {
    size_t i;
    REQUIRE_INSTANCE();
    for (i = 0; i < nvr; i++) {
        int v = 0;
        fmi2Status st = check(INST, model_get_int(INST->model, vr[i], &v), "fmi2GetInteger", vr[i]);
        if (st != fmi2OK) return st;
        value[i] = v;
    }
    return fmi2OK;
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[]) {
    size_t i;
    REQUIRE_INSTANCE();
    for (i = 0; i < nvr; i++) {
        int v = 0;
        fmi2Status st = check(INST, model_get_bool(INST->model, vr[i], &v), "fmi2GetBoolean", vr[i]);
        if (st != fmi2OK) return st;
        value[i] = v ? fmi2True : fmi2False;
    }
    return fmi2OK;
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String value[]) {
    (void)vr; (void)value;
    REQUIRE_INSTANCE();
    if (nvr == 0) return fmi2OK;
    return fail(INST, "%s: this FMU has no String variables", "fmi2GetString");
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[]) {
    size_t i;
    REQUIRE_INSTANCE();
    for (i = 0; i < nvr; i++) {
        fmi2Status st = check(INST, model_set_float(INST->model, initialized(INST), vr[i], value[i]), "fmi2SetReal", vr[i]);
        if (st != fmi2OK) return st;
    }
    return fmi2OK;
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer value[]) {
    size_t i;
    REQUIRE_INSTANCE();
    for (i = 0; i < nvr; i++) {
        fmi2Status st = check(INST, model_set_int(INST->model, initialized(INST), vr[i], value[i]), "fmi2SetInteger", vr[i]);
        if (st != fmi2OK) return st;
    }
    return fmi2OK;
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Boolean value[]) {
    size_t i;
    REQUIRE_INSTANCE();
    for (i = 0; i < nvr; i++) {
        fmi2Status st = check(INST, model_set_bool(INST->model, initialized(INST), vr[i], value[i] != fmi2False), "fmi2SetBoolean", vr[i]);
        if (st != fmi2OK) return st;
    }
    return fmi2OK;
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[]) {
    (void)vr; (void)value;
    REQUIRE_INSTANCE();
    if (nvr == 0) return fmi2OK;
    return fail(INST, "%s: this FMU has no String variables", "fmi2SetString");
}

/* ---------------------------------------------------------------- FMU state */
#ifdef MODEL_NO_FMU_STATE
/* Built for an FMU that declares canGetAndSetFMUstate="false": the functions are exported (as every
   fmi2 function is) but refuse, so an importer that ignores the flag fails loudly. */
#define NO_FMU_STATE(name) do { REQUIRE_INSTANCE(); return fail(INST, "%s: this FMU cannot save or restore its state (canGetAndSetFMUstate=false): reset it and replay instead", name); } while (0)

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) { (void)FMUstate; NO_FMU_STATE("fmi2GetFMUstate"); }
fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate) { (void)FMUstate; NO_FMU_STATE("fmi2SetFMUstate"); }
fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    (void)c;
    if (FMUstate) *FMUstate = NULL; /* there is never a state to free */
    return fmi2OK;
}
fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size) {
    (void)FMUstate; (void)size;
    NO_FMU_STATE("fmi2SerializedFMUstateSize");
}
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate, fmi2Byte serializedState[], size_t size) {
    (void)FMUstate; (void)serializedState; (void)size;
    NO_FMU_STATE("fmi2SerializeFMUstate");
}
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[], size_t size, fmi2FMUstate *FMUstate) {
    (void)serializedState; (void)size; (void)FMUstate;
    NO_FMU_STATE("fmi2DeSerializeFMUstate");
}

#else

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    void *blob;
    REQUIRE_INSTANCE();
    if (!FMUstate) return fmi2Error;
    blob = saved_capture(*FMUstate, (int)INST->state, INST->model);
    if (!blob) return fail(INST, "%s: out of memory", "fmi2GetFMUstate");
    *FMUstate = blob;
    return fmi2OK;
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate) {
    int st;
    REQUIRE_INSTANCE();
    if (saved_apply(FMUstate, &st, INST->model) != 0) return fail(INST, "%s: not a state of this FMU", "fmi2SetFMUstate");
    INST->state = (State)st;
    return fmi2OK;
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    (void)c;
    if (FMUstate && *FMUstate) {
        free(*FMUstate);
        *FMUstate = NULL;
    }
    return fmi2OK;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size) {
    (void)FMUstate;
    REQUIRE_INSTANCE();
    *size = saved_size();
    return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate, fmi2Byte serializedState[], size_t size) {
    REQUIRE_INSTANCE();
    if (!FMUstate || size != saved_size()) return fail(INST, "%s: bad state or size", "fmi2SerializeFMUstate");
    memcpy(serializedState, FMUstate, saved_size());
    return fmi2OK;
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[], size_t size, fmi2FMUstate *FMUstate) {
    void *blob;
    REQUIRE_INSTANCE();
    blob = saved_from_bytes(serializedState, size);
    if (!blob) return fail(INST, "%s: not a serialized state of this FMU", "fmi2DeSerializeFMUstate");
    *FMUstate = blob;
    return fmi2OK;
}

#endif

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[], size_t nUnknown,
                                        const fmi2ValueReference vKnown_ref[], size_t nKnown,
                                        const fmi2Real dvKnown[], fmi2Real dvUnknown[]) {
    (void)vUnknown_ref; (void)nUnknown; (void)vKnown_ref; (void)nKnown; (void)dvKnown; (void)dvUnknown;
    REQUIRE_INSTANCE();
    return fail(INST, "%s is not provided (providesDirectionalDerivative=false)", "fmi2GetDirectionalDerivative");
}

/* ---------------------------------------------------------------- co-simulation */

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[]) {
    (void)vr; (void)nvr; (void)order; (void)value;
    REQUIRE_INSTANCE();
    return fail(INST, "%s is not supported (canInterpolateInputs=false)", "fmi2SetRealInputDerivatives");
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[]) {
    (void)vr; (void)nvr; (void)order; (void)value;
    REQUIRE_INSTANCE();
    return fail(INST, "%s is not supported (maxOutputDerivativeOrder=0)", "fmi2GetRealOutputDerivatives");
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    int rc;
    (void)noSetFMUStatePriorToCurrentPoint;
    REQUIRE_INSTANCE();
    if (INST->state != ST_STEPPING) return fail(INST, "%s called in the wrong state", "fmi2DoStep");
    rc = model_step(INST->model, currentCommunicationPoint, communicationStepSize);
    if (rc == MODEL_BAD_STEP) {
        logmsg(INST, fmi2Error, "logStatusError", "fmi2DoStep: communication step size must be > 0, got %g",
               communicationStepSize);
        return fmi2Error;
    }
    if (rc != MODEL_OK) {
        char buf[512];
        model_describe(INST->model, buf, sizeof(buf));
        logmsg(INST, fmi2Error, "logStatusError", "fmi2DoStep: the state became non-finite in the step from t=%g s (%s)",
               currentCommunicationPoint, buf);
        INST->state = ST_ERROR;
        return fmi2Error;
    }
    return fmi2OK;
}

fmi2Status fmi2CancelStep(fmi2Component c) {
    REQUIRE_INSTANCE();
    return fail(INST, "%s: steps are never asynchronous", "fmi2CancelStep");
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value) {
    (void)s; (void)value;
    REQUIRE_INSTANCE();
    return fail(INST, "%s is not supported", "fmi2GetStatus");
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value) {
    REQUIRE_INSTANCE();
    if (s == fmi2LastSuccessfulTime) {
        double t = 0.0;
        model_get_float(INST->model, 1, 0u, &t); /* value reference 0 is time, by convention */
        *value = t;
        return fmi2OK;
    }
    return fail(INST, "%s: unsupported status kind", "fmi2GetRealStatus");
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value) {
    (void)s; (void)value;
    REQUIRE_INSTANCE();
    return fail(INST, "%s is not supported", "fmi2GetIntegerStatus");
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value) {
    REQUIRE_INSTANCE();
    if (s == fmi2Terminated) { *value = fmi2False; return fmi2OK; }
    return fail(INST, "%s: unsupported status kind", "fmi2GetBooleanStatus");
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value) {
    (void)s; (void)value;
    REQUIRE_INSTANCE();
    return fail(INST, "%s is not supported", "fmi2GetStringStatus");
}

/* ---------------------------------------------------------------- model exchange (not supported) */

#define ME_UNSUPPORTED(name) do { REQUIRE_INSTANCE(); return fail(INST, "%s: model exchange is not supported", name); } while (0)

fmi2Status fmi2EnterEventMode(fmi2Component c) { ME_UNSUPPORTED("fmi2EnterEventMode"); }
fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *eventInfo) { (void)eventInfo; ME_UNSUPPORTED("fmi2NewDiscreteStates"); }
fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c) { ME_UNSUPPORTED("fmi2EnterContinuousTimeMode"); }
fmi2Status fmi2CompletedIntegratorStep(fmi2Component c, fmi2Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi2Boolean *enterEventMode, fmi2Boolean *terminateSimulation) {
    (void)noSetFMUStatePriorToCurrentPoint; (void)enterEventMode; (void)terminateSimulation;
    ME_UNSUPPORTED("fmi2CompletedIntegratorStep");
}
fmi2Status fmi2SetTime(fmi2Component c, fmi2Real time) { (void)time; ME_UNSUPPORTED("fmi2SetTime"); }
fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t nx) { (void)x; (void)nx; ME_UNSUPPORTED("fmi2SetContinuousStates"); }
fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real derivatives[], size_t nx) { (void)derivatives; (void)nx; ME_UNSUPPORTED("fmi2GetDerivatives"); }
fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real eventIndicators[], size_t ni) { (void)eventIndicators; (void)ni; ME_UNSUPPORTED("fmi2GetEventIndicators"); }
fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t nx) { (void)x; (void)nx; ME_UNSUPPORTED("fmi2GetContinuousStates"); }
fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real x_nominal[], size_t nx) { (void)x_nominal; (void)nx; ME_UNSUPPORTED("fmi2GetNominalsOfContinuousStates"); }
