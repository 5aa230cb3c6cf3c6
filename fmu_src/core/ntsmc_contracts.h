/* The preconditions of the absence-of-run-time-errors proof of the controller's C (Frama-C EVA over
 * fmu_src/tests/eva_main.c, verification/eva.py): ACSL predicates, comments to a C compiler.
 *
 * ntsmc_registry_ranges is the registry's range of every gain (ntsmc/registry.py GAINS, one line a
 * gain: its name and its range kind; tests/test_eva.py reads these lines and compares them with the
 * registry). The registry leaves the positive gains unbounded above (any finite value > 0), where no
 * bound on the outputs exists (beta1 = 1e308 overflows beta1 * eps), so the proof holds in a stated box
 * inside those ranges: NTSMC_BOX_*, the same numbers for the driver and the contract. */
#ifndef NTSMC_CONTRACTS_H
#define NTSMC_CONTRACTS_H

/* the analysis box: positive gains, lambda and boundary_layer in [GAIN_LO, GAIN_HI]; tau_max in it or
 * +inf; the exponents over their whole open ranges (the doubles nearest inside the ends); eps_guard in
 * [EPS_GUARD_LO, EPS_GUARD_HI]; Ts (the sample time, the predictor's step) in [TS_LO, TS_HI]; t in
 * [0, T_HI]; every measured, reference, model and state input in [-X, X]; the nominal inertia M0
 * symmetric with its diagonal in [M_LO, M_HI] and |M0_ij| <= M_OFF off it; the arm's masses and
 * lengths in [ARM_LO, ARM_HI], g in [0, ARM_HI]. */
#define NTSMC_BOX_GAIN_LO 1e-3
#define NTSMC_BOX_GAIN_HI 1e3
#define NTSMC_BOX_ALPHA_LO 0x1p-1074
#define NTSMC_BOX_ALPHA_HI 0x1.fffffffffffffp-1
#define NTSMC_BOX_PHI_LO 0x1p-1074
#define NTSMC_BOX_PHI_HI 0x1.fffffffffffffp-1
#define NTSMC_BOX_GAMMA_LO 0x1.0000000000001p0
#define NTSMC_BOX_GAMMA_HI 0x1.fffffffffffffp0
#define NTSMC_BOX_EPS_GUARD_LO 1e-12
#define NTSMC_BOX_EPS_GUARD_HI 1.0
#define NTSMC_BOX_TS_LO 1e-6
#define NTSMC_BOX_TS_HI 0.1
#define NTSMC_BOX_T_HI 1e4
#define NTSMC_BOX_X 1e3
#define NTSMC_BOX_M_LO 1e-2
#define NTSMC_BOX_M_HI 1e2
#define NTSMC_BOX_M_OFF 1e-3
#define NTSMC_BOX_ARM_LO 1e-1
#define NTSMC_BOX_ARM_HI 1e1

/*@ predicate positive(double x) = \is_finite(x) && x > 0.0;
    predicate open_unit(double x) = \is_finite(x) && 0.0 < x < 1.0;
    predicate open_1_2(double x) = \is_finite(x) && 1.0 < x < 2.0;
    predicate positive_or_inf(double x) = \is_plus_infinity(x) || (\is_finite(x) && x > 0.0);
    predicate in_box(double x, real lo, real hi) = \is_finite(x) && lo <= x <= hi;
    predicate limit_in_box(double x) = \is_plus_infinity(x) || in_box(x, NTSMC_BOX_GAIN_LO, NTSMC_BOX_GAIN_HI);
    predicate ntsmc_registry_ranges(ntsmc_law_params *p) =
      0 <= p->law <= 4 && 1 <= p->n <= 8 &&
      (\forall integer i; 0 <= i < p->n ==> positive(p->beta1[i])) &&
      (\forall integer i; 0 <= i < p->n ==> positive(p->beta2[i])) &&
      open_unit(p->alpha) &&
      positive(p->lambda) &&
      positive(p->eps_guard) &&
      (\forall integer i; 0 <= i < p->n ==> positive(p->k1[i])) &&
      (\forall integer i; 0 <= i < p->n ==> positive(p->k2[i])) &&
      (\forall integer i; 0 <= i < p->n ==> positive(p->eta[i])) &&
      positive(p->boundary_layer) &&
      (\forall integer i; 0 <= i < p->n ==> positive(p->beta[i])) &&
      (\forall integer i; 0 <= i < p->n ==> positive(p->eta1[i])) &&
      (\forall integer i; 0 <= i < p->n ==> positive(p->eta2[i])) &&
      open_1_2(p->gamma) &&
      open_unit(p->phi) &&
      (\forall integer i; 0 <= i < p->n ==> positive_or_inf(p->tau_max[i])) &&
      0 <= p->anti_windup <= 1 &&
      0 <= p->discretisation <= 1 &&
      (p->discretisation == 1 ==> p->law <= 1);
    predicate ntsmc_gains_in_box(ntsmc_law_params *p) =
      (\forall integer i; 0 <= i < p->n ==>
         in_box(p->beta1[i], NTSMC_BOX_GAIN_LO, NTSMC_BOX_GAIN_HI) &&
         in_box(p->beta2[i], NTSMC_BOX_GAIN_LO, NTSMC_BOX_GAIN_HI) &&
         in_box(p->k1[i], NTSMC_BOX_GAIN_LO, NTSMC_BOX_GAIN_HI) &&
         in_box(p->k2[i], NTSMC_BOX_GAIN_LO, NTSMC_BOX_GAIN_HI) &&
         in_box(p->eta[i], NTSMC_BOX_GAIN_LO, NTSMC_BOX_GAIN_HI) &&
         in_box(p->beta[i], NTSMC_BOX_GAIN_LO, NTSMC_BOX_GAIN_HI) &&
         in_box(p->eta1[i], NTSMC_BOX_GAIN_LO, NTSMC_BOX_GAIN_HI) &&
         in_box(p->eta2[i], NTSMC_BOX_GAIN_LO, NTSMC_BOX_GAIN_HI) &&
         limit_in_box(p->tau_max[i])) &&
      in_box(p->lambda, NTSMC_BOX_GAIN_LO, NTSMC_BOX_GAIN_HI) &&
      in_box(p->boundary_layer, NTSMC_BOX_GAIN_LO, NTSMC_BOX_GAIN_HI) &&
      in_box(p->eps_guard, NTSMC_BOX_EPS_GUARD_LO, NTSMC_BOX_EPS_GUARD_HI);
    predicate inputs_in_box(double *v, integer n) =
      \forall integer i; 0 <= i < n ==> in_box(v[i], -NTSMC_BOX_X, NTSMC_BOX_X);
    predicate inertia_in_box(double *M, integer n) =
      \forall integer i, j; 0 <= i < n && 0 <= j < n ==>
        (i == j ? in_box(M[i * n + j], NTSMC_BOX_M_LO, NTSMC_BOX_M_HI)
                : in_box(M[i * n + j], -NTSMC_BOX_M_OFF, NTSMC_BOX_M_OFF) && M[i * n + j] == M[j * n + i]);
*/

#endif
