/* Plant FMU: the two-link arm (47)-(49) of Tran & Kang (2015), integrated by
 * fixed-step classic RK4 with the input torque held over each communication
 * step. The value references below are those of FMI2.xml and FMI3.xml. */
#ifndef NTSMC_PLANT_CONFIG_H
#define NTSMC_PLANT_CONFIG_H

#include <stdbool.h>
#include <stdint.h>

#include "ntsmc_core.h"

#define MODEL_IDENTIFIER ntsmc_plant
#define MODEL_NAME "ntsmc_plant"
#define INSTANTIATION_TOKEN "{db101f4e-c952-4dfe-907e-0cd0ee175e7b}"
#define MODEL_STATE_MAGIC 0x4e545030u /* "NTP0" */

typedef enum {
    vr_time = 0,
    /* parameters */
    vr_m1, vr_m2, vr_l1, vr_l2, vr_g,
    vr_friction,
    vr_disturbance,
    vr_h_max,
    /* inputs */
    vr_tau_1, vr_tau_2,
    /* outputs (the state; start values are the initial state (51)) */
    vr_q_1, vr_q_2,
    vr_qdot_1, vr_qdot_2,
    /* parameters added later: (49) scaled, at the end so that the references above stay */
    vr_friction_scale, vr_disturbance_amplitude, vr_disturbance_frequency,
    N_VARIABLES
} ValueReference;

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
