/* The full car behind the generic FMI wrappers (../../common/model_api.h). */
#include <stdio.h>

#include "model.h"
#include "model_api.h"

size_t model_state_size(void) { return sizeof(FullCar); }

void model_defaults(void *state) { fc_defaults((FullCar *)state); }

int model_init(void *state, double start_time) {
    FullCar *s = (FullCar *)state;
    if (!(s->m_body > 0 && s->I_pitch > 0 && s->I_roll > 0 && s->m_wheel > 0 && s->a > 0 && s->b > 0 &&
          s->track > 0) || s->nSubSteps < 1)
        return MODEL_BAD_PARAMETERS;
    fc_initialize(s, start_time);
    return MODEL_OK;
}

static double *param(FullCar *s, unsigned vr) {
    switch (vr) {
    case FC_M_BODY: return &s->m_body;
    case FC_I_PITCH: return &s->I_pitch;
    case FC_I_ROLL: return &s->I_roll;
    case FC_A: return &s->a;
    case FC_B: return &s->b;
    case FC_TRACK: return &s->track;
    case FC_M_WHEEL: return &s->m_wheel;
    case FC_C1_FRONT: return &s->c1_front;
    case FC_C2_FRONT: return &s->c2_front;
    case FC_C3_FRONT: return &s->c3_front;
    case FC_C1_REAR: return &s->c1_rear;
    case FC_C2_REAR: return &s->c2_rear;
    case FC_C3_REAR: return &s->c3_rear;
    case FC_D_FRONT: return &s->d_front;
    case FC_D_REAR: return &s->d_rear;
    case FC_K_TYRE: return &s->k_tyre;
    case FC_C_TYRE: return &s->c_tyre;
    case FC_Y_START: return &s->y_start;
    case FC_F_FL: return &s->F[FC_FL];
    case FC_F_FR: return &s->F[FC_FR];
    case FC_F_RL: return &s->F[FC_RL];
    case FC_F_RR: return &s->F[FC_RR];
    default: return NULL;
    }
}

static int is_output(unsigned vr) { return vr == FC_TIME || (vr >= FC_Y_FL && vr <= FC_ROLL); }
static int is_input(unsigned vr) { return vr >= FC_F_FL && vr <= FC_F_RR; }

int model_get_float(const void *state, int initialized, unsigned vr, double *value) {
    FullCar tmp = *(const FullCar *)state;
    double dx[FC_NX];
    double *p;
    if (!initialized) fc_initialize(&tmp, tmp.time);
    switch (vr) {
    case FC_TIME: *value = tmp.time; return MODEL_OK;
    case FC_Y_FL: *value = fc_y(&tmp, tmp.x, FC_FL); return MODEL_OK;
    case FC_Y_FR: *value = fc_y(&tmp, tmp.x, FC_FR); return MODEL_OK;
    case FC_Y_RL: *value = fc_y(&tmp, tmp.x, FC_RL); return MODEL_OK;
    case FC_Y_RR: *value = fc_y(&tmp, tmp.x, FC_RR); return MODEL_OK;
    case FC_A_BODY: fc_derivative(&tmp, tmp.x, dx); *value = dx[1]; return MODEL_OK;
    case FC_PITCH: *value = tmp.x[2]; return MODEL_OK;
    case FC_ROLL: *value = tmp.x[4]; return MODEL_OK;
    default: break;
    }
    p = param(&tmp, vr);
    if (!p) return MODEL_UNKNOWN_VR;
    *value = *p;
    return MODEL_OK;
}

int model_set_float(void *state, int initialized, unsigned vr, double value) {
    FullCar *s = (FullCar *)state;
    double *p = param(s, vr);
    if (!p) return is_output(vr) ? MODEL_NOT_SETTABLE : MODEL_UNKNOWN_VR;
    /* geometry, masses, springs and the operating point are fixed once initialized */
    if (initialized && !is_input(vr) && vr != FC_D_FRONT && vr != FC_D_REAR && vr != FC_C_TYRE)
        return MODEL_NOT_SETTABLE;
    *p = value;
    return MODEL_OK;
}

int model_get_int(const void *state, unsigned vr, int *value) {
    if (vr != FC_NSUBSTEPS) return MODEL_UNKNOWN_VR;
    *value = ((const FullCar *)state)->nSubSteps;
    return MODEL_OK;
}

int model_set_int(void *state, int initialized, unsigned vr, int value) {
    if (vr != FC_NSUBSTEPS) return MODEL_UNKNOWN_VR;
    if (initialized) return MODEL_NOT_SETTABLE;
    if (value < 1) return MODEL_BAD_VALUE;
    ((FullCar *)state)->nSubSteps = value;
    return MODEL_OK;
}

int model_get_bool(const void *state, unsigned vr, int *value) {
    if (vr != FC_LINEAR) return MODEL_UNKNOWN_VR;
    *value = ((const FullCar *)state)->linear;
    return MODEL_OK;
}

int model_set_bool(void *state, int initialized, unsigned vr, int value) {
    if (vr != FC_LINEAR) return MODEL_UNKNOWN_VR;
    if (initialized) return MODEL_NOT_SETTABLE;
    ((FullCar *)state)->linear = value ? 1 : 0;
    return MODEL_OK;
}

int model_step(void *state, double t, double h) {
    FullCar *s = (FullCar *)state;
    s->time = t;
    return fc_step(s, h);
}

void model_describe(const void *state, char *buf, size_t n) {
    const FullCar *s = (const FullCar *)state;
    snprintf(buf, n, "F_fl=%g N, F_fr=%g N, F_rl=%g N, F_rr=%g N, y_fl=%g m, y_fr=%g m, y_rl=%g m, y_rr=%g m",
             s->F[FC_FL], s->F[FC_FR], s->F[FC_RL], s->F[FC_RR], fc_y(s, s->x, FC_FL), fc_y(s, s->x, FC_FR),
             fc_y(s, s->x, FC_RL), fc_y(s, s->x, FC_RR));
}
