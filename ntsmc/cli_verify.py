"""`ntsmc verify` (the verification suite) and `ntsmc gains check|design` (the gain checker)."""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path
from typing import Any

import click

from ntsmc import gains as G

VERDICT_STYLE = {"holds": "green", "corrected": "yellow", "fails": "red"}


# --------------------------------------------------------------------- verify
@click.command("verify")
@click.option("--json", "json_path", type=click.Path(dir_okay=False, path_type=Path), default=None,
              help="Write the records (a JSON list, the source of truth) to this file.")
@click.option("--only", multiple=True, metavar="ID", help="Run only these checks (repeatable; default: all).")
def verify(json_path: Path | None, only: tuple[str, ...]) -> None:
    """Check each claim of the paper from its definitions; print a summary table.

    Exit code 0 when only the paper's claims fail (a verdict is a finding about the
    paper); 1 when an ntsmc guarantee fails (conformance, an internal consistency
    check, a check that could not run); 2 on bad arguments.
    """
    from rich.console import Console

    from verification.runner import CHECK_IDS, run

    bad = [i for i in only if i not in CHECK_IDS]
    if bad:
        raise click.BadParameter(f"unknown check id(s) {', '.join(bad)}; known: {', '.join(CHECK_IDS)}", param_hint="--only")
    console = Console(stderr=True)
    ids = list(only) or list(CHECK_IDS)
    done: list[dict[str, Any]] = []
    with console.status("verifying …") as status:

        def progress(cid: str, rec: dict[str, Any]) -> None:
            done.append(rec)
            status.update(f"verifying … {len(done)}/{len(ids)} ({cid}: {rec['verdict']})")

        records = run(ids, progress=progress)
    if json_path is not None:
        json_path.parent.mkdir(parents=True, exist_ok=True)
        json_path.write_text(json.dumps(records, indent=2, ensure_ascii=False) + "\n")
    _print_records(records, json_path)
    from verification.runner import failures

    for line in failures(records):
        console.print(f"[red]ntsmc failure[/] {line}")
    if failures(records):
        sys.exit(1)


def _print_records(records: list[dict[str, Any]], json_path: Path | None) -> None:
    from rich.console import Console
    from rich.table import Table

    from verification.summary import headline

    table = Table(title="ntsmc verify: claims of Tran & Kang (2015)", show_lines=False)
    table.add_column("check")
    table.add_column("equations")
    table.add_column("verdict")
    table.add_column("key evidence", overflow="fold")
    table.add_column("s", justify="right")
    for r in records:
        v = r["verdict"]
        table.add_row(r["id"], " ".join(r["equations"]), f"[{VERDICT_STYLE[v]}]{v}[/]", headline(r),
                      f"{r['evidence'].get('seconds', 0):.1f}")  # fmt: skip
    console = Console()
    console.print(table)
    counts = {v: sum(r["verdict"] == v for r in records) for v in VERDICT_STYLE}
    total = sum(r["evidence"].get("seconds", 0) for r in records)
    console.print(f"{counts['holds']} hold, {counts['corrected']} corrected, {counts['fails']} fail "
                  f"({total:.1f} s)" + (f"; records in {json_path}" if json_path else ""))  # fmt: skip


# ---------------------------------------------------------------------- gains
def _floats(text: str | None, name: str) -> list[float] | None:
    """'12' or '12,10' -> [12.0] / [12.0, 10.0]; None passes through."""
    if text is None:
        return None
    try:
        vals = [float(x) for x in str(text).replace(";", ",").split(",") if x.strip()]
    except ValueError:
        raise click.BadParameter(f"must be a number or comma-separated numbers, got {text!r}", param_hint=f"--{name}") from None
    if not vals:
        raise click.BadParameter("must not be empty", param_hint=f"--{name}")
    return vals


def load_gain_file(path: str | Path) -> dict[str, Any]:
    """Gains from a TOML or JSON file (the keys of ntsmc.gains.GAIN_KEYS) or an .fmu (its start values).

    For an FMU, per-joint variables `beta1[1]`, `beta1[2]`, … are collected into lists;
    `lambda`, `alpha`, `k1`, `k2`, `beta1`, `beta2`, `eta` are read when present.
    ValueError if the file cannot be read or holds no usable key.
    """
    p = Path(path)
    if not p.is_file():
        raise ValueError(f"no such file: {p}")
    suffix = p.suffix.lower()
    if suffix == ".fmu":
        from fmpy import read_model_description

        try:
            md = read_model_description(str(p))
        except Exception as exc:  # noqa: BLE001 - any unreadable archive is a bad input
            raise ValueError(f"{p} is not a readable FMU: {exc}") from None
        wanted = {"k1", "k2", "alpha", "lambda", "beta1", "beta2", "eta"}
        vec: dict[str, dict[int, float]] = {}
        out: dict[str, Any] = {}
        for v in md.modelVariables:
            if v.start is None:
                continue
            name = v.name
            base, _, idx = name.partition("[")
            if base not in wanted:
                continue
            if idx:
                vec.setdefault(base, {})[int(idx.rstrip("]"))] = float(v.start)
            else:
                out[base] = float(v.start)
        for base, entries in vec.items():
            out[base] = [entries[i] for i in sorted(entries)]
        if not out:
            raise ValueError(f"{p} has none of the variables {', '.join(sorted(wanted))}")
        return out
    try:
        if suffix == ".toml":
            import tomllib

            data = tomllib.loads(p.read_text())
        elif suffix == ".json":
            data = json.loads(p.read_text())
        else:
            raise ValueError(f"{p}: the file must be .toml, .json or .fmu")
    except (OSError, json.JSONDecodeError, Exception) as exc:  # tomllib.TOMLDecodeError is an Exception
        if isinstance(exc, ValueError) and "must be" in str(exc):
            raise
        raise ValueError(f"cannot read {p}: {exc}") from None
    if not isinstance(data, dict):
        raise ValueError(f"{p} must hold a table/object of gains")
    if "lam" in data:
        data.setdefault("lambda", data.pop("lam"))
    unknown = sorted(set(data) - set(G.GAIN_KEYS))
    if unknown:
        raise ValueError(f"{p}: unknown key(s) {', '.join(unknown)}; allowed: {', '.join(G.GAIN_KEYS)}")
    return data


_GAIN_OPTIONS = [
    ("k1", "ST gain k1 of (30) (scalar or one per joint)"),
    ("k2", "ST gain k2 of (30)"),
    ("delta", "bound δ of (33): |d| ≤ δ|s|^½ (Theorem 9)"),
    ("beta1", "surface gain β1 of (3) (scalar or per joint)"),
    ("beta2", "surface gain β2 of (3)"),
    ("alpha", "surface exponent α of (3), in (0, 1)"),
    ("lambda", "surface decay rate λ of (3)"),
    ("eta", "NTSMC gain η of (20) (scalar or per joint)"),
    ("dbar", "bound D̄ of (2): max_i |d_i| ≤ D̄ (Theorem 7)"),
    ("delta1", "Lipschitz route: |ρ1| ≤ δ1|s|^½"),
    ("delta2", "Lipschitz route: |dρ2/dt| ≤ δ2"),
    ("eps0", "ε at the start of the sliding phase, for Theorem 4's time bound"),
]


def _gain_options(fn: Any) -> Any:
    for name, help_text in reversed(_GAIN_OPTIONS):
        fn = click.option(f"--{name}", name, default=None, metavar="X[,X]", help=help_text)(fn)
    return fn


def _collect(kwargs: dict[str, Any], from_file: Path | None) -> dict[str, Any]:
    params: dict[str, Any] = {}
    if from_file is not None:
        try:
            params.update(load_gain_file(from_file))
        except ValueError as exc:
            raise click.BadParameter(str(exc), param_hint="--from") from None
    for name, _ in _GAIN_OPTIONS:
        vals = _floats(kwargs.get(name), name)
        if vals is not None:
            params[name] = vals[0] if len(vals) == 1 and name not in ("eps0",) else vals
    return params


def _fmt(x: Any) -> str:
    if isinstance(x, list):
        return ", ".join(_fmt(v) for v in x)
    if isinstance(x, str):
        return x
    return f"{x:.6g}"


@click.group("gains")
def gains() -> None:
    """Gain conditions of the paper (as corrected by `ntsmc verify`) and gain design."""


@gains.command("check")
@_gain_options
@click.option("--from", "from_file", type=click.Path(dir_okay=False, path_type=Path), default=None,
              help="Read gains from a TOML/JSON file (same keys) or an .fmu (start values); flags override it.")
@click.option("--json", "as_json", is_flag=True, help="Print the result as JSON (for machines).")
def check(from_file: Path | None, as_json: bool, **kwargs: Any) -> None:
    """Evaluate every condition the given gains and bounds allow, each with its margin.

    Exit code 0 when all pass, 1 when any fails, 2 on bad input.
    """
    params = _collect(kwargs, from_file)
    try:
        result = G.evaluate(params)
    except ValueError as exc:
        raise click.UsageError(str(exc)) from None
    if as_json:
        click.echo(json.dumps(result, indent=2, ensure_ascii=False))
    else:
        _print_check(result)
    sys.exit(0 if result["passed"] else 1)


def _print_check(result: dict[str, Any]) -> None:
    from rich.console import Console
    from rich.table import Table

    console = Console()
    table = Table(title="ntsmc gains check")
    for col in ("condition", "equations", "statement", "margin", "result"):
        table.add_column(col, overflow="fold")
    for c in result["conditions"]:
        ok = c["passed"]
        table.add_row(c["id"], " ".join(c["equations"]), c["statement"], f"{_fmt(c['margin'])}  ({c['margin_of']})",
                      "[green]pass[/]" if ok else "[red]FAIL[/]")  # fmt: skip
    if result["conditions"]:
        console.print(table)
    if result["certificates"]:
        console.print("certified bounds: " + "; ".join(f"{k} = {_fmt(v)}" for k, v in result["certificates"].items()))
    console.print("[green]all conditions pass[/]" if result["passed"] else "[red]some condition fails[/]")


@gains.command("design")
@click.option("--k1", default=None, type=float, help="given k1 (with --delta: smallest k2; with --k2: largest δ)")
@click.option("--k2", default=None, type=float, help="given k2 (with --k1: the largest δ, δ2 it certifies)")
@click.option("--delta", default=None, type=float, help="bound δ of (33) (alone: a recommended (k1, k2))")
@click.option("--delta1", default=None, type=float, help="Lipschitz route bound δ1 (with --delta2: recommended (k1, k2))")
@click.option("--delta2", default=None, type=float, help="Lipschitz route bound δ2 on |dρ2/dt|")
@click.option("--safety", default=0.2, show_default=True, type=float, help="relative margin built into recommended values")
@click.option("--json", "as_json", is_flag=True, help="Print the result as JSON.")
def design(k1: float | None, k2: float | None, delta: float | None, delta1: float | None, delta2: float | None,
           safety: float, as_json: bool) -> None:  # fmt: skip
    """Smallest k2 for k1 and δ; largest δ certified by k1, k2; a recommended (k1, k2) for a bound.

    Every printed value is verified with the same conditions `gains check` uses.
    Exit code 0 when every verification passes, 1 otherwise, 2 on bad input.
    """
    try:
        result = design_values(k1, k2, delta, delta1, delta2, safety)
    except ValueError as exc:
        raise click.UsageError(str(exc)) from None
    if as_json:
        click.echo(json.dumps(result, indent=2, ensure_ascii=False))
    else:
        from rich.console import Console

        console = Console()
        for item in result["items"]:
            mark = "[green]verified[/]" if item["verified"] else "[red]NOT verified[/]"
            console.print(f"{item['what']}: {item['value']}  — {item['note']}  {mark}")
    sys.exit(0 if result["verified"] else 1)


BOUNDARY_STEP = 1e-9  # relative step across a condition's boundary when verifying a supremum/infimum


def design_values(k1: float | None, k2: float | None, delta: float | None, delta1: float | None,
                  delta2: float | None, safety: float) -> dict[str, Any]:  # fmt: skip
    """The design answers the given arguments allow, each verified by ntsmc.gains' conditions."""
    if not (math.isfinite(safety) and safety > 0):
        raise ValueError(f"safety must be > 0, got {safety!r}")
    items: list[dict[str, Any]] = []

    def add(what: str, value: str, note: str, verified: bool, **data: Any) -> None:
        items.append({"what": what, "value": value, "note": note, "verified": bool(verified), **data})

    if k1 is not None and delta is not None:
        inf = G.k2_min_34(k1, delta)
        if not math.isfinite(inf):
            raise ValueError(f"no k2 works for k1 = {k1:g}, delta = {delta:g}: (34) needs k1 > 2·delta = {2 * delta:g}")
        rec = inf * (1 + safety)
        ok = (G.condition_34(k1, rec, delta).passes and G.condition_34(k1, inf * (1 + BOUNDARY_STEP), delta).passes
              and not G.condition_34(k1, inf * (1 - BOUNDARY_STEP), delta).passes)  # fmt: skip
        add("smallest k2 (34)", f"k2 > {inf:.6g}", f"recommended k2 = {rec:.6g} (safety {safety:g})", ok,
            k2_infimum=inf, k2_recommended=rec)  # fmt: skip
    if k1 is not None and k2 is not None:
        sup = G.delta_max_34(k1, k2)
        ok = G.condition_34(k1, k2, sup * (1 - BOUNDARY_STEP)).passes and not G.condition_34(k1, k2, sup * (1 + BOUNDARY_STEP)).passes
        add("largest δ (34)", f"δ < {sup:.6g}", f"(33) |d| ≤ δ|s|^½ certified for δ below this; exact for P of (36): "
            f"δ < {G.delta_max_p36(k1, k2):.6g}", ok, delta_supremum=sup, delta_supremum_exact_P36=G.delta_max_p36(k1, k2))  # fmt: skip
        d1 = delta1 or 0.0
        sup2 = G.delta2_max_lipschitz(k1, k2, d1)
        if sup2 > 0:
            ok2 = (G.condition_lipschitz(k1, k2, d1, sup2 * (1 - BOUNDARY_STEP)).passes
                   and not G.condition_lipschitz(k1, k2, d1, sup2 * (1 + BOUNDARY_STEP)).passes)  # fmt: skip
            add("largest δ2 (Lipschitz)", f"δ2 < {sup2:.6g}", f"|dρ2/dt| ≤ δ2 certified (δ1 = {d1:g}); exact for P of "
                f"(36): δ2 < {G.delta2_max_exact(k1, k2, d1):.6g}", ok2, delta2_supremum=sup2)  # fmt: skip
    if delta is not None and k1 is None and k2 is None:
        rk1, rk2 = G.recommend_34(delta, safety)
        c = G.condition_34(rk1, rk2, delta)
        add("recommended (k1, k2) for δ", f"k1 = {rk1:.6g}, k2 = {rk2:.6g}",
            f"smallest k2 on (34) for δ(1 + {safety:g}); margin {c.worst_margin:.3g}", c.passes, k1=rk1, k2=rk2)  # fmt: skip
    if (delta1 is not None or delta2 is not None) and k1 is None and k2 is None:
        rk1, rk2 = G.recommend_lipschitz(delta1 or 0.0, delta2 or 0.0, safety)
        c = G.condition_lipschitz(rk1, rk2, delta1 or 0.0, delta2 or 0.0)
        add("recommended (k1, k2) for δ1, δ2", f"k1 = {rk1:.6g}, k2 = {rk2:.6g}",
            f"least k1 + k2 on the Moreno-Osorio boundary for (1 + {safety:g})·(δ1, δ2); margin {c.worst_margin:.3g}",
            c.passes, k1=rk1, k2=rk2)  # fmt: skip
    if not items:
        raise ValueError("give --k1 with --delta (smallest k2), --k1 with --k2 (largest δ), or --delta / --delta1, "
                         "--delta2 alone (recommended gains)")
    return {"items": items, "verified": all(i["verified"] for i in items)}
