/* estimator_harness.c: checks one generated rbsteer estimator against vectors written by Python.
 *
 * Built per design by harness/estimator.py with
 *   -DRBS=<prefix> -DRBS_UP=<PREFIX> -DRBS_HEADER="<prefix>.h" -DRBS_NPP=<plant parameters>
 *   [-DRBSTEER_REAL=float].
 *
 *   estimator_harness vectors FILE  step against CasADi's virtual machine, record by record: each
 *                                   record gives the state before, x, tau, dt and the parameters, and
 *                                   the expected code, outputs and state after
 *   estimator_harness api           null pointers, defaults, two estimators side by side
 *
 * Tolerances are explicit (the file's header line: |C - Python| <= abs max|Python| + rel |Python|
 * per array, see harness/estimator.py); the last line is "N passed, N failed" and the exit status
 * is 1 if anything failed.
 */
#include RBS_HEADER
#include "preamble.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define NZ M(_NZ)
#define NO M(_NO)

typedef FN(_state) state_t;
typedef FN(_params) params_t;

static long n_passed, n_failed;
static double worst_out, worst_z, worst_p;

static void fill_params(params_t *p, const double *v)
{
    int i = 0;
#define SET_FIELD(name) p->name = (rbsteer_real)v[i++];
    M(_PARAM_FIELDS)(SET_FIELD)
#undef SET_FIELD
    (void)i;
}

static void check(int ok, const char *what, long record)
{
    if (ok) {
        n_passed++;
    } else {
        n_failed++;
        fprintf(stderr, "FAIL %s (record %ld)\n", what, record);
    }
}

/* |got - exp| <= abs max|exp| + rel |exp| for every element; the worst error relative to max|exp| goes to *worst. */
static int close_all(const rbsteer_real *got, const double *exp, int n, double abs_tol, double rel_tol, double *worst)
{
    int i, ok = 1;
    double scale = 0.0;
    for (i = 0; i < n; ++i) {
        scale = fabs(exp[i]) > scale ? fabs(exp[i]) : scale;
    }
    for (i = 0; i < n; ++i) {
        double err = fabs((double)got[i] - exp[i]);
        if (scale > 0.0 && err / scale > *worst) {
            *worst = err / scale;
        }
        if (!(err <= abs_tol * scale + rel_tol * fabs(exp[i]))) {
            ok = 0;
        }
    }
    return ok;
}

static int all_zero(const rbsteer_real *v, int n)
{
    int i, ok = 1;
    for (i = 0; i < n; ++i) {
        ok &= v[i] == (rbsteer_real)0;
    }
    return ok;
}

static void to_real(rbsteer_real *out, const double *in, int n)
{
    int i;
    for (i = 0; i < n; ++i) {
        out[i] = (rbsteer_real)in[i];
    }
}

/* Header: "tol ABS REL" then records "R rc x[NX] tau[NU] dt p[NP] warm z[NZ] P[NZ*NZ] out[NO] z'[NZ] P'[NZ*NZ]". */
static int vectors(const char *path)
{
    FILE *f = fopen(path, "r");
    char tag[8];
    static double x[NX], tau[NU], dt, p[NP], z[NZ], P[NZ * NZ], out_e[NO], z_e[NZ], P_e[NZ * NZ], tol[2];
    long record = 0;
    if (f == NULL || fscanf(f, "%7s", tag) != 1 || strcmp(tag, "tol") != 0 || !read_doubles(f, tol, 2)) {
        fprintf(stderr, "cannot read %s\n", path);
        return 2;
    }
    while (fscanf(f, "%7s", tag) == 1 && strcmp(tag, "R") == 0) {
        int rc_e, warm, rc;
        state_t s, before;
        params_t prm;
        rbsteer_real xr[NX], taur[NU], out[NO];
        int ok = fscanf(f, "%d", &rc_e) == 1 && read_doubles(f, x, NX) && read_doubles(f, tau, NU) &&
                 read_doubles(f, &dt, 1) && read_doubles(f, p, NP) && fscanf(f, "%d", &warm) == 1 &&
                 read_doubles(f, z, NZ) && read_doubles(f, P, NZ * NZ) && read_doubles(f, out_e, NO) &&
                 read_doubles(f, z_e, NZ) && read_doubles(f, P_e, NZ * NZ);
        if (!ok) {
            fprintf(stderr, "malformed record %ld in %s\n", record, path);
            fclose(f);
            return 2;
        }
        record++;
        memset(&s, 0, sizeof s);
        to_real(s.z, z, NZ);
        to_real(s.P, P, NZ * NZ);
        s.warm = warm;
        before = s;
        to_real(xr, x, NX);
        to_real(taur, tau, NU);
        fill_params(&prm, p);
        rc = FN(_step)(&s, &prm, xr, taur, (rbsteer_real)dt, out);
        check(rc == rc_e, "return code", record);
        if (rc_e == RBSTEER_OK || rc_e == RBSTEER_ERR_PARAM) { /* params_set decides as step does */
            params_t set;
            rbsteer_real values[NP];
            to_real(values, p, NP);
            check(FN(_params_set)(&set, values) == (rc_e == RBSTEER_OK ? RBSTEER_OK : RBSTEER_ERR_PARAM),
                  "params_set's code", record);
        }
        if (rc_e == RBSTEER_OK && rc == RBSTEER_OK) {
            check(close_all(out, out_e, NO, tol[0], tol[1], &worst_out), "outputs", record);
            check(close_all(s.z, z_e, NZ, tol[0], tol[1], &worst_z), "next estimate", record);
            check(close_all(s.P, P_e, NZ * NZ, tol[0], tol[1], &worst_p), "next covariance", record);
            check(s.warm == 1, "warm after a step", record);
        } else {
            check(all_zero(out, NO), "outputs zero on error", record);
            check(memcmp(&s, &before, sizeof s) == 0, "state untouched on error", record);
        }
    }
    fclose(f);
    printf("worst error relative to each array's largest: outputs %.3g, estimate %.3g, covariance %.3g\n",
           worst_out, worst_z, worst_p);
    printf("%ld passed, %ld failed\n", n_passed, n_failed);
    return n_failed ? 1 : 0;
}

static int api(void)
{
    state_t a, b;
    params_t prm, bad;
    rbsteer_real x[NX] = {0}, tau[NU] = {0}, out[NO], values[NP];
    int i;
    check(FN(_init)(NULL) == RBSTEER_ERR_NULL, "init(NULL)", 0);
    check(FN(_params_default)(NULL) == RBSTEER_ERR_NULL, "params_default(NULL)", 0);
    check(FN(_params_default)(&prm) == RBSTEER_OK, "params_default", 0);
    check(FN(_params_set)(NULL, values) == RBSTEER_ERR_NULL, "params_set(NULL, v)", 0);
    check(FN(_params_set)(&prm, NULL) == RBSTEER_ERR_NULL, "params_set(p, NULL)", 0);
    i = 0;
#define GET_FIELD(name) values[i++] = prm.name;
    M(_PARAM_FIELDS)(GET_FIELD)
#undef GET_FIELD
    check(FN(_params_set)(&bad, values) == RBSTEER_OK, "params_set of the defaults", 0);
    check(memcmp(&bad, &prm, sizeof prm) == 0, "params_set of the defaults gives the defaults", 0);
    for (i = 0; i < NX; ++i) {
        x[i] = (rbsteer_real)0.5;
    }
    check(FN(_init)(&a) == RBSTEER_OK && FN(_init)(&b) == RBSTEER_OK, "init", 0);
    for (i = 0; i < NO; ++i) {
        out[i] = (rbsteer_real)1;
    }
    check(FN(_step)(NULL, &prm, x, tau, (rbsteer_real)1e-3, out) == RBSTEER_ERR_NULL && all_zero(out, NO),
          "step(NULL state) zeroes out", 0);
    check(FN(_step)(&a, NULL, x, tau, (rbsteer_real)1e-3, out) == RBSTEER_ERR_NULL, "step(NULL params)", 0);
    check(FN(_step)(&a, &prm, NULL, tau, (rbsteer_real)1e-3, out) == RBSTEER_ERR_NULL, "step(NULL x)", 0);
    check(FN(_step)(&a, &prm, x, NULL, (rbsteer_real)1e-3, out) == RBSTEER_ERR_NULL, "step(NULL tau)", 0);
    check(FN(_step)(&a, &prm, x, tau, (rbsteer_real)1e-3, NULL) == RBSTEER_ERR_NULL, "step(NULL out)", 0);
    check(a.warm == 0, "a null pointer leaves the state cold", 0);
    /* two estimators side by side: stepping one leaves the other as it was */
    check(FN(_step)(&a, &prm, x, tau, (rbsteer_real)1e-3, out) == RBSTEER_OK, "step", 0);
    tau[0] = (rbsteer_real)10;
    check(FN(_step)(&a, &prm, x, tau, (rbsteer_real)1e-3, out) == RBSTEER_OK, "warm step", 0);
    check(b.warm == 0 && all_zero(b.z, NZ), "the other estimator is untouched", 0);
    printf("%ld passed, %ld failed\n", n_passed, n_failed);
    return n_failed ? 1 : 0;
}

int main(int argc, char **argv)
{
    if (argc >= 3 && strcmp(argv[1], "vectors") == 0) {
        return vectors(argv[2]);
    }
    if (argc >= 2 && strcmp(argv[1], "api") == 0) {
        return api();
    }
    fprintf(stderr, "usage: %s vectors FILE | api\n", argv[0]);
    return 2;
}
