/* Controller FMU: the sliding-mode laws of Tran & Kang (2015) for an n-joint
 * arm-shaped model, as a sampled-data co-simulation FMU (docs/equations.md).
 * The value references of the two-joint layout are those of FMI2.xml and FMI3.xml. */
#ifndef NTSMC_CONTROLLER_CONFIG_H
#define NTSMC_CONTROLLER_CONFIG_H

#include <stdbool.h>
#include <stdint.h>

#include "ntsmc_core.h"

/* The variable layout, chosen at compile time:
 * - scalar (default): one variable per element, q[1]..q[n], for NTSMC_FMI2_N = n
 *   joints (default 2: the two-joint FMUs, ntsmc_controller);
 * - NTSMC_FMI3_ARRAYS: FMI 3.0 array variables q, qdot, ..., M0 sized by the
 *   structural parameter n (1..NTSMC_NMAX), ntsmc_controller_n. Internally every
 *   array element is a scalar variable of the layout for NTSMC_NMAX joints
 *   (model.c maps the arrays' value references onto them). */
#if defined(NTSMC_FMI3_ARRAYS)
#if FMI_VERSION != 3
#error "NTSMC_FMI3_ARRAYS is an FMI 3.0 layout"
#endif
#define NTSMC_LAYOUT_N NTSMC_NMAX
#define MODEL_HAS_ARRAYS 1
#define MODEL_STATE_MAGIC (0x4e544330u + (0x40u << 8))
#elif defined(NTSMC_FMI2_N) && NTSMC_FMI2_N != 2
#if NTSMC_FMI2_N < 1 || NTSMC_FMI2_N > NTSMC_NMAX
#error "NTSMC_FMI2_N must be in 1..NTSMC_NMAX"
#endif
#define NTSMC_LAYOUT_N NTSMC_FMI2_N
#define MODEL_STATE_MAGIC (0x4e544330u + ((unsigned)NTSMC_FMI2_N << 8))
#else
#define NTSMC_LAYOUT_N 2
#endif

/* the scalar n-joint variants: their name and token come from fmus.cmake */
#if defined(NTSMC_VARIANT_NAME)
#define MODEL_NAME NTSMC_VARIANT_NAME
#endif
#if defined(NTSMC_VARIANT_TOKEN)
#define INSTANTIATION_TOKEN NTSMC_VARIANT_TOKEN
#endif

#ifndef MODEL_NAME
#define MODEL_NAME "ntsmc_controller"
#endif
#ifndef INSTANTIATION_TOKEN
#define INSTANTIATION_TOKEN "{58fc917e-d28c-4c6b-b4a9-9f630a65f321}"
#endif
#ifndef MODEL_STATE_MAGIC
#define MODEL_STATE_MAGIC 0x4e544330u /* "NTC0" */
#endif

/* Element variables of the layout: 20 scalars, 23 per-joint vectors, M0 (n x n),
 * and with arrays the structural parameter n. */
#define N_LAYOUT_VARIABLES (20 + 23 * NTSMC_LAYOUT_N + NTSMC_LAYOUT_N * NTSMC_LAYOUT_N)
#if defined(MODEL_HAS_ARRAYS)
#define MODEL_MAX_ELEMENTS (NTSMC_NMAX * NTSMC_NMAX) /* of one array variable (M0) */
#define vr_n_element N_LAYOUT_VARIABLES
#define N_VARIABLES (N_LAYOUT_VARIABLES + 1)
#else
#define N_VARIABLES N_LAYOUT_VARIABLES
#endif

#if NTSMC_LAYOUT_N == 2 && !defined(MODEL_HAS_ARRAYS)
/* The value references of the two-joint layout (FMI2.xml, FMI3.xml). */
typedef enum {
    vr_time = 0,
    /* parameters */
    vr_law,
    vr_use_external_reference,
    vr_use_external_model,
    vr_beta1_1, vr_beta1_2,
    vr_beta2_1, vr_beta2_2,
    vr_alpha,
    vr_lambda,
    vr_eps_guard,
    vr_k1_1, vr_k1_2,
    vr_k2_1, vr_k2_2,
    vr_eta_1, vr_eta_2,
    vr_boundary_layer,
    vr_beta_1, vr_beta_2,
    vr_eta1_1, vr_eta1_2,
    vr_eta2_1, vr_eta2_2,
    vr_gamma,
    vr_phi,
    vr_offset_1, vr_offset_2,
    vr_amplitude_1, vr_amplitude_2,
    vr_omega,
    vr_phase_1, vr_phase_2,
    vr_m1, vr_m2, vr_l1, vr_l2, vr_g,
    /* inputs */
    vr_q_1, vr_q_2,
    vr_qdot_1, vr_qdot_2,
    vr_q_d_1, vr_q_d_2,
    vr_qdot_d_1, vr_qdot_d_2,
    vr_qddot_d_1, vr_qddot_d_2,
    vr_M0_11, vr_M0_12, vr_M0_21, vr_M0_22,
    vr_h0_1, vr_h0_2,
    /* outputs */
    vr_tau_1, vr_tau_2,
    vr_s_1, vr_s_2,
    vr_e_1, vr_e_2,
    vr_edot_1, vr_edot_2,
    vr_z_1, vr_z_2,
    /* parameters added later, appended so that every earlier value reference stays */
    vr_compensate_delay,
    vr_tau_max_1, vr_tau_max_2, /* actuator parameters (ntsmc_actuator.h) */
    vr_anti_windup,
    vr_discretisation,
    vr_Ts,
    N_VR_2
} ValueReference;
#endif

/* The bookkeeping of the stale-measurement compensation (model.c, docs/equations.md "Stale
 * measurement"). The flags and the held torque are kept whether or not compensate_delay is on; the
 * prediction and its residuals only when it is. */
typedef struct {
    bool measurementSet;                /* q or qdot set since the last doStep (true before the first one) */
    bool tauFromStale;                  /* tauHeld was computed from a stale measurement since the last doStep */
    bool predValid;                     /* xPred, tauPred, hPred hold the prediction of the last doStep */
    bool warnedImplicitStale;           /* the implicit-on-stale-measurement warning was logged */
    int32_t nResiduals;                 /* 0, 1 or 2: how many of residual, residualPrev are measured */
    double tauHeld[NTSMC_NMAX];         /* the torque the plant holds from the current time */
    double xPred[2 * NTSMC_NMAX];       /* nominal one-step prediction of (q, qdot) at the current time */
    double tauPred[NTSMC_NMAX];         /* the torque xPred was predicted with */
    double hPred;                       /* the step xPred spans */
    double correction[2 * NTSMC_NMAX];  /* added to xPred while the measurement is stale */
    double residual[2 * NTSMC_NMAX];    /* measured minus predicted (q, qdot) at the last fresh measurement */
    double residualPrev[2 * NTSMC_NMAX]; /* the one before */
    double tauRes[NTSMC_NMAX], tauResPrev[NTSMC_NMAX]; /* the torques held over their steps */
} DelayState;

typedef struct {
    int32_t n; /* joint count: NTSMC_LAYOUT_N, or the structural parameter n */
    int32_t law;
    bool use_external_reference; /* reference from the inputs q_d, qdot_d, qddot_d instead of (50) */
    bool use_external_model;     /* nominal M0, h0 = C0 + G0 from the inputs instead of the built-in arm */
    ntsmc_law_params params;     /* params.law follows law (set by checkParameters) */
    ntsmc_reference ref;
    ntsmc_arm_params nominal;
    /* inputs; M0[i * NTSMC_NMAX + j] is row i, column j */
    double q[NTSMC_NMAX], qdot[NTSMC_NMAX];
    double q_d[NTSMC_NMAX], qdot_d[NTSMC_NMAX], qddot_d[NTSMC_NMAX];
    double M0[NTSMC_NMAX * NTSMC_NMAX], h0[NTSMC_NMAX];
    /* outputs; z is also the ST integral state of (30) */
    double tau[NTSMC_NMAX], s[NTSMC_NMAX], e[NTSMC_NMAX], edot[NTSMC_NMAX];
    /* the controller state (ntsmc_actuator.h) for n joints: z[1..n] (the ST integral state of (30),
     * an output), then the implicit scheme's dhat, spred and primed */
    double state[NTSMC_ACT_STATE_LEN(NTSMC_NMAX)];
    double Ts; /* the sample time the implicit discretisation assumes */
    bool compensate_delay; /* predict q, qdot at t_k when they were not set since the last doStep */
    DelayState delay;
} ModelData;

/* This model implements the optional hooks of fmu_src/fmi/model.h (inputSet, modelCanonicalState)
 * for the compensation's bookkeeping and the FMU state, and lists every field of ModelData. */
#define MODEL_HOOKS 1
#define MODEL_STATE_FIELDS 1

#endif
