/* Chain FMU: the n-link planar chain of docs/equations.md, n fixed at build time
 * (NTSMC_PLANT_N of chain_size.h, 1..NTSMC_PLANT_N_MAX; fmus.cmake builds
 * ntsmc_chain3 and ntsmc_chain6 from the subfolders of those names), integrated by fixed-step classic RK4 with the torques held over
 * each communication step. It also outputs its nominal model M0 (row-major) and
 * h0 = C0 + G0 for a controller's use_external_model.
 *
 * Value references (those of ntsmc_chain<n>/FMI<2|3>.xml), contiguous:
 * 0 time, 1 g, 2 friction, 3 h_max, then n each of m, l, b, tau, q, qdot, h0,
 * then the n*n entries of M0 row by row. */
#ifndef NTSMC_CHAIN_CONFIG_H
#define NTSMC_CHAIN_CONFIG_H

#include <stdbool.h>
#include <stdint.h>

#include "chain_size.h" /* NTSMC_PLANT_N, NTSMC_CHAIN_TOKEN, in the variant's folder (ntsmc_chain3/, ntsmc_chain6/) */
#include "ntsmc_plants.h"

#if NTSMC_PLANT_N < 1 || NTSMC_PLANT_N > NTSMC_PLANT_N_MAX
#error "NTSMC_PLANT_N must be in 1..NTSMC_PLANT_N_MAX"
#endif

#define CHAIN_N NTSMC_PLANT_N
#define NTSMC_STR2(x) #x
#define NTSMC_STR(x) NTSMC_STR2(x)
#define MODEL_NAME "ntsmc_chain" NTSMC_STR(NTSMC_PLANT_N)
/* each size its own token (a name-based UUID of MODEL_NAME, in chain_size.h and the size's modelDescription
 * templates), so that one size's modelDescription does not instantiate another size's binary */
#ifndef NTSMC_CHAIN_TOKEN
#error "chain_size.h must define NTSMC_CHAIN_TOKEN"
#endif
#define INSTANTIATION_TOKEN NTSMC_CHAIN_TOKEN
#define MODEL_STATE_MAGIC (0x4e544300u + 16u * (unsigned)NTSMC_PLANT_N) /* "NTC" + n */

enum {
    vr_time = 0,
    vr_g = 1,
    vr_friction = 2,
    vr_h_max = 3,
    vr_m = 4,
    vr_l = vr_m + CHAIN_N,
    vr_b = vr_l + CHAIN_N,
    vr_tau = vr_b + CHAIN_N,
    vr_q = vr_tau + CHAIN_N,
    vr_qdot = vr_q + CHAIN_N,
    vr_h0 = vr_qdot + CHAIN_N,
    vr_M0 = vr_h0 + CHAIN_N,
    N_VARIABLES = vr_M0 + CHAIN_N * CHAIN_N
};

typedef struct {
    ntsmc_chain_params chain;
    bool friction;  /* the joint friction b qdot, which the nominal model leaves out */
    double h_max;   /* largest RK4 step */
    double tau[NTSMC_PLANT_N_MAX];
    double q[NTSMC_PLANT_N_MAX], qdot[NTSMC_PLANT_N_MAX];
    double h0[NTSMC_PLANT_N_MAX];
    double M0[NTSMC_PLANT_N_MAX][NTSMC_PLANT_N_MAX]; /* M0[i][j], i, j < n */
} ModelData;

#endif
