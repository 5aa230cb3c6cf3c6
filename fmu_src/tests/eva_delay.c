/* The delay predictor's part of the absence-of-run-time-errors analysis (Frama-C EVA, verification/eva.py),
 * entered from eva_main.c: the built-in arm's RK4 step as the controller FMU's prediction takes it
 * (ntsmc_arm_rk4, one step without (49): nominalStep of fmu_src/Controller/model.c) and the correction the
 * estimate adds to the prediction (correctionFor, a static function of that model.c, which this translation
 * unit includes as the FMI 2.0 two-joint build compiles it: the function analysed is the FMU's own text).
 * Every input is built nondeterministically over the box of ntsmc_contracts.h; each output is asserted
 * finite. Analysed only, never compiled into a binary. */
#include "__fc_builtin.h"
#include "model.c"

static double delay_box(double lo, double hi)
{
    return Frama_C_double_interval(lo, hi);
}

/* one RK4 step of the built-in nominal arm over h from x = (q, qdot) with tau held, as nominalStep takes it */
void eva_delay_arm(void);
void eva_delay_arm(void)
{
    ntsmc_arm_params a;
    ntsmc_terms49 none;
    double tau[NTSMC_N], x[2 * NTSMC_N];
    int i;
    const double t = delay_box(0.0, NTSMC_BOX_T_HI), h = delay_box(NTSMC_BOX_TS_LO, NTSMC_BOX_TS_HI);
    a.m1 = delay_box(NTSMC_BOX_ARM_LO, NTSMC_BOX_ARM_HI);
    a.m2 = delay_box(NTSMC_BOX_ARM_LO, NTSMC_BOX_ARM_HI);
    a.l1 = delay_box(NTSMC_BOX_ARM_LO, NTSMC_BOX_ARM_HI);
    a.l2 = delay_box(NTSMC_BOX_ARM_LO, NTSMC_BOX_ARM_HI);
    a.g = delay_box(0.0, NTSMC_BOX_ARM_HI);
    ntsmc_terms49_default(&none);
    none.friction = 0;
    none.disturbance = 0;
    for (i = 0; i < NTSMC_N; i++) {
        x[i] = delay_box(-NTSMC_BOX_X, NTSMC_BOX_X);
        x[NTSMC_N + i] = delay_box(-NTSMC_BOX_X, NTSMC_BOX_X);
        tau[i] = delay_box(-NTSMC_BOX_X, NTSMC_BOX_X);
    }
    if (ntsmc_arm_rk4(&a, &none, t, h, 1, tau, x) == 0)
        for (i = 0; i < 2 * NTSMC_N; i++) {
            /*@ assert finite_prediction: \is_finite(x[i]); */
        }
}

/* the correction of the prediction made with torque tau, from none to NTSMC_DELAY_HISTORY residuals of n joints */
void eva_delay_correction(int n);
void eva_delay_correction(int n)
{
    DelayState d;
    double tau[NTSMC_NMAX];
    int i, j;
    d.nResiduals = Frama_C_interval(0, NTSMC_DELAY_HISTORY);
    for (i = 0; i < n; i++) tau[i] = delay_box(-NTSMC_BOX_X, NTSMC_BOX_X);
    for (j = 0; j < NTSMC_DELAY_HISTORY; j++) { /* every element: the FMU's past 2n (n) hold their start value 0 */
        for (i = 0; i < NTSMC_NMAX; i++) d.tauRes[j][i] = delay_box(-NTSMC_BOX_X, NTSMC_BOX_X);
        for (i = 0; i < 2 * NTSMC_NMAX; i++) d.residual[j][i] = delay_box(-NTSMC_BOX_X, NTSMC_BOX_X);
    }
    correctionFor(&d, n, tau);
    for (i = 0; i < 2 * n; i++) {
        /*@ assert finite_correction: \is_finite(d.correction[i]); */
    }
}
