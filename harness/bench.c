/* bench.c: the cost of one controller step, four ways, for one design and method.
 *
 * Built per design and method by `rbsteer bench` (harness/bench.py) with
 *   -DRBS=<prefix> -DRBS_UP=<PREFIX> -DRBS_HEADER="<prefix>.h" -DRBS_CASADI_HEADER="<prefix>_casadi.h"
 *   -DSYMPY_FN=<sympy function> -DREF_FN=<reference function>
 *
 *   (a) the generated public API step (input checks, then CasADi's code, state in place)
 *   (b) the raw CasADi function underneath it
 *   (c) the same laws printed by SymPy's C code generator with common-subexpression elimination
 *   (d) the hand-written reference of harness/reference.c
 *
 *   bench check            (a), (c), (d) against (b) on every input set; "N passed, N failed"
 *   bench time CALLS RUNS  nanoseconds per call, each run CALLS calls, inputs cycling over 256 sets
 *   bench count IMPL CALLS CALLS calls of one implementation (a-d), for callgrind
 */
#define _POSIX_C_SOURCE 199309L /* clock_gettime under -std=c99 */
#include RBS_HEADER
#include "preamble.h"
#include RBS_CASADI_HEADER
#include "reference.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#define XS (NXI > 0 ? NXI : 1)
#define NSET 256
#define CASADI_STEP FN(_casadi_step)
#define SZ(what) CAT(RBS, _casadi_step_SZ_##what) /* CASADI_STEP is a macro: its link name carries the precision */

#if NXI > 0
void SYMPY_FN(double *x, double *xi, double *p, double dt, double *tau, double *xi_next);
#else
void SYMPY_FN(double *x, double *p, double *tau);
#endif

static double X[NSET][NX], XI[NSET][XS], P[NP], DT = 1e-3;
static volatile double sink;
static FN(_state) S;
static FN(_params) PP;

static double uniform(unsigned long *seed)
{
    *seed = *seed * 6364136223846793005UL + 1442695040888963407UL;
    return (double)(*seed >> 11) / 9007199254740992.0;
}

static void fill(void)
{
    unsigned long seed = 2017;
    int k, i = 0;
    for (k = 0; k < NSET; ++k) {
        for (i = 0; i < NX; ++i) X[k][i] = (0.05 + uniform(&seed)) * (uniform(&seed) < 0.5 ? -1 : 1);
        for (i = 0; i < XS; ++i) XI[k][i] = 0.2 * (uniform(&seed) - 0.5);
    }
    FN(_params_default)(&PP);
    i = 0;
#define GET(name) P[i++] = PP.name;
    M(_PARAM_FIELDS)(GET)
#undef GET
}

typedef void (*impl_fn)(int k, double *tau, double *xi_next);

static void impl_a(int k, double *tau, double *xi_next)
{
    memcpy(S.xi, XI[k], sizeof S.xi);
    FN(_step)(&S, &PP, X[k], DT, tau);
    (void)xi_next; /* the API advances the state in place: S.xi */
}

static void impl_b(int k, double *tau, double *xi_next)
{
    const double *arg[SZ(ARG)];
    double *res[SZ(RES)];
    int iw[SZ(IW) + 1];
    double w[SZ(W) + 1];
    arg[0] = X[k];
    arg[1] = XI[k];
    arg[2] = P;
    arg[3] = &DT;
    res[0] = tau;
    res[1] = xi_next;
    CASADI_STEP(arg, res, iw, w, 0);
}

static void impl_c(int k, double *tau, double *xi_next)
{
#if NXI > 0
    SYMPY_FN(X[k], XI[k], P, DT, tau, xi_next);
#else
    (void)xi_next;
    SYMPY_FN(X[k], P, tau);
#endif
}

static void impl_d(int k, double *tau, double *xi_next)
{
    REF_FN(X[k], XI[k], P, DT, tau, xi_next);
}

static const impl_fn IMPLS[4] = {impl_a, impl_b, impl_c, impl_d};

static void outputs(int which, int k, double out[NU + XS])
{
    double tau[NU], xn[XS];
    memset(xn, 0, sizeof xn);
    IMPLS[which](k, tau, xn);
    memcpy(out, tau, sizeof tau);
    memcpy(out + NU, which == 0 ? S.xi : xn, NXI * sizeof(double));
}

static int check(void)
{
    /* (a) runs CasADi's code: bit-identical to (b). (c) and (d) order the operations
     * differently: 1e-12 relative to max(1, |b|) (inputs are of order 1). */
    const double tol[4] = {0.0, 0.0, 1e-12, 1e-12};
    long passed = 0, failed = 0;
    double worst[4] = {0, 0, 0, 0};
    int k, i, which;
    for (k = 0; k < NSET; ++k) {
        double ref[NU + XS], got[NU + XS];
        outputs(1, k, ref);
        for (which = 0; which < 4; ++which) {
            int ok = 1;
            if (which == 1) continue;
            outputs(which, k, got);
            for (i = 0; i < NU + NXI; ++i) {
                double err = fabs(got[i] - ref[i]) / fmax(1.0, fabs(ref[i]));
                if (err > worst[which]) worst[which] = err;
                if (!(err <= tol[which])) ok = 0;
            }
            if (ok) passed++; else failed++;
        }
    }
    printf("check against (b): (a) worst %.3g, (c) worst %.3g, (d) worst %.3g relative to max(1, |b|)\n",
           worst[0], worst[2], worst[3]);
    printf("%ld passed, %ld failed\n", passed, failed);
    return failed ? 1 : 0;
}

static double now_ns(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec * 1e9 + (double)t.tv_nsec;
}

static void run(impl_fn f, long calls)
{
    double tau[NU], xn[XS];
    long i;
    xn[0] = 0;
    for (i = 0; i < calls; ++i) {
        f((int)(i & (NSET - 1)), tau, xn);
        sink += tau[0] + xn[0];
    }
}

static int cmp(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

int main(int argc, char **argv)
{
    fill();
    if (argc == 2 && strcmp(argv[1], "check") == 0) {
        return check();
    }
    if (argc == 4 && strcmp(argv[1], "time") == 0) {
        long calls = atol(argv[2]);
        int runs = atoi(argv[3]), r, which;
        double t[64];
        if (calls < 1 || runs < 1 || runs > 64) return 2;
        for (which = 0; which < 4; ++which) {
            run(IMPLS[which], calls / 10 + 1); /* warm up */
            for (r = 0; r < runs; ++r) {
                double t0 = now_ns();
                run(IMPLS[which], calls);
                t[r] = (now_ns() - t0) / (double)calls;
            }
            printf("time %c", 'a' + which);
            for (r = 0; r < runs; ++r) printf(" %.4f", t[r]);
            qsort(t, (size_t)runs, sizeof t[0], cmp);
            printf(" median %.4f\n", runs % 2 ? t[runs / 2] : 0.5 * (t[runs / 2 - 1] + t[runs / 2]));
        }
        return 0;
    }
    if (argc == 4 && strcmp(argv[1], "count") == 0 && argv[2][0] >= 'a' && argv[2][0] <= 'd') {
        run(IMPLS[argv[2][0] - 'a'], atol(argv[3]));
        return 0;
    }
    fprintf(stderr, "usage: %s check | time CALLS RUNS | count a|b|c|d CALLS\n", argv[0]);
    return 2;
}
