/*
 * A backlash (play operator) whose FMU-state restore is incomplete (FMI 2.0 co-simulation through
 * ../../common/fmi2_cs.c, declaring canGetAndSetFMUstate="true"):
 *
 *     y follows u with a dead band of half-width b:  y <- min(max(y, u - b), u + b) at each step
 *
 * Its output y lives in a file-scope variable, outside the block the wrapper saves and restores
 * (as in legacy code with global state): fmi2SetFMUstate brings back the parameters and the
 * input but not y, so a simulation started from a restored state starts from where the last one
 * left y. fmi2Reset and initialization set y again, so reset-and-initialize is faithful. Because
 * of the global, the FMU can be instantiated only once per process (per loaded library).
 */
#include <math.h>
#include <stdio.h>

#include "model_api.h"

enum {
    VR_TIME = 0,     /* not declared in the modelDescription; answered by convention */
    VR_U = 1,        /* input */
    VR_Y = 2,        /* output */
    VR_B = 3,        /* parameter: half-width of the dead band */
    VR_Y_START = 4   /* parameter: initial output */
};

typedef struct {
    double b, y_start;
    double u, time;
} Backlash;

static double g_y;   /* the output: not part of the saved state */

size_t model_state_size(void) { return sizeof(Backlash); }

void model_defaults(void *state) {
    Backlash *s = (Backlash *)state;
    s->b = 0.05;
    s->y_start = 0.0;
    s->u = 0.0;
    s->time = 0.0;
    g_y = s->y_start;
}

int model_init(void *state, double start_time) {
    Backlash *s = (Backlash *)state;
    if (!(s->b >= 0.0)) return MODEL_BAD_PARAMETERS;
    g_y = s->y_start;
    s->time = start_time;
    return MODEL_OK;
}

int model_get_float(const void *state, int initialized, unsigned vr, double *value) {
    const Backlash *s = (const Backlash *)state;
    switch (vr) {
    case VR_TIME: *value = s->time; break;
    case VR_U: *value = s->u; break;
    case VR_Y: *value = initialized ? g_y : s->y_start; break;
    case VR_B: *value = s->b; break;
    case VR_Y_START: *value = s->y_start; break;
    default: return MODEL_UNKNOWN_VR;
    }
    return MODEL_OK;
}

int model_set_float(void *state, int initialized, unsigned vr, double value) {
    Backlash *s = (Backlash *)state;
    switch (vr) {
    case VR_U: s->u = value; break;
    case VR_B: if (initialized) return MODEL_NOT_SETTABLE; s->b = value; break;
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
    Backlash *s = (Backlash *)state;
    if (!(h > 0.0)) return MODEL_BAD_STEP;
    if (!isfinite(s->u)) return MODEL_NONFINITE;
    g_y = fmin(fmax(g_y, s->u - s->b), s->u + s->b);
    s->time = t + h;
    return MODEL_OK;
}

void model_describe(const void *state, char *buf, size_t n) {
    const Backlash *s = (const Backlash *)state;
    snprintf(buf, n, "u=%g, y=%g; b=%g (must be >= 0)", s->u, g_y, s->b);
}
