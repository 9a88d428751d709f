/* soak.c: a long closed-loop run of one adaptive design's generated C under measurement noise.
 *
 * Built by harness/soak.py like harness.c: -DRBS=<prefix> -DRBS_UP=<PREFIX> -DRBS_HEADER="<prefix>.h"
 * -DRBS_NPP=<plant parameters>, linked with the plant's RK4 step (rbsteer_plant_rk4.c).
 * Usage: soak STEPS DT NOISE REPORTS SEED. The plant (true inertia, the controller's default)
 * evolves from x = (0.5, 0.5, 0.5); the controller sees x plus Gaussian noise of standard
 * deviation NOISE (rad/s) on each component. REPORTS times it prints, with %.17g:
 * step, t, x1, x2, x3, and the controller states.
 */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include RBS_HEADER
#include "preamble.h"
#include "rbsteer_plant_rk4.h"

#define NPP RBS_NPP

static uint64_t rng_state;

static double uniform01(void) /* xorshift64*, (0, 1) */
{
    rng_state ^= rng_state >> 12;
    rng_state ^= rng_state << 25;
    rng_state ^= rng_state >> 27;
    return ((double)((rng_state * 2685821657736338717ULL) >> 11) + 0.5) / 9007199254740992.0;
}

static double gauss(void) /* Box-Muller */
{
    double u = uniform01(), v = uniform01();
    return sqrt(-2.0 * log(u)) * cos(6.283185307179586 * v);
}

#include "plant_step.h"

int main(int argc, char **argv)
{
    FN(_params) p;
    FN(_state) s;
    double x[NX], pp[NPP], dt, noise;
    long long steps, reports, k, every;
    int i, bad = 0;
    if (argc != 6) {
        fprintf(stderr, "usage: soak STEPS DT NOISE REPORTS SEED\n");
        return 2;
    }
    steps = atoll(argv[1]);
    dt = atof(argv[2]);
    noise = atof(argv[3]);
    reports = atoll(argv[4]);
    rng_state = (uint64_t)atoll(argv[5]) * 0x9E3779B97F4A7C15ULL + 1u;
    FN(_params_default)(&p);
    FN(_init)(&s);
    pp[0] = (double)p.j1;
    pp[1] = (double)p.j2;
    pp[2] = (double)p.j3;
    for (i = 0; i < NX; i++)
        x[i] = 0.5;
    every = reports > 0 ? steps / reports : steps + 1;
    for (k = 1; k <= steps; k++) {
        rbsteer_real xm[NX], tau[NU];
        double t_d[NU];
        for (i = 0; i < NX; i++)
            xm[i] = (rbsteer_real)(x[i] + noise * gauss());
        if (FN(_step)(&s, &p, xm, (rbsteer_real)dt, tau) != RBSTEER_OK)
            bad++;
        for (i = 0; i < NU; i++)
            t_d[i] = (double)tau[i];
        plant_step(x, t_d, pp, dt);
        if (every > 0 && k % every == 0) {
            printf("%lld %.17g %.17g %.17g %.17g", k, (double)k * dt, x[0], x[1], x[2]);
            for (i = 0; i < NXI; i++)
                printf(" %.17g", (double)s.xi[i]);
            printf(" %d\n", bad);
        }
    }
    return 0;
}
