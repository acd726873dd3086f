/*
 * A limiter with a first-order lag whose fmi2Reset does not restore its state (FMI 2.0
 * co-simulation through ../../common/fmi2_cs.c built with -DMODEL_NO_FMU_STATE
 * -DMODEL_RESET_KEEPS_STATE), like an exported limiter block whose discrete pre-values survive
 * a reset:
 *
 *     der(y) = (clamp(u, u_min, u_max) - y) / tau,   y(start) = 0
 *
 * doStep is exact for u held over the step: y(t+h) = c + (y(t) - c) exp(-h/tau), c = clamp(u).
 * Inside [u_min, u_max] it is linear (a fast lag). The FMU cannot save its state and its reset
 * keeps y (the next initialization does not recompute it): the second simulation after a reset
 * starts where the first ended. Only a new instance starts from 0 again.
 */
#include <math.h>
#include <stdio.h>

#include "model_api.h"

enum {
    VR_TIME = 0,     /* not declared in the modelDescription; answered by convention */
    VR_U = 1,        /* input */
    VR_Y = 2,        /* output */
    VR_TAU = 3,      /* parameter: time constant [s] */
    VR_U_MIN = 4,    /* parameter: lower limit */
    VR_U_MAX = 5     /* parameter: upper limit */
};

typedef struct {
    double tau, u_min, u_max;
    double u;
    double y, time;
} Limiter;

size_t model_state_size(void) { return sizeof(Limiter); }

void model_defaults(void *state) {
    Limiter *s = (Limiter *)state;
    s->tau = 0.002;
    s->u_min = -10.0;
    s->u_max = 10.0;
    s->u = 0.0;
    s->y = 0.0;
    s->time = 0.0;
}

int model_init(void *state, double start_time) {
    Limiter *s = (Limiter *)state;
    if (!(s->tau > 0.0) || !(s->u_max > s->u_min)) return MODEL_BAD_PARAMETERS;
    s->y = 0.0;
    s->time = start_time;
    return MODEL_OK;
}

int model_get_float(const void *state, int initialized, unsigned vr, double *value) {
    const Limiter *s = (const Limiter *)state;
    (void)initialized;
    switch (vr) {
    case VR_TIME: *value = s->time; break;
    case VR_U: *value = s->u; break;
    case VR_Y: *value = s->y; break;
    case VR_TAU: *value = s->tau; break;
    case VR_U_MIN: *value = s->u_min; break;
    case VR_U_MAX: *value = s->u_max; break;
    default: return MODEL_UNKNOWN_VR;
    }
    return MODEL_OK;
}

int model_set_float(void *state, int initialized, unsigned vr, double value) {
    Limiter *s = (Limiter *)state;
    switch (vr) {
    case VR_U: s->u = value; break;
    case VR_TAU: if (initialized) return MODEL_NOT_SETTABLE; s->tau = value; break;
    case VR_U_MIN: if (initialized) return MODEL_NOT_SETTABLE; s->u_min = value; break;
    case VR_U_MAX: if (initialized) return MODEL_NOT_SETTABLE; s->u_max = value; break;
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
    Limiter *s = (Limiter *)state;
    double c, y;
    if (!(h > 0.0)) return MODEL_BAD_STEP;
    c = s->u < s->u_min ? s->u_min : (s->u > s->u_max ? s->u_max : s->u);
    y = c + (s->y - c) * exp(-h / s->tau);
    s->time = t + h;
    if (!isfinite(y)) return MODEL_NONFINITE;
    s->y = y;
    return MODEL_OK;
}

void model_describe(const void *state, char *buf, size_t n) {
    const Limiter *s = (const Limiter *)state;
    snprintf(buf, n, "u=%g, y=%g; tau=%g, limits [%g, %g]", s->u, s->y, s->tau, s->u_min, s->u_max);
}
