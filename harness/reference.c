/* reference.c: hand-written C of each built-in law, an implementation independent of the generator.
 *
 * Written from the designs' equations (the docstrings in design/library and the paper), not
 * from generated code. Used by `rbsteer bench` as row (d) and by the tests, which compare
 * it with the generated C. Double precision, no input checks: the bare arithmetic.
 *
 * Every step: tau from the control law at (x, xi); xi advanced over dt with x held.
 * p = (j1, j2, j3, gains...). x-only subexpressions are computed once per step.
 */
#include "reference.h"

#include <math.h>

/* ---- paper-known, eqs. (3)-(12): xi = (eta, theta_tilde) ---- */

typedef struct {
    double J12x1x2, x1, s; /* s = x1 + x2 (= z1 without eta) */
    double x3;
} known_pre;

static void known_rate(const known_pre *q, const double xi[2], double out[2])
{
    double z1 = q->s;
    double z2 = q->x3 + 2.0 * z1 + xi[0];
    out[0] = -q->J12x1x2 - 3.0 * z2 + z1 + 2.0 * q->x1;
    out[1] = -z1 - 2.0 * z2 - xi[1];
}

static void known_setup(const double x[3], const double p[], double tau[2], const double xi[2], known_pre *q)
{
    double J23 = (p[1] - p[2]) / p[0], J31 = (p[2] - p[0]) / p[1], J12 = (p[0] - p[1]) / p[2];
    tau[0] = p[0] * (x[1] - J23 * x[1] * x[2]);
    tau[1] = p[1] * (x[2] - J31 * x[0] * x[2] + xi[0] + xi[1]);
    q->J12x1x2 = J12 * x[0] * x[1];
    q->x1 = x[0];
    q->s = x[0] + x[1];
    q->x3 = x[2];
}

/* ---- paper-adaptive, eqs. (13)-(22): xi = (eta, theta_tilde, J23_hat, J31_hat, J12_hat) ---- */

typedef struct {
    double x1, x2, x3, x1x2, x2x3, x1x3, s;
} adaptive_pre;

static void adaptive_rate(const adaptive_pre *q, const double xi[5], double out[5])
{
    double z1 = q->s;
    double z2 = q->x3 + 2.0 * z1 + xi[0];
    out[0] = -xi[4] * q->x1x2 - 3.0 * z2 + z1 + 2.0 * q->x1;
    out[1] = -z1 - 2.0 * z2 - xi[1];
    out[2] = q->x2x3 * (q->x1 + z1 + 2.0 * z2);
    out[3] = q->x1x3 * (z1 + 2.0 * z2);
    out[4] = z2 * q->x1x2;
}

static void adaptive_setup(const double x[3], const double p[], double tau[2], const double xi[5],
                           adaptive_pre *q)
{
    q->x1 = x[0];
    q->x2 = x[1];
    q->x3 = x[2];
    q->x1x2 = x[0] * x[1];
    q->x2x3 = x[1] * x[2];
    q->x1x3 = x[0] * x[2];
    q->s = x[0] + x[1];
    tau[0] = p[0] * (x[1] - xi[2] * q->x2x3);
    tau[1] = p[1] * (x[2] - xi[3] * q->x1x3 + xi[0] + xi[1]);
}

/* ---- the fixed-step updates, x held ---- */

#define RK4(N, RATE, Q)                                                           \
    do {                                                                          \
        double k1[N], k2[N], k3[N], k4[N], y[N];                                  \
        int i;                                                                    \
        RATE(Q, xi, k1);                                                          \
        for (i = 0; i < N; ++i) y[i] = xi[i] + 0.5 * dt * k1[i];                  \
        RATE(Q, y, k2);                                                           \
        for (i = 0; i < N; ++i) y[i] = xi[i] + 0.5 * dt * k2[i];                  \
        RATE(Q, y, k3);                                                           \
        for (i = 0; i < N; ++i) y[i] = xi[i] + dt * k3[i];                        \
        RATE(Q, y, k4);                                                           \
        for (i = 0; i < N; ++i)                                                   \
            xi_next[i] = xi[i] + dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]); \
    } while (0)

#define EULER(N, RATE, Q)                                                         \
    do {                                                                          \
        double k1[N];                                                             \
        int i;                                                                    \
        RATE(Q, xi, k1);                                                          \
        for (i = 0; i < N; ++i) xi_next[i] = xi[i] + dt * k1[i];                  \
    } while (0)

void ref_rbs_paper_known_step_rk4(const double *x, const double *xi, const double *p, double dt, double *tau,
                                  double *xi_next)
{
    known_pre q;
    known_setup(x, p, tau, xi, &q);
    RK4(2, known_rate, &q);
}

void ref_rbs_paper_known_step_euler(const double *x, const double *xi, const double *p, double dt, double *tau,
                                    double *xi_next)
{
    known_pre q;
    known_setup(x, p, tau, xi, &q);
    EULER(2, known_rate, &q);
}

void ref_rbs_paper_adaptive_step_rk4(const double *x, const double *xi, const double *p, double dt, double *tau,
                                     double *xi_next)
{
    adaptive_pre q;
    adaptive_setup(x, p, tau, xi, &q);
    RK4(5, adaptive_rate, &q);
}

void ref_rbs_paper_adaptive_step_euler(const double *x, const double *xi, const double *p, double dt,
                                       double *tau, double *xi_next)
{
    adaptive_pre q;
    adaptive_setup(x, p, tau, xi, &q);
    EULER(5, adaptive_rate, &q);
}

/* ---- smooth-steering: no controller state; the step is the control law ---- */

static void smooth_tau(const double *x, const double *p, double *tau)
{
    double J23 = (p[1] - p[2]) / p[0], J31 = (p[2] - p[0]) / p[1], J12 = (p[0] - p[1]) / p[2];
    double k = p[3], c1 = p[4], c2 = p[5];
    double x3sq = x[2] * x[2];
    double e1 = x[0] - x[2];
    double e2 = x[1] + k / J12 * x3sq;
    double x1x3 = x[0] * x[2];
    tau[0] = p[0] * (-J23 * x[1] * x[2] + J12 * x[0] * x[1] - c1 * e1 + k * x3sq * x[2]);
    tau[1] = p[1] * (-J31 * x1x3 - 2.0 * k * x1x3 * x[1] - c2 * e2 - J12 * x1x3);
}

void ref_rbs_smooth_steering_step_rk4(const double *x, const double *xi, const double *p, double dt,
                                      double *tau, double *xi_next)
{
    (void)xi;
    (void)dt;
    (void)xi_next;
    smooth_tau(x, p, tau);
}

void ref_rbs_smooth_steering_step_euler(const double *x, const double *xi, const double *p, double dt,
                                        double *tau, double *xi_next)
{
    (void)xi;
    (void)dt;
    (void)xi_next;
    smooth_tau(x, p, tau);
}

/* ---- fast-steering: no controller state; r = (x3^2 + eps^2)^(1/6) by cbrt and sqrt ---- */

static void fast_tau(const double *x, const double *p, double *tau)
{
    double J23 = (p[1] - p[2]) / p[0], J31 = (p[2] - p[0]) / p[1], J12 = (p[0] - p[1]) / p[2];
    double a = p[3], b = p[4], c = p[5], eps = p[6];
    double x1 = x[0], x2 = x[1], x3 = x[2];
    double w = x3 * x3 + eps * eps;
    double r = sqrt(cbrt(w)), r2 = r * r;
    double alpha = a * (r - cbrt(eps));
    double beta = -(b / J12) * x3 / r2;
    double dalpha = a * x3 * r / (3.0 * w);
    double dbeta = -(b / J12) * (1.0 - 2.0 * x3 * x3 / (3.0 * w)) / r2;
    double x3_dot = J12 * x1 * x2;
    double e1_dot = -(c / r) * (x1 - alpha) - J12 * x3 * beta;
    double e2_dot = -(c / r) * (x2 - beta) - J12 * x3 * x1;
    tau[0] = p[0] * (e1_dot + dalpha * x3_dot - J23 * x2 * x3);
    tau[1] = p[1] * (e2_dot + dbeta * x3_dot - J31 * x1 * x3);
}

void ref_rbs_fast_steering_step_rk4(const double *x, const double *xi, const double *p, double dt,
                                    double *tau, double *xi_next)
{
    (void)xi;
    (void)dt;
    (void)xi_next;
    fast_tau(x, p, tau);
}

void ref_rbs_fast_steering_step_euler(const double *x, const double *xi, const double *p, double dt,
                                      double *tau, double *xi_next)
{
    (void)xi;
    (void)dt;
    (void)xi_next;
    fast_tau(x, p, tau);
}
