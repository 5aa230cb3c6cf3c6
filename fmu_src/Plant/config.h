/* Plant FMU: the two-link arm (47)-(49) of Tran & Kang (2015), integrated by
 * fixed-step classic RK4 with the input torque held over each communication
 * step. The value references of the table below are those of FMI2.xml and FMI3.xml. */
#ifndef NTSMC_PLANT_CONFIG_H
#define NTSMC_PLANT_CONFIG_H

#include <stdbool.h>
#include <stdint.h>

#include "ntsmc_core.h"

#define MODEL_IDENTIFIER ntsmc_plant
#define MODEL_NAME "ntsmc_plant"
#define INSTANTIATION_TOKEN "{db101f4e-c952-4dfe-907e-0cd0ee175e7b}"
#define MODEL_STATE_MAGIC 0x4e545030u /* "NTP0" */

/* Every variable in value-reference order (variable_table.h): S a scalar (name, type, kind, field), V a
 * vector of the two joints (name, kind, first element). A variable added later goes at the end, so that
 * every earlier value reference stays. */
#define PLANT_VARIABLES(S, V, M)                                                                               \
    S(time, Float64Type, Independent, x[0])                                                                    \
    /* parameters */                                                                                           \
    S(m1, Float64Type, TunableParameter, arm.m1)                                                               \
    S(m2, Float64Type, TunableParameter, arm.m2)                                                               \
    S(l1, Float64Type, TunableParameter, arm.l1)                                                               \
    S(l2, Float64Type, TunableParameter, arm.l2)                                                               \
    S(g, Float64Type, TunableParameter, arm.g)                                                                 \
    S(friction, BooleanType, FixedParameter, friction)                                                         \
    S(disturbance, BooleanType, FixedParameter, disturbance)                                                   \
    S(h_max, Float64Type, TunableParameter, h_max)                                                             \
    /* input */                                                                                                \
    V(tau, Input, tau[0])                                                                                      \
    /* outputs (the state; start values are the initial state (51)) */                                         \
    V(q, ExactOutput, x[0])                                                                                    \
    V(qdot, ExactOutput, x[NTSMC_N])                                                                           \
    /* parameters added later: (49) scaled */                                                                  \
    S(friction_scale, Float64Type, TunableParameter, friction_scale)                                           \
    S(disturbance_amplitude, Float64Type, TunableParameter, disturbance_amplitude)                             \
    S(disturbance_frequency, Float64Type, TunableParameter, disturbance_frequency)

#define MODEL_TABLE_N NTSMC_N
#include "variable_table.h"
MODEL_VALUE_REFERENCES(PLANT_VARIABLES);
#define N_VARIABLES N_TABLE_VARIABLES

typedef struct {
    ntsmc_arm_params arm;
    bool friction;    /* F(q, qdot) of (49) */
    bool disturbance; /* tau_d(t) of (49) */
    double friction_scale, disturbance_amplitude, disturbance_frequency; /* ntsmc_terms49 */
    double h_max;     /* largest RK4 step */
    double tau[NTSMC_N];
    double x[2 * NTSMC_N]; /* q1, q2, qdot1, qdot2 */
    ntsmc_rk4_memo memo;   /* tau_d at the last stage time, for the next step (keyed bit for bit) */
} ModelData;

#endif
