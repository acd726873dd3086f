#include <math.h>
#include "model.h"

void model_set_defaults(SuspensionModel *s) {
    s->m = 200.0;
    s->b = 3000.0;
    s->c1 = 9.5e4;
    s->c2 = 1.2e6;
    s->c3 = 1.2e7;
    s->F_static = -3250.0; /* = Fs(-0.05): zero drive keeps y at -0.05 m */
    s->y_start = -0.05;
    s->v_start = 0.0;
    s->nSubSteps = 2;
    s->linear = 0;
    s->F = 0.0;
    s->y = s->y_start;
    s->v = s->v_start;
    s->time = 0.0;
    s->Fs0 = 0.0;
    s->k0 = 0.0;
}

static double cubic_force(const SuspensionModel *s, double y) {
    return ((s->c3 * y + s->c2) * y + s->c1) * y;
}

void model_initialize(SuspensionModel *s, double start_time) {
    double y0 = s->y_start;
    s->y = s->y_start;
    s->v = s->v_start;
    s->time = start_time;
    s->Fs0 = cubic_force(s, y0);
    s->k0 = (3.0 * s->c3 * y0 + 2.0 * s->c2) * y0 + s->c1;
}

double model_spring_force(const SuspensionModel *s, double y) {
    if (s->linear) {
        return s->Fs0 + s->k0 * (y - s->y_start);
    }
    return cubic_force(s, y);
}

double model_acceleration(const SuspensionModel *s, double y, double v) {
    return (s->F_static + s->F - s->b * v - model_spring_force(s, y)) / s->m;
}

int model_do_step(SuspensionModel *s, double h) {
    int n = s->nSubSteps;
    int i;
    double dt, y, v;
    if (!(h > 0.0) || n < 1) {
        return 2;
    }
    dt = h / n;
    y = s->y;
    v = s->v;
    for (i = 0; i < n; i++) {
        double k1y = v;
        double k1v = model_acceleration(s, y, v);
        double k2y = v + 0.5 * dt * k1v;
        double k2v = model_acceleration(s, y + 0.5 * dt * k1y, k2y);
        double k3y = v + 0.5 * dt * k2v;
        double k3v = model_acceleration(s, y + 0.5 * dt * k2y, k3y);
        double k4y = v + dt * k3v;
        double k4v = model_acceleration(s, y + dt * k3y, k4y);
        y = y + dt / 6.0 * (k1y + 2.0 * k2y + 2.0 * k3y + k4y);
        v = v + dt / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
    }
    s->time += h;
    if (!isfinite(y) || !isfinite(v)) {
        return 1;
    }
    s->y = y;
    s->v = v;
    return 0;
}
