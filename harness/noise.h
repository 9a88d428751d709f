/* noise.h: the harness programs' Gaussian noise, one stream a seed: splitmix64 and Box-Muller.
 * One definition for nmpc_harness.c's soak and composed.c; harness/noise.py draws the same numbers in
 * Python (the same integer steps, then the same libm calls), so a run in C and its Python reference see
 * the same measurements. */
#ifndef RBSTEER_HARNESS_NOISE_H
#define RBSTEER_HARNESS_NOISE_H

#include <math.h>

/* splitmix64: a uniform in (0, 1), advancing *z. */
static double uniform01(unsigned long long *z)
{
    unsigned long long r;
    *z += 0x9E3779B97F4A7C15ULL;
    r = *z;
    r = (r ^ (r >> 30)) * 0xBF58476D1CE4E5B9ULL;
    r = (r ^ (r >> 27)) * 0x94D049BB133111EBULL;
    r ^= r >> 31;
    return ((double)(r >> 11) + 0.5) * (1.0 / 9007199254740992.0);
}

/* A standard normal from two uniforms (Box-Muller, the cosine branch). */
static double gaussian(unsigned long long *z)
{
    double u = uniform01(z), v = uniform01(z);
    return sqrt(-2.0 * log(u)) * cos(6.283185307179586 * v);
}

#endif /* RBSTEER_HARNESS_NOISE_H */
