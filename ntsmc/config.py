"""The one reader of users' files: simulate configs, worst-case configs, gain files, campaign specs.

Every TOML or JSON input passes through `read_document` (UTF-8 text only; one-line
errors naming the file) and then through a strict, registry-driven schema: a string
is never a boolean or a number, a boolean is never a number, unknown keys are refused
with the list of allowed ones. Errors are `ConfigError` (a ValueError) whose message
names the file, the key and what is allowed.

A simulate config (also what a campaign writes for a worst case)::

    [gains]                 # registry keys of the law: beta1, lambda, k1 = [9, 8], …
    [scenario]              # model T Ts h q0 qdot0 payload friction disturbance friction_scale …
    [scenario.plant]        # m1 m2 l1 l2 g of the true arm (47); the servo's or chain's parameters
    [scenario.nominal]      # … of the controller's nominal model
    [bounds]                # delta, dbar, delta1, delta2: what a gain certificate assumes (gains check --from)

`model` (arm, servo, chain3, chain6, chainN) picks the plant; the servo and the chains take
T Ts h q0 qdot0 friction and their own [scenario.plant] / [scenario.nominal] keys.
"""

from __future__ import annotations

import json
import math
from dataclasses import replace
from pathlib import Path
from typing import Any, Mapping

from ntsmc.errors import ConfigError
from ntsmc.registry import (
    ACTUATOR_GAINS,
    ARM_PARAMS,
    CONDITION_KEYS,
    GAINS,
    SCENARIO_KEYS,
    TERMS49,
    allows_inf,
    get_model,
    huge_int,
)

MAX_INPUT_BYTES = 16 * 2**20  # a config or spec is a few kB; anything this large is not one


def read_document(path: str | Path, *, kinds: tuple[str, ...] = (".toml", ".json")) -> dict[str, Any]:
    """The table of a TOML or JSON file (chosen by suffix), read strictly as UTF-8 text."""
    p = Path(path)
    suffix = p.suffix.lower()
    if suffix not in kinds:
        raise ConfigError(f"{p}: the file must be one of {', '.join(kinds)}, got {suffix or 'no suffix'!r}")
    try:
        if p.is_dir():
            raise ConfigError(f"{p} is a directory, not a {suffix[1:].upper()} file")
        if p.exists() and not p.is_file():  # a FIFO would block the read, a device never end it
            raise ConfigError(f"{p} is not a regular file; give a {suffix[1:].upper()} file")
        raw = p.read_bytes()
    except FileNotFoundError:
        raise ConfigError(f"{p}: no such file") from None
    except OSError as exc:
        raise ConfigError(f"cannot read {p}: {exc.strerror or exc}") from None
    if len(raw) > MAX_INPUT_BYTES:
        raise ConfigError(f"{p} is {len(raw)} bytes; a config is at most {MAX_INPUT_BYTES} bytes")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ConfigError(f"{p} is not UTF-8 text (byte 0x{raw[exc.start]:02x} at offset {exc.start})") from None
    if "\x00" in text:
        raise ConfigError(f"{p} is a binary file (it contains NUL bytes), not {suffix[1:].upper()} text")
    import tomllib  # here: a command run without a config (`ntsmc simulate`) does not load the TOML parser

    try:
        data = tomllib.loads(text) if suffix == ".toml" else json.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{p} is not valid TOML: {exc}") from None
    except json.JSONDecodeError as exc:
        raise ConfigError(f"{p} is not valid JSON: {exc.msg} (line {exc.lineno}, column {exc.colno})") from None
    except ValueError as exc:  # an integer of more than 4300 digits, which Python will not convert
        raise ConfigError(f"{p} cannot be read: {str(exc).split(';')[0]}") from None
    if not isinstance(data, dict):
        raise ConfigError(f"{p} must hold a table (an object), got {type(data).__name__}")
    return data


# ----------------------------------------------------------------- strict value types
def is_number(v: object) -> bool:
    """An int or float, never a bool or a string."""
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def number(where: str, v: object, allowed: str = "a finite number", *, inf: bool = False) -> float:
    """v as a float if it is a finite number (or +inf, with `inf`); ConfigError naming `where` otherwise.

    `inf`: for a parameter whose range includes +inf (tau_max: no limit), which TOML writes `inf`.
    """
    if not is_number(v):
        raise ConfigError(f"{where} must be {allowed}, got {_show_text(v)}")
    try:
        x = float(v)
    except OverflowError:  # an integer of hundreds of digits (TOML and JSON integers have no bound here)
        raise ConfigError(f"{where} must be {allowed}, got {huge_int(v)}") from None
    if not (math.isfinite(x) or (inf and x == math.inf)):
        raise ConfigError(f"{where} must be {allowed}, got {_show(v)}")
    return x


def boolean(where: str, v: object) -> bool:
    """v if it is true or false (never the string "false", never 0/1)."""
    if not isinstance(v, bool):
        raise ConfigError(f"{where} must be true or false, got {_show(v)}")
    return v


def numbers(where: str, v: object, *, inf: bool = False) -> float | list[float]:
    """A number or a non-empty list of numbers (a per-joint value), strictly typed (+inf allowed with `inf`)."""
    if isinstance(v, list):
        if not v:
            raise ConfigError(f"{where} must be a number or a non-empty list of numbers, got []")
        return [number(f"{where}[{i + 1}]", x, inf=inf) for i, x in enumerate(v)]
    return number(where, v, "a number or a list of numbers", inf=inf)


def _show_text(v: object) -> str:
    """How a string in place of a number is shown: "inf" with the literal to write instead."""
    if isinstance(v, str) and v.strip().lower() in ("inf", "+inf", "infinity", "+infinity"):
        return f"{v!r} (a string: write inf unquoted in TOML, Infinity in JSON)"
    return _show(v)


def _show(v: object) -> str:
    return repr(v) if isinstance(v, (str, bool)) or v is None else json.dumps(v, default=str)


def check_keys(where: str, table: Mapping[str, Any], allowed: Any) -> None:
    """ConfigError if `table` has a key outside `allowed`, listing the allowed keys."""
    unknown = sorted(set(table) - set(allowed))
    if unknown:
        raise ConfigError(f"unknown key(s) {', '.join(unknown)} in {where}; allowed: {', '.join(allowed)}")


def table(where: str, v: object) -> dict[str, Any]:
    """v if it is a table; ConfigError otherwise."""
    if not isinstance(v, dict):
        raise ConfigError(f"{where} must be a table, got {_show(v)}")
    return v


# ----------------------------------------------------------------- simulate configs
def read_simulate_config(path: str | Path) -> tuple[dict[str, Any], dict[str, Any]]:
    """(gains, scenario) tables of a simulate config, with types checked; the values are not yet applied.

    The gains keep their registry keys (checked against the law by the caller with
    ntsmc.registry.law_gains); the scenario table is checked by `apply_scenario`.
    """
    p = Path(path)
    data = read_document(p, kinds=(".toml",))
    # [bounds]: the perturbation bounds a gain certificate assumes (read by `gains check --from`; not a run's input)
    check_keys(f"{p}", data, ("gains", "scenario", "bounds"))
    gains = table(f"{p}: [gains]", data.get("gains", {}))
    for k, v in gains.items():
        if k in GAINS and GAINS[k].choices and isinstance(v, str):
            continue  # a choice by name (discretisation = "implicit"): the registry checks it
        numbers(f"{p}: [gains] {k}", v, inf=allows_inf(k))  # the registry checks the range
    scen = table(f"{p}: [scenario]", data.get("scenario", {}))
    check_keys(f"{p}: [scenario]", scen, SCENARIO_KEYS)
    return dict(gains), dict(scen)


def scenario_model(scen: dict[str, Any], where: str = "[scenario]") -> str | None:
    """Remove and return the `model` key of a [scenario] table (None without one), checked against the registry."""

    if "model" not in scen:
        return None
    name = scen.pop("model")
    if not isinstance(name, str):
        raise ConfigError(f"{where} model must be a string, got {_show(name)}")
    try:
        return get_model(name).name
    except ValueError as exc:
        raise ConfigError(f"{where} {exc}") from None


# the arm's keys that the other models do not have
_ARM_ONLY = ("payload", "disturbance", *TERMS49)


def apply_scenario(base: Any, scen: Mapping[str, Any], where: str = "[scenario]") -> Any:
    """`base` (an ntsmc.scenarios.Scenario of any model) with the fields of a [scenario] table changed.

    T, Ts, h, q0, q̇0 (one number per joint of the scenario's model), friction, and [scenario.plant] /
    [scenario.nominal], which change fields of the true plant and of the nominal model (the registry's
    parameters of the model). The arm's (49) adds `disturbance`, its scales, and `payload` (kg), which goes
    on the tip of link 2 of the (given) true arm, else of the nominal one; another model refuses them.
    ConfigError for a wrong type or a value out of range.
    """
    check_keys(where, scen, SCENARIO_KEYS)
    if "model" in scen:
        raise ConfigError(f"{where} model is chosen before the scenario is applied (ntsmc.config.scenario_model)")
    spec = get_model(getattr(base, "model", "arm"))
    arm = spec.name == "arm"
    arm_only = sorted(set(scen) & set(_ARM_ONLY))
    if arm_only and not arm:
        raise ConfigError(
            f"{where} {', '.join(arm_only)} belong(s) to the arm's (49); model {spec.name} takes "
            f"{', '.join(k for k in SCENARIO_KEYS if k not in _ARM_ONLY and k != 'model')}"
        )
    changes: dict[str, Any] = {}
    for key in ("T", "Ts", "h"):
        if key in scen:
            changes[key] = number(f"{where} {key}", scen[key], "a finite number > 0 (s)")
    for key in ("q0", "qdot0"):
        if key in scen:
            v = scen[key]
            v = [v] if spec.n == 1 and is_number(v) else v
            if not (isinstance(v, list) and len(v) == spec.n):
                raise ConfigError(
                    f"{where} {key} must be {spec.n} numbers (one per joint of {spec.name}), got {_show(v)}"
                )
            changes[key] = tuple(number(f"{where} {key}[{i + 1}]", x) for i, x in enumerate(v))
    for key in ("friction", "disturbance"):
        if key in scen:
            changes[key] = boolean(f"{where} {key}", scen[key])
    for key, term in TERMS49.items():
        if key in scen:
            changes[key] = number(f"{where} {key}", scen[key], f"a number that {term.range.text}")
    for key in ("plant", "nominal"):
        if key in scen:
            tab = table(f"{where}.{key}", scen[key])
            check_keys(f"{where}.{key}", tab, tuple(spec.params))
            if arm:  # the arm's parameters are scalars with registry ranges; the others' may be per link
                tab = {
                    k: number(f"{where}.{key} {k}", v, f"a number that {ARM_PARAMS[k].range.text}")
                    for k, v in tab.items()
                }
            else:
                for k, v in tab.items():
                    numbers(f"{where}.{key} {k}", v)
            try:
                changes[key] = replace(getattr(base, key), **tab)
            except ValueError as exc:
                raise ConfigError(f"{where}.{key}: {exc}") from None
    if "payload" in scen:
        payload = number(f"{where} payload", scen["payload"], "a finite number >= 0 (kg)")
        plant = changes.get("plant", base.nominal)
        try:
            changes["plant"] = plant.with_payload(payload)
        except ValueError as exc:
            raise ConfigError(f"{where} {exc}") from None
    try:
        return base.with_(**changes)
    except ValueError as exc:
        raise ConfigError(f"{where}: {exc}") from None


def read_gain_file(path: str | Path) -> dict[str, Any]:
    """Inputs of `gains check` from a TOML/JSON file or an .fmu (its start values).

    TOML/JSON: either the keys of ntsmc.registry.CONDITION_KEYS at the top level, or
    a simulate config whose [gains] table holds the gains (of its [scenario] only Ts is read)
    with the perturbation bounds (delta, dbar, delta1, delta2, eps0) at the top level
    or in a [bounds] table. An .fmu gives its gains' start values, per-joint
    variables `k1[1]`, `k1[2]`, … collected into lists. The actuator options keep their
    registry form: tau_max may be inf, anti_windup and discretisation a name or a code.
    """
    p = Path(path)
    if p.suffix.lower() == ".fmu":
        return _fmu_gains(p)
    data = read_document(p)
    if "gains" in data or "scenario" in data or "bounds" in data:
        check_keys(f"{p}", data, ("gains", "scenario", "bounds"))
        merged = {**table(f"{p}: [gains]", data.get("gains", {})), **table(f"{p}: [bounds]", data.get("bounds", {}))}
        scenario = table(f"{p}: [scenario]", data.get("scenario", {}))
        if "Ts" in scenario:
            merged["Ts"] = scenario["Ts"]
    else:
        merged = data
    out: dict[str, Any] = {}
    for k, v in merged.items():
        if k not in CONDITION_KEYS:
            if "gains" in data and k in GAINS:
                continue  # a gain of the law that no condition involves (eps_guard, C-TSMC's gains)
            raise ConfigError(f"{p}: unknown key {k}; allowed: {', '.join(CONDITION_KEYS)}")
        out[k] = _actuator_option(f"{p}: ", k, v) if k in GAINS and _is_actuator_option(k) else numbers(f"{p}: {k}", v)
    if not out:
        raise ConfigError(f"{p} holds none of the keys {', '.join(CONDITION_KEYS)}")
    return out


def _is_actuator_option(key: str) -> bool:
    """tau_max (a limit: +inf is none) and the choices anti_windup, discretisation."""
    return key in ACTUATOR_GAINS or bool(GAINS[key].choices)


def _actuator_option(where: str, key: str, v: object) -> Any:
    """An actuator option as the registry validates it: tau_max a number or list (inf allowed), a choice its name."""
    prm = GAINS[key]
    n = len(v) if isinstance(v, list) and v else 1
    try:
        val = prm.coerce(v, n, where=where)
    except ValueError as exc:
        raise ConfigError(str(exc)) from None
    if isinstance(val, tuple):
        return list(val) if isinstance(v, list) else val[0]
    return prm.choice_name(val) if prm.choices else val


def _fmu_gains(p: Path) -> dict[str, Any]:
    from fmpy import read_model_description  # deferred: fmpy is slow to import

    if not p.is_file():
        raise ConfigError(f"{p}: no such file")
    try:
        md = read_model_description(str(p))
    except Exception as exc:  # noqa: BLE001 - any unreadable archive is a bad input
        raise ConfigError(f"{p} is not a readable FMU: {str(exc).splitlines()[0] if str(exc) else exc!r}") from None
    vec: dict[str, dict[int, float]] = {}
    out: dict[str, Any] = {}
    for v in md.modelVariables:
        if v.start is None:
            continue
        base, _, idx = v.name.partition("[")
        if base not in CONDITION_KEYS:
            continue
        try:  # an FMI 3.0 array variable holds its start values separated by spaces
            starts = [float(x) for x in str(v.start).split()]
        except ValueError:
            raise ConfigError(f"{p}: the start value {v.start!r} of {v.name} is not a number") from None
        if idx:
            vec.setdefault(base, {})[int(idx.rstrip("]"))] = starts[0]
        else:
            out[base] = starts[0] if len(starts) == 1 else starts
    for base, entries in vec.items():
        out[base] = [entries[i] for i in sorted(entries)]
    for key in ("anti_windup", "discretisation"):  # enumeration codes: their names, as a config writes them
        if key in out:
            out[key] = _actuator_option(f"{p}: ", key, out[key])
    if not out:
        raise ConfigError(f"{p} has none of the variables {', '.join(CONDITION_KEYS)}")
    return out
