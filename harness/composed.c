/* composed.c: a composition's closed loop in C, its estimator feeding its controller, run after run.
 *
 * Built per composition by harness/composed_runs.py with
 *   -DEST=<estimator prefix> -DEST_UP=<PREFIX> -DCTL=<controller prefix> -DCTL_UP=<PREFIX>
 *   -DCMP=<composition prefix> -DCMP_HEADER="<prefix>.h" -DRBS_NPP=<plant parameters> [-DRBSTEER_REAL=float]
 * and linked with the composition's generated C (its call sequence, its map from the estimates to the
 * controller's run-time vector and its re-plan rule: codegen/kinds/composition), both parts' and the
 * plant's RK4 (rbsteer_plant_rk4.c, double).
 *
 *   composed runs FILE NOISE
 *
 * FILE: "n N" (gyro samples a run), "every E" (gyro samples a controller sample), "check K" (the gyro sample
 * after which the estimator's outputs are reported too, -1: none), "dt GDT CDT" (the gyro
 * and the controller samples), "p P[NPC]" (the controller's run-time vector; its plant parameters are
 * replaced at every controller sample), "runs M TOL DELAY CLIP SIGMA", then M rows
 * "pp[NPP] x0[NX] SEED".
 * NOISE: "-" to draw the gyros' noise here (noise.h, SIGMA times a normal a state a sample, from the run's
 * SEED), or a file of M * N * NX doubles (this machine's order) to add instead.
 *
 * Every gyro sample: measure (x + noise), step the estimator with it and the torque applied over the last
 * sample; every E samples, the call sequence of the composition's header: a cold start of the controller if a
 * watched estimate moved (its _replan), its parameters and tuned gains set from the estimates (its
 * _controller_params, then params_set; a refusal keeps the last ones and is counted), a step
 * from the estimated x; the torque, clipped to CLIP per axis (0: none), reaches the body DELAY gyro
 * samples later (zero before); the body moves over the sample by one RK4 step. One line a run:
 *   "R INDEX NON_OK_EST NON_OK_CTL NON_FINITE REFUSED REPLANS SETTLED_AT PEAK EST_NS CTL_NS x_end[NX]
 *    out_end[NO] out_check[NO]"
 * (SETTLED_AT: the gyro sample from which the true |x| < TOL to the end, -1 if not; EST_NS and CTL_NS: the
 * slowest estimator and controller step of the run, this thread's CPU time; out_check: zero without a check).
 */
#define _POSIX_C_SOURCE 200112L
#include <time.h>
#include CMP_HEADER
#include "noise.h"
#include "read_doubles.h"
#include "rbsteer_plant_rk4.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define CAT_(a, b) a##b
#define CAT(a, b) CAT_(a, b)
#define EFN(name) CAT(EST, name)
#define CFN(name) CAT(CTL, name)
#define MFN(name) CAT(CMP, name)
#define NX CAT(CTL_UP, _NX)
#define NU CAT(CTL_UP, _NU)
#define NPC CAT(CTL_UP, _NP)
#define NO CAT(EST_UP, _NO)
#define NPP RBS_NPP
#define MAX_DELAY 1000

#include "plant_step.h"

static double now_ns(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
    return (double)ts.tv_sec * 1e9 + (double)ts.tv_nsec;
}

typedef struct {
    long n, every, check, runs, delay;
    double gdt, cdt, p[NPC], tol, clip, sigma;
} setup_t;

static int read_setup(FILE *f, setup_t *s)
{
    char tag[16];
    if (f == NULL || fscanf(f, "%15s %ld", tag, &s->n) != 2 || fscanf(f, "%15s %ld", tag, &s->every) != 2 ||
        fscanf(f, "%15s %ld", tag, &s->check) != 2 ||
        fscanf(f, "%15s", tag) != 1 || !read_doubles(f, &s->gdt, 1) || !read_doubles(f, &s->cdt, 1) ||
        fscanf(f, "%15s", tag) != 1 || !read_doubles(f, s->p, NPC)) {
        return 0;
    }
    return fscanf(f, "%15s %ld", tag, &s->runs) == 2 && read_doubles(f, &s->tol, 1) &&
           fscanf(f, "%ld", &s->delay) == 1 && read_doubles(f, &s->clip, 1) && read_doubles(f, &s->sigma, 1) &&
           s->n > 0 && s->every > 0 && s->runs > 0 && s->delay >= 0 && s->delay <= MAX_DELAY;
}

/* One run from x on the body pp; the results into the run's line. */
static int run(const setup_t *su, long r, const double pp[NPP], double x[NX], unsigned long long seed, FILE *nf)
{
    EFN(_state) es;
    EFN(_params) ep;
    CFN(_state) cs;
    CFN(_params) cp;
    MFN(_watch) watch;
    rbsteer_real out[NO], checked[NO], cmd[NU], pv[NPC], base[NPC];
    static double queue[MAX_DELAY + 1][NU];
    double applied[NU], peak = 0.0, est_ns = 0.0, ctl_ns = 0.0;
    long k, head = 0, non_ok_est = 0, non_ok_ctl = 0, non_finite = 0, refused = 0, replans = 0, settled = -1;
    int i;
    unsigned long long z = seed;
    EFN(_init)(&es);
    EFN(_params_default)(&ep);
    CFN(_init)(&cs);
    MFN(_watch_init)(&watch);
    for (i = 0; i < NPC; ++i) {
        base[i] = (rbsteer_real)su->p[i];
    }
    if (CFN(_params_set)(&cp, base) != RBSTEER_OK) {
        fprintf(stderr, "the controller's run-time vector is refused\n");
        return 0;
    }
    memset(queue, 0, sizeof queue);
    memset(applied, 0, sizeof applied);
    memset(cmd, 0, sizeof cmd);
    memset(out, 0, sizeof out);
    memset(checked, 0, sizeof checked);
    {
        double norm0 = 0.0;
        for (i = 0; i < NX; ++i) {
            norm0 += x[i] * x[i];
        }
        settled = (sqrt(norm0) < su->tol) ? 0 : -1;
    }
    for (k = 0; k < su->n; ++k) {
        rbsteer_real y[NX], tau_last[NU];
        double noise[NX], norm = 0.0;
        if (nf != NULL) {
            if (fread(noise, sizeof(double), NX, nf) != NX) {
                fprintf(stderr, "the noise file ends before run %ld, sample %ld\n", r, k);
                return 0;
            }
        } else {
            for (i = 0; i < NX; ++i) {
                noise[i] = su->sigma > 0.0 ? su->sigma * gaussian(&z) : 0.0;
            }
        }
        for (i = 0; i < NX; ++i) {
            y[i] = (rbsteer_real)(x[i] + noise[i]);
        }
        for (i = 0; i < NU; ++i) {
            tau_last[i] = (rbsteer_real)applied[i];
        }
        {
            double t0 = now_ns(), t1;
            non_ok_est += EFN(_step)(&es, &ep, y, tau_last, (rbsteer_real)su->gdt, out) != RBSTEER_OK;
            t1 = now_ns();
            est_ns = (t1 - t0 > est_ns) ? t1 - t0 : est_ns;
        }
        if (k == su->check) {
            memcpy(checked, out, sizeof checked);
        }
        if (k % su->every == 0) {
            int cold = 0;
            if (MFN(_replan)(&watch, out, &cold) != RBSTEER_OK) {
                refused++; /* a watched estimate not finite: the controller keeps its plan */
            }
            if (cold) {
                CFN(_init)(&cs);
                replans++;
            }
            if ((MFN(_controller_params)(out, base, pv) != RBSTEER_OK) || (CFN(_params_set)(&cp, pv) != RBSTEER_OK)) {
                refused++; /* cp keeps the last parameters it accepted */
            }
            {
                double t0 = now_ns(), t1;
                non_ok_ctl += CFN(_step)(&cs, &cp, out, (rbsteer_real)su->cdt, cmd) != RBSTEER_OK;
                t1 = now_ns();
                ctl_ns = (t1 - t0 > ctl_ns) ? t1 - t0 : ctl_ns;
            }
            for (i = 0; i < NU; ++i) {
                non_finite += !isfinite((double)cmd[i]);
                if (su->clip > 0.0 && fabs((double)cmd[i]) > su->clip) {
                    cmd[i] = (rbsteer_real)(cmd[i] > 0 ? su->clip : -su->clip);
                }
            }
        }
        /* the queue: the command reaches the body su->delay samples later */
        for (i = 0; i < NU; ++i) {
            queue[(head + su->delay) % (su->delay + 1)][i] = (double)cmd[i];
        }
        for (i = 0; i < NU; ++i) {
            applied[i] = queue[head][i];
            peak = fabs(applied[i]) > peak ? fabs(applied[i]) : peak;
        }
        head = (head + 1) % (su->delay + 1);
        plant_step(x, applied, pp, su->gdt);
        for (i = 0; i < NX; ++i) {
            norm += x[i] * x[i];
        }
        if (!(sqrt(norm) < su->tol)) {
            settled = -1;
        } else if (settled < 0) {
            settled = k + 1;
        }
    }
    printf("R %ld %ld %ld %ld %ld %ld %ld %.17g %.0f %.0f", r, non_ok_est, non_ok_ctl, non_finite, refused, replans,
           settled, peak, est_ns, ctl_ns);
    for (i = 0; i < NX; ++i) {
        printf(" %.17g", x[i]);
    }
    for (i = 0; i < NO; ++i) {
        printf(" %.17g", (double)out[i]);
    }
    for (i = 0; i < NO; ++i) {
        printf(" %.17g", (double)checked[i]);
    }
    printf("\n");
    return 1;
}

int main(int argc, char **argv)
{
    FILE *f, *nf = NULL;
    setup_t su;
    long r;
    if (argc < 4 || strcmp(argv[1], "runs") != 0) {
        fprintf(stderr, "usage: %s runs FILE NOISE\n", argv[0]);
        return 2;
    }
    f = fopen(argv[2], "r");
    if (!read_setup(f, &su)) {
        fprintf(stderr, "cannot read %s\n", argv[2]);
        if (f != NULL) {
            fclose(f);
        }
        return 2;
    }
    if (strcmp(argv[3], "-") != 0 && (nf = fopen(argv[3], "rb")) == NULL) {
        fprintf(stderr, "cannot read %s\n", argv[3]);
        fclose(f);
        return 2;
    }
    for (r = 0; r < su.runs; ++r) {
        double pp[NPP], x[NX], seed;
        if (!read_doubles(f, pp, NPP) || !read_doubles(f, x, NX) || !read_doubles(f, &seed, 1) ||
            !run(&su, r, pp, x, (unsigned long long)seed, nf)) {
            fprintf(stderr, "run %ld of %s failed\n", r, argv[2]);
            fclose(f);
            if (nf != NULL) {
                fclose(nf);
            }
            return 2;
        }
    }
    fclose(f);
    if (nf != NULL) {
        fclose(nf);
    }
    return 0;
}
