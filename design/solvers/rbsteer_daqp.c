/* rbsteer_daqp.c: DAQP 0.5.1 as one box-constrained QP call that allocates nothing.
 *
 * DAQP (Daniel Arnstrom, MIT licence, daqp/LICENSE) is a dual active-set solver for embedded MPC; its
 * sources in daqp/ are the four files of its core (daqp.c, auxiliary.c, factorization.c, utils.c) and
 * their headers as the daqp 0.5.1 source distribution on PyPI ships them, unchanged (CasADi 3.8.2
 * links the same version). The generated rbsteer_daqp.c is this file with them written in, and one
 * line of utils.c changed there, marked (design.qp_daqp.PATCHES: a double constant a float build
 * would promote to double). DAQP's own setup (api.c) allocates its workspace on the heap; this file
 * lays the workspace in arrays the caller passes instead, and calls the core: update_ldp (the LDP of
 * the QP), activate_constraints (the warm start), daqp_ldp (the iteration), ldp2qp_solution.
 *
 * This file is included, not compiled on its own. Before including it, define RBSTEER_REAL (float or
 * double: float builds DAQP with DAQP_SINGLE_PRECISION) and RBSTEER_DAQP_PREFIX (a C identifier): every
 * external name of DAQP becomes <prefix>_<name>_<real>, so that two controllers, or two precisions, link
 * into one program. The one function it adds, rbsteer_daqp_box, is static.
 */
#ifndef RBSTEER_DAQP_PREFIX
/* Compiled on its own (a build that compiles every .c file): nothing. The controller's source includes
 * this file after defining RBSTEER_DAQP_PREFIX. */
typedef int rbsteer_daqp_is_included_by_the_controller;
#else
#include <math.h>
#include <stddef.h>

#define RBSTEER_DAQP_PREC_float 1
#define RBSTEER_DAQP_PREC_double 2
#define RBSTEER_DAQP_PREC_(r) RBSTEER_DAQP_PREC_##r
#define RBSTEER_DAQP_PREC(r) RBSTEER_DAQP_PREC_(r)
#if RBSTEER_DAQP_PREC(RBSTEER_REAL) == 1
#define DAQP_SINGLE_PRECISION
/* single precision throughout: DAQP's sqrt on a float would go through double (software on a
 * single-precision FPU); sqrtf is correctly rounded as sqrt is, so the results are the same bits */
#define sqrt sqrtf
#elif RBSTEER_DAQP_PREC(RBSTEER_REAL) != 2
#error "RBSTEER_REAL must be float or double"
#endif

#define RBSTEER_DAQP_NAME_(p, n, r) p##_##n##_##r
#define RBSTEER_DAQP_NAME(p, n, r) RBSTEER_DAQP_NAME_(p, n, r)
#define daqp_ldp RBSTEER_DAQP_NAME(RBSTEER_DAQP_PREFIX, daqp_ldp, RBSTEER_REAL)
#define ldp2qp_solution RBSTEER_DAQP_NAME(RBSTEER_DAQP_PREFIX, ldp2qp_solution, RBSTEER_REAL)
#define warmstart_workspace RBSTEER_DAQP_NAME(RBSTEER_DAQP_PREFIX, warmstart_workspace, RBSTEER_REAL)
#define reset_daqp_workspace RBSTEER_DAQP_NAME(RBSTEER_DAQP_PREFIX, reset_daqp_workspace, RBSTEER_REAL)
#define update_ldp RBSTEER_DAQP_NAME(RBSTEER_DAQP_PREFIX, update_ldp, RBSTEER_REAL)
#define update_Rinv RBSTEER_DAQP_NAME(RBSTEER_DAQP_PREFIX, update_Rinv, RBSTEER_REAL)
#define update_M RBSTEER_DAQP_NAME(RBSTEER_DAQP_PREFIX, update_M, RBSTEER_REAL)
#define update_v RBSTEER_DAQP_NAME(RBSTEER_DAQP_PREFIX, update_v, RBSTEER_REAL)
#define update_d RBSTEER_DAQP_NAME(RBSTEER_DAQP_PREFIX, update_d, RBSTEER_REAL)
#define normalize_Rinv RBSTEER_DAQP_NAME(RBSTEER_DAQP_PREFIX, normalize_Rinv, RBSTEER_REAL)
#define normalize_M RBSTEER_DAQP_NAME(RBSTEER_DAQP_PREFIX, normalize_M, RBSTEER_REAL)
#define remove_constraint RBSTEER_DAQP_NAME(RBSTEER_DAQP_PREFIX, remove_constraint, RBSTEER_REAL)
#define add_constraint RBSTEER_DAQP_NAME(RBSTEER_DAQP_PREFIX, add_constraint, RBSTEER_REAL)
#define compute_primal_and_fval RBSTEER_DAQP_NAME(RBSTEER_DAQP_PREFIX, compute_primal_and_fval, RBSTEER_REAL)
#define add_infeasible RBSTEER_DAQP_NAME(RBSTEER_DAQP_PREFIX, add_infeasible, RBSTEER_REAL)
#define remove_blocking RBSTEER_DAQP_NAME(RBSTEER_DAQP_PREFIX, remove_blocking, RBSTEER_REAL)
#define compute_CSP RBSTEER_DAQP_NAME(RBSTEER_DAQP_PREFIX, compute_CSP, RBSTEER_REAL)
#define compute_singular_direction RBSTEER_DAQP_NAME(RBSTEER_DAQP_PREFIX, compute_singular_direction, RBSTEER_REAL)
#define reorder_LDL RBSTEER_DAQP_NAME(RBSTEER_DAQP_PREFIX, reorder_LDL, RBSTEER_REAL)
#define pivot_last RBSTEER_DAQP_NAME(RBSTEER_DAQP_PREFIX, pivot_last, RBSTEER_REAL)
#define activate_constraints RBSTEER_DAQP_NAME(RBSTEER_DAQP_PREFIX, activate_constraints, RBSTEER_REAL)
#define deactivate_constraints RBSTEER_DAQP_NAME(RBSTEER_DAQP_PREFIX, deactivate_constraints, RBSTEER_REAL)
#define update_LDL_add RBSTEER_DAQP_NAME(RBSTEER_DAQP_PREFIX, update_LDL_add, RBSTEER_REAL)
#define update_LDL_remove RBSTEER_DAQP_NAME(RBSTEER_DAQP_PREFIX, update_LDL_remove, RBSTEER_REAL)

/* DAQP's sources are compiled as DAQP wrote them: the strict flags of rbsteer's own code (conversions,
 * shadowing, double promotion) are DAQP's own business here, and are not applied to them. */
#if defined(__GNUC__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wconversion"
#pragma GCC diagnostic ignored "-Wfloat-conversion"
#pragma GCC diagnostic ignored "-Wsign-conversion"
#pragma GCC diagnostic ignored "-Wdouble-promotion"
#pragma GCC diagnostic ignored "-Wfloat-equal"
#pragma GCC diagnostic ignored "-Wshadow"
#pragma GCC diagnostic ignored "-Wcast-qual"
#pragma GCC diagnostic ignored "-Wunused-parameter"
#pragma GCC diagnostic ignored "-Wunused-variable"
#pragma GCC diagnostic ignored "-Wmissing-prototypes"
#pragma GCC diagnostic ignored "-Wmissing-declarations"
#pragma GCC diagnostic ignored "-Wstrict-prototypes"
#pragma GCC diagnostic ignored "-Wpedantic"
#endif
#include "daqp/daqp.c"
#include "daqp/auxiliary.c"
#include "daqp/factorization.c"
#include "daqp/utils.c"
#if defined(__GNUC__)
#pragma GCC diagnostic pop
#endif
#undef sqrt

/* The reals and ints of work rbsteer_daqp_box takes for n variables (box constraints only: DAQP's
 * m = ms = n): the inverse Cholesky factor, the LDL factors of the working set, the LDP's data and
 * iterates (daqp_ldp's workspace, as api.c's allocate_daqp_workspace and setup_daqp_ldp size it). */
#define RBSTEER_DAQP_NREAL(n) ((((n) * ((n) + 1)) / 2) + ((((n) + 1) * ((n) + 2)) / 2) + (6 * (n)) + (5 * ((n) + 1)))
#define RBSTEER_DAQP_NINT(n) ((3 * (n)) + 1)

/* The QP  min 1/2 x' H x + g' x  s.t.  lb <= x <= ub  (H dense n x n, symmetric positive definite)
 * by DAQP, warm-started with the working set that lam0's signs give (lam0[i] < 0: lower bound i
 * active, > 0: upper; CasADi's sign convention), DAQP's settings at their defaults but the primal
 * tolerance (tol) and the iteration limit; in float, the zero tolerance (a pivot below it is
 * singular, a range ub - lb below it an equality) is 1e-6 instead of 1e-11, which is below float's
 * resolution of the LDL's O(1) pivots. Writes x, the bound multipliers lam (CasADi's signs) and
 * *iterations; returns DAQP's exit flag (1: optimal; a negative flag: infeasible, cycling, the
 * iteration limit, H not positive definite), x and lam the last iterate on any flag but 1. rw and iw
 * hold RBSTEER_DAQP_NREAL(n) and RBSTEER_DAQP_NINT(n) elements; DAQP reads h, g, lb and ub and writes
 * nothing else. */
static int rbsteer_daqp_box(int n, c_float *h, c_float *g, c_float *lb, c_float *ub, const c_float *lam0,
                            c_float tol, int iter_limit, c_float *x, c_float *lam, int *iterations,
                            c_float *rw, int *iw)
{
    DAQPProblem qp;
    DAQPSettings settings;
    DAQPWorkspace work;
    c_float *r = rw;
    int i, flag;
    const int packed = (n * (n + 1)) / 2;
    const int ldl = ((n + 1) * (n + 2)) / 2;

    settings.primal_tol = tol;
    settings.dual_tol = (c_float)DEFAULT_DUAL_TOL;
#ifdef DAQP_SINGLE_PRECISION
    settings.zero_tol = 1e-6f;
#else
    settings.zero_tol = (c_float)DEFAULT_ZERO_TOL;
#endif
    settings.pivot_tol = (c_float)DEFAULT_PIVOT_TOL;
    settings.progress_tol = (c_float)DEFAULT_PROG_TOL;
    settings.cycle_tol = DEFAULT_CYCLE_TOL;
    settings.iter_limit = iter_limit;
    settings.fval_bound = DAQP_INF;
    settings.eps_prox = (c_float)0;
    settings.eta_prox = (c_float)DEFAULT_ETA;
    settings.rho_soft = (c_float)DEFAULT_RHO_SOFT;
    settings.rel_subopt = (c_float)DEFAULT_REL_SUBOPT;
    settings.abs_subopt = (c_float)DEFAULT_ABS_SUBOPT;

    qp.n = n;
    qp.m = n;
    qp.ms = n;
    qp.H = h;
    qp.f = g;
    qp.A = NULL;
    qp.bupper = ub;
    qp.blower = lb;
    qp.sense = iw;
    for (i = 0; i < n; ++i) {
        iw[i] = (lam0[i] < (c_float)0) ? (ACTIVE | LOWER) : ((lam0[i] > (c_float)0) ? ACTIVE : 0);
    }

    work.qp = &qp;
    work.n = n;
    work.m = n;
    work.ms = n;
    work.Rinv = r;
    r += packed;
    work.L = r;
    r += ldl;
    work.v = r;
    r += n;
    work.dupper = r;
    r += n;
    work.dlower = r;
    r += n;
    work.scaling = r;
    r += n;
    work.u = r;
    work.x = r;
    r += n;
    work.xold = r;
    r += n;
    work.lam = r;
    r += n + 1;
    work.lam_star = r;
    r += n + 1;
    work.D = r;
    r += n + 1;
    work.xldl = r;
    r += n + 1;
    work.zldl = r;
    work.M = rw; /* no general constraints: M has n (m - ms) = 0 elements, and DAQP reads none */
    work.RinvD = NULL;
    work.sense = iw + n;
    work.WS = iw + (2 * n);
    work.fval = (c_float)0;
    work.soft_slack = (c_float)0;
    work.iterations = 0;
    work.settings = &settings;
    work.bnb = NULL;
    for (i = 0; i < n; ++i) {
        work.scaling[i] = (c_float)1;
    }
    reset_daqp_workspace(&work);

    flag = update_ldp(UPDATE_Rinv + UPDATE_M + UPDATE_v + UPDATE_d + UPDATE_sense, &work);
    if (flag >= 0) {
        reset_daqp_workspace(&work);
        if (activate_constraints(&work) < 0) {
            /* a working set DAQP cannot start from: start from the empty one (the equalities kept) */
            for (i = 0; i < n; ++i) {
                work.sense[i] &= ~ACTIVE;
                if ((work.sense[i] & IMMUTABLE) != 0) {
                    work.sense[i] |= ACTIVE;
                }
            }
            reset_daqp_workspace(&work);
            (void)activate_constraints(&work);
        }
        flag = daqp_ldp(&work);
        if (flag > 0) {
            ldp2qp_solution(&work);
        }
    }
    for (i = 0; i < n; ++i) {
        x[i] = (flag >= 0) ? work.x[i] : (c_float)0;
        lam[i] = (c_float)0;
    }
    if (flag > 0) {
        for (i = 0; i < work.n_active; ++i) {
            lam[work.WS[i]] = work.lam_star[i];
        }
    }
    *iterations = work.iterations;
    return flag;
}

/* Nothing of DAQP's but its types and rbsteer_daqp_box is left for the including file: its macros (NX, ACTIVE,
 * EXIT_OPTIMAL, ...) and the renaming are undefined here. */
#undef ACTIVE
#undef ARSUM
#undef BINARY
#undef DAQP_INF
#undef DEFAULT_ABS_SUBOPT
#undef DEFAULT_CYCLE_TOL
#undef DEFAULT_DUAL_TOL
#undef DEFAULT_ETA
#undef DEFAULT_ITER_LIMIT
#undef DEFAULT_PIVOT_TOL
#undef DEFAULT_PRIM_TOL
#undef DEFAULT_PROG_TOL
#undef DEFAULT_REL_SUBOPT
#undef DEFAULT_RHO_SOFT
#undef DEFAULT_ZERO_TOL
#undef EMPTY_IND
#undef EXIT_CYCLE
#undef EXIT_INFEASIBLE
#undef EXIT_ITERLIMIT
#undef EXIT_NONCONVEX
#undef EXIT_OPTIMAL
#undef EXIT_OVERDETERMINED_INITIAL
#undef EXIT_SOFT_OPTIMAL
#undef EXIT_UNBOUNDED
#undef IMMUTABLE
#undef IS_ACTIVE
#undef IS_BINARY
#undef IS_IMMUTABLE
#undef IS_LOWER
#undef IS_SIMPLE
#undef IS_SLACK_FIXED
#undef IS_SLACK_FREE
#undef IS_SOFT
#undef LOWER
#undef NX
#undef N_CONSTR
#undef N_SIMPLE
#undef R_OFFSET
#undef SET_ACTIVE
#undef SET_HARD
#undef SET_IMMUTABLE
#undef SET_INACTIVE
#undef SET_LOWER
#undef SET_MUTABLE
#undef SET_SLACK_FIXED
#undef SET_SLACK_FREE
#undef SET_SOFT
#undef SET_UPPER
#undef SLACK_FIXED
#undef SOFT
#undef SQUARE
#undef UPDATE_M
#undef UPDATE_Rinv
#undef UPDATE_d
#undef UPDATE_sense
#undef UPDATE_v
#undef daqp_ldp
#undef warmstart_workspace
#undef reset_daqp_workspace
#undef update_ldp
#undef update_Rinv
#undef update_M
#undef update_v
#undef update_d
#undef normalize_Rinv
#undef normalize_M
#undef remove_constraint
#undef add_constraint
#undef compute_primal_and_fval
#undef add_infeasible
#undef remove_blocking
#undef compute_CSP
#undef compute_singular_direction
#undef reorder_LDL
#undef pivot_last
#undef activate_constraints
#undef deactivate_constraints
#undef update_LDL_add
#undef update_LDL_remove
#undef DAQP_SINGLE_PRECISION
#endif /* RBSTEER_DAQP_PREFIX */
