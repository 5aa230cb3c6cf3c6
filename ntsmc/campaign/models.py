"""Campaigns over the servo and the n-link chains: their scenario variables, spec schema and closed loop.

A servo or chain campaign (``model = "servo"``, ``"chain3"``, …) draws the model's own parameters
(ntsmc.registry SERVO_PARAMS / CHAIN_PARAMS: a scalar parameter ``g`` is one variable, a joint
parameter ``m`` one variable per joint ``m_1`` … ``m_n``), the initial state per joint (``q0_1`` …
``q0_n``, ``qdot0_1`` …) and the unmodelled friction switch; the controller's nominal parameters are
constants. Runs go through ntsmc.scenarios.run on an ntsmc.scenarios.Scenario, on the spec's engine: the native
one (ntsmc.native.closed_loop, the default) or the Python oracle, the same rows bit for bit.
Their rows live in the store's table ``model_runs``: the drawn inputs and the per-joint metrics as
JSON columns, the campaign-level metrics and verdicts as columns, as the arm's rows.
"""

from __future__ import annotations

from typing import Any, Mapping

from ntsmc.campaign.dist import BOOL, Dist, Domain, finite_number, parse_dist
from ntsmc.errors import SpecError
from ntsmc.plants import model_params
from ntsmc.registry import Model, get_model
from ntsmc.scenarios import model_scenario


def _domain(model: Model, key: str) -> Domain:
    p = model.params[key]
    return Domain(lo=p.range.lo, lo_closed=not p.range.lo_open, unit=p.unit)


def model_vars(name: str) -> dict[str, tuple[Domain, Any]]:
    """The drawn variables of a model's campaign: name -> (domain, default), in column order."""
    m = get_model(name)

    defaults = model_params(m)
    out: dict[str, tuple[Domain, Any]] = {}
    for j in range(m.n):
        out[f"q0_{j + 1}"] = (Domain(unit="rad"), m.q0[j])
    for j in range(m.n):
        out[f"qdot0_{j + 1}"] = (Domain(unit="rad/s"), m.qdot0[j])
    for key, p in m.params.items():
        v = getattr(defaults, key)
        if p.shape == "joint":
            for j in range(m.n):
                out[f"{key}_{j + 1}"] = (_domain(m, key), v[j])
        else:
            out[key] = (_domain(m, key), v)
    out["friction"] = (BOOL, True)
    return out


_KEYS = ("q0", "qdot0", "plant", "nominal", "friction")


def _per_joint(path: str, raw: Any, n: int) -> list[Any]:
    if isinstance(raw, list):
        if len(raw) != n:
            raise SpecError(f"{path} must be one entry or a list of {n} (one per joint); got {raw!r}")
        return raw
    return [raw] * n


def parse_model_scenario(name: str, sc_raw: Mapping[str, Any]) -> tuple[dict[str, Dist], dict[str, Any]]:
    """The [scenario] table of a servo or chain campaign: (drawn variables, nominal parameters)."""
    m = get_model(name)

    unknown = sorted(set(sc_raw) - set(_KEYS))
    if unknown:
        raise SpecError(
            f"unknown key(s) {', '.join(unknown)} in [scenario] of model {name}; allowed: {', '.join(_KEYS)}"
        )
    variables = model_vars(name)
    nom_raw = sc_raw.get("nominal", {})
    plant_raw = sc_raw.get("plant", {})
    for path, t in (("scenario.nominal", nom_raw), ("scenario.plant", plant_raw)):
        if not isinstance(t, dict):
            raise SpecError(f"{path} must be a table, got {t!r}")
        bad = sorted(set(t) - set(m.params))
        if bad:
            raise SpecError(f"unknown key(s) {', '.join(bad)} in [{path}]; {name}'s parameters: {', '.join(m.params)}")
    nominal: dict[str, Any] = {}
    for key, v in nom_raw.items():
        path = f"scenario.nominal.{key}"
        if m.params[key].shape == "joint" and isinstance(v, list):
            nominal[key] = [finite_number(f"{path}[{j}]", x) for j, x in enumerate(_per_joint(path, v, m.n))]
        else:
            nominal[key] = finite_number(path, v, "a finite number (constant: the controller's model)")
    try:
        nom_params = model_params(m, {k: tuple(v) if isinstance(v, list) else v for k, v in nominal.items()})
    except ValueError as exc:
        raise SpecError(f"scenario.nominal: {exc}") from None
    scenario: dict[str, Dist] = {}
    for base in ("q0", "qdot0"):
        default = [variables[f"{base}_{j + 1}"][1] for j in range(m.n)]
        raw = sc_raw.get(base, default)
        if not (isinstance(raw, list) and len(raw) == m.n):
            raise SpecError(f"scenario.{base} must be a list of {m.n} entries (one per joint) for {name}; got {raw!r}")
        for j, item in enumerate(raw):
            var = f"{base}_{j + 1}"
            scenario[var] = parse_dist(f"scenario.{base}[{j}]", item, variables[var][0])
    for key, p in m.params.items():
        nv = getattr(nom_params, key)
        if p.shape == "joint":
            items = _per_joint(f"scenario.plant.{key}", plant_raw.get(key, list(nv)), m.n)
            for j, item in enumerate(items):
                var = f"{key}_{j + 1}"
                scenario[var] = parse_dist(f"scenario.plant.{key}[{j}]", item, variables[var][0])
        else:
            scenario[key] = parse_dist(f"scenario.plant.{key}", plant_raw.get(key, nv), variables[key][0])
    scenario["friction"] = parse_dist("scenario.friction", sc_raw.get("friction", True), BOOL)
    return scenario, nominal


def model_scenario_spec(c: Any) -> dict[str, Any]:
    """The normalized [scenario] table of a servo or chain Campaign (parse_model_scenario reads it back)."""
    m = get_model(c.model)
    sc = c.scenario
    plant: dict[str, Any] = {}
    for key, p in m.params.items():
        if p.shape == "joint":
            plant[key] = [sc[f"{key}_{j + 1}"].to_spec() for j in range(m.n)]
        else:
            plant[key] = sc[key].to_spec()
    return {
        "q0": [sc[f"q0_{j + 1}"].to_spec() for j in range(m.n)],
        "qdot0": [sc[f"qdot0_{j + 1}"].to_spec() for j in range(m.n)],
        "plant": plant,
        "nominal": dict(c.model_nominal),
        "friction": sc["friction"].to_spec(),
    }


def plant_scenario_of(task: Mapping[str, Any]) -> Any:
    """The ntsmc.scenarios.Scenario of one servo or chain task: the drawn plant, the nominal model, T, Ts, h."""

    m = get_model(task["model"])
    x = task["inputs"]
    values: dict[str, Any] = {}
    for key, p in m.params.items():
        values[key] = tuple(x[f"{key}_{j + 1}"] for j in range(m.n)) if p.shape == "joint" else x[key]
    nominal = {k: tuple(v) if isinstance(v, list) else v for k, v in task["nominal"].items()}
    return model_scenario(m.name).with_(
        plant=model_params(m, values),
        nominal=model_params(m, nominal),
        q0=tuple(x[f"q0_{j + 1}"] for j in range(m.n)),
        qdot0=tuple(x[f"qdot0_{j + 1}"] for j in range(m.n)),
        friction=bool(x["friction"]),
        T=task["T"],
        Ts=task["Ts"],
        h=task["h"],
    )
