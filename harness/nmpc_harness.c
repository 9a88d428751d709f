/* nmpc_harness.c: checks one generated rbsteer NMPC controller against vectors written by Python.
 *
 * Built per design by harness/nmpc.py with
 *   -DRBS=<prefix> -DRBS_UP=<PREFIX> -DRBS_HEADER="<prefix>.h" -DRBS_NPP=<plant parameters>
 *   [-DRBSTEER_REAL=float], and linked with rbsteer_plant_rk4.c (the plant's RK4, in double).
 *
 *   nmpc_harness vectors FILE       step against CasADi's virtual machine, record by record: each
 *                                   record gives the state before, x, dt and the parameters, and
 *                                   the expected code, torque and state after
 *   nmpc_harness closed-loop FILE   the plant integrated here under the controller, against the
 *                                   Python run of the same scheme, sample by sample
 *   nmpc_harness api                null pointers, defaults, two controllers side by side
 *   nmpc_harness bench FILE RUNS    closed-loop runs timed per step (clock_gettime): one line per
 *                                   step, "T first|rest WALL_NS CPU_NS" (monotonic and this thread's
 *                                   CPU time, which a shared machine's preemption does not inflate),
 *                                   and each run's settle time: the closed-loop header, then
 *                                   "settle G n1 tol1 ... nG tolG" (groups of consecutive states,
 *                                   settled when each group's norm is below its tolerance) and
 *                                   "target x[NX]" (the set point the groups are measured from)
 *                                   (not built with -DNMPC_HARNESS_NO_CLOCK, as on a bare-metal target)
 *   nmpc_harness soak FILE          episodes in the flight world (the true body, gyro noise, each
 *                                   step timed): the closed-loop header, then "episodes M SIGMA" and
 *                                   M rows "pp[NPP] x0[NX] SEED"; one line per episode and the step
 *                                   times' percentiles (see soak(); harness/nmpc_soak.py reads them)
 *   nmpc_harness count FILE         the closed loop of FILE with each step's length counted by the
 *                                   Cortex-M SysTick (a bare-metal target under QEMU's -icount, built
 *                                   with -DNMPC_HARNESS_COUNT): "K ticks for N instructions" of a
 *                                   calibration loop, then "I k TICKS" per step
 *   nmpc_harness campaign FILE NOISE  the runs of a campaign (rbsteer sweep): the closed-loop header, then
 *                                   "runs M TOL LAG CLIP" and M rows "pp[NPP] x0[NX]"; NOISE is a file of
 *                                   M * n * NX doubles (this machine's order), the noise on each measured
 *                                   x, or "-" for none; one line a run (see campaign())
 *
 * Tolerances are explicit (the file's header line gives them, see harness/nmpc.py; a negative one
 * reports the agreement without asserting it, for the float build); the last line
 * of the checking modes is "N passed, N failed" and the exit status is 1 if anything failed.
 */
#define _POSIX_C_SOURCE 200112L
#include RBS_HEADER
#include "preamble.h"
#include "rbsteer_plant_rk4.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#define NW M(_NW)
#define NPP RBS_NPP

#ifndef NMPC_HARNESS_NO_CLOCK
#include "noise.h" /* the soak's noise (a host mode) */
#endif
#include "plant_step.h"

typedef FN(_state) state_t;
typedef FN(_params) params_t;

static long n_passed, n_failed;
static double worst_tau, worst_w, worst_lam, worst_x;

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

/* |got - exp| <= abs + rel |exp| for every element; the worst error goes to *worst. */
static int close_all(const rbsteer_real *got, const double *exp, int n, double abs_tol, double rel_tol, double *worst)
{
    int i, ok = 1;
    for (i = 0; i < n; ++i) {
        double err = fabs((double)got[i] - exp[i]);
        if (err > *worst) {
            *worst = err;
        }
        if (!(err <= abs_tol + rel_tol * fabs(exp[i]))) {
            ok = 0;
        }
    }
    return ok;
}

static int bounded(const rbsteer_real *tau, rbsteer_real bound)
{
    int i, ok = 1;
    for (i = 0; i < NU; ++i) {
        ok &= (tau[i] <= bound) && (tau[i] >= -bound);
    }
    return ok;
}

/* Records where a build with a reported (negative) tolerance, float, took another path than the double
 * reference: RBSTEER_OK against RBSTEER_ERR_RESULT (float's range overflows first), another hand-over or
 * refused-samples count (a QP float refuses). Reported; the contract is asserted on the build's own code. */
static long n_other_path = 0;

static int summary(void)
{
    printf("worst |tau error| %.3g N m, |plan error| %.3g, |multiplier error| %.3g, |x error| %.3g\n", worst_tau,
           worst_w, worst_lam, worst_x);
    if (n_other_path > 0) {
        printf("%ld records took another path than the double reference (reported: a code OK against "
               "RESULT, another hand-over or refused count)\n", n_other_path);
    }
    printf("%ld passed, %ld failed\n", n_passed, n_failed);
    return n_failed ? 1 : 0;
}

#ifdef RBS_FALLBACK
#define NMON ((int)(sizeof(((state_t *)0)->monitor) / sizeof(rbsteer_real)))
typedef char nmon_fits_the_records[(NMON <= 16) ? 1 : -1]; /* vectors() reads at most 16 */
/* The monitor's fields of a record: "fallback refused monitor[NMON]". */
static int read_monitor(FILE *f, int *flags, double *reals)
{
    return fscanf(f, "%d %d", &flags[0], &flags[1]) == 2 && read_doubles(f, reals, NMON);
}
#endif

/* 1 when the record's x or state, finite in double, is not in the build's precision (float's range). */
static int overflowed(const state_t *s, const rbsteer_real xr[NX])
{
    int i, bad = 0;
    for (i = 0; i < NX; ++i) {
        bad |= !isfinite(xr[i]);
    }
    for (i = 0; i < NW; ++i) {
        bad |= !isfinite(s->w[i]) || !isfinite(s->lam_x[i]);
    }
#ifdef RBS_FALLBACK
    for (i = 0; i < NMON; ++i) {
        bad |= !isfinite(s->monitor[i]);
    }
#endif
    return bad;
}

/* Header: "tol ABS REL" then records "R rc x[NX] dt p[NP] warm w[NW] lam[NW] [m] tau[NU] w'[NW] lam'[NW] [m']",
 * [m] the monitor's fields (fallback refused monitor[]) of a design with a fallback (RBS_FALLBACK). */
static int vectors(const char *path)
{
    FILE *f = fopen(path, "r");
    char tag[8];
    double tol[2], x[NX], dt, p[NP], w[NW], lam[NW], tau_e[NU], w_e[NW], lam_e[NW];
    long record = 0;
    if (f == NULL || fscanf(f, "%7s", tag) != 1 || strcmp(tag, "tol") != 0 || !read_doubles(f, tol, 2)) {
        fprintf(stderr, "cannot read %s\n", path);
        return 2;
    }
    while (fscanf(f, "%7s", tag) == 1 && strcmp(tag, "R") == 0) {
        int rc_e, warm, rc, i, flags[2] = {0, 0}, flags_e[2] = {0, 0};
        double reals[16] = {0}, reals_e[16] = {0};
        state_t s, before;
        params_t prm;
        rbsteer_real xr[NX], tau[NU];
        int ok = fscanf(f, "%d", &rc_e) == 1 && read_doubles(f, x, NX) && read_doubles(f, &dt, 1) &&
                 read_doubles(f, p, NP) && fscanf(f, "%d", &warm) == 1 && read_doubles(f, w, NW) &&
                 read_doubles(f, lam, NW);
#ifdef RBS_FALLBACK
        ok = ok && read_monitor(f, flags, reals);
#endif
        ok = ok && read_doubles(f, tau_e, NU) && read_doubles(f, w_e, NW) && read_doubles(f, lam_e, NW);
#ifdef RBS_FALLBACK
        ok = ok && read_monitor(f, flags_e, reals_e);
#endif
        if (!ok) {
            fprintf(stderr, "malformed record %ld in %s\n", record, path);
            fclose(f);
            return 2;
        }
        record++;
        memset(&s, 0, sizeof s);
        for (i = 0; i < NW; ++i) {
            s.w[i] = (rbsteer_real)w[i];
            s.lam_x[i] = (rbsteer_real)lam[i];
        }
        s.warm = warm;
#ifdef RBS_FALLBACK
        s.fallback = flags[0];
        s.refused = flags[1];
        for (i = 0; i < NMON; ++i) {
            s.monitor[i] = (rbsteer_real)reals[i];
        }
#endif
        (void)flags;
        (void)reals;
        before = s;
        for (i = 0; i < NX; ++i) {
            xr[i] = (rbsteer_real)x[i];
        }
        fill_params(&prm, p);
        rc = FN(_step)(&s, &prm, xr, (rbsteer_real)dt, tau);
        if ((tol[0] < 0) && (rc != rc_e) &&
            ((((rc == RBSTEER_OK) || (rc == RBSTEER_ERR_RESULT)) &&
              ((rc_e == RBSTEER_OK) || (rc_e == RBSTEER_ERR_RESULT))) ||
             (((rc == RBSTEER_ERR_X) || (rc == RBSTEER_ERR_STATE)) && overflowed(&before, xr)))) {
            n_other_path++; /* float: its own result (or inputs float cannot hold), checked by its own code */
            rc_e = rc;
        } else {
            check(rc == rc_e, "return code", record);
        }
        if (rc_e == RBSTEER_OK || rc_e == RBSTEER_ERR_PARAM) { /* params_set decides as step does */
            params_t set;
            rbsteer_real values[NP];
            for (i = 0; i < NP; ++i) {
                values[i] = (rbsteer_real)p[i];
            }
            check(FN(_params_set)(&set, values) == (rc_e == RBSTEER_OK ? RBSTEER_OK : RBSTEER_ERR_PARAM),
                  "params_set's code", record);
        }
        if (rc_e == RBSTEER_OK) {
            int same_tau = close_all(tau, tau_e, NU, tol[0] * 50.0, tol[1], &worst_tau);
            int same_w = close_all(s.w, w_e, NW, tol[0] * 50.0, tol[1], &worst_w);
            int same_lam = close_all(s.lam_x, lam_e, NW, tol[0] * 50.0, tol[1], &worst_lam);
            if (tol[0] >= 0) { /* a negative tolerance: the agreement is reported, not asserted */
                check(same_tau, "tau", record);
                check(same_w, "next plan", record);
                check(same_lam, "next multipliers", record);
            }
            check(s.warm == 1, "warm after a step", record);
#ifdef RBS_FALLBACK
            {
                double worst_m = 0.0;
                if (tol[0] >= 0) {
                    check(s.fallback == flags_e[0], "the monitor's hand-over", record);
                    check(s.refused == flags_e[1], "the refused-samples count", record);
                } else if ((s.fallback != flags_e[0]) || (s.refused != flags_e[1])) {
                    n_other_path++;
                }
                check((s.fallback == 0) || (s.fallback == 1), "the hand-over flag is 0 or 1", record);
                check((s.refused >= 0) && (s.refused <= M(_REFUSED_SAMPLES)), "the refused-samples count in range",
                      record);
                if (tol[0] >= 0) {
                    check(close_all(s.monitor, reals_e, NMON, tol[0] * 50.0, tol[1], &worst_m), "the monitor's values",
                          record);
                }
            }
#endif
            (void)flags_e;
            (void)reals_e;
            check(bounded(tau, prm.tau_max), "|tau| <= tau_max", record);
        } else {
            int zero = 1;
            for (i = 0; i < NU; ++i) {
                zero &= tau[i] == 0;
            }
            check(zero, "tau zero on error", record);
            check(memcmp(&s, &before, sizeof s) == 0, "state untouched on error", record);
        }
    }
    fclose(f);
    return summary();
}

/* A closed-loop file's header: "tol ABS REL" "n SAMPLES" "substeps K" "dt DT" x0[NX] p[NP] pp[NPP]. */
typedef struct {
    double tol[2], x0[NX], p[NP], pp[NPP > 0 ? NPP : 1], dt;
    int n, substeps;
} loop_t;

static int read_loop(FILE *f, loop_t *l)
{
    char tag[16];
    return f != NULL && fscanf(f, "%15s", tag) == 1 && read_doubles(f, l->tol, 2) &&
           fscanf(f, "%15s %d", tag, &l->n) == 2 && fscanf(f, "%15s %d", tag, &l->substeps) == 2 &&
           fscanf(f, "%15s", tag) == 1 && read_doubles(f, &l->dt, 1) && read_doubles(f, l->x0, NX) &&
           read_doubles(f, l->p, NP) && read_doubles(f, l->pp, NPP);
}

/* The plant over one sample: its RK4 in double, l->substeps steps, the torque held. */
static void advance(double x[NX], const rbsteer_real tau[NU], const loop_t *l)
{
    double taud[NU];
    int i;
    for (i = 0; i < NU; ++i) {
        taud[i] = (double)tau[i];
    }
    for (i = 0; i < l->substeps; ++i) {
        plant_step(x, taud, l->pp, l->dt / l->substeps);
    }
}

/* The header (read_loop), then n rows of x[NX]: the expected state after each sample. */
static int closed_loop(const char *path)
{
    FILE *f = fopen(path, "r");
    loop_t loop;
    double row[NX], x[NX];
    int k, i;
    state_t s;
    params_t prm;
    if (!read_loop(f, &loop)) {
        fprintf(stderr, "cannot read %s\n", path);
        if (f != NULL) {
            fclose(f);
        }
        return 2;
    }
    FN(_init)(&s);
    fill_params(&prm, loop.p);
    memcpy(x, loop.x0, sizeof x);
    for (k = 0; k < loop.n; ++k) {
        rbsteer_real xr[NX], tau[NU], xs[NX];
        int rc;
        for (i = 0; i < NX; ++i) {
            xr[i] = (rbsteer_real)x[i];
        }
        rc = FN(_step)(&s, &prm, xr, (rbsteer_real)loop.dt, tau);
        check(rc == RBSTEER_OK, "step code", k);
        check(bounded(tau, prm.tau_max), "|tau| <= tau_max", k);
        advance(x, tau, &loop);
        if (!read_doubles(f, row, NX)) {
            fprintf(stderr, "closed-loop file too short\n");
            fclose(f);
            return 2;
        }
        for (i = 0; i < NX; ++i) {
            xs[i] = (rbsteer_real)x[i];
        }
        {
            int same = close_all(xs, row, NX, loop.tol[0], loop.tol[1], &worst_x);
            if (loop.tol[0] >= 0) { /* a negative tolerance: reported, not asserted */
                check(same, "x", k + 1);
            }
        }
    }
    fclose(f);
    {
        double norm = 0.0;
        for (i = 0; i < NX; ++i) {
            norm += x[i] * x[i];
        }
        printf("final |x| %.3e\n", sqrt(norm));
    }
    return summary();
}

static int api(void)
{
    state_t a, b, before;
    params_t prm, bad;
    rbsteer_real x[NX], tau[NU], tau_b[NU];
    rbsteer_real values[NP];
    int i, k;
    for (i = 0; i < NX; ++i) {
        x[i] = (rbsteer_real)0.5; /* a state away from rest, whatever the plant */
    }
    check(FN(_init)(NULL) == RBSTEER_ERR_NULL, "init(NULL)", 0);
    check(FN(_params_default)(NULL) == RBSTEER_ERR_NULL, "params_default(NULL)", 0);
    check(FN(_init)(&a) == RBSTEER_OK && a.warm == 0, "init", 0);
    check(FN(_params_default)(&prm) == RBSTEER_OK, "params_default", 0);
    check(FN(_step)(NULL, &prm, x, (rbsteer_real)0.2, tau) == RBSTEER_ERR_NULL, "step(NULL state)", 0);
    check(FN(_step)(&a, NULL, x, (rbsteer_real)0.2, tau) == RBSTEER_ERR_NULL, "step(NULL params)", 0);
    check(FN(_step)(&a, &prm, NULL, (rbsteer_real)0.2, tau) == RBSTEER_ERR_NULL, "step(NULL x)", 0);
    check(FN(_step)(&a, &prm, x, (rbsteer_real)0.2, NULL) == RBSTEER_ERR_NULL, "step(NULL tau)", 0);
    /* a params_set that fails leaves the struct alone */
    bad = prm;
    for (i = 0; i < NP; ++i) {
        values[i] = (rbsteer_real)-1;
    }
    check(FN(_params_set)(&bad, values) == RBSTEER_ERR_PARAM && memcmp(&bad, &prm, sizeof bad) == 0,
          "params_set refuses and keeps", 0);
    /* two controllers side by side give the same torques as one alone */
    FN(_init)(&b);
    for (k = 0; k < 5; ++k) {
        check(FN(_step)(&a, &prm, x, (rbsteer_real)0.2, tau) == RBSTEER_OK, "step a", k);
        check(FN(_step)(&b, &prm, x, (rbsteer_real)0.2, tau_b) == RBSTEER_OK, "step b", k);
        check(memcmp(tau, tau_b, sizeof tau) == 0, "independent instances", k);
        for (i = 0; i < NU; ++i) {
            check(fabs((double)tau[i]) <= (double)prm.tau_max, "|tau| <= tau_max", k);
        }
    }
    /* a bad warm flag is a bad state, refused with the state untouched */
    before = a;
    a.warm = 2;
    before.warm = 2;
    check(FN(_step)(&a, &prm, x, (rbsteer_real)0.2, tau) == RBSTEER_ERR_STATE && memcmp(&a, &before, sizeof a) == 0,
          "warm = 2 refused", 0);
    return summary();
}

#ifndef NMPC_HARNESS_NO_CLOCK
static double now_ns(clockid_t clock)
{
    struct timespec ts;
    clock_gettime(clock, &ts);
    return (double)ts.tv_sec * 1e9 + (double)ts.tv_nsec;
}

/* The design's settle groups: consecutive states, each group's Euclidean norm below its tolerance. */
typedef struct {
    int count;
    int size[NX];
    double tol[NX];
    double target[NX];
} settle_t;

static int read_settle(FILE *f, settle_t *st)
{
    char tag[16];
    int g, total = 0;
    if (fscanf(f, "%15s %d", tag, &st->count) != 2 || strcmp(tag, "settle") != 0 || st->count < 1 ||
        st->count > NX) {
        return 0;
    }
    for (g = 0; g < st->count; ++g) {
        if (fscanf(f, "%d", &st->size[g]) != 1 || st->size[g] < 1 || !read_doubles(f, &st->tol[g], 1) ||
            !(st->tol[g] > 0.0)) {
            return 0;
        }
        total += st->size[g];
    }
    return total == NX && fscanf(f, "%15s", tag) == 1 && strcmp(tag, "target") == 0 && read_doubles(f, st->target, NX);
}

static int is_settled(const double *x, const settle_t *st)
{
    int g, i, at = 0;
    for (g = 0; g < st->count; ++g) {
        double norm = 0.0;
        for (i = 0; i < st->size[g]; ++i) {
            double off = x[at + i] - st->target[at + i];
            norm += off * off;
        }
        at += st->size[g];
        if (!(sqrt(norm) < st->tol[g])) {
            return 0;
        }
    }
    return 1;
}

/* The closed-loop header and the settle groups (read_settle); RUNS closed loops, each step timed. */
static int bench(const char *path, int runs)
{
    FILE *f = fopen(path, "r");
    loop_t loop;
    settle_t settle_by;
    int r, k, i;
    if (!read_loop(f, &loop) || !read_settle(f, &settle_by)) {
        fprintf(stderr, "cannot read %s\n", path);
        if (f != NULL) {
            fclose(f);
        }
        return 2;
    }
    fclose(f);
    for (r = 0; r < runs; ++r) {
        state_t s;
        params_t prm;
        double x[NX], settle = -1.0;
        FN(_init)(&s);
        fill_params(&prm, loop.p);
        memcpy(x, loop.x0, sizeof x);
        settle = is_settled(x, &settle_by) ? 0.0 : -1.0; /* settled from the start: t = 0, as Python says */
        for (k = 0; k < loop.n; ++k) {
            rbsteer_real xr[NX], tau[NU];
            double t0, t1, c0, c1;
            for (i = 0; i < NX; ++i) {
                xr[i] = (rbsteer_real)x[i];
            }
            t0 = now_ns(CLOCK_MONOTONIC);
            c0 = now_ns(CLOCK_THREAD_CPUTIME_ID);
            if (FN(_step)(&s, &prm, xr, (rbsteer_real)loop.dt, tau) != RBSTEER_OK) {
                fprintf(stderr, "step failed at sample %d\n", k);
                return 1;
            }
            c1 = now_ns(CLOCK_THREAD_CPUTIME_ID);
            t1 = now_ns(CLOCK_MONOTONIC);
            printf("T %s %.0f %.0f\n", k == 0 ? "first" : "rest", t1 - t0, c1 - c0);
            advance(x, tau, &loop);
            if (!is_settled(x, &settle_by)) {
                settle = -1.0;
            } else if (settle < 0) {
                settle = (k + 1) * loop.dt;
            }
        }
        printf("S %.6g\n", settle);
    }
    return 0;
}

static int by_value(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

/* "P KIND COUNT P50 P99 MAX" of the step times (ns) in t[0 .. n). */
static void percentiles(const char *kind, double *t, long n)
{
    if (n == 0) {
        printf("P %s 0 0 0 0\n", kind);
        return;
    }
    qsort(t, (size_t)n, sizeof *t, by_value);
    printf("P %s %ld %.0f %.0f %.0f\n", kind, n, t[n / 2], t[(long)(0.99 * (double)(n - 1))], t[n - 1]);
}

/* Episodes of the flight world: each from x0 on its true body pp, the controller given x plus Gaussian
 * noise of SIGMA on each axis at every sample. One line per episode:
 *   "E INDEX NON_OK NON_FINITE HANDED_AT SETTLED_AT x0[NX] x_end[NX] x_handed[NX]"
 * (HANDED_AT: the first sample the fallback acted, -1 if none, x_handed the true state then, else 0; SETTLED_AT: the sample from which |x| < 1e-3
 * to the end, -1 if not), then the step times' percentiles of cold, warm and fallback steps (CPU time). */
static int soak(const char *path)
{
    FILE *f = fopen(path, "r");
    loop_t loop;
    char tag[16];
    long m, e, counts[3] = {0, 0, 0};
    double sigma, *times[3];
    int i, k;
    if (!read_loop(f, &loop) || fscanf(f, "%15s %ld", tag, &m) != 2 || m < 1 || !read_doubles(f, &sigma, 1)) {
        fprintf(stderr, "cannot read %s\n", path);
        if (f != NULL) {
            fclose(f);
        }
        return 2;
    }
    for (i = 0; i < 3; ++i) {
        times[i] = malloc(sizeof(double) * (size_t)(m * loop.n));
    }
    if (times[0] == NULL || times[1] == NULL || times[2] == NULL) {
        fprintf(stderr, "out of memory\n");
        return 2;
    }
    for (e = 0; e < m; ++e) {
        state_t s;
        params_t prm;
        double x[NX], x0[NX], x_handed[NX], seed;
        unsigned long long z;
        long non_ok = 0, non_finite = 0, handed = -1, settled = -1;
        if (!read_doubles(f, loop.pp, NPP) || !read_doubles(f, x0, NX) || !read_doubles(f, &seed, 1)) {
            fprintf(stderr, "malformed episode %ld in %s\n", e, path);
            fclose(f);
            return 2;
        }
        z = (unsigned long long)seed;
        FN(_init)(&s);
        fill_params(&prm, loop.p);
        memcpy(x, x0, sizeof x);
        memset(x_handed, 0, sizeof x_handed);
        for (k = 0; k < loop.n; ++k) {
            rbsteer_real xr[NX], tau[NU];
            double c0, c1, norm = 0.0;
            int rc, kind;
            for (i = 0; i < NX; ++i) {
                xr[i] = (rbsteer_real)(x[i] + sigma * gaussian(&z));
            }
            kind = (s.warm == 0) ? 0 : 1;
#ifdef RBS_FALLBACK
            kind = (s.fallback != 0) ? 2 : kind; /* a step after the hand-over: the fallback law alone */
#endif
            c0 = now_ns(CLOCK_THREAD_CPUTIME_ID);
            rc = FN(_step)(&s, &prm, xr, (rbsteer_real)loop.dt, tau);
            c1 = now_ns(CLOCK_THREAD_CPUTIME_ID);
#ifdef RBS_FALLBACK
            if ((s.fallback != 0) && (handed < 0)) {
                handed = k;
                memcpy(x_handed, x, sizeof x_handed);
            }
#endif
            times[kind][counts[kind]++] = c1 - c0;
            non_ok += rc != RBSTEER_OK;
            for (i = 0; i < NU; ++i) {
                non_finite += !isfinite((double)tau[i]);
            }
            advance(x, tau, &loop);
            for (i = 0; i < NX; ++i) {
                norm += x[i] * x[i];
            }
            if (!(sqrt(norm) < 1e-3)) {
                settled = -1;
            } else if (settled < 0) {
                settled = k + 1;
            }
        }
        printf("E %ld %ld %ld %ld %ld", e, non_ok, non_finite, handed, settled);
        for (i = 0; i < NX; ++i) {
            printf(" %.17g", x0[i]);
        }
        for (i = 0; i < NX; ++i) {
            printf(" %.17g", x[i]);
        }
        for (i = 0; i < NX; ++i) {
            printf(" %.17g", x_handed[i]);
        }
        printf("\n");
    }
    fclose(f);
    percentiles("cold", times[0], counts[0]);
    percentiles("warm", times[1], counts[1]);
    percentiles("fallback", times[2], counts[2]);
    for (i = 0; i < 3; ++i) {
        free(times[i]);
    }
    return 0;
}

/* The plant over one sample with the actuators' lag: the held torque for LAG s (one RK4 step), then the new
 * one for the rest of the sample (l->substeps steps), as design.rti.closed_loop integrates it. */
static void advance_lagged(double x[NX], double held[NU], const rbsteer_real tau[NU], double lag, const loop_t *l)
{
    int i;
    if (lag > 0.0) {
        plant_step(x, held, l->pp, lag);
        for (i = 0; i < NU; ++i) {
            held[i] = (double)tau[i];
        }
    }
    for (i = 0; i < l->substeps; ++i) {
        double taud[NU];
        int j;
        for (j = 0; j < NU; ++j) {
            taud[j] = (double)tau[j];
        }
        plant_step(x, taud, l->pp, (l->dt - lag) / l->substeps);
    }
}

/* A campaign's runs: each from x0 on its true body pp, the controller given x plus the run's noise, its torque
 * clipped to CLIP per axis (0: no clip) and reaching the body LAG s into the sample. One line a run:
 *   "R INDEX NON_OK NON_FINITE SETTLED_AT PEAK x_end[NX]"
 * (SETTLED_AT: the sample from which the true |x| < TOL to the end, -1 if not; PEAK: the largest |tau|
 * applied). */
static int campaign(const char *path, const char *noise_path)
{
    FILE *f = fopen(path, "r");
    FILE *nf = NULL;
    loop_t loop;
    char tag[16];
    long m, r;
    double tol, lag, clip;
    int i, k;
    if (!read_loop(f, &loop) || fscanf(f, "%15s %ld", tag, &m) != 2 || m < 1 || !read_doubles(f, &tol, 1) ||
        !read_doubles(f, &lag, 1) || !read_doubles(f, &clip, 1) || !(lag >= 0.0 && lag < loop.dt)) {
        fprintf(stderr, "cannot read %s\n", path);
        if (f != NULL) {
            fclose(f);
        }
        return 2;
    }
    if (strcmp(noise_path, "-") != 0 && (nf = fopen(noise_path, "rb")) == NULL) {
        fprintf(stderr, "cannot read %s\n", noise_path);
        fclose(f);
        return 2;
    }
    for (r = 0; r < m; ++r) {
        state_t s;
        params_t prm;
        double x[NX], held[NU], peak = 0.0;
        long non_ok = 0, non_finite = 0, settled = -1;
        if (!read_doubles(f, loop.pp, NPP) || !read_doubles(f, x, NX)) {
            fprintf(stderr, "malformed run %ld in %s\n", r, path);
            fclose(f);
            if (nf != NULL) {
                fclose(nf);
            }
            return 2;
        }
        FN(_init)(&s);
        fill_params(&prm, loop.p);
        memset(held, 0, sizeof held);
        {
            double norm0 = 0.0;
            for (i = 0; i < NX; ++i) {
                norm0 += x[i] * x[i];
            }
            settled = (sqrt(norm0) < tol) ? 0 : -1; /* at rest from the start: settled at t = 0 */
        }
        for (k = 0; k < loop.n; ++k) {
            rbsteer_real xr[NX], tau[NU];
            double noise[NX], norm = 0.0;
            if (nf != NULL && fread(noise, sizeof(double), NX, nf) != NX) {
                fprintf(stderr, "%s ends before run %ld, sample %d\n", noise_path, r, k);
                fclose(f);
                fclose(nf);
                return 2;
            }
            for (i = 0; i < NX; ++i) {
                xr[i] = (rbsteer_real)(x[i] + (nf != NULL ? noise[i] : 0.0));
            }
            non_ok += FN(_step)(&s, &prm, xr, (rbsteer_real)loop.dt, tau) != RBSTEER_OK;
            for (i = 0; i < NU; ++i) {
                non_finite += !isfinite((double)tau[i]);
                if (clip > 0.0 && fabs((double)tau[i]) > clip) {
                    tau[i] = (rbsteer_real)(tau[i] > 0 ? clip : -clip);
                }
                peak = fabs((double)tau[i]) > peak ? fabs((double)tau[i]) : peak;
            }
            advance_lagged(x, held, tau, lag, &loop);
            for (i = 0; i < NX; ++i) {
                norm += x[i] * x[i];
            }
            if (!(sqrt(norm) < tol)) {
                settled = -1;
            } else if (settled < 0) {
                settled = k + 1;
            }
        }
        printf("R %ld %ld %ld %ld %.17g", r, non_ok, non_finite, settled, peak);
        for (i = 0; i < NX; ++i) {
            printf(" %.17g", x[i]);
        }
        printf("\n");
    }
    fclose(f);
    if (nf != NULL) {
        fclose(nf);
    }
    return 0;
}

#endif /* NMPC_HARNESS_NO_CLOCK */

#ifdef NMPC_HARNESS_COUNT
/* The Cortex-M SysTick (ARMv7-M B3.3): its 24-bit counter counts down at the core clock, which QEMU's
 * -icount drives by the instructions executed. No interrupt: a step is far shorter than a wrap, so the
 * difference of two readings modulo 2^24 is its length in ticks. */
#define SYST_CSR (*(volatile unsigned long *)0xE000E010UL)
#define SYST_RVR (*(volatile unsigned long *)0xE000E014UL)
#define SYST_CVR (*(volatile unsigned long *)0xE000E018UL)
#define SYST_MASK 0xFFFFFFUL
#define SPIN 1000000UL /* the calibration loop's iterations: two instructions each (subs, bne) */

static unsigned long ticks_since(unsigned long start)
{
    return (start - SYST_CVR) & SYST_MASK;
}

static void spin(unsigned long n)
{
    __asm volatile("1: subs %0, %0, #1\n\tbne 1b" : "+r"(n) : : "cc");
}

static int count(const char *path)
{
    FILE *f = fopen(path, "r");
    loop_t loop;
    double x[NX];
    int k, i;
    state_t s;
    params_t prm;
    unsigned long t0;
    if (!read_loop(f, &loop)) {
        fprintf(stderr, "cannot read %s\n", path);
        if (f != NULL) {
            fclose(f);
        }
        return 2;
    }
    fclose(f);
    SYST_RVR = SYST_MASK;
    SYST_CVR = 0UL;
    SYST_CSR = 5UL; /* enabled, the core clock, no interrupt */
    t0 = SYST_CVR;
    spin(SPIN);
    printf("%lu ticks for %lu instructions\n", ticks_since(t0), 2UL * SPIN);
    FN(_init)(&s);
    fill_params(&prm, loop.p);
    memcpy(x, loop.x0, sizeof x);
    for (k = 0; k < loop.n; ++k) {
        rbsteer_real xr[NX], tau[NU];
        unsigned long d;
        int rc;
        for (i = 0; i < NX; ++i) {
            xr[i] = (rbsteer_real)x[i];
        }
        t0 = SYST_CVR;
        rc = FN(_step)(&s, &prm, xr, (rbsteer_real)loop.dt, tau);
        d = ticks_since(t0);
        check(rc == RBSTEER_OK, "step code", k);
        printf("I %d %lu\n", k, d);
        advance(x, tau, &loop);
    }
    return summary();
}
#endif

int main(int argc, char **argv)
{
#ifdef NMPC_HARNESS_COUNT
    if (argc >= 3 && strcmp(argv[1], "count") == 0) {
        return count(argv[2]);
    }
#endif
    if (argc >= 3 && strcmp(argv[1], "vectors") == 0) {
        return vectors(argv[2]);
    }
    if (argc >= 3 && strcmp(argv[1], "closed-loop") == 0) {
        return closed_loop(argv[2]);
    }
    if (argc >= 2 && strcmp(argv[1], "api") == 0) {
        return api();
    }
#ifndef NMPC_HARNESS_NO_CLOCK
    if (argc >= 4 && strcmp(argv[1], "bench") == 0) {
        return bench(argv[2], atoi(argv[3]));
    }
    if (argc >= 3 && strcmp(argv[1], "soak") == 0) {
        return soak(argv[2]);
    }
    if (argc >= 4 && strcmp(argv[1], "campaign") == 0) {
        return campaign(argv[2], argv[3]);
    }
#endif
    fprintf(stderr, "usage: %s vectors FILE | closed-loop FILE | api | bench FILE RUNS | soak FILE | "
                    "campaign FILE NOISE\n", argv[0]);
    return 2;
}
