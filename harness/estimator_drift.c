/* estimator_drift.c: an estimator over a long noisy run, to compare its float build's estimates with its double
 * build's (issue 18 §2: estimates that stay right over 1e7 steps in float).
 *
 * Built per estimator and precision by harness/estimator_drift.py with -DEST=<prefix> -DEST_UP=<PREFIX>
 * -DEST_HEADER="<prefix>.h" -DRBS_NPP=<plant parameters> [-DRBSTEER_REAL=float].
 *   estimator_drift STEPS DT SIGMA SEED GAIN AMPLITUDE W[NU] X0[NX] P[NP] PP[NPP]
 * The body (PP, the plant's RK4 in double) is driven by a law of its true state computed in double, so both
 * builds see the same inputs whatever they estimate: each actuated rate tracks AMPLITUDE sin(W_i t) with
 * tau_i = -GAIN (x_i - AMPLITUDE sin(W_i t)) (two frequencies, so the coupled rates keep moving and every
 * quantity stays observable). Each sample the estimator gets x + SIGMA n (n standard normal from
 * harness/noise.h, computed in double: the same numbers for both builds) and the torque applied over the last
 * sample. Prints "out <k> %.17g" for each output and "P <k> %.17g" for each covariance entry at the end, and
 * "codes <count>": the steps that did not return RBSTEER_OK.
 */
#include EST_HEADER
#include "noise.h"
#include "rbsteer_plant_rk4.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>

#define CAT_(a, b) a##b
#define CAT(a, b) CAT_(a, b)
#define EFN(name) CAT(EST, name)
#define NX CAT(EST_UP, _NX)
#define NU CAT(EST_UP, _NU)
#define NP CAT(EST_UP, _NP)
#define NZ CAT(EST_UP, _NZ)
#define NO CAT(EST_UP, _NO)
#define NPP RBS_NPP

#include "plant_step.h"

int main(int argc, char **argv)
{
    EFN(_state) st;
    EFN(_params) p;
    rbsteer_real pv[NP], y[NX], tau_r[NU], out[NO];
    double x[NX], pp[NPP], tau[NU], w[NU], dt, sigma, gain, amp;
    unsigned long long z;
    long steps, k, codes = 0;
    int i, a = 1;
    if (argc != 7 + NU + NX + NP + NPP) {
        fprintf(stderr, "usage: estimator_drift STEPS DT SIGMA SEED GAIN AMPLITUDE W[%d] X0[%d] P[%d] PP[%d]\n", NU, NX,
                NP, NPP);
        return 2;
    }
    steps = atol(argv[a++]);
    dt = atof(argv[a++]);
    sigma = atof(argv[a++]);
    z = strtoull(argv[a++], NULL, 10);
    gain = atof(argv[a++]);
    amp = atof(argv[a++]);
    for (i = 0; i < NU; ++i) {
        w[i] = atof(argv[a++]);
        tau[i] = 0.0;
    }
    for (i = 0; i < NX; ++i) {
        x[i] = atof(argv[a++]);
    }
    for (i = 0; i < NP; ++i) {
        pv[i] = (rbsteer_real)atof(argv[a++]);
    }
    for (i = 0; i < NPP; ++i) {
        pp[i] = atof(argv[a++]);
    }
    if (EFN(_params_set)(&p, pv) != RBSTEER_OK || EFN(_init)(&st) != RBSTEER_OK) {
        fprintf(stderr, "estimator_drift: parameters refused\n");
        return 2;
    }
    for (k = 0; k < steps; ++k) {
        double t = (double)k * dt;
        for (i = 0; i < NU; ++i) {
            tau[i] = -gain * (x[i] - amp * sin(w[i] * t));
            tau_r[i] = (rbsteer_real)tau[i];
        }
        plant_step(x, tau, pp, dt);
        for (i = 0; i < NX; ++i) {
            y[i] = (rbsteer_real)(x[i] + sigma * gaussian(&z));
        }
        codes += EFN(_step)(&st, &p, y, tau_r, (rbsteer_real)dt, out) != RBSTEER_OK;
    }
    for (i = 0; i < NO; ++i) {
        printf("out %d %.17g\n", i, (double)out[i]);
    }
    for (i = 0; i < NZ * NZ; ++i) {
        printf("P %d %.17g\n", i, (double)st.P[i]);
    }
    printf("codes %ld\n", codes);
    return 0;
}
