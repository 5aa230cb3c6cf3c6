"""Mutation testing: do the tests (and `ntsmc verify`) notice a plausible single-point bug?

A curated list of mutants of the C core, the FMU wrapper, the Python laws, models, gains and
metrics. Each mutant is a (file, exact original snippet, replacement) triple, applied one at a
time to a temporary copy of the tree, which then runs the tests that cover the file (and, with
``--verify``, ``ntsmc verify``). A mutant is *killed* when a test fails (or the run exceeds its
time limit), *survives* otherwise; a mutant whose snippet is no longer in the file (the code
changed) is *stale* and one whose snippet occurs more than once is *ambiguous*: both are
reported and left out of the kill rate, as are the mutants marked equivalent (no input can tell
them from the original; the reason is given) that survive.

    python -m ntsmc.verification.mutation [--only ID ...] [--verify] [--out DIR] [--jobs-timeout S]

writes DIR/mutation.json and DIR/mutation.md (default: benchmarks/results/). It runs in the
`thorough` profile, not in every CI run: about one to two minutes per mutant on two cores. Add a
mutant here whenever a bug is found that the tests missed.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CORE = "fmu_src/core/ntsmc_core.c"
REGISTRY = "ntsmc/registry.py"
COSIM = "fmu_src/fmi/cosimulation.c"
FMI2 = "fmu_src/fmi/fmi2Functions.c"
FMI3 = "fmu_src/fmi/fmi3Functions.c"
CTRL = "fmu_src/Controller/model.c"
LINALG = "fmu_src/core/ntsmc_linalg.h"
ACT, PYACT = "fmu_src/core/ntsmc_actuator.c", "ntsmc/actuator.py"
LAWS, MODELS, GAINS, METRICS = "ntsmc/laws.py", "ntsmc/plants/arm.py", "ntsmc/gains.py", "ntsmc/metrics.py"

# The tests that cover each file, fastest and most sensitive first (the first failure ends a run: -x);
# the 10 s oracle comparisons and the co-simulation loops are left to the full suite (minutes each).
FAST = ("-k", "not 10s")
TESTS: dict[str, tuple[str, ...]] = {
    CORE: (
        "tests/test_fmu_edges.py",
        "tests/test_native.py",
        "tests/test_registry.py",
        "tests/test_fmu_semantics.py",
        *FAST,
    ),
    COSIM: (
        "tests/test_fmu_edges.py",
        "tests/test_fmu_state_integrity.py",
        "tests/test_fmu_api.py",
        "tests/test_fmu_state.py",
        "tests/test_fmu_state_adversarial.py",
        "tests/regressions/test_fmu_refused_step.py",
        "tests/regressions/test_fmu_state_crash.py",
        "tests/test_fmi_stateful.py",
    ),
    FMI2: ("tests/test_fmu_edges.py", "tests/test_fmu_api.py", "tests/test_fmu_state.py", "tests/test_fmi_stateful.py"),
    FMI3: ("tests/test_fmu_edges.py", "tests/test_fmu_api.py", "tests/test_fmu_state.py", "tests/test_fmi_stateful.py"),
    CTRL: ("tests/test_fmu_edges.py", "tests/test_fmu_api.py", "tests/test_fmu_semantics.py", "tests/test_coupling.py"),
    LINALG: ("tests/test_fmu_edges.py", "tests/test_linalg.py", "tests/test_native.py", *FAST),
    REGISTRY: ("tests/test_registry.py", "tests/test_laws.py", "tests/test_native.py"),
    LAWS: ("tests/test_laws.py", "tests/test_fmu_edges.py", "tests/test_native.py", "tests/test_simulate.py", *FAST),
    MODELS: ("tests/test_models.py", "tests/test_native.py", "tests/test_simulate.py", *FAST),
    GAINS: ("tests/test_gains.py", "tests/test_fmu_edges.py"),
    METRICS: ("tests/test_metric_windows.py", "tests/test_metrics.py", "tests/test_reproduce.py"),
    ACT: ("tests/test_actuator.py",),
    PYACT: ("tests/test_actuator.py",),
}
C_FILES = {CORE, COSIM, FMI2, FMI3, CTRL, ACT, LINALG}


@dataclass(frozen=True)
class Mutant:
    """One single-point change: `original` (exact, once in `path`) becomes `replacement`."""

    id: str
    path: str
    original: str
    replacement: str
    note: str = ""
    equivalent: str = ""  # why no input can distinguish it (then a survivor is not counted)


M = Mutant
MUTANTS: tuple[Mutant, ...] = (
    # ---------------------------------------------------------------- C core: surface and A
    M(
        "core-guard-lt-le",
        CORE,
        "    if (r < eg2) {\n        guarded = 1;",
        "    if (r <= eg2) {\n        guarded = 1;",
        "the boundary ‖ε‖ = ε_g belongs to the exact formula",
    ),
    M("core-surface-decay-sign", CORE, "el = exp(-p->lambda * t);", "el = exp(p->lambda * t);"),
    M("core-surface-alpha-sign", CORE, "ra = pow(r, -p->alpha);", "ra = pow(r, p->alpha);"),
    M("core-A-mid-factor", CORE, "mid = el * 2.0 * p->alpha * ra / r * ed;", "mid = el * p->alpha * ra / r * ed;"),
    M(
        "core-A-mid-sign",
        CORE,
        "if (!guarded) A[i] = A[i] - mid * eps[i];",
        "if (!guarded) A[i] = A[i] + mid * eps[i];",
    ),
    M(
        "core-A-mid-guarded",
        CORE,
        "if (!guarded) A[i] = A[i] - mid * eps[i];",
        "A[i] = A[i] - mid * eps[i];",
        equivalent="mid stays 0.0 where the guard is active, so A − 0·ε = A (up to the sign of a zero A, which no "
        "output can show: A enters τ only inside a sum with β₁ε̇ and f)",
    ),
    M(
        "core-A-lambda-sign",
        CORE,
        "A[i] = ela * (deps[i] - p->lambda * eps[i]);",
        "A[i] = ela * (deps[i] + p->lambda * eps[i]);",
    ),
    M(
        "core-s-beta1",
        CORE,
        "s[i] = deps[i] + p->beta1[i] * eps[i] + p->beta2[i] * ela * eps[i];",
        "s[i] = deps[i] + p->beta2[i] * eps[i] + p->beta2[i] * ela * eps[i];",
    ),
    M(
        "core-ed-index",
        CORE,
        "for (i = 1; i < n; i++) ed = ed + eps[i] * deps[i];",
        "for (i = 1; i < n; i++) ed = ed + eps[i] * deps[0];",
    ),
    # ---------------------------------------------------------------- C core: laws
    M(
        "core-st-plus-z",
        CORE,
        "sw[i] = p->k1[i] * sqrt(fabs(s[i])) * sign_of(s[i]) - z[i];",
        "sw[i] = p->k1[i] * sqrt(fabs(s[i])) * sign_of(s[i]) + z[i];",
        "the printed (30)",
    ),
    M(
        "core-st-no-sqrt",
        CORE,
        "sw[i] = p->k1[i] * sqrt(fabs(s[i])) * sign_of(s[i]) - z[i];",
        "sw[i] = p->k1[i] * fabs(s[i]) * sign_of(s[i]) - z[i];",
    ),
    M("core-sat-clip", CORE, "r = r > 1.0 ? 1.0 : (r < -1.0 ? -1.0 : r);", "r = r > 1.0 ? 1.0 : r;"),
    M(
        "core-smooth-norm",
        CORE,
        "for (i = 1; i < n; i++) nrm = nrm + s[i] * s[i];",
        "for (i = 1; i < n; i++) nrm = nrm + fabs(s[i]);",
        "|s_i| for s_i^2 in the Euclidean norm of Remark 8",
    ),
    M(
        "core-sign-eta-index",
        CORE,
        "sw[i] = p->eta[i] * sign_of(s[i]);",
        "sw[i] = p->eta[0] * sign_of(s[i]);",
    ),
    M(
        "core-bracket-beta1",
        CORE,
        "v[i] = f[i] - qd_ddot[i] + p->beta1[i] * ed[i] + p->beta2[i] * A[i];",
        "v[i] = f[i] - qd_ddot[i] + p->beta1[i] * ed[i] + p->beta1[i] * A[i];",
    ),
    M(
        "core-bracket-xdd-sign",
        CORE,
        "v[i] = f[i] - qd_ddot[i] + p->beta1[i] * ed[i] + p->beta2[i] * A[i];",
        "v[i] = f[i] + qd_ddot[i] + p->beta1[i] * ed[i] + p->beta2[i] * A[i];",
    ),
    M(
        "core-f-sign",
        CORE,
        "for (i = 0; i < n; i++) f[i] = -f[i];",
        "for (i = 0; i < n; i++) f[i] = i == 0 ? f[i] : -f[i];",
    ),
    M(
        "core-u-sign",
        CORE,
        "for (i = 0; i < n; i++) uc[i] = -Mv[i];",
        "for (i = 0; i < n; i++) uc[i] = i == 1 ? Mv[i] : -Mv[i];",
    ),
    M(
        "core-z-update-sign",
        CORE,
        "for (i = 0; i < p->n; i++) z[i] = z[i] - Ts * p->k2[i] * sign_of(s[i]);",
        "for (i = 0; i < p->n; i++) z[i] = z[i] + Ts * p->k2[i] * sign_of(s[i]);",
    ),
    M(
        "core-z-update-k1",
        CORE,
        "for (i = 0; i < p->n; i++) z[i] = z[i] - Ts * p->k2[i] * sign_of(s[i]);",
        "for (i = 0; i < p->n; i++) z[i] = z[i] - Ts * p->k1[i] * sign_of(s[i]);",
    ),
    M(
        "core-ctsmc-s",
        CORE,
        "            s[i] = e[i] + p->beta[i] * sg;\n            v[i]",
        "            s[i] = e[i] - p->beta[i] * sg;\n            v[i]",
    ),
    M(
        "core-ctsmc-2g",
        CORE,
        "v[i] = qd_ddot[i] - s2g / (p->beta[i] * p->gamma)",
        "v[i] = qd_ddot[i] - s2g / (p->beta[i])",
    ),
    M(
        "core-ctsmc-eta2",
        CORE,
        "- p->eta1[i] * s[i] - p->eta2[i] * sig_pow(s[i], p->phi);",
        "- p->eta1[i] * s[i] - p->eta2[i] * sig_pow(s[i], p->gamma);",
    ),
    M("core-sig-pair", CORE, "*sig_2g = (a > 0.0 ? ax / a : 0.0) * sg;", "*sig_2g = (a > 0.0 ? ax * a : 0.0) * sg;"),
    # ---------------------------------------------------------------- the rule for M0 (ntsmc_linalg.h)
    M(
        "core-singular-tol",
        LINALG,
        "#define NTSMC_LA_PIVOT_TOL 1e-14",
        "#define NTSMC_LA_PIVOT_TOL 1e-6",
        "singularity tolerance raised by eight orders",
    ),
    M("core-singular-none", LINALG, "#define NTSMC_LA_PIVOT_TOL 1e-14", "#define NTSMC_LA_PIVOT_TOL 0.0"),
    M(
        "core-symmetry-none",
        LINALG,
        "if (fabs(M[i * n + j] - M[j * n + i]) > NTSMC_LA_SYM_TOL * scale) {",
        "if (fabs(M[i * n + j] - M[j * n + i]) > 1.0 * scale) {",
        "a non-symmetric M0 accepted (the two-joint FMUs' behaviour before the one rule)",
    ),
    # ---------------------------------------------------------------- C core: arm, plant, RK4, reference
    M("core-coriolis-sign", CORE, "C[1] = h * (qdot[0] * qdot[0]);", "C[1] = -h * (qdot[0] * qdot[0]);"),
    M(
        "core-coriolis-2",
        CORE,
        "C[0] = -h * (qdot[1] * qdot[1]) - 2.0 * h * qdot[0] * qdot[1];",
        "C[0] = -h * (qdot[1] * qdot[1]) - h * qdot[0] * qdot[1];",
    ),
    M("core-gravity-c12", CORE, "G[1] = k->m2l2g * c12;", "G[1] = k->m2l2g * c1;"),
    M(
        "core-m12",
        CORE,
        "const double m12 = k->l22m2 + k->l1l2m2 * c2;",
        "const double m12 = k->l22m2 + k->two_l1l2m2 * c2;",
    ),
    M(
        "core-friction-sign",
        CORE,
        "rhs[0] = rhs[0] + e->friction_scale * (qdot[0]",
        "rhs[0] = rhs[0] - e->friction_scale * (qdot[0]",
    ),
    M(
        "core-friction2",
        CORE,
        "rhs[1] = rhs[1] + e->friction_scale * (0.5 * tr->s2);",
        "rhs[1] = rhs[1] + e->friction_scale * (0.5 * tr->c2);",
    ),
    M(
        "core-disturbance-2w",
        CORE,
        "d[1] = e->disturbance_amplitude * cos(2.0 * wt);",
        "d[1] = e->disturbance_amplitude * cos(wt);",
    ),
    M("core-rk4-stage-time", CORE, "arm_deriv(a, e, &tr, dh, xs, tau, k3);", "arm_deriv(a, e, &tr, d1, xs, tau, k3);"),
    M(
        "core-rk4-weight",
        CORE,
        "x[i] = x[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);",
        "x[i] = x[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + k3[i] + 2.0 * k4[i]);",
    ),
    M(
        "core-rk4-k3-step",
        CORE,
        "for (i = 0; i < 2 * N; i++) xs[i] = x[i] + h * k3[i];",
        "for (i = 0; i < 2 * N; i++) xs[i] = x[i] + 0.5 * h * k3[i];",
    ),
    M(
        "core-plant-time-offset",
        CORE,
        "arm_rk4(&kp, &terms, tk, Ts, n_sub, uk, x, &tr, &memo);",
        "arm_rk4(&kp, &terms, tk + Ts, Ts, n_sub, uk, x, &tr, &memo);",
    ),
    M("core-ref-velocity", CORE, "qd_dot[i] = r->amplitude[i] * w * cs;", "qd_dot[i] = r->amplitude[i] * cs;"),
    M(
        "core-ref-accel-sign",
        CORE,
        "qd_ddot[i] = -r->amplitude[i] * w * w * sn;",
        "qd_ddot[i] = r->amplitude[i] * w * w * sn;",
    ),
    M("core-loop-e", CORE, "(e + N * k)[i] = x[i] - qd[i];", "(e + N * k)[i] = qd[i] - x[i];"),
    M(
        "core-open-unit",
        CORE,
        "case OPEN_UNIT: return v > 0.0 && v < 1.0;",
        "case OPEN_UNIT: return v > 0.0 && v <= 1.0;",
    ),
    M("core-positive", CORE, "case POSITIVE: return v > 0.0;", "case POSITIVE: return v >= 0.0;"),
    # ---------------------------------------------------------------- FMU wrapper
    M(
        "ctrl-dostep-s-at-t-plus-h",
        CTRL,
        "ntsmc_surface(&M(params), elapsedTime(comp), e, ed, s, A);",
        "ntsmc_surface(&M(params), elapsedTime(comp) + h, e, ed, s, A);",
        "s at t + h in doStep without a read",
    ),
    M(
        "ctrl-dostep-stale-s",
        CTRL,
        "    if (comp->isDirtyValues) {\n        /* s_k alone",
        "    if (0) {\n        /* s_k alone",
        "doStep always uses the last outputs' s",
    ),
    M(
        "ctrl-dostep-h",
        CTRL,
        "ntsmc_integral_update(&M(params), h, s, M(state));",
        "ntsmc_integral_update(&M(params), 0.5 * h, s, M(state));",
    ),
    M(
        "ctrl-reference-time",
        CTRL,
        "ntsmc_reference_eval(&M(ref), comp->time, qd, vd, ad);",
        "ntsmc_reference_eval(&M(ref), elapsedTime(comp), qd, vd, ad);",
    ),
    M(
        "ctrl-stale-never-set",
        CTRL,
        "    if (v->offset >= offsetof(ModelData, q) && v->offset < offsetof(ModelData, q) + sizeof M(q))\n"
        "        M(delay).measurementSet = true;\n"
        "    if (v->offset >= offsetof(ModelData, qdot) && v->offset < offsetof(ModelData, qdot) + sizeof M(qdot))\n"
        "        M(delay).measurementSet = true;\n",
        "    (void)comp;\n    (void)v;\n",
        "a set of q, qdot is never seen: the compensation predicts over a fresh measurement",
    ),
    M(
        "ctrl-h0",
        CTRL,
        "for (i = 0; i < NTSMC_N; i++) h0[i] = C0[i] + G0[i];",
        "for (i = 0; i < NTSMC_N; i++) h0[i] = C0[i] - G0[i];",
    ),
    M(
        "ctrl-finite-check",
        CTRL,
        "if (!isfinite(u[i]) || !isfinite(s[i]) || !isfinite(e[i]) || !isfinite(ed[i])) {",
        "if (!isfinite(s[i]) || !isfinite(e[i]) || !isfinite(ed[i])) {",
    ),
    M("cosim-step-positive", COSIM, "if (!isfinite(h) || !(h > 0.0)) {", "if (!isfinite(h) || !(h >= 0.0)) {"),
    M(
        "cosim-time-check",
        COSIM,
        "if (!isfinite(t) || fabs(t - comp->time) > TIME_TOLERANCE * (fabs(comp->time) > 1.0 ? fabs(comp->time) : "
        "1.0)) {",
        "if (!isfinite(t)) {",
    ),
    M(
        "cosim-dirty-after-step",
        COSIM,
        "    comp->nSteps++;\n    comp->time = comp->stepBase + (double)comp->nSteps * comp->stepSize;\n"
        "    comp->isDirtyValues = true;\n",
        "    comp->nSteps++;\n    comp->time = comp->stepBase + (double)comp->nSteps * comp->stepSize;\n",
    ),
    M(
        "cosim-restore-clock",
        COSIM,
        "            comp->time = time0;\n",
        "            comp->time = time0 + h;\n",
        "a refused step moves the clock",
    ),
    M(
        "cosim-dirty-on-set",
        COSIM,
        "if (nvr > 0) comp->isDirtyValues = true;",
        "if (nvr > 1) comp->isDirtyValues = true;",
    ),
    M(
        "cosim-nan-input",
        COSIM,
        "if (type == Float64Type && !isfinite(((const double *)values)[i])\n",
        "if (0 && type == Float64Type && !isfinite(((const double *)values)[i])\n",
    ),
    M("cosim-tuning-check", COSIM, "if (tuning && checkParameters(comp, f) != OK) {", "if (0) {"),
    M("cosim-state-mask", COSIM, "if (!((int)comp->state & mask)) {", "if (!((int)comp->state & mask) && 0) {"),
    M("cosim-start-time", COSIM, "comp->time = startTime;", "comp->time = 0.0;"),
    M(
        "cosim-state-round-trip",
        COSIM,
        "        if (bytes[k] != cb[k]) {",
        "        if (0 && bytes[k] != cb[k]) {",
        "a state whose derived fields, padding or cached outputs the API cannot produce is restored",
    ),
    M(
        "cosim-state-clock",
        COSIM,
        "else if (s->time != s->stepBase + (double)s->nSteps * s->stepSize)",
        "else if (0)",
        "a step counter inconsistent with the time is restored",
    ),
    # ---------------------------------------------------------------- actuator (C and Python)
    M("act-sat-sign", ACT, "tau[i] = v > t ? t : (v < -t ? -t : v);", "tau[i] = v > t ? t : (v < -t ? t : v);"),
    M(
        "act-conditioned-direction",
        ACT,
        "(step[i] * dw[i] < 0.0) ? 0.0 : step[i]",
        "(step[i] * dw[i] > 0.0) ? 0.0 : step[i]",
    ),
    M("act-projection-region", ACT, "if (c <= 0.0) {", "if (c < -0.5 * th) {"),
    M("act-zoh-gain", ACT, "g[i] = 1.0 + 0.5 * Ts * (beta1[i]", "g[i] = 1.0 + Ts * (beta1[i]"),
    M(
        "pyact-residual",
        PYACT,
        "dhat = state.dhat + (s - state.spred) / Ts",
        "dhat = state.dhat + (s - state.spred) / (2.0 * Ts)",
    ),
    # ---------------------------------------------------------------- Python laws
    M(
        "laws-guard-lt-le",
        LAWS,
        "return (floor, True) if r < floor else (r, False)",
        "return (floor, True) if r <= floor else (r, False)",
        "the boundary ‖ε‖ = ε_g belongs to the exact formula",
    ),
    M(
        "laws-surface-beta2",
        LAWS,
        "return deps + p.beta1 * eps + p.beta2 * (math.exp(-p.lam * t) * r ** (-p.alpha)) * eps",
        "return deps + p.beta1 * eps + p.beta1 * (math.exp(-p.lam * t) * r ** (-p.alpha)) * eps",
    ),
    M(
        "laws-A-mid",
        LAWS,
        "A = A - (decay * 2.0 * p.alpha * r_a / r * _dot(eps, deps)) * eps",
        "A = A - (decay * p.alpha * r_a / r * _dot(eps, deps)) * eps",
    ),
    M("laws-A-lambda", LAWS, "A = decay * r_a * (deps - p.lam * eps)", "A = decay * r_a * (deps + p.lam * eps)"),
    M(
        "laws-bracket-xdd",
        LAWS,
        "bracket = self.model.f(x1, x2, t) - xd_ddot + p.beta1 * deps + p.beta2 * A",
        "bracket = self.model.f(x1, x2, t) + xd_ddot + p.beta1 * deps + p.beta2 * A",
    ),
    M(
        "laws-st-plus-z",
        LAWS,
        "stw = self.k1 * np.sqrt(np.abs(s)) * np.sign(s) - z",
        "stw = self.k1 * np.sqrt(np.abs(s)) * np.sign(s) + z",
    ),
    M("laws-z-update", LAWS, "return z - Ts * self.k2 * np.sign(s)", "return z + Ts * self.k2 * np.sign(s)"),
    M(
        "laws-sat",
        LAWS,
        "return np.clip(s / self.boundary_layer, -1.0, 1.0)",
        "return np.clip(s / self.boundary_layer, -1.0, 2.0)",
    ),
    M(
        "laws-smooth",
        LAWS,
        "return s / (math.sqrt(_dot(s, s)) + self.boundary_layer)",
        "return s / (_dot(s, s) + self.boundary_layer)",
    ),
    M(
        "laws-ctsmc-eta2",
        LAWS,
        "- self.eta1 * s - self.eta2 * sig(s, self.phi)",
        "- self.eta1 * s - self.eta2 * sig(s, self.gamma)",
    ),
    M(
        "laws-ctsmc-2g",
        LAWS,
        "v = xd_ddot - sig_2g / (self.beta * self.gamma)",
        "v = xd_ddot - sig_2g * (self.beta * self.gamma)",
    ),
    M("laws-sig-pair", LAWS, "return ax * a * sg, ratio * sg", "return ax * a * sg, ratio"),
    M(
        "laws-alpha-range",
        REGISTRY,
        '_p("alpha", "α", "scalar", OPEN_UNIT,',
        '_p("alpha", "α", "scalar", Range(0.0, 2.0),',
    ),
    M("laws-positive", REGISTRY, "POSITIVE = Range(0.0)\n", "POSITIVE = Range(0.0, lo_open=False)\n"),
    # ---------------------------------------------------------------- Python models
    M("models-coriolis-sign", MODELS, "h * (qdot[0] * qdot[0])])", "-h * (qdot[0] * qdot[0])])"),
    M(
        "models-m11",
        MODELS,
        "m11 = l2 * l2 * m2 + 2.0 * l1 * l2 * m2 * c2 + l1 * l1 * (m1 + m2)",
        "m11 = l2 * l2 * m2 + l1 * l2 * m2 * c2 + l1 * l1 * (m1 + m2)",
    ),
    M(
        "models-gravity",
        MODELS,
        "G = np.array([m2 * l2 * g * c12 + (m1 + m2) * l1 * g * c1, m2 * l2 * g * c12])",
        "G = np.array([m2 * l2 * g * c12 + m1 * l1 * g * c1, m2 * l2 * g * c12])",
    ),
    M(
        "models-friction",
        MODELS,
        "return np.array([qdot[0] + 2.0 * math.sin(q[0]), 0.5 * math.sin(q[1])])",
        "return np.array([qdot[0] + 2.0 * math.sin(q[0]), 0.5 * math.sin(q[0])])",
    ),
    M(
        "models-disturbance",
        MODELS,
        "return np.array([amplitude * math.sin(wt), amplitude * math.cos(2.0 * wt)])",
        "return np.array([amplitude * math.sin(wt), amplitude * math.cos(wt)])",
    ),
    M(
        "models-friction-sign",
        MODELS,
        "rhs += self.friction_scale * friction_49(q, qdot)",
        "rhs -= self.friction_scale * friction_49(q, qdot)",
    ),
    M("models-f-sign", MODELS, "return -nominal_solve(M, C + G)", "return nominal_solve(M, C + G)"),
    M(
        "models-payload",
        MODELS,
        "return ArmParams(self.m1, self.m2 + payload, self.l1, self.l2, self.g)",
        "return ArmParams(self.m1 + payload, self.m2, self.l1, self.l2, self.g)",
    ),
    # ---------------------------------------------------------------- gains
    M(
        "gains-lambda-max",
        GAINS,
        "return 2.0 * a * float(b1.min()), 2.0 ** (1.0 - a) * a * float(b2.min())",
        "return 2.0 * a * float(b1.max()), 2.0 ** (1.0 - a) * a * float(b2.min())",
        "λmax(β₁) for λmin",
    ),
    M(
        "gains-lambda-max-b2",
        GAINS,
        "return 2.0 * a * float(b1.min()), 2.0 ** (1.0 - a) * a * float(b2.min())",
        "return 2.0 * a * float(b1.min()), 2.0 ** (1.0 - a) * a * float(b2.max())",
    ),
    M(
        "gains-thm4-cond-max",
        GAINS,
        "    c = 2.0 * a * float(b1.min())\n    details",
        "    c = 2.0 * a * float(b1.max())\n    details",
    ),
    M(
        "gains-thm7-max",
        GAINS,
        'g = float(positive("eta", eta).min()) - float(dbar)',
        'g = float(positive("eta", eta).max()) - float(dbar)',
    ),
    M(
        "gains-k2min",
        GAINS,
        "return k1 * delta * (5.0 * k1 + 4.0 * delta) / (2.0 * (k1 - 2.0 * delta))",
        "return k1 * delta * (5.0 * k1 + 4.0 * delta) / (k1 - 2.0 * delta)",
    ),
    M("gains-q12", GAINS, "q12 = -(k1 + 2.0 * delta)", "q12 = -(k1 + delta)"),
    M(
        "gains-p36",
        GAINS,
        "return 0.5 * np.array([[k1 * k1 + 4.0 * k2, -k1], [-k1, 2.0]])",
        "return 0.5 * np.array([[k1 * k1 + 2.0 * k2, -k1], [-k1, 2.0]])",
    ),
    M("gains-kappa", GAINS, "return math.sqrt(lp[0]) * lq / lp[1]", "return math.sqrt(lp[1]) * lq / lp[1]"),
    M("gains-thm4-q", GAINS, "    q = g * Va / b\n", "    q = Va / b\n"),
    M(
        "gains-delta-max-34",
        GAINS,
        "return 4.0 * k1 * k2 / (b + math.sqrt(b * b + 32.0 * k1 * k1 * k2))",
        "return 4.0 * k1 * k2 / (b + math.sqrt(b * b + 16.0 * k1 * k1 * k2))",
    ),
    M("gains-lipschitz-6", GAINS, "b = 6.0 + 8.0 * delta1 / k1", "b = 3.0 + 8.0 * delta1 / k1"),
    # ---------------------------------------------------------------- metrics
    M(
        "metrics-window",
        METRICS,
        "win = t >= window_start - 1e-12 * max(1.0, abs(window_start))",
        "win = t > window_start + 1e-12 * max(1.0, abs(window_start))",
    ),
    M(
        "metrics-applied",
        METRICS,
        "applied = result.tau[:-1]  # the last row was computed, never applied",
        "applied = result.tau",
    ),
    M(
        "metrics-rms",
        METRICS,
        '"rms_error": float(math.sqrt(np.trapezoid(ew**2, tw) / (tw[-1] - tw[0]))),',
        '"rms_error": float(math.sqrt(np.mean(ew**2))),',
    ),
    M("metrics-settle", METRICS, "return float(t[above[-1] + 1])", "return float(t[above[-1]])"),
    M("metrics-settle-never", METRICS, "    if above[-1] == x.size - 1:\n        return None\n", ""),
    M(
        "metrics-effort",
        METRICS,
        '"control_effort": float(np.sum(tau**2) * Ts),',
        '"control_effort": float(np.sum(tau**2)),',
    ),
    M(
        "metrics-chatter",
        METRICS,
        '"chattering_index": float(np.sum(np.abs(np.diff(tau))) / duration),',
        '"chattering_index": float(np.sum(np.abs(np.diff(tau)))),',
    ),
    M(
        "metrics-reach",
        METRICS,
        '"reaching_time": settle_time(t, result.s[:, i], reach_tol),',
        '"reaching_time": settle_time(t, result.e[:, i], reach_tol),',
    ),
)


@dataclass
class Outcome:
    id: str
    path: str
    status: str  # killed | survived | stale | ambiguous | build-error | equivalent
    seconds: float = 0.0
    killed_by: str = ""
    verify_exit: int | None = None
    note: str = ""
    equivalent: str = ""
    detail: list[str] = field(default_factory=list)


def copy_tree(dst: Path) -> None:
    """The tracked and untracked-but-not-ignored files of the tree, without .venv and build outputs."""
    files = (
        subprocess.run(
            ["git", "ls-files", "-co", "--exclude-standard", "-z"], cwd=ROOT, check=True, capture_output=True
        )
        .stdout.decode()
        .split("\0")
    )
    for rel in filter(None, files):
        src = ROOT / rel
        if src.is_file():
            (dst / rel).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, dst / rel)


def _env(tree: Path) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k != "NTSMC_CORE_LIB"}
    env["PYTHONPATH"] = str(tree)  # the copy's ntsmc and verification, not the installed (editable) ones
    env["HYPOTHESIS_PROFILE"] = "ci"
    env["PYTHONDONTWRITEBYTECODE"] = "1"
    return env


def _build(tree: Path, timeout: float) -> tuple[bool, str]:
    p = subprocess.run(
        [sys.executable, "-m", "ntsmc.build"],
        cwd=tree,
        env=_env(tree),
        capture_output=True,
        text=True,
        timeout=timeout,
        check=False,
    )
    return p.returncode == 0, (p.stderr or p.stdout)[-2000:]


def _pytest(tree: Path, tests: tuple[str, ...], timeout: float) -> tuple[int, str]:
    args = [sys.executable, "-m", "pytest", "-x", "-q", "-p", "no:cacheprovider", "-p", "no:xdist", *tests]
    try:
        p = subprocess.run(args, cwd=tree, env=_env(tree), capture_output=True, text=True, timeout=timeout, check=False)
    except subprocess.TimeoutExpired:
        return -1, "timeout"
    failed = re.findall(r"^(?:FAILED|ERROR) (\S+)", p.stdout, flags=re.MULTILINE)
    return p.returncode, failed[0] if failed else p.stdout.strip().splitlines()[-1] if p.stdout.strip() else ""


def _verify(tree: Path, timeout: float) -> int:
    try:
        return subprocess.run(
            [sys.executable, "-m", "ntsmc", "verify"],
            cwd=tree,
            env=_env(tree),
            capture_output=True,
            timeout=timeout,
            check=False,
        ).returncode
    except subprocess.TimeoutExpired:
        return -1


def run(
    mutants: tuple[Mutant, ...], verify: bool = False, timeout: float = 1200.0, progress=print
) -> dict[str, object]:
    """Apply each mutant to a fresh copy of the tree, run its tests; the outcomes and the kill rate."""
    outcomes: list[Outcome] = []
    with tempfile.TemporaryDirectory(prefix="ntsmc-mutation-") as tmp:
        tree = Path(tmp) / "tree"
        copy_tree(tree)
        ok, log = _build(tree, timeout)
        if not ok:
            raise RuntimeError(f"the unmutated copy does not build:\n{log}")
        baseline = {}
        for path in sorted({m.path for m in mutants}):
            rc, what = _pytest(tree, TESTS[path], timeout)
            if rc != 0:
                raise RuntimeError(f"the unmutated tests of {path} fail ({what}): fix them before mutating")
            baseline[path] = "passed"
        verify_base = _verify(tree, timeout) if verify else None
        for m in mutants:
            target = tree / m.path
            text = target.read_text()
            n = text.count(m.original)
            out = Outcome(m.id, m.path, "", note=m.note, equivalent=m.equivalent)
            if n != 1:
                out.status = "stale" if n == 0 else "ambiguous"
                outcomes.append(out)
                progress(f"{m.id}: {out.status}")
                continue
            t0 = time.perf_counter()
            target.write_text(text.replace(m.original, m.replacement))
            try:
                if m.path in C_FILES:
                    built, blog = _build(tree, timeout)
                    if not built:
                        out.status, out.detail = "build-error", [blog[-400:]]
                if not out.status:
                    rc, what = _pytest(tree, TESTS[m.path], timeout)
                    out.status = "killed" if rc != 0 else ("equivalent" if m.equivalent else "survived")
                    out.killed_by = what if rc != 0 else ""
                    if verify:
                        out.verify_exit = _verify(tree, timeout)
            finally:
                target.write_text(text)
            out.seconds = round(time.perf_counter() - t0, 1)
            outcomes.append(out)
            progress(f"{m.id}: {out.status} {out.killed_by} ({out.seconds} s)")
        if any(m.path in C_FILES for m in mutants):
            _build(tree, timeout)  # leave the copy consistent (it is deleted anyway)
    return summarize([asdict(o) for o in outcomes], verify, verify_base)


def summarize(
    outcomes: list[dict[str, object]], verify: bool = False, verify_base: int | None = None
) -> dict[str, object]:
    """Kill rate (killed over killed + survived), survivors, equivalent, stale and non-compiling mutants."""
    counted = [o for o in outcomes if o["status"] in ("killed", "survived")]
    killed = sum(o["status"] == "killed" for o in counted)
    return {
        "mutants": len(outcomes),
        "counted": len(counted),
        "killed": killed,
        "kill_rate": killed / len(counted) if counted else None,
        "survivors": [o["id"] for o in outcomes if o["status"] == "survived"],
        "equivalent": [o["id"] for o in outcomes if o["status"] == "equivalent"],
        "stale": [o["id"] for o in outcomes if o["status"] in ("stale", "ambiguous")],
        "build_errors": [o["id"] for o in outcomes if o["status"] == "build-error"],
        "verify_baseline_exit": verify_base,
        "verify_detected": (sum(o["verify_exit"] not in (0, None) for o in counted) if verify else None),
        "verify_runs": (sum(o["verify_exit"] is not None for o in counted) if verify else None),
        "outcomes": outcomes,
    }


def merge(paths: list[Path]) -> dict[str, object]:
    """Several runs' mutation.json as one (a later run's outcome of a mutant replaces an earlier one)."""
    by_id: dict[str, dict[str, object]] = {}
    for p in paths:
        for o in json.loads(Path(p).read_text())["outcomes"]:
            by_id[str(o["id"])] = o
    order = {m.id: i for i, m in enumerate(MUTANTS)}
    outcomes = sorted(by_id.values(), key=lambda o: order.get(str(o["id"]), len(order)))
    return summarize(outcomes, any(o.get("verify_exit") is not None for o in outcomes))


def markdown(summary: dict[str, object]) -> str:
    """The run as a Markdown report: the kill rate, then every mutant."""
    rate = summary["kill_rate"]
    lines = [
        "# Mutation run",
        "",
        f"{summary['killed']} of {summary['counted']} counted mutants killed"
        + (f" ({100 * rate:.1f} %)" if isinstance(rate, float) else "")
        + f"; {len(summary['equivalent'])} equivalent, {len(summary['stale'])} stale, "
        f"{len(summary['build_errors'])} not compiling, of {summary['mutants']} listed.",
        "",
        "| mutant | file | outcome | killed by | s |"
        + (" verify exit |" if summary["verify_detected"] is not None else ""),
        "|---|---|---|---|---|" + ("---|" if summary["verify_detected"] is not None else ""),
    ]
    for o in summary["outcomes"]:
        why = o["killed_by"] or o["equivalent"] or o["note"]
        row = f"| `{o['id']}` | {o['path']} | {o['status']} | {why} | {o['seconds']} |"
        if summary["verify_detected"] is not None:
            row += f" {'' if o['verify_exit'] is None else o['verify_exit']} |"
        lines.append(row)
    if summary["verify_detected"] is not None:
        lines += [
            "",
            (
                f"`ntsmc verify` exits non-zero on {summary['verify_detected']} of the {summary.get('verify_runs')} "
                "counted mutants it was run on (`--verify`; empty cells: not run)."
            ),
        ]
    if summary["survivors"]:
        lines += ["", "Survivors: " + ", ".join(f"`{s}`" for s in summary["survivors"])]
    runs = summary.get("runs") or []
    if runs:
        lines += ["", "Runs (two cores shared with other work; the load average is the machine's):", ""]
        lines += [
            f"* `{r['command']}`: {r['started']}, {r['wall_s']} s, load average {r['load_average_at_end']}"
            for r in runs
        ]
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m ntsmc.verification.mutation", description=__doc__.splitlines()[0])
    ap.add_argument("--only", nargs="*", metavar="ID", help="run only these mutants")
    ap.add_argument("--path", nargs="*", metavar="FILE", help="run only the mutants of these files")
    ap.add_argument("--verify", action="store_true", help="also run `ntsmc verify` on every mutant")
    ap.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "results", help="directory of the reports")
    ap.add_argument("--timeout", type=float, default=1200.0, help="seconds per test run (a timeout kills)")
    ap.add_argument("--list", action="store_true", help="list the mutants and whether their snippets are found")
    ap.add_argument(
        "--merge", nargs="+", type=Path, metavar="JSON", help="merge earlier runs' mutation.json into --out"
    )
    a = ap.parse_args(argv)
    chosen = tuple(m for m in MUTANTS if (not a.only or m.id in a.only) and (not a.path or m.path in a.path))
    unknown = set(a.only or ()) - {m.id for m in MUTANTS}
    if unknown:
        print(f"unknown mutant id(s): {', '.join(sorted(unknown))}", file=sys.stderr)
        return 2
    if a.list:
        for m in chosen:
            n = (ROOT / m.path).read_text().count(m.original)
            print(f"{m.id:32s} {m.path:32s} {'ok' if n == 1 else 'stale' if n == 0 else 'ambiguous'}")
        return 0
    t0 = time.time()
    if a.merge:
        summary = merge(a.merge)
        summary["runs"] = [run_info for p in a.merge for run_info in json.loads(Path(p).read_text()).get("runs", [])]
    else:
        summary = run(chosen, verify=a.verify, timeout=a.timeout, progress=lambda s: print(s, flush=True))
        summary["runs"] = [
            {
                "command": "python -m ntsmc.verification.mutation "
                + " ".join(argv if argv is not None else sys.argv[1:]),
                "started": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime(t0)),
                "wall_s": round(time.time() - t0),
                "load_average_at_end": list(os.getloadavg()),
            }
        ]
    a.out.mkdir(parents=True, exist_ok=True)
    for name, text in (("mutation.json", json.dumps(summary, indent=2) + "\n"), ("mutation.md", markdown(summary))):
        tmp = a.out / f".{name}.tmp"
        tmp.write_text(text)
        os.replace(tmp, a.out / name)
    print(markdown(summary).splitlines()[2])
    return 0


if __name__ == "__main__":
    sys.exit(main())
