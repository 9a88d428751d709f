/* preamble.h: what every harness program built for one design shares: the design's names by
 * token pasting, its sizes, and one reader of doubles. One definition for harness.c,
 * nmpc_harness.c, bench.c, campaign.c, soak.c and drift.c.
 *
 * Before including: the design's header (RBS_HEADER), and RBS and RBS_UP defined as the design's
 * prefix in lower and upper case (harness/build.py's harness_units passes them). */
#ifndef RBSTEER_HARNESS_PREAMBLE_H
#define RBSTEER_HARNESS_PREAMBLE_H

#include "read_doubles.h"

#include <stdio.h>
#include <stdlib.h>

#define CAT_(a, b) a##b
#define CAT(a, b) CAT_(a, b)
#define FN(name) CAT(RBS, name) /* FN(_step): the design's rbs_<design>_step */
#define M(name) CAT(RBS_UP, name) /* M(_NX): the design's RBS_<DESIGN>_NX */
#define NX M(_NX)
#define NU M(_NU)
#define NP M(_NP)
#define NXI M(_NXI) /* a closed-form design's controller states (an NMPC design has none) */

#endif /* RBSTEER_HARNESS_PREAMBLE_H */
