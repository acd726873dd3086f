/*
 * FMI 2.0 co-simulation wrapper of the suspension model (model.c).
 * Every fmi2 function is exported; the model-exchange ones return fmi2Error because the
 * FMU declares co-simulation only.
 */
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <math.h>

#include "fmi2Functions.h"
#include "model.h"

#ifndef MODEL_GUID
#error "MODEL_GUID must be defined by the build (it is read from modelDescription.xml)"
#endif

typedef enum { ST_INSTANTIATED, ST_INITIALIZATION, ST_STEPPING, ST_TERMINATED, ST_ERROR } State;

typedef struct {
    SuspensionModel model;
    State state;
    int loggingOn;
    char *instanceName;
    fmi2CallbackFunctions functions;
} Instance;

typedef struct {
    SuspensionModel model;
    State state;
} SavedState;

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
    inst->instanceName = (char *)malloc(strlen(instanceName) + 1);
    if (!inst->instanceName) { free(inst); return NULL; }
    strcpy(inst->instanceName, instanceName);
    inst->functions = *functions;
    inst->loggingOn = loggingOn;
    model_set_defaults(&inst->model);
    inst->state = ST_INSTANTIATED;
    return inst;
}

void fmi2FreeInstance(fmi2Component c) {
    if (!c) return;
    free(INST->instanceName);
    free(c);
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    (void)toleranceDefined; (void)tolerance; (void)stopTimeDefined; (void)stopTime;
    REQUIRE_INSTANCE();
    if (INST->state != ST_INSTANTIATED) return fail(INST, "%s called in the wrong state", "fmi2SetupExperiment");
    INST->model.time = startTime;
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
    if (!(INST->model.m > 0.0)) return fail(INST, "parameter %s must be > 0", "m");
    if (INST->model.nSubSteps < 1) return fail(INST, "parameter %s must be >= 1", "nSubSteps");
    model_initialize(&INST->model, INST->model.time);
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
    model_set_defaults(&INST->model);
    INST->state = ST_INSTANTIATED;
    return fmi2OK;
}

/* ---------------------------------------------------------------- getters */

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[]) {
    size_t i;
    SuspensionModel *s;
    REQUIRE_INSTANCE();
    s = &INST->model;
    for (i = 0; i < nvr; i++) {
        switch (vr[i]) {
        case VR_F: value[i] = s->F; break;
        case VR_Y: value[i] = (INST->state == ST_STEPPING) ? s->y : s->y_start; break;
        case VR_V: value[i] = (INST->state == ST_STEPPING) ? s->v : s->v_start; break;
        case VR_A:
            if (INST->state == ST_STEPPING) {
                value[i] = model_acceleration(s, s->y, s->v);
            } else {
                SuspensionModel tmp = *s;
                model_initialize(&tmp, s->time);
                value[i] = model_acceleration(&tmp, tmp.y, tmp.v);
            }
            break;
        case VR_M: value[i] = s->m; break;
        case VR_B: value[i] = s->b; break;
        case VR_C1: value[i] = s->c1; break;
        case VR_C2: value[i] = s->c2; break;
        case VR_C3: value[i] = s->c3; break;
        case VR_F_STATIC: value[i] = s->F_static; break;
        case VR_Y_START: value[i] = s->y_start; break;
        case VR_V_START: value[i] = s->v_start; break;
        default:
            logmsg(INST, fmi2Error, "logStatusError", "fmi2GetReal: unknown value reference %u", vr[i]);
            return fmi2Error;
        }
    }
    return fmi2OK;
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[]) {
    size_t i;
    REQUIRE_INSTANCE();
    for (i = 0; i < nvr; i++) {
        if (vr[i] != VR_NSUBSTEPS) {
            logmsg(INST, fmi2Error, "logStatusError", "fmi2GetInteger: unknown value reference %u", vr[i]);
            return fmi2Error;
        }
        value[i] = INST->model.nSubSteps;
    }
    return fmi2OK;
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[]) {
    size_t i;
    REQUIRE_INSTANCE();
    for (i = 0; i < nvr; i++) {
        if (vr[i] != VR_LINEAR) {
            logmsg(INST, fmi2Error, "logStatusError", "fmi2GetBoolean: unknown value reference %u", vr[i]);
            return fmi2Error;
        }
        value[i] = INST->model.linear ? fmi2True : fmi2False;
    }
    return fmi2OK;
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String value[]) {
    (void)vr; (void)value;
    REQUIRE_INSTANCE();
    if (nvr == 0) return fmi2OK;
    return fail(INST, "%s: this FMU has no String variables", "fmi2GetString");
}

/* ---------------------------------------------------------------- setters */

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[]) {
    size_t i;
    SuspensionModel *s;
    int before_init;
    REQUIRE_INSTANCE();
    s = &INST->model;
    before_init = INST->state == ST_INSTANTIATED || INST->state == ST_INITIALIZATION;
    for (i = 0; i < nvr; i++) {
        switch (vr[i]) {
        case VR_F: s->F = value[i]; break;
        case VR_M: s->m = value[i]; break;
        case VR_B: s->b = value[i]; break;
        case VR_C1: s->c1 = value[i]; break;
        case VR_C2: s->c2 = value[i]; break;
        case VR_C3: s->c3 = value[i]; break;
        case VR_F_STATIC: s->F_static = value[i]; break;
        case VR_Y_START:
            if (!before_init) return fail(INST, "%s can only be set before initialization", "y_start");
            s->y_start = value[i];
            break;
        case VR_V_START:
            if (!before_init) return fail(INST, "%s can only be set before initialization", "v_start");
            s->v_start = value[i];
            break;
        default:
            logmsg(INST, fmi2Error, "logStatusError", "fmi2SetReal: value reference %u cannot be set", vr[i]);
            return fmi2Error;
        }
    }
    return fmi2OK;
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer value[]) {
    size_t i;
    REQUIRE_INSTANCE();
    for (i = 0; i < nvr; i++) {
        if (vr[i] != VR_NSUBSTEPS) {
            logmsg(INST, fmi2Error, "logStatusError", "fmi2SetInteger: value reference %u cannot be set", vr[i]);
            return fmi2Error;
        }
        if (INST->state != ST_INSTANTIATED && INST->state != ST_INITIALIZATION)
            return fail(INST, "%s can only be set before initialization", "nSubSteps");
        if (value[i] < 1) return fail(INST, "parameter %s must be >= 1", "nSubSteps");
        INST->model.nSubSteps = value[i];
    }
    return fmi2OK;
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Boolean value[]) {
    size_t i;
    REQUIRE_INSTANCE();
    for (i = 0; i < nvr; i++) {
        if (vr[i] != VR_LINEAR) {
            logmsg(INST, fmi2Error, "logStatusError", "fmi2SetBoolean: value reference %u cannot be set", vr[i]);
            return fmi2Error;
        }
        if (INST->state != ST_INSTANTIATED && INST->state != ST_INITIALIZATION)
            return fail(INST, "%s can only be set before initialization", "linear");
        INST->model.linear = value[i] ? 1 : 0;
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

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    SavedState *saved;
    REQUIRE_INSTANCE();
    if (!FMUstate) return fmi2Error;
    saved = (SavedState *)*FMUstate;
    if (!saved) {
        saved = (SavedState *)malloc(sizeof(SavedState));
        if (!saved) return fail(INST, "%s: out of memory", "fmi2GetFMUstate");
    }
    saved->model = INST->model;
    saved->state = INST->state;
    *FMUstate = saved;
    return fmi2OK;
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate) {
    SavedState *saved = (SavedState *)FMUstate;
    REQUIRE_INSTANCE();
    if (!saved) return fail(INST, "%s: null state", "fmi2SetFMUstate");
    INST->model = saved->model;
    INST->state = saved->state;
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
    *size = sizeof(SavedState);
    return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate, fmi2Byte serializedState[], size_t size) {
    REQUIRE_INSTANCE();
    if (!FMUstate || size != sizeof(SavedState)) return fail(INST, "%s: bad state or size", "fmi2SerializeFMUstate");
    memcpy(serializedState, FMUstate, sizeof(SavedState));
    return fmi2OK;
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[], size_t size, fmi2FMUstate *FMUstate) {
    SavedState *saved;
    REQUIRE_INSTANCE();
    if (size != sizeof(SavedState)) return fail(INST, "%s: bad size", "fmi2DeSerializeFMUstate");
    saved = (SavedState *)malloc(sizeof(SavedState));
    if (!saved) return fail(INST, "%s: out of memory", "fmi2DeSerializeFMUstate");
    memcpy(saved, serializedState, sizeof(SavedState));
    *FMUstate = saved;
    return fmi2OK;
}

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
    INST->model.time = currentCommunicationPoint;
    rc = model_do_step(&INST->model, communicationStepSize);
    if (rc == 2) {
        logmsg(INST, fmi2Error, "logStatusError", "fmi2DoStep: communication step size must be > 0, got %g",
               communicationStepSize);
        return fmi2Error;
    }
    if (rc == 1) {
        logmsg(INST, fmi2Error, "logStatusError",
               "fmi2DoStep: the state became non-finite in the step from t=%g s (F=%g N, y=%g m)",
               currentCommunicationPoint, INST->model.F, INST->model.y);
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
    if (s == fmi2LastSuccessfulTime) { *value = INST->model.time; return fmi2OK; }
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
