/* fuzz_nmpc.c: the libFuzzer target of an NMPC design's C API (init, params_default, params_set,
 * step), with the contract as its oracle (harness/fuzz.h).
 *
 * Built per design by harness/fuzz.py: clang -fsanitize=fuzzer,address,undefined -DRBS=<prefix>
 * -DRBS_UP=<PREFIX> -DRBS_HEADER="<prefix>.h" -DRBS_FUZZ_DT=<its sample> -DRBS_TAU_BOUND=<the
 * parameter that bounds |tau_i|>. The state is bytes to the oracle: no field of it is named here,
 * so a field added to it changes nothing; whether a state is valid is decided by the codes alone. */
#include RBS_HEADER

#include "preamble.h"
#include "fuzz.h"

#ifndef RBS_TAU_BOUND
#error "RBS_TAU_BOUND (the parameter that bounds every |tau_i| on RBSTEER_OK) is defined by harness/fuzz.py"
#endif

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    fz_step_input(data, size);
    return 0;
}
