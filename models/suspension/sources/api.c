/* The suspension model behind the generic FMI wrappers (../../common/model_api.h). */
#include <math.h>
#include <stdio.h>

#include "model.h"
#include "model_api.h"

size_t model_state_size(void) { return sizeof(SuspensionModel); }

void model_defaults(void *state) { model_set_defaults((SuspensionModel *)state); }

int model_init(void *state, double start_time) {
    SuspensionModel *s = (SuspensionModel *)state;
    if (!(s->m > 0.0) || s->nSubSteps < 1) return MODEL_BAD_PARAMETERS;
    model_initialize(s, start_time);
    return MODEL_OK;
}

int model_get_float(const void *state, int initialized, unsigned vr, double *value) {
    const SuspensionModel *s = (const SuspensionModel *)state;
    SuspensionModel start;
    if (!initialized && (vr == VR_Y || vr == VR_V || vr == VR_A)) {
        start = *s;  /* outputs before initialization: from the start parameters */
        model_initialize(&start, s->time);
        s = &start;
    }
    switch (vr) {
    case VR_TIME: *value = s->time; break;
    case VR_F: *value = s->F; break;
    case VR_Y: *value = s->y; break;
    case VR_V: *value = s->v; break;
    case VR_A: *value = model_acceleration(s, s->y, s->v); break;
    case VR_M: *value = s->m; break;
    case VR_B: *value = s->b; break;
    case VR_C1: *value = s->c1; break;
    case VR_C2: *value = s->c2; break;
    case VR_C3: *value = s->c3; break;
    case VR_F_STATIC: *value = s->F_static; break;
    case VR_Y_START: *value = s->y_start; break;
    case VR_V_START: *value = s->v_start; break;
    default: return MODEL_UNKNOWN_VR;
    }
    return MODEL_OK;
}

int model_set_float(void *state, int initialized, unsigned vr, double value) {
    SuspensionModel *s = (SuspensionModel *)state;
    switch (vr) {
    case VR_F: s->F = value; break;
    case VR_M: s->m = value; break;
    case VR_B: s->b = value; break;
    case VR_C1: s->c1 = value; break;
    case VR_C2: s->c2 = value; break;
    case VR_C3: s->c3 = value; break;
    case VR_F_STATIC: s->F_static = value; break;
    case VR_Y_START:
        if (initialized) return MODEL_NOT_SETTABLE;
        s->y_start = value;
        break;
    case VR_V_START:
        if (initialized) return MODEL_NOT_SETTABLE;
        s->v_start = value;
        break;
    case VR_TIME: case VR_Y: case VR_V: case VR_A: return MODEL_NOT_SETTABLE;
    default: return MODEL_UNKNOWN_VR;
    }
    return MODEL_OK;
}

int model_get_int(const void *state, unsigned vr, int *value) {
    if (vr != VR_NSUBSTEPS) return MODEL_UNKNOWN_VR;
    *value = ((const SuspensionModel *)state)->nSubSteps;
    return MODEL_OK;
}

int model_set_int(void *state, int initialized, unsigned vr, int value) {
    if (vr != VR_NSUBSTEPS) return MODEL_UNKNOWN_VR;
    if (initialized) return MODEL_NOT_SETTABLE;
    if (value < 1) return MODEL_BAD_VALUE;
    ((SuspensionModel *)state)->nSubSteps = value;
    return MODEL_OK;
}

int model_get_bool(const void *state, unsigned vr, int *value) {
    if (vr != VR_LINEAR) return MODEL_UNKNOWN_VR;
    *value = ((const SuspensionModel *)state)->linear;
    return MODEL_OK;
}

int model_set_bool(void *state, int initialized, unsigned vr, int value) {
    if (vr != VR_LINEAR) return MODEL_UNKNOWN_VR;
    if (initialized) return MODEL_NOT_SETTABLE;
    ((SuspensionModel *)state)->linear = value ? 1 : 0;
    return MODEL_OK;
}

int model_step(void *state, double t, double h) {
    SuspensionModel *s = (SuspensionModel *)state;
    s->time = t;
    return model_do_step(s, h);  /* 0 ok, 1 non-finite, 2 bad step: the MODEL_* codes */
}

void model_describe(const void *state, char *buf, size_t n) {
    const SuspensionModel *s = (const SuspensionModel *)state;
    snprintf(buf, n, "F=%g N, y=%g m, v=%g m/s; m=%g kg, nSubSteps=%d", s->F, s->y, s->v, s->m, s->nSubSteps);
}
