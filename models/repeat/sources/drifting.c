/*
 * A gain whose output drifts with every initialization in the process (FMI 2.0 co-simulation
 * through ../../common/fmi2_cs.c built with -DMODEL_NO_FMU_STATE):
 *
 *     y = k * u + drift * n      (n: how many times an instance was initialized in this process)
 *
 * n is counted in the process environment (variable DFID_DRIFTING_INITS), which survives a reset,
 * a new instance and even unloading and reloading the library: no importer can get the same
 * response twice (as with a plant seeded from a clock or process-wide counter).
 */
#define _POSIX_C_SOURCE 200112L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>

#include "model_api.h"

enum {
    VR_TIME = 0,   /* not declared in the modelDescription; answered by convention */
    VR_U = 1,      /* input */
    VR_Y = 2,      /* output */
    VR_K = 3,      /* parameter: gain */
    VR_DRIFT = 4   /* parameter: output offset per initialization */
};

typedef struct {
    double k, drift;
    double u, offset, time;
} Drifting;

size_t model_state_size(void) { return sizeof(Drifting); }

void model_defaults(void *state) {
    Drifting *s = (Drifting *)state;
    s->k = 1.0;
    s->drift = 1e-3;
    s->u = 0.0;
    s->offset = 0.0;
    s->time = 0.0;
}

int model_init(void *state, double start_time) {
    Drifting *s = (Drifting *)state;
    const char *text = getenv("DFID_DRIFTING_INITS");
    long n = text ? strtol(text, NULL, 10) + 1 : 1;
    char buf[32];
    snprintf(buf, sizeof(buf), "%ld", n);
    setenv("DFID_DRIFTING_INITS", buf, 1);
    if (!isfinite(s->k) || !isfinite(s->drift)) return MODEL_BAD_PARAMETERS;
    s->offset = s->drift * (double)n;
    s->time = start_time;
    return MODEL_OK;
}

int model_get_float(const void *state, int initialized, unsigned vr, double *value) {
    const Drifting *s = (const Drifting *)state;
    switch (vr) {
    case VR_TIME: *value = s->time; break;
    case VR_U: *value = s->u; break;
    case VR_Y: *value = s->k * s->u + (initialized ? s->offset : 0.0); break;
    case VR_K: *value = s->k; break;
    case VR_DRIFT: *value = s->drift; break;
    default: return MODEL_UNKNOWN_VR;
    }
    return MODEL_OK;
}

int model_set_float(void *state, int initialized, unsigned vr, double value) {
    Drifting *s = (Drifting *)state;
    switch (vr) {
    case VR_U: s->u = value; break;
    case VR_K: if (initialized) return MODEL_NOT_SETTABLE; s->k = value; break;
    case VR_DRIFT: if (initialized) return MODEL_NOT_SETTABLE; s->drift = value; break;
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
    Drifting *s = (Drifting *)state;
    if (!(h > 0.0)) return MODEL_BAD_STEP;
    s->time = t + h;
    return isfinite(s->u) ? MODEL_OK : MODEL_NONFINITE;
}

void model_describe(const void *state, char *buf, size_t n) {
    const Drifting *s = (const Drifting *)state;
    snprintf(buf, n, "u=%g, offset=%g; k=%g, drift=%g", s->u, s->offset, s->k, s->drift);
}
