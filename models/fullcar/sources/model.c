/*
 * Full car on a four-poster rig (the four-corner sibling of ../../halfcar).
 *
 * Physical model
 * --------------
 * A rigid body (sprung mass m_body, pitch inertia I_pitch, roll inertia I_roll about the centre
 * of gravity) on four corners: front left (fl), front right (fr), rear left (rl), rear right (rr).
 * The front axle is a ahead of the CG, the rear axle b behind it; left and right corners are
 * track/2 either side of it. Each corner has an unsprung mass m_wheel standing on a tyre
 * (linear spring k_tyre and damper c_tyre) on a fixed pad, and between body and wheel a cubic
 * suspension spring and a linear damper (front: c1_front, c2_front, c3_front, d_front; rear:
 * c1_rear, c2_rear, c3_rear, d_rear). Four actuators push the body up at the suspension mounts
 * with the forces F_fl, F_fr, F_rl, F_rr [N] (as the half car's F_front, F_rear).
 *
 * States (deviations from the static equilibrium, SI units, all zero at rest):
 *   z, zd      body heave at the CG [m], up positive, and its rate [m/s]
 *   th, thd    pitch [rad], nose up positive, and its rate [rad/s]
 *   ph, phd    roll [rad], left side up (right side down) positive, and its rate [rad/s]
 *   zw_c, zwd_c  wheel c's vertical displacement [m], up positive, and its rate [m/s]
 *
 * Corner levers (small angles, as the half car): x_c = +a (front), -b (rear);
 * l_c = +track/2 (left), -track/2 (right). Body height at corner c: z + x_c th + l_c ph.
 *
 * Sensor (output y_c [m], the half car's definition): suspension displacement
 *   y_c = y_start + (z + x_c th + l_c ph - zw_c),       y_c = y_start at rest, compression negative
 *   v_c = zd + x_c thd + l_c phd - zwd_c
 * Spring force Fs_c(y) = c3 y^3 + c2 y^2 + c1 y (the corner's axle coefficients; with linear=true
 * its tangent Fs0_c + k0_c (y - y_start) at y_start), Fs0_c = Fs_c(y_start) being balanced by the
 * corner's static load (gravity and the static loads are not in the equations: the states are
 * deviations from the static equilibrium). Force of corner c on the body (up):
 *   S_c = -(Fs_c(y_c) - Fs0_c) - d_c v_c
 * Equations of motion:
 *   m_body  zdd   = sum_c (S_c + F_c)
 *   I_pitch thdd  = sum_c x_c (S_c + F_c)
 *   I_roll  phdd  = sum_c l_c (S_c + F_c)
 *   m_wheel zwdd_c = -S_c - k_tyre zw_c - c_tyre zwd_c                    (c = fl, fr, rl, rr)
 * Outputs: y_fl, y_fr, y_rl, y_rr as above; a_body = zdd (direct feedthrough from the forces);
 * pitch = th; roll = ph.
 *
 * Every actuator moves every sensor: a corner force heaves, pitches and rolls the rigid body.
 *
 * Start values: the corner springs have the half car's form, softer (about 0.37 and 0.32 of its
 * coefficients, front and rear) so that the 1300 kg body rides at 1.7-2 Hz. At y_start = -0.05 m
 * their tangent stiffnesses are k0 = 47.5 kN/m (front) and 41.25 kN/m (rear), their static
 * forces Fs0 = -2375 N and -2062.5 N; the tyres are 200 kN/m, the wheels 50 kg. With these start
 * values the linearized body modes are a front-axle bounce at 1.71 Hz and a rear-axle bounce at
 * 1.76 Hz (heave and pitch combine into axle modes: the dynamic index I_pitch / (m_body a b) is
 * 1.02) and roll at 2.04 Hz, damping ratios 0.27, 0.29 and 0.32; the four wheel-hop modes
 * (left/right anti-phase, rear, front, warp) lie at 10.64-11.05 Hz, damping ratios 0.42-0.48.
 *
 * Integration: fixed-step RK4 with nSubSteps sub-steps per communication step, the inputs held
 * over the step; the state is a plain struct, so the FMI wrappers save and restore it by copy.
 */
#include <math.h>
#include <string.h>

#include "model.h"

void fc_defaults(FullCar *s) {
    memset(s, 0, sizeof(*s));
    s->m_body = 1300.0;      /* kg: sprung mass */
    s->I_pitch = 1900.0;     /* kg m2: pitch inertia about the CG */
    s->I_roll = 550.0;       /* kg m2: roll inertia about the CG */
    s->a = 1.1;              /* m: CG to front axle (as the half car) */
    s->b = 1.3;              /* m: CG to rear axle */
    s->track = 1.5;          /* m: left to right corner */
    s->m_wheel = 50.0;       /* kg: each unsprung mass */
    s->c1_front = 7.0e4;     /* N/m  : k0 = dFs/dy(-0.05) = 47.5 kN/m, */
    s->c2_front = 9.0e5;     /* N/m2 : Fs(-0.05) = -2375 N */
    s->c3_front = 9.0e6;     /* N/m3 */
    s->c1_rear = 6.0e4;      /* N/m  : k0 = 41.25 kN/m, */
    s->c2_rear = 7.5e5;      /* N/m2 : Fs(-0.05) = -2062.5 N */
    s->c3_rear = 7.5e6;      /* N/m3 */
    s->d_front = 3000.0;     /* N s/m */
    s->d_rear = 2700.0;
    s->k_tyre = 2.0e5;       /* N/m */
    s->c_tyre = 100.0;       /* N s/m */
    s->y_start = -0.05;      /* m: static suspension displacement */
    s->nSubSteps = 2;
    s->linear = 0;
}

static double cubic(double c1, double c2, double c3, double y) { return ((c3 * y + c2) * y + c1) * y; }
static double slope(double c1, double c2, double c3, double y) { return (3.0 * c3 * y + 2.0 * c2) * y + c1; }

void fc_initialize(FullCar *s, double t0) {
    double y = s->y_start;
    int i;
    for (i = 0; i < FC_NX; i++) s->x[i] = 0.0;
    s->time = t0;
    s->Fs0[0] = cubic(s->c1_front, s->c2_front, s->c3_front, y);
    s->k0[0] = slope(s->c1_front, s->c2_front, s->c3_front, y);
    s->Fs0[1] = cubic(s->c1_rear, s->c2_rear, s->c3_rear, y);
    s->k0[1] = slope(s->c1_rear, s->c2_rear, s->c3_rear, y);
}

/* spring force of an axle (0 front, 1 rear) at suspension displacement y */
static double spring(const FullCar *s, int axle, double y) {
    if (s->linear) return s->Fs0[axle] + s->k0[axle] * (y - s->y_start);
    if (axle == 0) return cubic(s->c1_front, s->c2_front, s->c3_front, y);
    return cubic(s->c1_rear, s->c2_rear, s->c3_rear, y);
}

static double lever_x(const FullCar *s, int c) { return c < 2 ? s->a : -s->b; }
static double lever_l(const FullCar *s, int c) { return (c % 2 == 0 ? 0.5 : -0.5) * s->track; }

double fc_y(const FullCar *s, const double *x, int c) {
    return s->y_start + (x[0] + lever_x(s, c) * x[2] + lever_l(s, c) * x[4] - x[6 + 2 * c]);
}

void fc_derivative(const FullCar *s, const double *x, double *dx) {
    double P[4];  /* total upward force on the body at each corner */
    int c;
    for (c = 0; c < 4; c++) {
        int axle = c / 2;
        double y = fc_y(s, x, c);
        double v = x[1] + lever_x(s, c) * x[3] + lever_l(s, c) * x[5] - x[7 + 2 * c];
        double d = axle == 0 ? s->d_front : s->d_rear;
        /* corner force on the body (up), deviation from the static load */
        double S = -(spring(s, axle, y) - s->Fs0[axle]) - d * v;
        P[c] = S + s->F[c];
        dx[6 + 2 * c] = x[7 + 2 * c];
        dx[7 + 2 * c] = (-S - s->k_tyre * x[6 + 2 * c] - s->c_tyre * x[7 + 2 * c]) / s->m_wheel;
    }
    /* grouped by axle and side, so that equal left and right forces give exactly zero roll */
    dx[0] = x[1];
    dx[1] = ((P[FC_FL] + P[FC_FR]) + (P[FC_RL] + P[FC_RR])) / s->m_body;
    dx[2] = x[3];
    dx[3] = (s->a * (P[FC_FL] + P[FC_FR]) - s->b * (P[FC_RL] + P[FC_RR])) / s->I_pitch;
    dx[4] = x[5];
    dx[5] = 0.5 * s->track * ((P[FC_FL] - P[FC_FR]) + (P[FC_RL] - P[FC_RR])) / s->I_roll;
}

int fc_step(FullCar *s, double h) {
    double k1[FC_NX], k2[FC_NX], k3[FC_NX], k4[FC_NX], tmp[FC_NX], x[FC_NX];
    int n = s->nSubSteps, i, j;
    double dt;
    if (!(h > 0.0) || n < 1) return 2;
    dt = h / n;
    memcpy(x, s->x, sizeof(x));
    for (i = 0; i < n; i++) {
        fc_derivative(s, x, k1);
        for (j = 0; j < FC_NX; j++) tmp[j] = x[j] + 0.5 * dt * k1[j];
        fc_derivative(s, tmp, k2);
        for (j = 0; j < FC_NX; j++) tmp[j] = x[j] + 0.5 * dt * k2[j];
        fc_derivative(s, tmp, k3);
        for (j = 0; j < FC_NX; j++) tmp[j] = x[j] + dt * k3[j];
        fc_derivative(s, tmp, k4);
        for (j = 0; j < FC_NX; j++) x[j] = x[j] + dt / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j]);
    }
    s->time += h;
    for (j = 0; j < FC_NX; j++) {
        if (!isfinite(x[j])) return 1;
    }
    memcpy(s->x, x, sizeof(x));
    return 0;
}
