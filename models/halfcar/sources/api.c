/* The half car behind the generic FMI wrappers (../../common/model_api.h). */
#include <stdio.h>

#include "model.h"
#include "model_api.h"

size_t model_state_size(void) { return sizeof(HalfCar); }

void model_defaults(void *state) { hc_defaults((HalfCar *)state); }

int model_init(void *state, double start_time) {
    HalfCar *s = (HalfCar *)state;
    if (!(s->m_body > 0 && s->I_body > 0 && s->m_wheel > 0 && s->a > 0 && s->b > 0) || s->nSubSteps < 1)
        return MODEL_BAD_PARAMETERS;
    hc_initialize(s, start_time);
    return MODEL_OK;
}

static double *param(HalfCar *s, unsigned vr) {
    switch (vr) {
    case HC_M_BODY: return &s->m_body;
    case HC_I_BODY: return &s->I_body;
    case HC_A: return &s->a;
    case HC_B: return &s->b;
    case HC_M_WHEEL: return &s->m_wheel;
    case HC_C1: return &s->c1;
    case HC_C2: return &s->c2;
    case HC_C3: return &s->c3;
    case HC_D_FRONT: return &s->d_front;
    case HC_D_REAR: return &s->d_rear;
    case HC_K_TYRE: return &s->k_tyre;
    case HC_C_TYRE: return &s->c_tyre;
    case HC_Y_START: return &s->y_start;
    case HC_F_FRONT: return &s->F_front;
    case HC_F_REAR: return &s->F_rear;
    default: return NULL;
    }
}

int model_get_float(const void *state, int initialized, unsigned vr, double *value) {
    HalfCar tmp = *(const HalfCar *)state;
    double dx[HC_NX];
    double *p;
    if (!initialized) hc_initialize(&tmp, tmp.time);
    switch (vr) {
    case HC_TIME: *value = tmp.time; return MODEL_OK;
    case HC_Y_FRONT: *value = hc_y_front(&tmp, tmp.x); return MODEL_OK;
    case HC_Y_REAR: *value = hc_y_rear(&tmp, tmp.x); return MODEL_OK;
    case HC_A_BODY: hc_derivative(&tmp, tmp.x, dx); *value = dx[1]; return MODEL_OK;
    case HC_PITCH: *value = tmp.x[2]; return MODEL_OK;
    default: break;
    }
    p = param(&tmp, vr);
    if (!p) return MODEL_UNKNOWN_VR;
    *value = *p;
    return MODEL_OK;
}

int model_set_float(void *state, int initialized, unsigned vr, double value) {
    HalfCar *s = (HalfCar *)state;
    double *p = param(s, vr);
    if (!p) {
        if (vr == HC_TIME || vr == HC_Y_FRONT || vr == HC_Y_REAR || vr == HC_A_BODY || vr == HC_PITCH)
            return MODEL_NOT_SETTABLE;
        return MODEL_UNKNOWN_VR;
    }
    /* geometry, masses and the operating point are fixed once initialized */
    if (initialized && vr != HC_F_FRONT && vr != HC_F_REAR && vr != HC_D_FRONT && vr != HC_D_REAR &&
        vr != HC_C_TYRE)
        return MODEL_NOT_SETTABLE;
    *p = value;
    return MODEL_OK;
}

int model_get_int(const void *state, unsigned vr, int *value) {
    if (vr != HC_NSUBSTEPS) return MODEL_UNKNOWN_VR;
    *value = ((const HalfCar *)state)->nSubSteps;
    return MODEL_OK;
}

int model_set_int(void *state, int initialized, unsigned vr, int value) {
    if (vr != HC_NSUBSTEPS) return MODEL_UNKNOWN_VR;
    if (initialized) return MODEL_NOT_SETTABLE;
    if (value < 1) return MODEL_BAD_VALUE;
    ((HalfCar *)state)->nSubSteps = value;
    return MODEL_OK;
}

int model_get_bool(const void *state, unsigned vr, int *value) {
    if (vr != HC_LINEAR) return MODEL_UNKNOWN_VR;
    *value = ((const HalfCar *)state)->linear;
    return MODEL_OK;
}

int model_set_bool(void *state, int initialized, unsigned vr, int value) {
    if (vr != HC_LINEAR) return MODEL_UNKNOWN_VR;
    if (initialized) return MODEL_NOT_SETTABLE;
    ((HalfCar *)state)->linear = value ? 1 : 0;
    return MODEL_OK;
}

int model_step(void *state, double t, double h) {
    HalfCar *s = (HalfCar *)state;
    s->time = t;
    return hc_step(s, h);
}

void model_describe(const void *state, char *buf, size_t n) {
    const HalfCar *s = (const HalfCar *)state;
    snprintf(buf, n, "F_front=%g N, F_rear=%g N, y_front=%g m, y_rear=%g m", s->F_front, s->F_rear,
             hc_y_front(s, s->x), hc_y_rear(s, s->x));
}
