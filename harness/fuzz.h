/* fuzz.h: what every kind's libFuzzer target shares: the decoder of the fuzzer's bytes into C API
 * inputs, the heap counter, and the contract as an oracle (the codes in their documented order,
 * outputs zero on error and finite on RBSTEER_OK, the state bit-identical on error).
 *
 * Included after preamble.h by fuzz_closed_form.c, fuzz_nmpc.c and fuzz_estimator.c (harness/fuzz.py
 * builds them with clang -fsanitize=fuzzer,address,undefined). A broken promise prints one line,
 * "rbsteer-fuzz: contract violation: ...", and aborts: libFuzzer writes the input that did it. */
#ifndef RBSTEER_HARNESS_FUZZ_H
#define RBSTEER_HARNESS_FUZZ_H

#include <float.h>
#include <math.h>
#include <pthread.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include <sanitizer/allocator_interface.h>

/* ---- a violation ends the run ---- */

static void fz_violation(const char *what, const char *fn, int rc)
{
    fprintf(stderr, "rbsteer-fuzz: contract violation: %s: %s (returned %d)\n", fn, what, rc);
    fflush(stderr);
    abort();
}

/* ---- no heap: every allocation and free while an API call runs is counted (ASan's hooks) ----
 * Only the fuzzing thread's: libFuzzer's own threads allocate too (its RSS thread frees its start
 * state as it starts, during the first input). */

static volatile int fz_in_api = 0;
static volatile long fz_heap_calls = 0;
static pthread_t fz_api_thread;

static void fz_count(void)
{
    if (fz_in_api && pthread_equal(pthread_self(), fz_api_thread)) {
        ++fz_heap_calls;
    }
}

static void fz_malloc_hook(const volatile void *ptr, size_t size)
{
    (void)ptr;
    (void)size;
    fz_count();
}

static void fz_free_hook(const volatile void *ptr)
{
    (void)ptr;
    fz_count();
}

static void fz_install_heap_hooks(void)
{
    fz_api_thread = pthread_self();
    (void)__sanitizer_install_malloc_and_free_hooks(fz_malloc_hook, fz_free_hook);
}

/* rc = call, with the heap watched: FZ_CALL(rc, "step", FN(_step)(...)). */
#define FZ_CALL(rc, fn, call)                                                                       \
    do {                                                                                            \
        fz_heap_calls = 0;                                                                          \
        fz_in_api = 1;                                                                              \
        (rc) = (call);                                                                              \
        fz_in_api = 0;                                                                              \
        if (fz_heap_calls != 0) {                                                                   \
            fz_violation("used the heap (malloc, calloc, realloc or free)", (fn), (rc));            \
        }                                                                                           \
    } while (0)

/* ---- the decoder: bytes past the end read as zeros, and zeros decode to the defaults ---- */

typedef struct {
    const uint8_t *data;
    size_t size, at;
} fz_bytes;

static uint8_t fz_byte(fz_bytes *b)
{
    return (b->at < b->size) ? b->data[b->at++] : (uint8_t)0;
}

static void fz_raw(fz_bytes *b, void *out, size_t n)
{
    size_t i;
    for (i = 0; i < n; ++i) {
        ((uint8_t *)out)[i] = fz_byte(b);
    }
}

/* d in the working precision; a finite double beyond its range is the infinity of its sign (a float
 * build: converting it is undefined behaviour). */
static rbsteer_real fz_real_of(double d)
{
    if ((sizeof(rbsteer_real) < sizeof(double)) && isfinite(d) && (fabs(d) > FLT_MAX)) {
        return (rbsteer_real)((d > 0) ? HUGE_VALF : -HUGE_VALF);
    }
    return (rbsteer_real)d;
}

/* One value: a tag byte, then what the tag reads. Zero: ``usual`` (a default, or 0). The other tags
 * reach what the contract must survive: ``usual`` scaled by a power of two, any bit pattern, NaN,
 * +-infinity, the largest finite values, denormals, +-0 and negative values. */
static rbsteer_real fz_value(fz_bytes *b, rbsteer_real usual)
{
    uint8_t tag = fz_byte(b);
    uint8_t arg;
    rbsteer_real raw;
    int sign;
    switch (tag % 16u) {
    case 0: case 1: case 2: case 3: case 4: case 5:
        return usual;
    case 6: case 7: /* usual * 2^((arg - 128) / 8), either sign */
        arg = fz_byte(b);
        return fz_real_of((double)usual * ldexp(1.0, ((int)arg - 128) / 8) * ((tag & 16u) ? -1.0 : 1.0));
    case 8: /* a small number: int16 / 256 */
        arg = fz_byte(b);
        return fz_real_of((double)(int16_t)(uint16_t)(((unsigned)fz_byte(b) << 8) | arg) / 256.0);
    case 9: /* any bit pattern */
        fz_raw(b, &raw, sizeof raw);
        return raw;
    case 10:
        return fz_real_of(NAN);
    case 11:
        return fz_real_of(INFINITY);
    case 12:
        return fz_real_of(-INFINITY);
    default:
        break;
    }
    sign = (tag & 16u) ? -1 : 1;
    switch (tag % 16u) {
    case 13: /* huge: whose square, or product with another, overflows */
        return fz_real_of(sign * ((tag & 32u) ? (double)(sizeof(rbsteer_real) < sizeof(double) ? FLT_MAX : DBL_MAX)
                                              : ((sizeof(rbsteer_real) < sizeof(double)) ? 1e20 : 1e155)));
    case 14: /* denormal, or the least normal */
        return fz_real_of(sign * ((tag & 32u) ? (double)((sizeof(rbsteer_real) < sizeof(double)) ? FLT_MIN : DBL_MIN)
                                              : ((sizeof(rbsteer_real) < sizeof(double)) ? 1e-40 : 4.9e-324)));
    default: /* 15: +-0, or -usual */
        return (tag & 32u) ? (rbsteer_real)(-usual) : (rbsteer_real)(sign * 0.0);
    }
}

/* The controller state as bytes (no field is named): ``mode`` 0 keeps ``s``; otherwise up to three
 * edits, each a value at a real-aligned offset, a byte anywhere, or (rarely) every byte from the input. */
static void fz_edit_state(fz_bytes *b, void *s, size_t size)
{
    uint8_t *bytes = (uint8_t *)s;
    unsigned n = fz_byte(b) % 4u, k;
    if (n == 3u && (fz_byte(b) & 1u)) {
        fz_raw(b, s, size);
        return;
    }
    for (k = 0; k < n; ++k) {
        uint8_t how = fz_byte(b);
        size_t at = ((size_t)fz_byte(b) << 8) | fz_byte(b);
        if ((how & 1u) && size >= sizeof(rbsteer_real)) {
            rbsteer_real v = fz_value(b, (rbsteer_real)0);
            at = (at % (size / sizeof(rbsteer_real))) * sizeof(rbsteer_real);
            (void)memcpy(bytes + at, &v, sizeof v);
        } else {
            bytes[at % size] = fz_byte(b);
        }
    }
}

/* ---- the oracle ---- */

/* What the calls so far have shown of one state: the STATE check is the state's own, whatever x, dt
 * and the parameters are, so every call that reaches it must answer alike. */
enum { FZ_STATE_UNKNOWN = 0, FZ_STATE_VALID = 1, FZ_STATE_REFUSED = 2 };

/* The inputs' verdicts before the call, each by the contract alone. */
typedef struct {
    int null;   /* a required pointer is NULL */
    int x_bad;  /* x has a NaN or an infinity */
    int dt_bad; /* dt is not finite or not > 0 (calls with dt only) */
    int p_bad;  /* params_set refuses the values */
    int dt_rule_bad; /* with valid values, dt breaks a sampling rule (FZ_DT_RULE_BAD; calls with dt only) */
} fz_inputs;

static int fz_finite_all(const rbsteer_real *v, int n)
{
    int i;
    for (i = 0; i < n; ++i) {
        if (!isfinite(v[i])) {
            return 0;
        }
    }
    return 1;
}

/* The code rc of ``fn`` against the documented order: the first failing check decides it; when
 * none fails, rc is OK, STATE or RESULT, and STATE as every other call on the same state said. */
static void fz_check_code(const char *fn, int rc, const fz_inputs *in, int with_dt, int *state_seen)
{
    int want = in->null ? RBSTEER_ERR_NULL : in->x_bad ? RBSTEER_ERR_X
             : (with_dt && in->dt_bad) ? RBSTEER_ERR_DT : in->p_bad ? RBSTEER_ERR_PARAM
             : (with_dt && in->dt_rule_bad) ? RBSTEER_ERR_DT : -1;
    if (want >= 0) {
        if (rc != want) {
            fprintf(stderr, "rbsteer-fuzz: expected code %d by the documented order\n", want);
            fz_violation("a code out of the documented order", fn, rc);
        }
        return;
    }
    if (rc != RBSTEER_OK && rc != RBSTEER_ERR_STATE && rc != RBSTEER_ERR_RESULT) {
        fz_violation("a code that names an input the contract accepts", fn, rc);
    }
    if (rc == RBSTEER_ERR_STATE) {
        if (*state_seen == FZ_STATE_VALID) {
            fz_violation("RBSTEER_ERR_STATE for a state accepted before", fn, rc);
        }
        *state_seen = FZ_STATE_REFUSED;
    } else {
        if (*state_seen == FZ_STATE_REFUSED) {
            fz_violation("a state refused before (RBSTEER_ERR_STATE) accepted now", fn, rc);
        }
        *state_seen = FZ_STATE_VALID;
    }
}

/* On an error every output (n values at out, NULL skipped) is zero; on OK every one is finite. */
static void fz_check_output(const char *fn, int rc, const rbsteer_real *out, int n)
{
    int i;
    if (out == NULL) {
        return;
    }
    for (i = 0; i < n; ++i) {
        if (rc != RBSTEER_OK && out[i] != (rbsteer_real)0) {
            fz_violation("an output not zero on error", fn, rc);
        }
        if (rc == RBSTEER_OK && !isfinite(out[i])) {
            fz_violation("an output not finite on RBSTEER_OK", fn, rc);
        }
    }
}

/* On an error the state is bit-identical to ``before``; a const state never changes. */
static void fz_check_state(const char *fn, int rc, const void *state, const void *before, size_t size, int may_write)
{
    if ((rc != RBSTEER_OK || !may_write) && memcmp(state, before, size) != 0) {
        fz_violation(may_write ? "the state changed on error" : "a const state changed", fn, rc);
    }
}

/* Every output slot of ``v`` poisoned, so that "zero on error" and "written on OK" mean something. */
static void fz_poison(rbsteer_real *v, int n)
{
    int i;
    for (i = 0; i < n; ++i) {
        v[i] = fz_real_of(NAN);
    }
}

/* ---- what every kind's API has: the parameters (their X-macro), params_default and params_set ---- */

/* The step's shape. A controller's: step(state, params, x, dt, tau_out[NU]). An estimator's (FZ_ESTIMATOR,
 * defined by fuzz_estimator.c): step(state, params, x, tau[NU], dt, out[NO]), tau an input checked with x. */
#ifdef FZ_ESTIMATOR
#define FZ_NIN NU
#define FZ_NOUT M(_NO)
#else
#define FZ_NIN 0
#define FZ_NOUT NU
#endif
#define FZ_IN_ROOM ((FZ_NIN > 0) ? FZ_NIN : 1)

/* Whether dt breaks a sampling rule of valid parameters p: a target whose C API states such rules
 * defines it before including this file (the closed-form target: its dt_check); none by default. */
#ifndef FZ_DT_RULE_BAD
#define FZ_DT_RULE_BAD(p, dt) 0
#endif

typedef CAT(RBS, _state) fz_state;
typedef CAT(RBS, _params) fz_params;

#ifndef RBS_FUZZ_DT
#error "RBS_FUZZ_DT (the design's usual sample period) is defined by harness/fuzz.py"
#endif

/* The reference inputs: x of 0.1 on every axis, an estimator's tau of 0, the usual dt, the default parameters. */
static rbsteer_real fz_x_ref[NX];
static rbsteer_real fz_u_ref[FZ_IN_ROOM];
static fz_params fz_p_default;
/* The states a fuzzed state starts from: init's, and one after an OK step from it (warm). */
static fz_state fz_cold, fz_warm;

/* values[NP] decoded around the defaults and stored in *p as given, valid or not (the X-macro, so no
 * field is named here); params_set on the same values must refuse them leaving its struct
 * bit-identical, or store each one bit for bit. Sets in->p_bad to its verdict. */
static void fz_decode_params(fz_bytes *b, uint8_t nulls, rbsteer_real values[NP], fz_params *p, fz_inputs *in)
{
    fz_params set = fz_p_default, before = fz_p_default;
    int i = 0, rc;
#define FZ_DECODE(f) values[i] = fz_value(b, fz_p_default.f); ++i;
#define FZ_STORE(f) p->f = values[i]; ++i;
#define FZ_STORED(f) if (memcmp(&set.f, &values[i], sizeof values[i]) != 0) { \
        fz_violation("a field does not hold the value given for it", "params_set", rc); } ++i;
    M(_PARAM_FIELDS)(FZ_DECODE)
    i = 0;
    M(_PARAM_FIELDS)(FZ_STORE)
    if (nulls & 1u) {
        FZ_CALL(rc, "params_set", FN(_params_set)(NULL, values));
        if (rc != RBSTEER_ERR_NULL) {
            fz_violation("a NULL params not RBSTEER_ERR_NULL", "params_set", rc);
        }
    }
    if (nulls & 2u) {
        FZ_CALL(rc, "params_set", FN(_params_set)(&set, NULL));
        if (rc != RBSTEER_ERR_NULL || memcmp(&set, &before, sizeof set) != 0) {
            fz_violation("NULL values not RBSTEER_ERR_NULL with params unchanged", "params_set", rc);
        }
    }
    FZ_CALL(rc, "params_set", FN(_params_set)(&set, values));
    if (rc == RBSTEER_OK) {
        i = 0;
        M(_PARAM_FIELDS)(FZ_STORED)
    } else if (rc == RBSTEER_ERR_PARAM) {
        if (memcmp(&set, &before, sizeof set) != 0) {
            fz_violation("params changed on error", "params_set", rc);
        }
    } else {
        fz_violation("a code other than RBSTEER_OK or RBSTEER_ERR_PARAM", "params_set", rc);
    }
    if (!fz_finite_all(values, NP) && rc == RBSTEER_OK) {
        fz_violation("a value not finite accepted", "params_set", rc);
    }
#undef FZ_DECODE
#undef FZ_STORE
#undef FZ_STORED
    in->p_bad = (rc != RBSTEER_OK);
}

static int fz_step(const char *why, fz_state *s, const fz_params *p, const rbsteer_real *x, const rbsteer_real *u,
                   rbsteer_real dt, uint8_t nulls, const fz_inputs *in, int *state_seen);

/* Once, in the first input (so that a violation here has a reproducer too): the heap hooks, the NULL
 * answers of init and params_default, the reference inputs, and the states to start from. */
static void fz_setup(void)
{
    static int done = 0;
    fz_inputs good = {0, 0, 0, 0, 0};
    int i, rc, seen = FZ_STATE_VALID;
    if (done) {
        return;
    }
    done = 1;
    fz_install_heap_hooks();
    FZ_CALL(rc, "init", FN(_init)(NULL));
    if (rc != RBSTEER_ERR_NULL) {
        fz_violation("init(NULL) not RBSTEER_ERR_NULL", "init", rc);
    }
    FZ_CALL(rc, "params_default", FN(_params_default)(NULL));
    if (rc != RBSTEER_ERR_NULL) {
        fz_violation("params_default(NULL) not RBSTEER_ERR_NULL", "params_default", rc);
    }
    memset(&fz_p_default, 0, sizeof fz_p_default);
    FZ_CALL(rc, "params_default", FN(_params_default)(&fz_p_default));
    if (rc != RBSTEER_OK) {
        fz_violation("params_default not RBSTEER_OK", "params_default", rc);
    }
    memset(&fz_cold, 0, sizeof fz_cold);
    FZ_CALL(rc, "init", FN(_init)(&fz_cold));
    if (rc != RBSTEER_OK) {
        fz_violation("init not RBSTEER_OK", "init", rc);
    }
    for (i = 0; i < NX; ++i) {
        fz_x_ref[i] = (rbsteer_real)0.1;
    }
    (void)memcpy(&fz_warm, &fz_cold, sizeof fz_warm);
    if (fz_step("step from init", &fz_warm, &fz_p_default, fz_x_ref, fz_u_ref, (rbsteer_real)RBS_FUZZ_DT, 0, &good,
                &seen) != RBSTEER_OK) {
        fz_violation("the reference inputs from init not RBSTEER_OK", "step", -1);
    }
}

/* step on *s, every promise checked; a pointer i with bit i of ``nulls`` (state, params, x, the output, an
 * estimator's tau) passed as NULL. Returns the code. */
static int fz_step(const char *why, fz_state *s, const fz_params *p, const rbsteer_real *x, const rbsteer_real *u,
                   rbsteer_real dt, uint8_t nulls, const fz_inputs *in, int *state_seen)
{
    fz_state before;
    rbsteer_real tau[FZ_NOUT];
    fz_inputs call = *in;
    int rc, i;
    (void)memcpy(&before, s, sizeof before); /* the bytes, padding too: memcmp compares them */
    call.null = call.null || (nulls & ((FZ_NIN > 0) ? 31u : 15u)) != 0;
    fz_poison(tau, FZ_NOUT);
#ifdef FZ_ESTIMATOR
    FZ_CALL(rc, why, FN(_step)((nulls & 1u) ? NULL : s, (nulls & 2u) ? NULL : p, (nulls & 4u) ? NULL : x,
                               (nulls & 16u) ? NULL : u, dt, (nulls & 8u) ? NULL : tau));
#else
    (void)u;
    FZ_CALL(rc, why, FN(_step)((nulls & 1u) ? NULL : s, (nulls & 2u) ? NULL : p, (nulls & 4u) ? NULL : x, dt,
                               (nulls & 8u) ? NULL : tau));
#endif
    fz_check_code(why, rc, &call, 1, state_seen);
    fz_check_output(why, rc, (nulls & 8u) ? NULL : tau, FZ_NOUT);
    fz_check_state(why, rc, s, &before, sizeof before, 1);
#ifdef RBS_TAU_BOUND
    for (i = 0; rc == RBSTEER_OK && i < NU; ++i) {
        if (!(fabs((double)tau[i]) <= (double)p->RBS_TAU_BOUND)) {
            fz_violation("|tau_i| > the bound the header states", why, rc);
        }
    }
#else
    (void)i;
#endif
    return rc;
}

/* One fuzzer input decoded: a flags byte (bit 7: the low bits pick NULL pointers), x, dt, the
 * parameters, which state to start from and its edits. */
typedef struct {
    uint8_t nulls;
    rbsteer_real x[NX], u[FZ_IN_ROOM], dt, values[NP];
    fz_params p;
    fz_state s;
    int edited;
    fz_inputs in;
} fz_case;

static void fz_decode(fz_bytes *b, fz_case *c)
{
    uint8_t flags = fz_byte(b), mode;
    int i;
    memset(&c->in, 0, sizeof c->in);
    c->nulls = (flags & 0x80u) ? (uint8_t)(flags & 0x7fu) : (uint8_t)0;
    for (i = 0; i < NX; ++i) {
        c->x[i] = fz_value(b, fz_x_ref[i]);
    }
    c->u[0] = (rbsteer_real)0;
    for (i = 0; i < FZ_NIN; ++i) {
        c->u[i] = fz_value(b, fz_u_ref[i]);
    }
    c->dt = fz_value(b, (rbsteer_real)RBS_FUZZ_DT);
    fz_decode_params(b, (uint8_t)(c->nulls >> 5), c->values, &c->p, &c->in);
    mode = fz_byte(b);
    (void)memcpy(&c->s, (mode & 1u) ? &fz_warm : &fz_cold, sizeof c->s);
    c->edited = (mode & 2u) != 0;
    if (c->edited) {
        fz_edit_state(b, &c->s, sizeof c->s);
    }
    c->in.x_bad = !fz_finite_all(c->x, NX) || !fz_finite_all(c->u, FZ_NIN);
    c->in.dt_bad = !(isfinite(c->dt) && c->dt > (rbsteer_real)0);
    c->in.dt_rule_bad = !c->in.dt_bad && !c->in.p_bad && FZ_DT_RULE_BAD(&c->p, c->dt);
}

/* One input: the setup once, then its case decoded, and what is known of its state (init's and the
 * warm one are valid; an edited one is not known yet). */
static void fz_begin(const uint8_t *data, size_t size, fz_case *c, int *state_seen)
{
    fz_bytes b;
    b.data = data;
    b.size = size;
    b.at = 0;
    fz_setup();
    fz_decode(&b, c);
    *state_seen = c->edited ? FZ_STATE_UNKNOWN : FZ_STATE_VALID;
}

/* The step of a decoded case, then what follows from the contract: a state an OK step leaves is
 * accepted by the next call, and a state's verdict is the same with the reference inputs. */
static void fz_step_case(const fz_case *c, int *state_seen)
{
    fz_inputs good = {0, 0, 0, 0, 0};
    fz_state s, again;
    int rc, seen_next = FZ_STATE_VALID;
    (void)memcpy(&s, &c->s, sizeof s);
    rc = fz_step("step", &s, &c->p, c->x, c->u, c->dt, c->nulls, &c->in, state_seen);
    if (rc == RBSTEER_OK) {
        (void)memcpy(&again, &s, sizeof again);
        (void)fz_step("step after an OK step", &again, &fz_p_default, fz_x_ref, fz_u_ref, (rbsteer_real)RBS_FUZZ_DT,
                      0, &good, &seen_next);
    }
    if (c->edited && *state_seen != FZ_STATE_UNKNOWN) {
        (void)memcpy(&again, &c->s, sizeof again);
        (void)fz_step("step with the reference inputs", &again, &fz_p_default, fz_x_ref, fz_u_ref,
                      (rbsteer_real)RBS_FUZZ_DT, 0, &good, state_seen);
    }
}

/* One input of a kind whose API is its step alone (an NMPC design, an estimator): the case decoded and stepped. */
static inline void fz_step_input(const uint8_t *data, size_t size)
{
    fz_case c;
    int state_seen;
    fz_begin(data, size, &c, &state_seen);
    fz_step_case(&c, &state_seen);
}

#endif /* RBSTEER_HARNESS_FUZZ_H */
