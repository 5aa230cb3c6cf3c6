"""The controller FMU's stale-measurement prediction (compensate_delay): its local error order.

A Jacobi master hands the controller x_k−1 = (q, q̇)(t_k−1) when it reads τ_k at t_k. With
compensate_delay the FMU uses x̂_k = Φ_h(x_k−1, τ_k−1) + c_k, one RK4 step of the nominal arm (47)-(48)
with the held torque plus the correction c_k of its last residuals r = x_measured − Φ_h(x_previous, τ)
(docs/equations.md, "Stale measurement"; ntsmc.delay holds the FMU's arithmetic, to the bit).

Derived there: with a true plant ẋ = f(x, τ) + g(t, x, τ) (f the nominal model, g the friction and
disturbance (49) and any model error) and a torque that moves smoothly, the error of x̂_k is
O(h³) in q and O(h²) in q̇, against O(h), O(h) for the stale x_k−1 and O(h²), O(h) for Φ_h alone.
Checked on fuzzed states and torques against an independent integration of the true arm (scipy's
DOP853 at rtol 1e-12), by the slope of log error over log h. And for a torque that alternates
(period-2 chattering) under an inertia mismatch, where the torque-dependent part of the last
residual would double the error, the nearer-torque correction must undo that.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.integrate import solve_ivp

from ntsmc.delay import correction, nominal_step
from ntsmc.plants import ArmParams, ArmPlant
from ntsmc.verification.record import EvidenceError, Record, g3

N_STATES = 20
STEPS = (8e-3, 4e-3, 2e-3)  # s: large enough that the O(h³) error stays far above the integration's 1e-12
SEED = 20151
# The derived orders (q, q̇) and how far a fitted slope may be from them. The error constants vary along a
# step, so the slope of three points carries an O(h) bias: the median over the states must be within 0.25
# of the order (half the distance to its neighbours, with room for that bias). A single state can show a
# higher slope where its leading coefficient vanishes (e.g. q̇ ≈ 0 for the stale q, g ≈ 0 for the model),
# never a lower one: the compensated estimate's slope must reach the order minus 0.4 on every state.
ORDERS = {"stale": (1, 1), "model": (2, 1), "compensated": (3, 2)}
MEDIAN_TOL = 0.25
MIN_TOL = 0.4
PAYLOAD = 0.5  # kg on link 2, unknown to the nominal model (the `mismatch` scenario)


def _true_states(plant: object, x0: np.ndarray, taus: list[np.ndarray], h: float) -> list[np.ndarray]:
    """x at t = 0, h, …, len(taus) h of the true arm with τ_k held over [k h, (k + 1) h), by DOP853."""
    xs = [x0]
    for k, tau in enumerate(taus):

        def rhs(t: float, x: np.ndarray, tau: np.ndarray = tau) -> np.ndarray:
            return np.concatenate([x[2:], plant.accel(t, x[:2], x[2:], tau)])

        sol = solve_ivp(rhs, (k * h, (k + 1) * h), xs[-1], method="DOP853", rtol=1e-12, atol=1e-14)
        if not sol.success:
            raise EvidenceError(f"the true arm could not be integrated: {sol.message}")
        xs.append(sol.y[:, -1])
    return xs


def _errors(plant: object, nominal: object, x0: np.ndarray, taus: list[np.ndarray], h: float) -> dict[str, list]:
    """|x̂_4 − x_4| (max over q, over q̇) of the stale x_3, of Φ_h(x_3, τ_3) and of the compensated estimate,
    and of the last-residual estimate Φ_h(x_3, τ_3) + r_3 (for the alternating case)."""

    x = _true_states(plant, x0, taus, h)
    r2 = (x[2] - nominal_step(nominal, x[1], taus[1], h), taus[1])
    r3 = (x[3] - nominal_step(nominal, x[2], taus[2], h), taus[2])
    pred = nominal_step(nominal, x[3], taus[3], h)
    est = {
        "stale": x[3],
        "model": pred,
        "compensated": pred + correction([r2, r3], taus[3]),
        "last_residual": pred + r3[0],
    }
    return {
        k: [float(np.max(np.abs(v[:2] - x[4][:2]))), float(np.max(np.abs(v[2:] - x[4][2:])))] for k, v in est.items()
    }


def delay_prediction() -> Record:

    rng = np.random.default_rng(SEED)
    nominal = ArmParams()
    plant = ArmPlant()  # (49) as printed: unknown to the prediction
    slopes: dict[str, list[list[float]]] = {k: [] for k in ORDERS}
    for _ in range(N_STATES):
        x0 = np.concatenate([rng.uniform(-math.pi, math.pi, 2), rng.uniform(-2.0, 2.0, 2)])
        tau0, rate = rng.uniform(-30.0, 30.0, 2), rng.uniform(-50.0, 50.0, 2)  # N·m, N·m/s: a smooth torque
        errs = []
        for h in STEPS:
            taus = [tau0 + rate * (k * h) for k in range(4)]
            errs.append(_errors(plant, nominal, x0, taus, h))
        logh = np.log(np.asarray(STEPS))
        for k in ORDERS:
            slopes[k].append(
                [float(np.polyfit(logh, np.log([e[k][c] for e in errs]), 1)[0]) for c in (0, 1)]  # q, then q̇
            )
    median = {k: [float(np.median([s[c] for s in v])) for c in (0, 1)] for k, v in slopes.items()}
    lowest = {k: [float(min(s[c] for s in v)) for c in (0, 1)] for k, v in slopes.items()}
    orders_ok = all(abs(median[k][c] - ORDERS[k][c]) <= MEDIAN_TOL for k in ORDERS for c in (0, 1)) and all(
        lowest["compensated"][c] >= ORDERS["compensated"][c] - MIN_TOL for c in (0, 1)
    )

    # a torque that alternates (period 2) under a 0.5 kg payload the nominal model does not know
    mism = ArmPlant(ArmParams().with_payload(PAYLOAD))
    alt_rows = []
    for _ in range(N_STATES // 2):
        x0 = np.concatenate([rng.uniform(-math.pi, math.pi, 2), rng.uniform(-2.0, 2.0, 2)])
        mean, amp = rng.uniform(-30.0, 30.0, 2), rng.uniform(5.0, 40.0, 2)
        h = 1e-3
        taus = [mean + amp * (1.0 if k % 2 == 0 else -1.0) for k in range(4)]
        e = _errors(mism, nominal, x0, taus, h)
        alt_rows.append({k: v[1] for k, v in e.items()})  # q̇: where the torque acts first
    gain_vs_last = max(r["compensated"] / r["last_residual"] for r in alt_rows)
    gain_vs_stale = max(r["compensated"] / r["stale"] for r in alt_rows)
    alternating_ok = gain_vs_last < 0.1 and gain_vs_stale < 0.1
    ok = orders_ok and alternating_ok
    fmt = {k: "/".join(f"{v:.2f}" for v in median[k]) for k in median}
    return Record(
        id="delay-prediction",
        equations=["(47)", "(48)", "(49)"],
        claim=(
            "ntsmc: the controller FMU's compensate_delay estimates (q, q̇)(t_k) from the one-sample-old measurement "
            "with a local error O(h³) in q and O(h²) in q̇ for a smoothly moving torque (the stale value: O(h), O(h); "
            "the nominal model alone: O(h²), O(h)), and its nearer-torque correction keeps a torque that alternates "
            "under an inertia mismatch from doubling the error."
        ),
        method=(
            f"{N_STATES} fuzzed states (q ∈ [−π, π]², q̇ ∈ [−2, 2]² rad/s) and torques τ_k = τ₀ + τ̇ k h "
            "(τ₀ ∈ [−30, 30]² N·m, τ̇ ∈ [−50, 50]² N·m/s) held over each step; the true arm (47)-(49) integrated by "
            f"scipy DOP853 (rtol 1e-12) over four steps of h ∈ {list(STEPS)} s; the estimate of x_4 from x_3 "
            "(ntsmc.delay: the FMU's arithmetic) against the integrated x_4; the order is the slope of log error "
            f"over log h. Then {N_STATES // 2} states with an alternating torque τ_k = τ̄ ± a (a ∈ [5, 40]² N·m, "
            f"h = 1e-3 s) on an arm with a {PAYLOAD} kg payload the nominal model does not know."
        ),
        verdict="holds" if ok else "fails",
        evidence={
            "median_order_q_qdot": median,
            "derived_order_q_qdot": {k: list(v) for k, v in ORDERS.items()},
            "lowest_order_q_qdot": lowest,
            "median_tolerance": MEDIAN_TOL,
            "lowest_tolerance_compensated": MIN_TOL,
            "alternating_torque_mismatch": {
                "max_error_ratio_compensated_to_last_residual": gain_vs_last,
                "max_error_ratio_compensated_to_stale": gain_vs_stale,
                "rows_qdot_error": alt_rows,
            },
        },
        corrected=None if ok else "see the evidence: an order or the alternating case is not as derived",
        headline=(
            f"order (q/q̇) on {N_STATES} fuzzed states: stale {fmt['stale']}, model {fmt['model']}, compensated "
            f"{fmt['compensated']}; alternating τ, {PAYLOAD} kg mismatch: error ≤ {g3(gain_vs_last)} of the "
            f"last-residual one, ≤ {g3(gain_vs_stale)} of the stale one"
        ),
        reading="",
        subject="ntsmc",
        guarantees={"orders_as_derived": orders_ok, "alternating_torque_corrected": alternating_ok},
    )
