/*
 * Nonlinear quarter-suspension of Balasubramanya & Southward (Machines 2024, Table 1):
 *
 *     m * y'' + b * y' + Fs(y) = F_static + F(t)
 *     Fs(y) = c3*y^3 + c2*y^2 + c1*y            [N]
 *
 * Plain C99, no FMI types: the FMI 2.0 and FMI 3.0 wrappers (fmi2.c, fmi3.c) and the
 * native-Python stand-in (src/dfid_fmi/rig/python_plants.py) all implement exactly this
 * arithmetic, in this order, so that their responses agree to rounding.
 */
#ifndef SUSPENSION_MODEL_H
#define SUSPENSION_MODEL_H

/* Value references, shared by both FMI versions (FMI 3.0 adds time = 0). */
enum {
    VR_TIME = 0,
    VR_F = 1,          /* input: dynamic actuator force [N] */
    VR_Y = 2,          /* output: displacement [m] */
    VR_V = 3,          /* output: velocity [m/s] */
    VR_A = 4,          /* output: acceleration [m/s2] (direct feedthrough from F) */
    VR_M = 5,          /* parameter: mass [kg] */
    VR_B = 6,          /* parameter: damping [N.s/m] */
    VR_C1 = 7,         /* parameter: linear spring coefficient [N/m] */
    VR_C2 = 8,         /* parameter: quadratic spring coefficient [N/m2] */
    VR_C3 = 9,         /* parameter: cubic spring coefficient [N/m3] */
    VR_F_STATIC = 10,  /* parameter: static preload [N] */
    VR_Y_START = 11,   /* parameter: initial displacement = operating point [m] */
    VR_V_START = 12,   /* parameter: initial velocity [m/s] */
    VR_NSUBSTEPS = 13, /* parameter (integer): RK4 sub-steps per communication step */
    VR_LINEAR = 14     /* parameter (boolean): replace Fs by its tangent at y_start */
};

typedef struct {
    /* parameters */
    double m, b, c1, c2, c3, F_static, y_start, v_start;
    int nSubSteps;
    int linear;
    /* input */
    double F;
    /* continuous state and time */
    double y, v, time;
    /* tangent of Fs at y_start, computed by model_initialize() */
    double Fs0, k0;
} SuspensionModel;

void model_set_defaults(SuspensionModel *s);
void model_initialize(SuspensionModel *s, double start_time);
double model_spring_force(const SuspensionModel *s, double y);
double model_acceleration(const SuspensionModel *s, double y, double v);
/* Advance by h seconds with nSubSteps classical RK4 steps, the input F held constant.
   Returns 0 on success, 1 when the state became non-finite, 2 for a bad step size. */
int model_do_step(SuspensionModel *s, double h);

#endif
