/*
 * The interface between a plant model and the generic FMI wrappers (fmi2_cs.c, fmi3_cs.c).
 * A model provides its state as an opaque, copyable block of model_state_size() bytes (so the
 * wrappers can save and restore it with memcpy) and answers these calls by value reference.
 */
#ifndef DFID_MODEL_API_H
#define DFID_MODEL_API_H

#include <stddef.h>

enum {
    MODEL_OK = 0,
    MODEL_UNKNOWN_VR = -1,    /* no variable of that type with that value reference */
    MODEL_NOT_SETTABLE = -2,  /* exists, but cannot be set now (fixed parameter after init, output) */
    MODEL_BAD_VALUE = -3,     /* value out of range */
    MODEL_NONFINITE = 1,      /* the state became NaN/inf during a step */
    MODEL_BAD_STEP = 2,       /* step size <= 0 */
    MODEL_BAD_PARAMETERS = 3  /* parameters inconsistent at initialization */
};

size_t model_state_size(void);
void model_defaults(void *state);
/* Set the initial state from the parameters; MODEL_OK or MODEL_BAD_PARAMETERS. */
int model_init(void *state, double start_time);
/* initialized = 0 before model_init (outputs then come from the start parameters). */
int model_get_float(const void *state, int initialized, unsigned vr, double *value);
int model_set_float(void *state, int initialized, unsigned vr, double value);
int model_get_int(const void *state, unsigned vr, int *value);
int model_set_int(void *state, int initialized, unsigned vr, int value);
int model_get_bool(const void *state, unsigned vr, int *value);
int model_set_bool(void *state, int initialized, unsigned vr, int value);
/* Advance from t by h with the inputs held; MODEL_OK, MODEL_NONFINITE or MODEL_BAD_STEP. */
int model_step(void *state, double t, double h);
/* A short description of the last failure (for the FMU log). */
void model_describe(const void *state, char *buf, size_t n);

#endif
