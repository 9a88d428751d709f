/* campaign.c: whole closed-loop runs in C for `rbsteer sweep` (harness/compiled.py), many runs a call.
 *
 * Built once per campaign (and once per Dask worker process) as a shared library with
 *   -DRBS=<prefix> -DRBS_UP=<PREFIX> -DRBS_HEADER="<prefix>.h" -DRBS_NPP=<plant parameters>
 * and linked with the design's generated C (double), rbsteer_campaign_plant.c (the plant over one sample,
 * CasADi's C of codegen.sampled.plant_rk4 with its sub-steps) and rbsteer_campaign_v.c (V at the true state).
 * Each sample is the scheme of codegen.sampled.delayed_sample_function: the controller's step on
 * the measurement (x from `delay` samples ago, plus noise), the torque clipped, the plant by RK4
 * over the sample, the torque held.
 */
#include RBS_HEADER
#include "rbsteer_campaign_v.h"
#include "rbsteer_campaign_plant.h"

#include <math.h>
#include <string.h>

#define CAT_(a, b) a##b
#define CAT(a, b) CAT_(a, b)
#define FN(name) CAT(RBS, name)
#define M(name) CAT(RBS_UP, name)

#define NX M(_NX)
#define NU M(_NU)
#define NXI M(_NXI)
#define NP M(_NP)
#define NPP_STORAGE (RBS_NPP > 0 ? RBS_NPP : 1)
#define NXI_STORAGE (NXI > 0 ? NXI : 1)
/* The longest measurement delay, in samples (the buffer is on the stack). */
#define RBSTEER_MAX_DELAY 1000

/* Results, in order, after x(T) and xi(T). */
enum { OUT_WORST_INC, OUT_LAST, OUT_PEAK, OUT_BAD_RC, OUT_EXTRA };

int rbsteer_campaign_outputs(void);
int rbsteer_campaign_max_delay(void);
int rbsteer_campaign_runs(long n, const double *x0, const double xi0[NXI_STORAGE], const double pv[NP],
                          const double *pp, double dt, long steps, const double bound[NU], long delay,
                          const double *noise, double sigma, double tol, double *out);

int rbsteer_campaign_outputs(void) { return NX + NXI + OUT_EXTRA; }

int rbsteer_campaign_max_delay(void) { return RBSTEER_MAX_DELAY; }

#define PLANT_FN rbsteer_campaign_plant
#include "plant_step.h"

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

/* One run from x0 on the true plant pp; noise: NX rows of `steps` standard normals (NULL: none), the
 * measurement of x_i at sample k being off by sigma noise[i steps + k]. Results as rbsteer_campaign_runs. */
static void run_one(const double x0[NX], const double xi0[NXI_STORAGE], const FN(_params) *p,
                    const double pp[NPP_STORAGE], double dt, long steps, const double bound[NU], long delay,
                    const double *noise, double sigma, double tol, double *out)
{
    double x[NX], ring[RBSTEER_MAX_DELAY * NX + 1], xi[NXI_STORAGE], seen[NX], taud[NU];
    double v, worst = -INFINITY, last, peak = 0, bad = 0;
    rbsteer_real xr[NX], tau[NU];
    FN(_state) st;
    long k, head = 0;
    int i;
    (void)FN(_init)(&st); /* RBSTEER_OK: st is not NULL */
    memcpy(x, x0, sizeof x);
    for (i = 0; i < NXI; ++i) {
        st.xi[i] = xi0[i];
        xi[i] = xi0[i];
    }
    if (NXI == 0) {
        xi[0] = 0;
    }
    for (k = 0; k < delay; ++k) {
        memcpy(ring + k * NX, x0, sizeof x);
    }
    v = lyapunov(x, xi);
    last = norm(x) >= tol ? 0 : -1;
    for (k = 0; k < steps; ++k) {
        const double *m = delay ? ring + head * NX : x;
        double v_next;
        for (i = 0; i < NX; ++i) {
            /* 0 + sigma z is NumPy's normal(0, sigma): the value rbsteer simulate adds */
            seen[i] = m[i] + (noise ? 0.0 + sigma * noise[i * steps + k] : 0.0);
            xr[i] = seen[i];
        }
        if (delay) {
            memcpy(ring + head * NX, x, sizeof x);
            head = (head + 1) % delay;
        }
        memset(tau, 0, sizeof tau);
        if (FN(_step)(&st, p, xr, dt, tau) != RBSTEER_OK) {
            memset(tau, 0, sizeof tau);
            bad += 1;
        }
        for (i = 0; i < NU; ++i) {
            taud[i] = fmin(fmax(tau[i], -bound[i]), bound[i]);
            peak = fmax(peak, fabs(taud[i]));
        }
        plant_step(x, taud, pp, dt);
        for (i = 0; i < NXI; ++i) {
            xi[i] = st.xi[i];
        }
        v_next = lyapunov(x, xi);
        worst = fmax(worst, (v_next - v) / fmax(1.0, v));
        v = v_next;
        if (norm(x) >= tol) {
            last = (double)(k + 1);
        }
    }
    for (i = 0; i < NX; ++i) {
        out[i] = x[i];
    }
    for (i = 0; i < NXI; ++i) {
        out[NX + i] = xi[i];
    }
    out[NX + NXI + OUT_WORST_INC] = worst;
    out[NX + NXI + OUT_LAST] = last;
    out[NX + NXI + OUT_PEAK] = peak;
    out[NX + NXI + OUT_BAD_RC] = bad;
}

/* n runs with the campaign's controller parameters pv, xi0, dt, bound, delay and tol: run j from
 * x0[j NX ...] on the true plant pp[j max(1, NPP) ...], its noise (when not NULL) from
 * noise[j NX steps ...]. Returns 0, or -1 on bad arguments.
 * out[j outputs ...] (outputs = rbsteer_campaign_outputs()): x(T), xi(T), the largest
 * (V_next - V) / max(1, V), the last sample with |x| >= tol (-1: none), the largest |tau| applied,
 * the number of steps that did not return RBSTEER_OK (their torque is 0). */
int rbsteer_campaign_runs(long n, const double *x0, const double xi0[NXI_STORAGE], const double pv[NP],
                          const double *pp, double dt, long steps, const double bound[NU], long delay,
                          const double *noise, double sigma, double tol, double *out)
{
    FN(_params) p;
    long j;
    if (n < 0 || delay < 0 || delay > RBSTEER_MAX_DELAY || steps < 0) {
        return -1;
    }
    if (FN(_params_set)(&p, pv) != RBSTEER_OK) {
        return -1;
    }
    for (j = 0; j < n; ++j) {
        run_one(x0 + j * NX, xi0, &p, pp + j * NPP_STORAGE, dt, steps, bound, delay,
                noise ? noise + j * NX * steps : NULL, sigma, tol, out + j * (NX + NXI + OUT_EXTRA));
    }
    return 0;
}
