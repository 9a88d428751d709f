/* read_doubles.h: the harness programs' one reader of doubles from their text files (preamble.h includes
 * it for the programs of one design; composed.c, of two, includes it alone). */
#ifndef RBSTEER_HARNESS_READ_DOUBLES_H
#define RBSTEER_HARNESS_READ_DOUBLES_H

#include <stdio.h>
#include <stdlib.h>

/* n doubles from f, each as strtod reads it (so "nan", "inf" and hex floats too); 0 on a short read or a
 * token that is not a number as a whole (strtod would read "np.float64(0.001)" as 0 and say nothing). */
static inline int read_doubles(FILE *f, double *v, int n)
{
    int i;
    char tok[64];
    for (i = 0; i < n; ++i) {
        char *end = NULL;
        if (fscanf(f, "%63s", tok) != 1) {
            return 0;
        }
        v[i] = strtod(tok, &end);
        if (end == tok || *end != '\0') {
            return 0;
        }
    }
    return 1;
}

#endif /* RBSTEER_HARNESS_READ_DOUBLES_H */
