/* The variable table of a model, one X-macro in its config.h, and what the wrapper derives from it.
 *
 * A model's config.h defines MODEL_TABLE_N (the joint count of its vectors: 1..8) and
 * MODEL_TABLE_STRIDE (the columns of a row of its matrices in ModelData), then lists every variable in
 * value-reference order as MODEL_VARIABLES(S, V, M):
 *   S(name, type, kind, field)  a scalar: modelDescription's `name`, at ModelData's `field`;
 *   V(name, kind, first)        a vector of Float64 elements name[1]..name[n], n = MODEL_TABLE_N, the
 *                               first at ModelData's `first`, the others the doubles after it;
 *   M(name, kind, first)        an n x n matrix of Float64 elements name[i,j], row-major from `first`
 *                               with MODEL_TABLE_STRIDE doubles a row.
 * `name` is an identifier: the variable's name is its spelling, its value reference vr_<name> (of its
 * first element) in the enum MODEL_VALUE_REFERENCES makes, whose last member N_TABLE_VARIABLES counts
 * the elements. model.c builds the ModelVariable table with MODEL_VARIABLE_ENTRIES. A Float64 that may
 * be +INF is one whose offset satisfies MODEL_MAY_BE_INF(offset), defined by config.h (default: none). */
#ifndef NTSMC_VARIABLE_TABLE_H
#define NTSMC_VARIABLE_TABLE_H

#if !defined(MODEL_TABLE_N) || MODEL_TABLE_N < 1 || MODEL_TABLE_N > 8
#error "config.h defines MODEL_TABLE_N in 1..8 before it includes variable_table.h"
#endif
#ifndef MODEL_TABLE_STRIDE
#define MODEL_TABLE_STRIDE MODEL_TABLE_N
#endif

/* ---- the value references: vr_<name> of a variable's first element ------------------------------ */
#define VT_VR_S(name, type, kind, field) vr_##name,
#define VT_VR_V(name, kind, first) vr_##name, vr_##name##_last_ = vr_##name + MODEL_TABLE_N - 1,
#define VT_VR_M(name, kind, first) vr_##name, vr_##name##_last_ = vr_##name + MODEL_TABLE_N * MODEL_TABLE_N - 1,
/* enum { vr_time, ..., N_TABLE_VARIABLES } of a table X-macro */
#define MODEL_VALUE_REFERENCES(TABLE) enum { TABLE(VT_VR_S, VT_VR_V, VT_VR_M) N_TABLE_VARIABLES }

/* ---- the ModelVariable entries (model.c, inside its static const table) ----------------------------- */
#ifndef MODEL_MAY_BE_INF
#define MODEL_MAY_BE_INF(off) false
#endif
#define VT_ENTRY(name, type, kind, off) {name, type, kind, (off), MODEL_MAY_BE_INF(off)},
#define VT_AT(first, k) (offsetof(ModelData, first) + (size_t)(k) * sizeof(double))
#define VT_S(name, type, kind, field) VT_ENTRY(#name, type, kind, offsetof(ModelData, field))
/* element j (1-based) of a vector, listed if the table has j joints */
#define VT_E(j, name, kind, first) VT_ENTRY(name "[" #j "]", Float64Type, kind, VT_AT(first, (j) - 1))
#define VT_NONE(j, name, kind, first)
/* element (i, j) of a matrix, at row i of MODEL_TABLE_STRIDE columns */
#define VT_ME(i, j, name, kind, first)                                                                         \
    VT_ENTRY(name "[" #i "," #j "]", Float64Type, kind, VT_AT(first, ((i) - 1) * MODEL_TABLE_STRIDE + (j) - 1))
#define VT_MNONE(i, j, name, kind, first)
#define VT_RNONE(i, name, kind, first)
#if MODEL_TABLE_N >= 2
#define VT_E2 VT_E
#define VT_M2 VT_ME
#define VT_R2 VT_ROW
#else
#define VT_E2 VT_NONE
#define VT_M2 VT_MNONE
#define VT_R2 VT_RNONE
#endif
#if MODEL_TABLE_N >= 3
#define VT_E3 VT_E
#define VT_M3 VT_ME
#define VT_R3 VT_ROW
#else
#define VT_E3 VT_NONE
#define VT_M3 VT_MNONE
#define VT_R3 VT_RNONE
#endif
#if MODEL_TABLE_N >= 4
#define VT_E4 VT_E
#define VT_M4 VT_ME
#define VT_R4 VT_ROW
#else
#define VT_E4 VT_NONE
#define VT_M4 VT_MNONE
#define VT_R4 VT_RNONE
#endif
#if MODEL_TABLE_N >= 5
#define VT_E5 VT_E
#define VT_M5 VT_ME
#define VT_R5 VT_ROW
#else
#define VT_E5 VT_NONE
#define VT_M5 VT_MNONE
#define VT_R5 VT_RNONE
#endif
#if MODEL_TABLE_N >= 6
#define VT_E6 VT_E
#define VT_M6 VT_ME
#define VT_R6 VT_ROW
#else
#define VT_E6 VT_NONE
#define VT_M6 VT_MNONE
#define VT_R6 VT_RNONE
#endif
#if MODEL_TABLE_N >= 7
#define VT_E7 VT_E
#define VT_M7 VT_ME
#define VT_R7 VT_ROW
#else
#define VT_E7 VT_NONE
#define VT_M7 VT_MNONE
#define VT_R7 VT_RNONE
#endif
#if MODEL_TABLE_N >= 8
#define VT_E8 VT_E
#define VT_M8 VT_ME
#define VT_R8 VT_ROW
#else
#define VT_E8 VT_NONE
#define VT_M8 VT_MNONE
#define VT_R8 VT_RNONE
#endif
#define VT_ELEMENTS(name, kind, first)                                                                         \
    VT_E(1, name, kind, first) VT_E2(2, name, kind, first) VT_E3(3, name, kind, first)                        \
    VT_E4(4, name, kind, first) VT_E5(5, name, kind, first) VT_E6(6, name, kind, first)                       \
    VT_E7(7, name, kind, first) VT_E8(8, name, kind, first)
#define VT_ROW(i, name, kind, first)                                                                           \
    VT_ME(i, 1, name, kind, first) VT_M2(i, 2, name, kind, first) VT_M3(i, 3, name, kind, first)              \
    VT_M4(i, 4, name, kind, first) VT_M5(i, 5, name, kind, first) VT_M6(i, 6, name, kind, first)              \
    VT_M7(i, 7, name, kind, first) VT_M8(i, 8, name, kind, first)
#define VT_ROWS(name, kind, first)                                                                             \
    VT_ROW(1, name, kind, first) VT_R2(2, name, kind, first) VT_R3(3, name, kind, first)                      \
    VT_R4(4, name, kind, first) VT_R5(5, name, kind, first) VT_R6(6, name, kind, first)                       \
    VT_R7(7, name, kind, first) VT_R8(8, name, kind, first)
#define VT_V(name, kind, first) VT_ELEMENTS(#name, kind, first)
#define VT_M(name, kind, first) VT_ROWS(#name, kind, first)
/* the initialisers of ModelVariable variables[N_TABLE_VARIABLES], in value-reference order */
#define MODEL_VARIABLE_ENTRIES(TABLE) TABLE(VT_S, VT_V, VT_M)

#endif
