/* fuzz_estimator.c: the libFuzzer target of an estimator's C API (init, params_default, params_set,
 * step), with the contract as its oracle (harness/fuzz.h): the codes in their documented order (x and
 * tau together, then dt, the parameters, the state), the state bit-identical and every output zero on
 * error, every output finite on RBSTEER_OK, no heap.
 *
 * Built per design by harness/fuzz.py: clang -fsanitize=fuzzer,address,undefined -DRBS=<prefix>
 * -DRBS_UP=<PREFIX> -DRBS_HEADER="<prefix>.h" -DRBS_FUZZ_DT=<its gyro sample>. Its step takes the
 * inputs applied over the last sample (tau) as well as x, and writes RBS_..._NO outputs. */
#include RBS_HEADER

#include "preamble.h"
#define FZ_ESTIMATOR 1
#include "fuzz.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    fz_step_input(data, size);
    return 0;
}
