/* fuzz_closed_form.c: the libFuzzer target of a closed-form law's C API (init, params_default,
 * params_set, step, control, update), with the contract as its oracle (harness/fuzz.h).
 *
 * Built per design by harness/fuzz.py: clang -fsanitize=fuzzer,address,undefined -DRBS=<prefix>
 * -DRBS_UP=<PREFIX> -DRBS_HEADER="<prefix>.h" -DRBS_FUZZ_DT=<dt>. The law states no torque bound
 * (its header), so an OK output need only be finite. */
#include RBS_HEADER

#include "preamble.h"

/* The sampling rules step states (its header): dt_check decides them without a state, and step must
 * agree, in the documented order (after the parameters). dt_check's own codes are checked below. */
#define FZ_DT_RULE_BAD(p, dt) (FN(_dt_check)((p), (dt)) == RBSTEER_ERR_DT)

#include "fuzz.h"

/* update's output: NXI values (room for one when NXI is 0, where it may be NULL). */
#define XI_ROOM ((NXI > 0) ? NXI : 1)

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

/* control and update on the case's state (const: it must never change), against the same verdicts
 * as step (no dt); bits 0-2 of nulls as step's, bit 3 control's u_out and update's xi_dot_out, bit 4
 * control's tau_out. */
static void laws(const fz_case *c, int *state_seen)
{
    fz_state s;
    rbsteer_real u[NU], tau[NU], xi_dot[XI_ROOM];
    fz_inputs in = c->in;
    uint8_t n = c->nulls;
    int rc;
    const fz_state *sp = (n & 1u) ? NULL : &s;
    const fz_params *pp = (n & 2u) ? NULL : &c->p;
    const rbsteer_real *xp = (n & 4u) ? NULL : c->x;

    (void)memcpy(&s, &c->s, sizeof s);
    in.null = (n & 31u) != 0;
    fz_poison(u, NU);
    fz_poison(tau, NU);
    FZ_CALL(rc, "control", FN(_control)(sp, pp, xp, (n & 8u) ? NULL : u, (n & 16u) ? NULL : tau));
    fz_check_code("control", rc, &in, 0, state_seen);
    fz_check_output("control", rc, (n & 8u) ? NULL : u, NU);
    fz_check_output("control", rc, (n & 16u) ? NULL : tau, NU);
    fz_check_state("control", rc, &s, &c->s, sizeof s, 0);

    in.null = (n & 7u) != 0 || ((n & 8u) && NXI > 0);
    fz_poison(xi_dot, XI_ROOM);
    FZ_CALL(rc, "update", FN(_update)(sp, pp, xp, (n & 8u) ? NULL : xi_dot));
    fz_check_code("update", rc, &in, 0, state_seen);
    fz_check_output("update", rc, (n & 8u) ? NULL : xi_dot, NXI);
    fz_check_state("update", rc, &s, &c->s, sizeof s, 0);
}

/* dt_check against the same verdicts: NULL params, then dt, then the parameters; with both valid,
 * OK or RBSTEER_ERR_DT (the sampling rules, which step must then agree with: fz_check_code). */
static void dt_check(const fz_case *c)
{
    int rc, want = c->in.dt_bad ? RBSTEER_ERR_DT : c->in.p_bad ? RBSTEER_ERR_PARAM : -1;
    FZ_CALL(rc, "dt_check", FN(_dt_check)(NULL, c->dt));
    if (rc != RBSTEER_ERR_NULL) {
        fz_violation("a NULL params not RBSTEER_ERR_NULL", "dt_check", rc);
    }
    FZ_CALL(rc, "dt_check", FN(_dt_check)(&c->p, c->dt));
    if ((want >= 0 && rc != want) || (want < 0 && rc != RBSTEER_OK && rc != RBSTEER_ERR_DT)) {
        fz_violation("a code out of the documented order", "dt_check", rc);
    }
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    fz_case c;
    int state_seen;
    fz_begin(data, size, &c, &state_seen);
    dt_check(&c);
    laws(&c, &state_seen);
    fz_step_case(&c, &state_seen);
    return 0;
}
