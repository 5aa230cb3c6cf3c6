/* Chain FMU: the n-link planar chain of docs/equations.md, n fixed at build time
 * (NTSMC_PLANT_N of chain_size.h, 1..NTSMC_PLANT_N_MAX; fmus.cmake builds
 * ntsmc_chain3 and ntsmc_chain6 from the subfolders of those names), integrated by fixed-step classic RK4 with the torques held over
 * each communication step. It also outputs its nominal model M0 (row-major) and
 * h0 = C0 + G0 for a controller's use_external_model.
 *
 * Value references (those of ntsmc_chain<n>/FMI<2|3>.xml), contiguous, in the order of the table
 * below: 0 time, 1 g, 2 friction, 3 h_max, then n each of m, l, b, tau, q, qdot, h0, then the n*n
 * entries of M0 row by row. */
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

/* Every variable in value-reference order (variable_table.h): S a scalar (name, type, kind, field), V a
 * vector of the n links (name, kind, array), M the n x n matrix M0 (row-major, NTSMC_PLANT_N_MAX columns
 * a row). */
#define CHAIN_VARIABLES(S, V, M)                                                                               \
    S(time, Float64Type, Independent, q[0])                                                                    \
    S(g, Float64Type, TunableParameter, chain.g)                                                               \
    S(friction, BooleanType, FixedParameter, friction)                                                         \
    S(h_max, Float64Type, TunableParameter, h_max)                                                             \
    V(m, TunableParameter, chain.m)                                                                            \
    V(l, TunableParameter, chain.l)                                                                            \
    V(b, TunableParameter, chain.b)                                                                            \
    V(tau, Input, tau)                                                                                         \
    V(q, ExactOutput, q)                                                                                       \
    V(qdot, ExactOutput, qdot)                                                                                 \
    V(h0, CalculatedOutput, h0)                                                                                \
    M(M0, CalculatedOutput, M0)

#define MODEL_TABLE_N CHAIN_N
#define MODEL_TABLE_STRIDE NTSMC_PLANT_N_MAX
#include "variable_table.h"
MODEL_VALUE_REFERENCES(CHAIN_VARIABLES);
#define N_VARIABLES N_TABLE_VARIABLES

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
