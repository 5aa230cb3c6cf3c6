"""`ntsmc gains check|design|tune`: the gain conditions of the paper (as corrected by `ntsmc verify`), gain design
and certified tuning."""

from __future__ import annotations

import dataclasses
import json
import sys
from pathlib import Path
from typing import Any

import click

from ntsmc import gains as G
from ntsmc.cli.options import (
    Output,
    OutputConsole,
    PathArg,
    check_output_dir,
    check_outputs,
    collect_gains,
    gain_options,
    scheduler_option,
    usage_error,
    workers_option,
)
from ntsmc.fmt import num
from ntsmc.registry import (
    BOUNDS,
    CONDITION_GAINS,
    CONDITION_KEYS,
    GAINS,
    MODEL_NAMES,
    N_JOINTS,
    N_MAX_PLANT,
    SAMPLING,
    get_model,
)

_PARAMS = {**{k: GAINS[k] for k in CONDITION_GAINS}, **BOUNDS, **SAMPLING}


def _fmt(x: Any) -> str:
    return num(x, digits=6, plain=True)


@click.group("gains")
def gains() -> None:
    """Gain conditions of the paper (as corrected by `ntsmc verify`) and gain design."""


@gains.command("check")
@gain_options(CONDITION_KEYS, _PARAMS)
@click.option(
    "--from",
    "from_file",
    type=PathArg(dir_okay=False, path_type=Path),
    default=None,
    help="Read gains from a TOML/JSON file (the same keys, or a simulate config's [gains] table) or an "
    ".fmu (its start values, the actuator options and Ts included); flags override it.",
)
@click.option(
    "--joints",
    type=click.IntRange(min=1, max=N_MAX_PLANT),
    default=None,
    help=f"Joint count (1..{N_MAX_PLANT}, as the plant models and the n-joint controller FMU): per-joint values "
    f"must have 1 or this many entries [default: the model's, {N_JOINTS} for the arm].",
)
@click.option(
    "--model",
    "model_name",
    default=None,
    metavar="|".join(MODEL_NAMES),
    help="The plant whose joints the gains are for (arm, servo, chain3, chain6, chainN): sets --joints; its default "
    "reference and nominal model are what the torque conditions (torque-limit, z-box) evaluate [default: the arm "
    "for 2 joints].",
)
@click.option(
    "--require",
    "require",
    default=None,
    metavar="ID[,ID]",
    help="Conditions that must be evaluated (e.g. 34,theorem4): exit 2 if the inputs cannot evaluate one "
    "(for CI gates).",
)
@click.option(
    "--run",
    "run_scenario",
    is_flag=True,
    help="With --tau-max: simulate ST-NTSMC on the model's default scenario (native engine, these gains, "
    "the given Ts), without and with the limit, for the condition torque-run (its peak demanded torque).",
)
@click.option("--json", "as_json", is_flag=True, help="Print the result as JSON (for machines).")
def check(
    from_file: Path | None,
    joints: int | None,
    model_name: str | None,
    require: str | None,
    run_scenario: bool,
    as_json: bool,
    **kwargs: Any,
) -> None:
    """Evaluate every condition the given gains and bounds allow, each with its margin.

    With --discretisation implicit and --delta2 (the bound L on |ḋ|) also (I7); with --tau-max the torque
    that tracking the model's reference needs (torque-limit) and, for the conditioned anti-windup with
    --dbar, the box of z (z-box); with --run also the peak torque of the model's scenario (torque-run).

    Exit code 0 when every evaluated condition passes, 1 when one fails, 2 on bad input,
    including inputs from which no condition (or a --require'd one) can be evaluated.
    """
    from ntsmc.config import read_gain_file  # deferred: a subcommand's modules load when it runs

    try:
        if model_name is not None:
            n = get_model(model_name).n
            if joints is not None and joints != n:
                raise ValueError(f"--joints {joints} contradicts --model {model_name}, which has {n} joints")
            joints = n
        joints = joints if joints is not None else N_JOINTS
        params: dict[str, Any] = read_gain_file(from_file) if from_file is not None else {}
        params.update(collect_gains(kwargs, CONDITION_KEYS))
        req = [r for r in (require or "").split(",") if r.strip()]
        result = G.evaluate(params, joints=joints, require=req, model=model_name, run=run_scenario)
    except ValueError as exc:
        raise usage_error(exc) from None
    if as_json:
        click.echo(json.dumps(result, indent=2, ensure_ascii=False))
    else:
        _print_check(result)
    sys.exit(0 if result["passed"] else 1)


def _print_check(result: dict[str, Any]) -> None:
    from rich.table import Table  # deferred: rich is slow to import

    console = OutputConsole()
    table = Table(title="ntsmc gains check")
    for col in ("condition", "equations", "statement", "margin", "result"):
        table.add_column(col, overflow="fold")
    for c in result["conditions"]:
        table.add_row(
            c["id"],
            " ".join(c["equations"]),
            c["statement"],
            f"{_fmt(c['margin'])}  ({c['margin_of']})",
            "[green]pass[/]" if c["passed"] else "[red]FAIL[/]",
        )
    console.print(table)
    if result["certificates"]:
        console.print("certified bounds: " + "; ".join(f"{k} = {_fmt(v)}" for k, v in result["certificates"].items()))
    for cid, why in result.get("not_evaluated", {}).items():
        console.print(f"not evaluated: {cid}: {why}", highlight=False)
    n = len(result["conditions"])
    console.print(f"[green]all {n} conditions pass[/]" if result["passed"] else "[red]some condition fails[/]")


@gains.command("design")
@click.option("--k1", default=None, type=float, help="given k1 (with --delta: smallest k2; with --k2: largest δ)")
@click.option("--k2", default=None, type=float, help="given k2 (with --k1: the largest δ, δ2 it certifies)")
@click.option("--delta", default=None, type=float, help="bound δ of (33) (alone: a recommended (k1, k2))")
@click.option(
    "--delta1", default=None, type=float, help="Lipschitz route bound δ1 (with --delta2: recommended (k1, k2))"
)
@click.option("--delta2", default=None, type=float, help="Lipschitz route bound δ2 on |dρ2/dt|")
@click.option(
    "--safety", default=0.2, show_default=True, type=float, help="relative margin built into recommended values"
)
@click.option("--json", "as_json", is_flag=True, help="Print the result as JSON.")
def design(
    k1: float | None,
    k2: float | None,
    delta: float | None,
    delta1: float | None,
    delta2: float | None,
    safety: float,
    as_json: bool,
) -> None:
    """Smallest k2 for k1 and δ; largest δ certified by k1, k2; a recommended (k1, k2) for a bound.

    Every printed value is verified with the same conditions `gains check` uses.
    Exit code 0 when every verification passes, 1 otherwise, 2 on bad input.
    """
    try:
        result = G.design(k1, k2, delta, delta1, delta2, safety)
    except ValueError as exc:
        raise usage_error(exc) from None
    if as_json:
        click.echo(json.dumps(result, indent=2, ensure_ascii=False))
    else:
        console = OutputConsole()
        for item in result["items"]:
            mark = "[green]verified[/]" if item["verified"] else "[red]NOT verified[/]"
            console.print(f"{item['what']}: {item['value']}  — {item['note']}  {mark}")
    sys.exit(0 if result["verified"] else 1)


@gains.command("tune")
@click.argument("spec", type=PathArg(dir_okay=False, path_type=Path))
@click.option(
    "--db",
    type=PathArg(dir_okay=False, path_type=Path),
    default=None,
    help="Campaign database of the runs (default: <spec name>.db in the current directory). Runs already "
    "stored in it are not run again: an interrupted tuning started again resumes.",
)
@click.option(
    "--out",
    "out_dir",
    type=PathArg(file_okay=False, path_type=Path),
    default=None,
    help="Directory of the front (front.csv, .parquet, .json), the tuned config (tuned.toml) and the figures "
    "(default: <spec name>_tune/).",
)
@workers_option
@scheduler_option
@click.option(
    "--pick",
    "rule",
    default="knee",
    show_default=True,
    metavar="RULE",
    help='The front point written as tuned.toml: "knee", or "min:OBJ[,OBJ<=VALUE…]" (the least OBJ among the '
    "points within the bounds).",
)
@click.option("--no-figures", is_flag=True, help="Write the tables and the tuned config only.")
@click.option(
    "--samples", type=click.IntRange(min=1), default=None, help="Plants of the robustness set [default: the spec's]."
)
@click.option(
    "--population", type=click.IntRange(min=4), default=None, help="NSGA-II population [default: the spec's]."
)
@click.option(
    "--generations", type=click.IntRange(min=1), default=None, help="NSGA-II generations [default: the spec's]."
)
def tune_cmd(
    spec: Path,
    db: Path | None,
    out_dir: Path | None,
    workers: int | None,
    scheduler: str | None,
    rule: str,
    no_figures: bool,
    samples: int | None,
    population: int | None,
    generations: int | None,
) -> None:
    """Tune the gains of SPEC.toml (see examples/tune.toml; examples/tune_gantry.toml for a user's own plant, a
    Python class): NSGA-II over the gain ranges, every point certified by the required conditions and checked on
    the robustness set; the front, its figures and the picked point.

    Exit code 0 when the front has a point, 1 when no candidate was certified and robust, 2 on bad input.
    """
    from ntsmc.errors import SpecError  # here: with the tuning imports below
    from ntsmc.tuning import load_spec, parse_rule, pick, tune  # here: the campaign and pymoo, for tune only
    from ntsmc.tuning.output import write_outputs  # here: as above

    if scheduler is not None and workers is not None:
        raise click.UsageError("--workers sizes the local pool; with --scheduler the cluster's workers run the runs")
    try:
        ts = load_spec(spec)
    except SpecError as exc:
        raise usage_error(exc) from None
    given = {"samples": samples, "population": population, "generations": generations}
    ts = dataclasses.replace(ts, **{k: v for k, v in given.items() if v is not None})
    try:
        picker = parse_rule(rule, [o.name for o in ts.objectives])
    except ValueError as exc:
        raise usage_error(exc) from None
    db = db if db is not None else Path(spec.stem + ".db")
    out_dir = out_dir if out_dir is not None else Path(spec.stem + "_tune")
    if db.resolve() == spec.resolve():
        raise click.BadParameter(f"{db} is the spec itself; the database must be another file", param_hint="--db")
    check_outputs([Output(db, "--db")], [spec])
    check_output_dir(out_dir, [spec, db])
    console = OutputConsole(stderr=True)

    def on_generation(h: dict[str, Any]) -> None:
        console.print(
            f"generation {h['generation'] + 1}/{ts.generations}: {h['evaluations']} evaluations "
            f"({h['certified']} certified, {h['feasible']} robust), front {h['front']} points, "
            f"hypervolume {_fmt(h['hypervolume'])}",
            highlight=False,
        )

    try:
        result = tune(ts, db, workers=workers, scheduler=scheduler, progress=on_generation)
    except ValueError as exc:
        raise usage_error(exc) from None
    front = result.front_points()
    if not front:
        console.print("[red]no candidate was certified and robust[/]: widen the ranges, the budget or the bounds")
        sys.exit(1)
    try:
        chosen = pick(
            picker, [[e.objectives[o.name] for o in ts.objectives] for e in front], [o.name for o in ts.objectives]
        )
    except ValueError as exc:
        raise usage_error(exc) from None
    paths = write_outputs(result, out_dir, chosen, picker.text(), figures=not no_figures)
    c = front[chosen]
    console.print(
        f"front: {len(front)} certified points of {len(result.evaluations)} evaluations "
        f"({result.runs} runs in {result.wall_s:.1f} s, {result.executor}); pick {picker.text()}: "
        + ", ".join(f"{k} = {_fmt(c.gains[k])}" for k in ts.names)
        + "; "
        + ", ".join(f"{o.label} {_fmt(c.objectives[o.name])}" for o in ts.objectives),
        highlight=False,
    )
    for p in paths.values():
        console.print(f"wrote {p}", highlight=False)
