/* harness.c: checks one generated rbsteer controller against vectors written by Python.
 *
 * Built per design by `rbsteer harness` (harness/build.py) with
 *   -DRBS=<prefix> -DRBS_UP=<PREFIX> -DRBS_HEADER="<prefix>.h" -DRBS_NPP=<plant parameters>
 *   [-DRBSTEER_REAL=float], and linked with rbsteer_plant_rk4.c: the plant's RK4 step,
 *   generated in double by CasADi from the design's Plant.
 *
 *   harness vectors FILE       mode 1: control, update, step and params_set against Python (the
 *                              code, the outputs, and every field params_set stores)
 *   harness closed-loop FILE   mode 2: the plant integrated here (its RK4, sub-steps) under the
 *                              generated controller, against Python's run of the same scheme
 *   harness vectors FILE dump  the same, and each record's outputs as hex bits ("= record rc ...")
 *   harness api                null pointers, defaults, and two controllers side by side
 *
 * Every comparison has an explicit tolerance (see tolerance()); the last line is
 * "N passed, N failed" and the exit status is 1 if anything failed.
 */
#include RBS_HEADER
#include "preamble.h"
#include "rbsteer_plant_rk4.h"

#include <float.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define NPP RBS_NPP /* plant parameters: the harness build passes the plant's count */
#define NPP_STORAGE (NPP > 0 ? NPP : 1) /* C99 has no empty arrays */
#define MAXV 64

typedef FN(_state) state_t;
typedef FN(_params) params_t;

/* Double: CasADi's virtual machine (Python) and the generated C run the same
 * operation sequence, each IEEE-754 operation correctly rounded, and -std=c99 keeps
 * GCC from contracting to FMA: the results should be bit-identical. We allow
 * DOUBLE_ULPS units in the last place of the expected value.
 * Float: 1e-5 relative to the double result; where the computation cancels (its
 * error scale, |f| evaluated on magnitudes, far exceeds |f|) the bound is
 * FLOAT_SCALE_EPS times that scale instead, and the element is counted as
 * ill-conditioned. */
#define DOUBLE_ULPS 4.0
#define FLOAT_REL 1e-5
#define FLOAT_SCALE_EPS (4.0 * (double)FLT_EPSILON)

static int is_float_build(void) { return sizeof(rbsteer_real) == sizeof(float); }

typedef struct {
    const char *name;
    double worst_abs, worst_rel, worst_ulps, worst_of_scale;
    long count;
} stat_t;

static long n_passed, n_failed, n_illcond;

static double ulp(double v)
{
    double a = fabs(v);
    if (!isfinite(a)) {
        return 0.0;
    }
    return nextafter(a, INFINITY) - a;
}

/* The tolerance for one element, with expected value e and error scale s. */
static double tolerance(double e, double s)
{
    if (!is_float_build()) {
        return DOUBLE_ULPS * ulp(e);
    }
    return fmax(FLOAT_REL * fabs(e), FLOAT_SCALE_EPS * s);
}

static int compare(stat_t *st, const rbsteer_real *got, const double *exp, const double *scale, int n)
{
    int i, ok = 1;
    for (i = 0; i < n; ++i) {
        double g = (double)got[i], e = exp[i];
        double err = fabs(g - e);
        double tol = tolerance(e, scale[i]);
        st->count++;
        if (err > st->worst_abs) {
            st->worst_abs = err;
        }
        if (e != 0.0 && err / fabs(e) > st->worst_rel) {
            st->worst_rel = err / fabs(e);
        }
        if (ulp(e) > 0 && err / ulp(e) > st->worst_ulps) {
            st->worst_ulps = err / ulp(e);
        }
        if (scale[i] > 0 && err / ((double)FLT_EPSILON * scale[i]) > st->worst_of_scale) {
            st->worst_of_scale = err / ((double)FLT_EPSILON * scale[i]);
        }
        /* the relative bound failed and the error-scale bound was needed */
        n_illcond += is_float_build() && err > FLOAT_REL * fabs(e) && err <= tol;
        if (!(err <= tol)) {
            ok = 0;
        }
    }
    return ok;
}

static int all_zero(const rbsteer_real *v, int n)
{
    int i;
    for (i = 0; i < n; ++i) {
        if (v[i] != 0) {
            return 0;
        }
    }
    return 1;
}

static void fill_params(params_t *p, const double *v)
{
    int i = 0;
#define SET_FIELD(name) p->name = (rbsteer_real)v[i++];
    M(_PARAM_FIELDS)(SET_FIELD)
#undef SET_FIELD
    (void)i;
}

/* Every field of p, in the X-macro's order, holds exactly the value v gives for it. */
static int params_equal(const params_t *p, const double *v)
{
    int i = 0, same = 1;
#define CMP_FIELD(name) same &= p->name == (rbsteer_real)v[i++];
    M(_PARAM_FIELDS)(CMP_FIELD)
#undef CMP_FIELD
    return same;
}

static void to_real(rbsteer_real *dst, const double *src, int n)
{
    int i;
    for (i = 0; i < n; ++i) {
        dst[i] = (rbsteer_real)src[i];
    }
}

static int read_block(FILE *f, double *v, int want)
{
    int n;
    if (fscanf(f, "%d", &n) != 1 || n != want || n > MAXV) {
        return 0;
    }
    return read_doubles(f, v, n);
}

static void report(const char *what, long line, const char *why)
{
    fprintf(stderr, "FAIL %s (record %ld): %s\n", what, line, why);
}

/* "= <record> <rc> <hex> ...": the outputs' bits, for a bit-for-bit comparison of two builds. */
static void dump(long record, int rc, const rbsteer_real *a, int na, const rbsteer_real *b, int nb)
{
    int i;
    size_t k;
    printf("= %ld %d", record, rc);
    for (i = 0; i < na + nb; ++i) {
        unsigned char bytes[sizeof(rbsteer_real)];
        memcpy(bytes, i < na ? &a[i] : &b[i - na], sizeof bytes);
        printf(" ");
        for (k = sizeof bytes; k-- > 0;) {
            printf("%02x", bytes[k]);
        }
    }
    printf("\n");
}

static int vectors(const char *path, int with_dump)
{
    FILE *f = fopen(path, "r");
    char kind[8];
    long record = 0;
    stat_t st[5] = {{"control.u", 0, 0, 0, 0, 0}, {"control.tau", 0, 0, 0, 0, 0},
                    {"update.xi_dot", 0, 0, 0, 0, 0}, {"step.tau", 0, 0, 0, 0, 0},
                    {"step.xi_next", 0, 0, 0, 0, 0}};
    int i;
    if (!f) {
        fprintf(stderr, "harness: cannot open %s\n", path);
        return 2;
    }
    while (fscanf(f, "%7s", kind) == 1) {
        int rc_exp, rc, ok = 1;
        double in[MAXV], out[MAXV], sc[MAXV];
        state_t s, before;
        params_t p;
        rbsteer_real x[NX], a[MAXV], b[MAXV];
        if (kind[0] == '#') {
            int c;
            while ((c = fgetc(f)) != '\n' && c != EOF) {
            }
            continue;
        }
        record++;
        if (fscanf(f, "%d", &rc_exp) != 1) {
            fprintf(stderr, "harness: malformed record %ld\n", record);
            return 2;
        }
        memset(&s, 0, sizeof s);
        if (kind[0] == 'P') {
            params_t q;
            if (!read_block(f, in, NP) || !read_block(f, out, NP) || !read_block(f, sc, NP)) {
                fprintf(stderr, "harness: malformed P record %ld\n", record);
                return 2;
            }
            FN(_params_default)(&p);
            q = p;
            rc = FN(_params_set)(&p, (to_real(a, in, NP), a));
            if (rc != rc_exp) {
                report("params_set", record, "return code");
                ok = 0;
            } else if (rc != RBSTEER_OK && memcmp(&p, &q, sizeof p) != 0) {
                report("params_set", record, "params changed on error");
                ok = 0;
            } else if (rc == RBSTEER_OK && !params_equal(&p, out)) {
                report("params_set", record, "a field does not hold the value given for it");
                ok = 0;
            }
        } else {
            int nin = NX + NXI + NP + (kind[0] == 'S');
            int nout = kind[0] == 'C' ? 2 * NU : kind[0] == 'U' ? NXI : NU + NXI;
            if (!read_block(f, in, nin) || !read_block(f, out, nout) || !read_block(f, sc, nout)) {
                fprintf(stderr, "harness: malformed %s record %ld\n", kind, record);
                return 2;
            }
            to_real(x, in, NX);
            to_real(s.xi, in + NX, NXI);
            fill_params(&p, in + NX + NXI);
            before = s;
            for (i = 0; i < MAXV; ++i) {
                a[i] = b[i] = (rbsteer_real)1; /* outputs must be overwritten */
            }
            if (kind[0] == 'C') {
                rc = FN(_control)(&s, &p, x, a, b);
                if (rc == rc_exp && rc == RBSTEER_OK) {
                    ok &= compare(&st[0], a, out, sc, NU);
                    ok &= compare(&st[1], b, out + NU, sc + NU, NU);
                } else if (rc == rc_exp && !(all_zero(a, NU) && all_zero(b, NU))) {
                    report("control", record, "outputs not zero on error");
                    ok = 0;
                }
            } else if (kind[0] == 'U') {
                rc = FN(_update)(&s, &p, x, a);
                if (rc == rc_exp && rc == RBSTEER_OK) {
                    ok &= compare(&st[2], a, out, sc, NXI);
                } else if (rc == rc_exp && !all_zero(a, NXI)) {
                    report("update", record, "outputs not zero on error");
                    ok = 0;
                }
            } else {
                rc = FN(_step)(&s, &p, x, (rbsteer_real)in[NX + NXI + NP], a);
                if (rc == rc_exp && rc == RBSTEER_OK) {
                    ok &= compare(&st[3], a, out, sc, NU);
                    ok &= compare(&st[4], s.xi, out + NU, sc + NU, NXI);
                } else if (rc == rc_exp) {
                    if (!all_zero(a, NU)) {
                        report("step", record, "torque not zero on error");
                        ok = 0;
                    }
                    if (memcmp(&s, &before, sizeof s) != 0) {
                        report("step", record, "state changed on error");
                        ok = 0;
                    }
                }
            }
            if (with_dump) {
                int nout_a = kind[0] == 'C' ? NU : kind[0] == 'U' ? NXI : NU;
                int nout_b = kind[0] == 'C' ? NU : kind[0] == 'U' ? 0 : NXI;
                dump(record, rc, a, nout_a, kind[0] == 'C' ? b : s.xi, nout_b);
            }
            if (rc != rc_exp) {
                char why[64];
                sprintf(why, "return code %d, expected %d", rc, rc_exp);
                report(kind, record, why);
                ok = 0;
            } else if (!ok) {
                report(kind, record, "outputs outside tolerance");
            }
        }
        if (ok) {
            n_passed++;
        } else {
            n_failed++;
        }
    }
    fclose(f);
    printf("mode vectors, %s build, %ld records\n", is_float_build() ? "float" : "double", record);
    for (i = 0; i < 5; ++i) {
        printf("  %-14s %6ld values  worst abs %.3g  worst rel %.3g  worst %.3g ulp", st[i].name,
               st[i].count, st[i].worst_abs, st[i].worst_rel, st[i].worst_ulps);
        if (is_float_build()) {
            printf("  worst %.3g FLT_EPSILON x scale", st[i].worst_of_scale);
        }
        printf("\n");
    }
    if (is_float_build()) {
        printf("  values outside 1e-5 relative, within %.0f FLT_EPSILON x error scale (cancellation): %ld\n",
               FLOAT_SCALE_EPS / (double)FLT_EPSILON, n_illcond);
    }
    return 0;
}

#include "plant_step.h"

static int closed_loop(const char *path)
{
    FILE *f = fopen(path, "r");
    double x[NX], xi0[MAXV], pv[MAXV], pp[NPP_STORAGE], setup[5], worst = 0, sample[MAXV];
    long steps, substeps, stride, k, s;
    double dt, tol;
    state_t st;
    params_t p;
    rbsteer_real pr[MAXV];
    if (!f) {
        fprintf(stderr, "harness: cannot open %s\n", path);
        return 2;
    }
    if (!read_block(f, x, NX) || !read_block(f, xi0, NXI) || !read_block(f, pv, NP) || !read_block(f, pp, NPP)
        || !read_block(f, setup, 5)) {
        fprintf(stderr, "harness: malformed closed-loop header\n");
        return 2;
    }
    dt = setup[0];
    steps = (long)setup[1];
    substeps = (long)setup[2];
    stride = (long)setup[3];
    tol = setup[4];
    memset(&st, 0, sizeof st);
    to_real(st.xi, xi0, NXI);
    if (NXI == 0) {
        st.xi[0] = 0;
    }
    to_real(pr, pv, NP);
    if (FN(_params_set)(&p, pr) != RBSTEER_OK) {
        fprintf(stderr, "harness: closed-loop parameters refused\n");
        return 2;
    }
    for (k = 0; k <= steps; ++k) {
        rbsteer_real xr[NX], tau[NU];
        double taud[NU];
        int i;
        if (k % stride == 0) {
            double err = 0;
            if (!read_block(f, sample, NX + NXI)) {
                fprintf(stderr, "harness: missing sample at step %ld\n", k);
                return 2;
            }
            for (i = 0; i < NX + NXI; ++i) {
                double got = i < NX ? x[i] : (double)st.xi[i - NX];
                double e = fabs(got - sample[i]) / fmax(1.0, fabs(sample[i]));
                err = fmax(err, e);
            }
            worst = fmax(worst, err);
            if (err <= tol) {
                n_passed++;
            } else {
                n_failed++;
                if (n_failed <= 5) {
                    fprintf(stderr, "FAIL closed-loop sample at t = %.6g s: error %.3g > %.3g\n", k * dt, err, tol);
                }
            }
        }
        if (k == steps) {
            break;
        }
        to_real(xr, x, NX);
        if (FN(_step)(&st, &p, xr, (rbsteer_real)dt, tau) != RBSTEER_OK) {
            fprintf(stderr, "FAIL closed-loop step %ld returned an error\n", k);
            n_failed++;
            break;
        }
        for (i = 0; i < NU; ++i) {
            taud[i] = (double)tau[i];
        }
        for (s = 0; s < substeps; ++s) {
            plant_step(x, taud, pp, dt / (double)substeps);
        }
    }
    fclose(f);
    printf("mode closed-loop, %s build, %ld steps of %.3g s, %ld RK4 sub-steps: worst relative error %.3g "
           "(tolerance %.3g)\n", is_float_build() ? "float" : "double", steps, dt, substeps, worst, tol);
    return 0;
}

static void expect(int cond, const char *what)
{
    if (cond) {
        n_passed++;
    } else {
        n_failed++;
        fprintf(stderr, "FAIL api: %s\n", what);
    }
}

static int api(void)
{
    state_t a, b, b0;
    params_t p;
    rbsteer_real x[NX], tau[NU], u[NU], xd[NXI > 0 ? NXI : 1];
    rbsteer_real dt = (rbsteer_real)1e-3, pv[NP] = {0};
    int k, i, zeroed;
    for (k = 0; k < NX; ++k) {
        x[k] = (rbsteer_real)(0.3 - 0.25 * k); /* a state with no symmetry */
    }
    expect(FN(_init)(0) == RBSTEER_ERR_NULL, "init(NULL)");
    expect(FN(_params_default)(0) == RBSTEER_ERR_NULL, "params_default(NULL)");
    expect(FN(_params_set)(0, pv) == RBSTEER_ERR_NULL, "params_set(NULL, values)");
    expect(FN(_params_set)(&p, 0) == RBSTEER_ERR_NULL, "params_set(params, NULL)");
    expect(FN(_params_default)(&p) == RBSTEER_OK, "params_default");
    k = 0;
#define GET_FIELD(name) pv[k++] = p.name;
    M(_PARAM_FIELDS)(GET_FIELD)
#undef GET_FIELD
    expect(FN(_params_set)(&p, pv) == RBSTEER_OK, "the default parameters pass params_set");
    expect(FN(_init)(&a) == RBSTEER_OK && FN(_init)(&b) == RBSTEER_OK, "init");
    for (i = 0; i < NU; ++i) {
        tau[i] = 1;
    }
    zeroed = FN(_step)(0, &p, x, dt, tau) == RBSTEER_ERR_NULL;
    for (i = 0; i < NU; ++i) {
        zeroed &= tau[i] == 0;
    }
    expect(zeroed, "step(NULL state) returns RBSTEER_ERR_NULL and zeroes tau");
    expect(FN(_step)(&a, 0, x, dt, tau) == RBSTEER_ERR_NULL, "step(NULL params)");
    expect(FN(_step)(&a, &p, 0, dt, tau) == RBSTEER_ERR_NULL, "step(NULL x)");
    expect(FN(_step)(&a, &p, x, dt, 0) == RBSTEER_ERR_NULL, "step(NULL tau)");
    expect(FN(_control)(&a, &p, x, 0, tau) == RBSTEER_ERR_NULL, "control(NULL u)");
    expect(FN(_control)(&a, &p, x, u, 0) == RBSTEER_ERR_NULL, "control(NULL tau)");
    expect(FN(_update)(&a, &p, 0, xd) == RBSTEER_ERR_NULL, "update(NULL x)");
    expect(FN(_update)(&a, &p, x, NXI > 0 ? 0 : xd) == (NXI > 0 ? RBSTEER_ERR_NULL : RBSTEER_OK),
           "update(NULL xi_dot) is an error only when NXI > 0");
    /* Two controllers side by side: stepping one leaves the other untouched. */
    b0 = b;
    for (k = 0; k < 100; ++k) {
        expect(FN(_step)(&a, &p, x, dt, tau) == RBSTEER_OK, "step");
    }
    expect(memcmp(&b, &b0, sizeof b) == 0, "a second controller is independent of the first");
    printf("mode api: null pointers, defaults, independent instances\n");
    return 0;
}

int main(int argc, char **argv)
{
    int rc;
    if (argc == 2 && strcmp(argv[1], "api") == 0) {
        rc = api();
    } else if (argc == 4 && strcmp(argv[1], "vectors") == 0 && strcmp(argv[3], "dump") == 0) {
        rc = vectors(argv[2], 1);
    } else if (argc == 3 && (strcmp(argv[1], "vectors") == 0 || strcmp(argv[1], "closed-loop") == 0)) {
        rc = strcmp(argv[1], "vectors") == 0 ? vectors(argv[2], 0) : closed_loop(argv[2]);
    } else {
        fprintf(stderr, "usage: %s vectors FILE [dump] | closed-loop FILE | api\n", argv[0]);
        return 2;
    }
    if (rc != 0) {
        return rc;
    }
    printf("%ld passed, %ld failed\n", n_passed, n_failed);
    return n_failed ? 1 : 0;
}
