/*
 * An integrator whose fmi2Reset does not restore its state (FMI 2.0 co-simulation through
 * ../../common/fmi2_cs.c built with -DMODEL_NO_FMU_STATE -DMODEL_RESET_KEEPS_STATE):
 *
 *     der(y) = k * u,   y(start) = y_start
 *
 * doStep is exact for u held over the step: y(t+h) = y(t) + k*u*h. The FMU cannot save its state
 * and its reset keeps y (the next initialization does not recompute it), as the reset of some
 * exporters does: the second simulation after a reset starts where the first ended. Only a new
 * instance starts from y_start again.
 */
#include <math.h>
#include <stdio.h>

#include "model_api.h"

enum {
    VR_TIME = 0,     /* not declared in the modelDescription; answered by convention */
    VR_U = 1,        /* input */
    VR_Y = 2,        /* output: the integral */
    VR_K = 3,        /* parameter: gain [1/s] */
    VR_Y_START = 4   /* parameter: initial value */
};

typedef struct {
    double k, y_start;
    double u;
    double y, time;
} Integrator;

size_t model_state_size(void) { return sizeof(Integrator); }

void model_defaults(void *state) {
    Integrator *s = (Integrator *)state;
    s->k = 1.0;
    s->y_start = 0.0;
    s->u = 0.0;
    s->y = s->y_start;
    s->time = 0.0;
}

int model_init(void *state, double start_time) {
    Integrator *s = (Integrator *)state;
    if (!isfinite(s->k)) return MODEL_BAD_PARAMETERS;
    s->y = s->y_start;
    s->time = start_time;
    return MODEL_OK;
}

int model_get_float(const void *state, int initialized, unsigned vr, double *value) {
    const Integrator *s = (const Integrator *)state;
    switch (vr) {
    case VR_TIME: *value = s->time; break;
    case VR_U: *value = s->u; break;
    case VR_Y: *value = initialized ? s->y : s->y_start; break;
    case VR_K: *value = s->k; break;
    case VR_Y_START: *value = s->y_start; break;
    default: return MODEL_UNKNOWN_VR;
    }
    return MODEL_OK;
}

int model_set_float(void *state, int initialized, unsigned vr, double value) {
    Integrator *s = (Integrator *)state;
    switch (vr) {
    case VR_U: s->u = value; break;
    case VR_K: if (initialized) return MODEL_NOT_SETTABLE; s->k = value; break;
    case VR_Y_START: if (initialized) return MODEL_NOT_SETTABLE; s->y_start = value; break;
    case VR_TIME: case VR_Y: return MODEL_NOT_SETTABLE;
    default: return MODEL_UNKNOWN_VR;
    }
    return MODEL_OK;
}

int model_get_int(const void *state, unsigned vr, int *value) { (void)state; (void)vr; (void)value; return MODEL_UNKNOWN_VR; }
int model_set_int(void *state, int initialized, unsigned vr, int value) {
    (void)state; (void)initialized; (void)vr; (void)value;
    return MODEL_UNKNOWN_VR;
}
int model_get_bool(const void *state, unsigned vr, int *value) { (void)state; (void)vr; (void)value; return MODEL_UNKNOWN_VR; }
int model_set_bool(void *state, int initialized, unsigned vr, int value) {
    (void)state; (void)initialized; (void)vr; (void)value;
    return MODEL_UNKNOWN_VR;
}

int model_step(void *state, double t, double h) {
    Integrator *s = (Integrator *)state;
    double y;
    if (!(h > 0.0)) return MODEL_BAD_STEP;
    y = s->y + s->k * s->u * h;
    s->time = t + h;
    if (!isfinite(y)) return MODEL_NONFINITE;
    s->y = y;
    return MODEL_OK;
}

void model_describe(const void *state, char *buf, size_t n) {
    const Integrator *s = (const Integrator *)state;
    snprintf(buf, n, "u=%g, y=%g; k=%g", s->u, s->y, s->k);
}
