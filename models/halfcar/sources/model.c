#include <math.h>
#include <string.h>

#include "model.h"

void hc_defaults(HalfCar *s) {
    memset(s, 0, sizeof(*s));
    s->m_body = 600.0;     /* kg: half of the sprung mass of a car */
    s->I_body = 700.0;     /* kg m2: pitch inertia of that half */
    s->a = 1.1;            /* m: CG to front axle */
    s->b = 1.3;            /* m: CG to rear axle */
    s->m_wheel = 40.0;     /* kg: each unsprung mass */
    s->c1 = 1.9e5;         /* N/m   : twice the paper's spring per corner, */
    s->c2 = 2.4e6;         /* N/m2  : so k_J = dFs/dy(-0.05) = 1.3e5 N/m */
    s->c3 = 2.4e7;         /* N/m3 */
    s->d_front = 5000.0;   /* N s/m */
    s->d_rear = 5000.0;
    s->k_tyre = 2.5e5;     /* N/m */
    s->c_tyre = 100.0;     /* N s/m */
    s->y_start = -0.05;    /* m: static suspension displacement */
    s->nSubSteps = 2;
    s->linear = 0;
}

void hc_initialize(HalfCar *s, double t0) {
    double y = s->y_start;
    int i;
    for (i = 0; i < HC_NX; i++) s->x[i] = 0.0;
    s->time = t0;
    s->Fs0 = ((s->c3 * y + s->c2) * y + s->c1) * y;
    s->k0 = (3.0 * s->c3 * y + 2.0 * s->c2) * y + s->c1;
}

static double spring(const HalfCar *s, double y) {
    if (s->linear) return s->Fs0 + s->k0 * (y - s->y_start);
    return ((s->c3 * y + s->c2) * y + s->c1) * y;
}

double hc_y_front(const HalfCar *s, const double *x) { return s->y_start + (x[0] + s->a * x[2] - x[4]); }
double hc_y_rear(const HalfCar *s, const double *x) { return s->y_start + (x[0] - s->b * x[2] - x[6]); }

void hc_derivative(const HalfCar *s, const double *x, double *dx) {
    double yf = hc_y_front(s, x), yr = hc_y_rear(s, x);
    double vf = x[1] + s->a * x[3] - x[5];
    double vr = x[1] - s->b * x[3] - x[7];
    /* corner forces on the body (up), deviations from the static load */
    double Sf = -(spring(s, yf) - s->Fs0) - s->d_front * vf;
    double Sr = -(spring(s, yr) - s->Fs0) - s->d_rear * vr;
    dx[0] = x[1];
    dx[1] = (Sf + Sr + s->F_front + s->F_rear) / s->m_body;
    dx[2] = x[3];
    dx[3] = (s->a * (Sf + s->F_front) - s->b * (Sr + s->F_rear)) / s->I_body;
    dx[4] = x[5];
    dx[5] = (-Sf - s->k_tyre * x[4] - s->c_tyre * x[5]) / s->m_wheel;
    dx[6] = x[7];
    dx[7] = (-Sr - s->k_tyre * x[6] - s->c_tyre * x[7]) / s->m_wheel;
}

int hc_step(HalfCar *s, double h) {
    double k1[HC_NX], k2[HC_NX], k3[HC_NX], k4[HC_NX], tmp[HC_NX], x[HC_NX];
    int n = s->nSubSteps, i, j;
    double dt;
    if (!(h > 0.0) || n < 1) return 2;
    dt = h / n;
    memcpy(x, s->x, sizeof(x));
    for (i = 0; i < n; i++) {
        hc_derivative(s, x, k1);
        for (j = 0; j < HC_NX; j++) tmp[j] = x[j] + 0.5 * dt * k1[j];
        hc_derivative(s, tmp, k2);
        for (j = 0; j < HC_NX; j++) tmp[j] = x[j] + 0.5 * dt * k2[j];
        hc_derivative(s, tmp, k3);
        for (j = 0; j < HC_NX; j++) tmp[j] = x[j] + dt * k3[j];
        hc_derivative(s, tmp, k4);
        for (j = 0; j < HC_NX; j++) x[j] = x[j] + dt / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j]);
    }
    s->time += h;
    for (j = 0; j < HC_NX; j++) {
        if (!isfinite(x[j])) return 1;
    }
    memcpy(s->x, x, sizeof(x));
    return 0;
}
