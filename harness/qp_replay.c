/* Box QPs replayed through a design's generated QP solver, qrqp or DAQP (harness/qp_replay.py builds and drives
 * this).
 *
 * Built with -DRBS_QP=<prefix>_casadi_qp, -DRBS_SZ_<X>=<prefix>_casadi_qp_SZ_<X> (X: ARG, RES, IW, W),
 * -DRBS_CASADI_HEADER="<prefix>_casadi.h" and -DRBS_NW=<nw>; run as ``qp_replay [k]``, k the ints added to the
 * header's iw size (default 0; -1 is CasADi's own size for qrqp). Reads QPs from stdin, one after the other, each as
 * h (nw x nw, column-major), g, lbx, ubx, lam_x0, and prints per QP its index, qrqp's return code
 * and x, lam_x with %.17g. The work vectors are heap blocks of exactly the header's sizes (iw
 * k ints more or fewer), each QP's own, so AddressSanitizer reports the first element
 * written or read past them.
 */
#include <stdio.h>
#include <stdlib.h>

#ifdef RBS_DAQP
/* A design whose QP solver is DAQP: built with -DRBS_DAQP, -DRBS_QP_TOL, -DRBS_QP_MAX_ITER and -DRBS_NW
 * instead, the QPs go through the generated rbsteer_daqp.c (its rbsteer_daqp_box), each QP's work heap
 * blocks of exactly RBSTEER_DAQP_NREAL(nw) reals and RBSTEER_DAQP_NINT(nw) ints (k is then added to the
 * reals); the return code printed is 0 when DAQP reports the optimum, else DAQP's exit flag. */
#include "rbsteer_common.h"
#define RBSTEER_DAQP_PREFIX rbs_replay
#include "rbsteer_daqp.c"
#define NIN (RBS_NW * RBS_NW + 4 * RBS_NW)

int main(int argc, char** argv)
{
    static rbsteer_real in[NIN], x[RBS_NW], lam_x[RBS_NW];
    long k;
    int j, flag, iterations;
    double v;
    const long sz_rw = RBSTEER_DAQP_NREAL(RBS_NW) + (argc > 1 ? atol(argv[1]) : 0L);
    for (k = 0;; ++k) {
        int* iw;
        rbsteer_real* rw;
        for (j = 0; j < NIN; ++j) {
            if (scanf("%lg", &v) != 1) {
                return j == 0 ? 0 : 2; /* 2: a QP cut short */
            }
            in[j] = (rbsteer_real)v;
        }
        iw = (int*)malloc(sizeof(int) * (size_t)RBSTEER_DAQP_NINT(RBS_NW));
        rw = (rbsteer_real*)malloc(sizeof(rbsteer_real) * (size_t)(sz_rw > 0 ? sz_rw : 1));
        if (iw == NULL || rw == NULL) {
            return 3;
        }
        flag = rbsteer_daqp_box(RBS_NW, in, in + RBS_NW * RBS_NW, in + RBS_NW * RBS_NW + RBS_NW,
                                in + RBS_NW * RBS_NW + 2 * RBS_NW, in + RBS_NW * RBS_NW + 3 * RBS_NW,
                                (rbsteer_real)RBS_QP_TOL, RBS_QP_MAX_ITER, x, lam_x, &iterations, rw, iw);
        printf("%ld %d", k, flag == 1 ? 0 : flag);
        for (j = 0; j < RBS_NW; ++j) {
            printf(" %.17g", (double)x[j]);
        }
        for (j = 0; j < RBS_NW; ++j) {
            printf(" %.17g", (double)lam_x[j]);
        }
        printf("\n");
        free(iw);
        free(rw);
    }
}
#else
#include RBS_CASADI_HEADER

#define SZ_W RBS_SZ_W
#define NIN (RBS_NW * RBS_NW + 4 * RBS_NW)

int main(int argc, char** argv)
{
    static rbsteer_real in[NIN], x[RBS_NW], lam_x[RBS_NW], cost;
    const rbsteer_real* arg[RBS_SZ_ARG] = {0};
    rbsteer_real* res[RBS_SZ_RES] = {0};
    long k;
    int j, flag;
    double v;
    const long sz_iw = RBS_SZ_IW + (argc > 1 ? atol(argv[1]) : 0L);
    arg[0] = in;                              /* h */
    arg[1] = in + RBS_NW * RBS_NW;            /* g */
    arg[5] = in + RBS_NW * RBS_NW + RBS_NW;   /* lbx */
    arg[6] = in + RBS_NW * RBS_NW + 2 * RBS_NW; /* ubx */
    arg[8] = in + RBS_NW * RBS_NW + 3 * RBS_NW; /* lam_x0 */
    res[0] = x;
    res[1] = &cost;
    res[3] = lam_x;
    for (k = 0;; ++k) {
        int* iw;
        rbsteer_real* w;
        for (j = 0; j < NIN; ++j) {
            if (scanf("%lg", &v) != 1) {
                return j == 0 ? 0 : 2; /* 2: a QP cut short */
            }
            in[j] = (rbsteer_real)v;
        }
        iw = (int*)malloc(sizeof(int) * (size_t)(sz_iw > 0 ? sz_iw : 1));
        w = (rbsteer_real*)malloc(sizeof(rbsteer_real) * (size_t)(SZ_W > 0 ? SZ_W : 1));
        if (iw == NULL || w == NULL) {
            return 3;
        }
        flag = RBS_QP(arg, res, iw, w, 0);
        printf("%ld %d", k, flag);
        for (j = 0; j < RBS_NW; ++j) {
            printf(" %.17g", (double)x[j]);
        }
        for (j = 0; j < RBS_NW; ++j) {
            printf(" %.17g", (double)lam_x[j]);
        }
        printf("\n");
        free(iw);
        free(w);
    }
}
#endif
