/* campaign.c: whole closed-loop runs in C for `rbsteer sweep` (harness/compiled.py), many runs a call.
 *
 * Built once per campaign (and once per Dask worker process) as a shared library with
 *   -DRBS=<prefix> -DRBS_UP=<PREFIX> -DRBS_HEADER="<prefix>.h" -DRBS_NPP=<plant parameters>
 * and linked with the design's generated C (double), rbsteer_campaign_plant.c (the plant over one sample,
 * codegen.sampled.plant_rk4 with its sub-steps: CasADi's algorithm of it, on several runs a call) and
 * rbsteer_campaign_v.c (V at the true state, CasADi's C).
 * Each sample is the scheme of codegen.sampled.delayed_sample_function: the controller's step on
 * the measurement (x from `delay` samples ago, plus noise), the torque clipped, the plant by RK4
 * over the sample, the torque held.
 *
 * The runs go in groups of WIDTH, in lockstep sample by sample, so that one plant call advances
 * them all (the plant is most of a sample's work, and a long chain of dependent operations: one run
 * alone leaves the processor waiting, several fill it, and the compiler vectorises across them).
 * Each run's arithmetic is its own and in the same order as alone, so a run's results do not depend
 * on its group.
 */
#include RBS_HEADER
#include "preamble.h"
#include "rbsteer_campaign_v.h"
#include "rbsteer_campaign_plant.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#define NPP_STORAGE (RBS_NPP > 0 ? RBS_NPP : 1)
#define NXI_STORAGE (NXI > 0 ? NXI : 1)
/* The longest measurement delay, in samples. */
#define RBSTEER_MAX_DELAY 1000
/* Runs advanced together (the plant function's width). */
#define WIDTH RBSTEER_CAMPAIGN_PLANT_WIDTH

/* Results, in order, after x(T) and xi(T). */
enum { OUT_WORST_INC, OUT_LAST, OUT_PEAK, OUT_BAD_RC, OUT_EXTRA };

int rbsteer_campaign_outputs(void);
int rbsteer_campaign_max_delay(void);
int rbsteer_campaign_runs(long n, const double *x0, const double xi0[NXI_STORAGE], const double pv[NP],
                          const double *pp, double dt, long steps, const double bound[NU], long delay,
                          const double *noise, double sigma, double tol, double *out);

int rbsteer_campaign_outputs(void) { return NX + NXI + OUT_EXTRA; }

int rbsteer_campaign_max_delay(void) { return RBSTEER_MAX_DELAY; }

static double lyapunov(const double x[NX], const double xi[NXI_STORAGE])
{
    const double *arg[rbsteer_campaign_v_SZ_ARG + 1];
    double *res[rbsteer_campaign_v_SZ_RES + 1];
    int iw[rbsteer_campaign_v_SZ_IW + 1];
    double w[rbsteer_campaign_v_SZ_W + 1];
    double v = 0;
    arg[0] = x;
    arg[1] = xi;
    res[0] = &v;
    rbsteer_campaign_v(arg, res, iw, w, 0);
    return v;
}

static double norm(const double x[NX])
{
    double s = 0;
    int i;
    for (i = 0; i < NX; ++i) {
        s += x[i] * x[i];
    }
    return sqrt(s);
}

/* One run's state between samples. */
typedef struct {
    double x[NX], xi[NXI_STORAGE];
    double v, worst, last, peak, bad;
    double *ring; /* delay * NX: the measurements still to come */
    const double *noise; /* NX rows of steps standard normals, or NULL */
    FN(_state) st;
} lane;

static void lane_start(lane *r, const double x0[NX], const double xi0[NXI_STORAGE], long delay, double *ring,
                       const double *noise, double tol)
{
    long k;
    int i;
    memcpy(r->x, x0, sizeof r->x);
    (void)FN(_init)(&r->st); /* RBSTEER_OK: the state is not NULL */
    for (i = 0; i < NXI; ++i) {
        r->st.xi[i] = xi0[i];
        r->xi[i] = xi0[i];
    }
    if (NXI == 0) {
        r->xi[0] = 0;
    }
    r->ring = ring;
    for (k = 0; k < delay; ++k) {
        memcpy(ring + k * NX, x0, sizeof r->x);
    }
    r->noise = noise;
    r->v = lyapunov(r->x, r->xi);
    r->worst = -INFINITY;
    r->last = norm(r->x) >= tol ? 0 : -1;
    r->peak = 0;
    r->bad = 0;
}

/* Sample k of a run up to the plant: the controller's step on the measurement, the torque clipped
 * into taud[i WIDTH] (i = 0..NU-1); head: where the delayed measurement is in the ring. */
static void lane_control(lane *r, const FN(_params) *p, long k, long steps, long head, long delay, double sigma,
                         double dt, const double bound[NU], double *taud)
{
    const double *m = delay ? r->ring + head * NX : r->x;
    rbsteer_real xr[NX], tau[NU];
    int i;
    for (i = 0; i < NX; ++i) {
        /* 0 + sigma z is NumPy's normal(0, sigma): the value rbsteer simulate adds */
        xr[i] = m[i] + (r->noise ? 0.0 + sigma * r->noise[i * steps + k] : 0.0);
    }
    if (delay) {
        memcpy(r->ring + head * NX, r->x, sizeof r->x);
    }
    memset(tau, 0, sizeof tau);
    if (FN(_step)(&r->st, p, xr, dt, tau) != RBSTEER_OK) {
        memset(tau, 0, sizeof tau);
        r->bad += 1;
    }
    for (i = 0; i < NU; ++i) {
        taud[i * WIDTH] = fmin(fmax(tau[i], -bound[i]), bound[i]);
        r->peak = fmax(r->peak, fabs(taud[i * WIDTH]));
    }
}

/* Sample k of a run after the plant (its x(t + dt) in xn[i WIDTH]): V's increase and |x| against tol. */
static void lane_after(lane *r, long k, const double *xn, double tol)
{
    double v_next;
    int i;
    for (i = 0; i < NX; ++i) {
        r->x[i] = xn[i * WIDTH];
    }
    for (i = 0; i < NXI; ++i) {
        r->xi[i] = r->st.xi[i];
    }
    v_next = lyapunov(r->x, r->xi);
    r->worst = fmax(r->worst, (v_next - r->v) / fmax(1.0, r->v));
    r->v = v_next;
    if (norm(r->x) >= tol) {
        r->last = (double)(k + 1);
    }
}

static void lane_end(const lane *r, double *out)
{
    int i;
    for (i = 0; i < NX; ++i) {
        out[i] = r->x[i];
    }
    for (i = 0; i < NXI; ++i) {
        out[NX + i] = r->xi[i];
    }
    out[NX + NXI + OUT_WORST_INC] = r->worst;
    out[NX + NXI + OUT_LAST] = r->last;
    out[NX + NXI + OUT_PEAK] = r->peak;
    out[NX + NXI + OUT_BAD_RC] = r->bad;
}

/* WIDTH runs (fewer: the group's last `width`) from sample 0 to `steps`, their plants in one call. */
static void group(lane *lanes, int width, const FN(_params) *p, const double *pp, double dt, long steps,
                  const double bound[NU], long delay, double sigma, double tol)
{
    double xs[NX * WIDTH], taus[NU * WIDTH], pps[NPP_STORAGE * WIDTH], dts[WIDTH], xn[NX * WIDTH];
    long k, head = 0;
    int i, l;
    /* lanes past `width` compute a copy of run 0, whose results are not read */
    memset(taus, 0, sizeof taus);
    for (l = 0; l < WIDTH; ++l) {
        for (i = 0; i < NPP_STORAGE; ++i) {
            pps[i * WIDTH + l] = pp[(l < width ? l : 0) * NPP_STORAGE + i];
        }
        dts[l] = dt;
    }
    for (k = 0; k < steps; ++k) {
        for (l = 0; l < WIDTH; ++l) {
            const lane *r = &lanes[l < width ? l : 0];
            if (l < width) {
                lane_control(&lanes[l], p, k, steps, head, delay, sigma, dt, bound, taus + l);
            }
            for (i = 0; i < NX; ++i) {
                xs[i * WIDTH + l] = r->x[i];
            }
        }
        rbsteer_campaign_plant(xs, taus, pps, dts, xn);
        for (l = 0; l < width; ++l) {
            lane_after(&lanes[l], k, xn + l, tol);
        }
        if (delay) {
            head = (head + 1) % delay;
        }
    }
}

/* n runs with the campaign's controller parameters pv, xi0, dt, bound, delay and tol: run j from
 * x0[j NX ...] on the true plant pp[j max(1, NPP) ...], its noise (when not NULL) from
 * noise[j NX steps ...]: NX rows of `steps` standard normals, the measurement of x_i at sample k
 * off by sigma noise[i steps + k]. Returns 0, or -1 on bad arguments or no memory for the delays.
 * out[j outputs ...] (outputs = rbsteer_campaign_outputs()): x(T), xi(T), the largest
 * (V_next - V) / max(1, V), the last sample with |x| >= tol (-1: none), the largest |tau| applied,
 * the number of steps that did not return RBSTEER_OK (their torque is 0). */
int rbsteer_campaign_runs(long n, const double *x0, const double xi0[NXI_STORAGE], const double pv[NP],
                          const double *pp, double dt, long steps, const double bound[NU], long delay,
                          const double *noise, double sigma, double tol, double *out)
{
    lane lanes[WIDTH];
    FN(_params) p;
    double *rings = NULL;
    long j;
    int l;
    if (n < 0 || delay < 0 || delay > RBSTEER_MAX_DELAY || steps < 0 || !x0 || !pp || !out) {
        return -1;
    }
    if (FN(_params_set)(&p, pv) != RBSTEER_OK) {
        return -1;
    }
    if (delay) {
        rings = malloc(sizeof(double) * (size_t)(WIDTH * delay * NX));
        if (!rings) {
            return -1;
        }
    }
    for (j = 0; j < n; j += WIDTH) {
        int width = n - j < WIDTH ? (int)(n - j) : WIDTH;
        for (l = 0; l < width; ++l) {
            lane_start(&lanes[l], x0 + (j + l) * NX, xi0, delay, rings ? rings + l * delay * NX : NULL,
                       noise ? noise + (j + l) * NX * steps : NULL, tol);
        }
        group(lanes, width, &p, pp + j * NPP_STORAGE, dt, steps, bound, delay, sigma, tol);
        for (l = 0; l < width; ++l) {
            lane_end(&lanes[l], out + (j + l) * (NX + NXI + OUT_EXTRA));
        }
    }
    free(rings);
    return 0;
}
