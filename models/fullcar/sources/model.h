/*
 * Full car on a four-poster rig: body heave z, pitch theta and roll phi, four unsprung masses,
 * one nonlinear (cubic) spring and a damper per corner, tyres on fixed pads. Four actuators push
 * the body at the suspension mounts (forces F_fl, F_fr, F_rl, F_rr); each moves all four
 * suspension displacements through heave, pitch and roll. The equations are in model.c.
 *
 * Suspension displacement of a corner (the sensor): y = y_start + (z_body_corner - z_wheel);
 * its spring force Fs(y) = c3 y^3 + c2 y^2 + c1 y (front or rear coefficients; or the tangent
 * at y_start when linear), balanced at rest by the static load, so a zero drive keeps the car
 * at the operating point.
 */
#ifndef FULLCAR_MODEL_H
#define FULLCAR_MODEL_H

enum {
    FC_TIME = 0,
    FC_F_FL = 1, FC_F_FR = 2, FC_F_RL = 3, FC_F_RR = 4,   /* inputs [N] */
    FC_Y_FL = 5, FC_Y_FR = 6, FC_Y_RL = 7, FC_Y_RR = 8,   /* outputs: suspension displacement [m] */
    FC_A_BODY = 9, FC_PITCH = 10, FC_ROLL = 11,           /* outputs: heave accel [m/s2], pitch, roll [rad] */
    FC_M_BODY = 12, FC_I_PITCH = 13, FC_I_ROLL = 14, FC_A = 15, FC_B = 16, FC_TRACK = 17,
    FC_M_WHEEL = 18,
    FC_C1_FRONT = 19, FC_C2_FRONT = 20, FC_C3_FRONT = 21,
    FC_C1_REAR = 22, FC_C2_REAR = 23, FC_C3_REAR = 24,
    FC_D_FRONT = 25, FC_D_REAR = 26, FC_K_TYRE = 27, FC_C_TYRE = 28, FC_Y_START = 29,
    FC_NSUBSTEPS = 30, FC_LINEAR = 31
};

/* corners, in the order of the inputs and outputs */
enum { FC_FL = 0, FC_FR = 1, FC_RL = 2, FC_RR = 3 };

/* z, zd, th, thd, ph, phd, then per corner (fl, fr, rl, rr) the wheel's zw, zwd */
#define FC_NX 14

typedef struct {
    double m_body, I_pitch, I_roll, a, b, track, m_wheel;
    double c1_front, c2_front, c3_front, c1_rear, c2_rear, c3_rear;
    double d_front, d_rear, k_tyre, c_tyre, y_start;
    int nSubSteps, linear;
    double F[4];        /* F_fl, F_fr, F_rl, F_rr */
    double x[FC_NX];
    double time;
    double Fs0[2], k0[2];  /* front [0] and rear [1]: Fs(y_start) and its slope, set at initialization */
} FullCar;

void fc_defaults(FullCar *s);
void fc_initialize(FullCar *s, double t0);
/* derivative of the state; dx[1] is the body heave acceleration */
void fc_derivative(const FullCar *s, const double *x, double *dx);
/* suspension displacement of corner c (FC_FL .. FC_RR) */
double fc_y(const FullCar *s, const double *x, int c);
int fc_step(FullCar *s, double h);

#endif
