/* Servo FMU: the one-joint servo (motor, gear, load) of docs/equations.md,
 * integrated by fixed-step classic RK4 with the motor torque held over each
 * communication step; it also outputs its nominal model M0, h0 for a
 * controller's use_external_model. The value references are those of FMI2.xml
 * and FMI3.xml. */
#ifndef NTSMC_SERVO_CONFIG_H
#define NTSMC_SERVO_CONFIG_H

#include <stdbool.h>
#include <stdint.h>

#include "ntsmc_plants.h"

#define MODEL_IDENTIFIER ntsmc_servo
#define MODEL_NAME "ntsmc_servo"
#define INSTANTIATION_TOKEN "{5b0c2f57-8a1e-4d0b-9b7e-4f3c1a2d6e01}"
#define MODEL_STATE_MAGIC 0x4e545331u /* "NTS1" */

/* Every variable in value-reference order (variable_table.h): S a scalar (name, type, kind, field), V a
 * vector and M a matrix of the one joint (name, kind, element). */
#define SERVO_VARIABLES(S, V, M)                                                                               \
    S(time, Float64Type, Independent, x[0])                                                                    \
    /* parameters */                                                                                           \
    S(J_m, Float64Type, TunableParameter, servo.J_m)                                                           \
    S(N, Float64Type, TunableParameter, servo.N)                                                               \
    S(J_l, Float64Type, TunableParameter, servo.J_l)                                                           \
    S(b, Float64Type, TunableParameter, servo.b)                                                               \
    S(tau_c, Float64Type, TunableParameter, servo.tau_c)                                                       \
    S(v_s, Float64Type, TunableParameter, servo.v_s)                                                           \
    S(m_l, Float64Type, TunableParameter, servo.m_l)                                                           \
    S(r, Float64Type, TunableParameter, servo.r)                                                               \
    S(g, Float64Type, TunableParameter, servo.g)                                                               \
    S(friction, BooleanType, FixedParameter, friction)                                                         \
    S(h_max, Float64Type, TunableParameter, h_max)                                                             \
    /* input */                                                                                                \
    V(tau, Input, tau)                                                                                         \
    /* outputs: the state (start values are the initial state) and the nominal model */                        \
    V(q, ExactOutput, x[0])                                                                                    \
    V(qdot, ExactOutput, x[1])                                                                                 \
    M(M0, CalculatedOutput, M0)                                                                                \
    V(h0, CalculatedOutput, h0)

#define MODEL_TABLE_N 1
#include "variable_table.h"
MODEL_VALUE_REFERENCES(SERVO_VARIABLES);
#define N_VARIABLES N_TABLE_VARIABLES

typedef struct {
    ntsmc_servo_params servo;
    bool friction;  /* the Coulomb friction, which the nominal model leaves out */
    double h_max;   /* largest RK4 step */
    double tau;     /* motor torque */
    double x[2];    /* q, qdot */
    double M0, h0;  /* nominal model at x */
} ModelData;

#endif
