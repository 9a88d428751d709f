/* plant_step.h: the plant's RK4 step of h with the input held, in double, through CasADi's C of
 * codegen.sampled.plant_rk4 (the same operations as the Python reference). One definition for the
 * harness and the soak programs (the campaign's advances 8 runs a call: harness/compiled.py).
 *
 * Before including: NX and NU (the plant's sizes), the CasADi function's header, and PLANT_FN if
 * the function is not named rbsteer_plant_rk4. */
#ifndef RBSTEER_PLANT_STEP_H
#define RBSTEER_PLANT_STEP_H

#include <string.h>

#ifndef PLANT_FN
#define PLANT_FN rbsteer_plant_rk4
#endif
#define PLANT_CAT_(a, b) a##b
#define PLANT_CAT(a, b) PLANT_CAT_(a, b)
#define PLANT_SZ(what) PLANT_CAT(PLANT_FN, _SZ_##what)

static void plant_step(double x[NX], const double tau[NU], const double *pp, double h)
{
    const double *arg[PLANT_SZ(ARG) + 1];
    double *res[PLANT_SZ(RES) + 1];
    int iw[PLANT_SZ(IW) + 1];
    double w[PLANT_SZ(W) + 1];
    double next[NX];
    arg[0] = x;
    arg[1] = tau;
    arg[2] = pp;
    arg[3] = &h;
    res[0] = next;
    PLANT_FN(arg, res, iw, w, 0);
    memcpy(x, next, sizeof next);
}

#endif /* RBSTEER_PLANT_STEP_H */
