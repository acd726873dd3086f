/*
 * Half car on a rig: body heave z and pitch theta, front and rear unsprung masses, one nonlinear
 * (cubic) spring and a damper per corner, tyres on fixed pads. Two actuators push the body at
 * the front and rear suspension mounts (forces F_front, F_rear), as the paper's 1-DOF rig pushes
 * its sprung mass; each moves both suspension displacements through heave and pitch.
 *
 * Suspension displacement of a corner (the sensor): y = y_start + (z_body_corner - z_wheel);
 * its spring force Fs(y) = c3 y^3 + c2 y^2 + c1 y (or the tangent at y_start when linear),
 * balanced at rest by the static load, so a zero drive keeps the car at the operating point.
 */
#ifndef HALFCAR_MODEL_H
#define HALFCAR_MODEL_H

enum {
    HC_TIME = 0,
    HC_F_FRONT = 1, HC_F_REAR = 2,                   /* inputs [N] */
    HC_Y_FRONT = 3, HC_Y_REAR = 4,                   /* outputs: suspension displacement [m] */
    HC_A_BODY = 5, HC_PITCH = 6,                     /* outputs: body heave accel [m/s2], pitch [rad] */
    HC_M_BODY = 7, HC_I_BODY = 8, HC_A = 9, HC_B = 10, HC_M_WHEEL = 11,
    HC_C1 = 12, HC_C2 = 13, HC_C3 = 14, HC_D_FRONT = 15, HC_D_REAR = 16,
    HC_K_TYRE = 17, HC_C_TYRE = 18, HC_Y_START = 19,
    HC_NSUBSTEPS = 20, HC_LINEAR = 21
};

#define HC_NX 8  /* z, zd, th, thd, zf, zfd, zr, zrd */

typedef struct {
    double m_body, I_body, a, b, m_wheel, c1, c2, c3, d_front, d_rear, k_tyre, c_tyre, y_start;
    int nSubSteps, linear;
    double F_front, F_rear;
    double x[HC_NX];
    double time;
    double Fs0, k0;  /* Fs(y_start) and its slope, set at initialization */
} HalfCar;

void hc_defaults(HalfCar *s);
void hc_initialize(HalfCar *s, double t0);
/* derivative of the state; also the corner displacements and body acceleration */
void hc_derivative(const HalfCar *s, const double *x, double *dx);
double hc_y_front(const HalfCar *s, const double *x);
double hc_y_rear(const HalfCar *s, const double *x);
int hc_step(HalfCar *s, double h);

#endif
