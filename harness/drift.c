/* drift.c: a long closed loop with measurement noise, to compare the float build's controller
 * states with the double build's (issue: estimates that really integrate in float).
 *
 * Built per design and precision by harness/drift.py with -DRBS=<prefix> -DRBS_UP=<PREFIX>
 * -DRBS_HEADER="<prefix>.h" -DRBS_NPP=<plant parameters> [-DRBSTEER_REAL=float].
 *   drift STEPS DT SIGMA SEED X0... XI0... P... PP...
 * The plant runs in double (CasADi's RK4, 4 sub-steps); each sample the controller sees
 * x + sigma n, n standard normal from a fixed xorshift64* sequence computed in double, so
 * both builds see the same noise. Prints "xi <k> %.17g" for each controller state at the end.
 */
#include RBS_HEADER
#include "preamble.h"
#include "rbsteer_plant_rk4.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>


static unsigned long long rng_state;

static double uniform(void)
{
    rng_state ^= rng_state >> 12;
    rng_state ^= rng_state << 25;
    rng_state ^= rng_state >> 27;
    return ((double)((rng_state * 2685821657736338717ULL) >> 11) + 0.5) / 9007199254740992.0;
}

static double normal(void)
{
    return sqrt(-2.0 * log(uniform())) * cos(6.283185307179586 * uniform());
}

int main(int argc, char **argv)
{
    FN(_state) st;
    FN(_params) p;
    rbsteer_real pv[NP], xr[NX], tau[NU];
    double x[NX], pp[RBS_NPP], dt, sigma, taud[NU], next[NX];
    long steps, k;
    int i, s, a = 1;
    if (argc != 5 + NX + NXI + NP + RBS_NPP) {
        fprintf(stderr, "usage: drift STEPS DT SIGMA SEED X0[%d] XI0[%d] P[%d] PP[%d]\n", NX, NXI, NP, RBS_NPP);
        return 2;
    }
    steps = atol(argv[a++]);
    dt = atof(argv[a++]);
    sigma = atof(argv[a++]);
    rng_state = strtoull(argv[a++], NULL, 10) | 1ULL;
    for (i = 0; i < NX; ++i) {
        x[i] = atof(argv[a++]);
    }
    FN(_init)(&st);
    for (i = 0; i < NXI; ++i) {
        st.xi[i] = (rbsteer_real)atof(argv[a++]);
    }
    for (i = 0; i < NP; ++i) {
        pv[i] = (rbsteer_real)atof(argv[a++]);
    }
    for (i = 0; i < RBS_NPP; ++i) {
        pp[i] = atof(argv[a++]);
    }
    if (FN(_params_set)(&p, pv) != RBSTEER_OK) {
        fprintf(stderr, "drift: parameters refused\n");
        return 2;
    }
    for (k = 0; k < steps; ++k) {
        for (i = 0; i < NX; ++i) {
            xr[i] = (rbsteer_real)(x[i] + sigma * normal());
        }
        if (FN(_step)(&st, &p, xr, (rbsteer_real)dt, tau) != RBSTEER_OK) {
            fprintf(stderr, "drift: step %ld failed\n", k);
            return 1;
        }
        for (i = 0; i < NU; ++i) {
            taud[i] = (double)tau[i];
        }
        for (s = 0; s < 4; ++s) {
            const double *arg[rbsteer_plant_rk4_SZ_ARG];
            double *res[rbsteer_plant_rk4_SZ_RES];
            int iw[rbsteer_plant_rk4_SZ_IW + 1];
            double w[rbsteer_plant_rk4_SZ_W + 1], h = dt / 4.0;
            arg[0] = x;
            arg[1] = taud;
            arg[2] = pp;
            arg[3] = &h;
            res[0] = next;
            rbsteer_plant_rk4(arg, res, iw, w, 0);
            memcpy(x, next, sizeof next);
        }
    }
    for (i = 0; i < NXI; ++i) {
        printf("xi %d %.17g\n", i, (double)st.xi[i]);
    }
    return 0;
}
