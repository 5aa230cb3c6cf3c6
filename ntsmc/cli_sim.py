"""`ntsmc reproduce` and `ntsmc simulate`."""

from __future__ import annotations

import json
import tomllib
from contextlib import contextmanager
from dataclasses import replace
from pathlib import Path
from typing import Iterator

import click
from rich.console import Console
from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn
from rich.table import Table

from ntsmc.laws import LAW_NAMES
from ntsmc.metrics import joint_metrics
from ntsmc.scenarios import ENGINES, SCENARIOS, get_scenario, run

console = Console(stderr=True)

# flag name -> law keyword; the flags are the paper's symbols
GAIN_FLAGS = {
    "beta1": "beta1", "beta2": "beta2", "alpha": "alpha", "lambda": "lam", "k1": "k1", "k2": "k2",
    "eta": "eta", "boundary-layer": "boundary_layer", "eps-guard": "eps_guard",
    "beta": "beta", "eta1": "eta1", "eta2": "eta2", "gamma": "gamma", "phi": "phi",
}  # fmt: skip
LAW_GAINS = {
    "st-ntsmc": {"beta1", "beta2", "alpha", "lam", "k1", "k2", "eps_guard"},
    "ntsmc": {"beta1", "beta2", "alpha", "lam", "eta", "boundary_layer", "eps_guard"},
    "c-tsmc": {"beta", "eta1", "eta2", "gamma", "phi"},
}
SCENARIO_KEYS = {"T", "Ts", "h", "q0", "qdot0", "payload", "friction", "disturbance", "friction_scale",
                 "disturbance_amplitude", "disturbance_frequency", "plant", "nominal"}  # fmt: skip
ARM_KEYS = ("m1", "m2", "l1", "l2", "g")  # [scenario.plant] / [scenario.nominal]: fields of ArmParams (48)


def _law_family(law: str) -> str:
    return "ntsmc" if law.startswith("ntsmc-") else law


def _number_list(text: str) -> float | list[float]:
    vals = [float(v) for v in text.split(",")]
    return vals[0] if len(vals) == 1 else vals


@contextmanager
def _progress() -> Iterator[Progress]:
    with Progress(
        TextColumn("[bold]{task.description}"), BarColumn(), TextColumn("{task.percentage:>3.0f}%"),
        TimeElapsedColumn(), console=console, transient=False,
    ) as prog:  # fmt: skip
        yield prog


def _metrics_table(title: str, metrics: dict[str, dict[str, dict[str, float | None]]]) -> Table:
    """One row per metric, one column per controller and joint (fits an 80-column terminal)."""
    cols = [(ctrl, joint) for ctrl, joints in metrics.items() for joint in joints]
    names = list(metrics[cols[0][0]][cols[0][1]])
    table = Table(title=title)
    table.add_column("metric")
    for ctrl, joint in cols:
        table.add_column(f"{ctrl} {joint}", justify="right")
    for n in names:
        table.add_row(n, *("—" if (v := metrics[c][j][n]) is None else f"{v:.4g}" for c, j in cols))
    return table


@click.command()
@click.option("--out", "out_dir", type=click.Path(file_okay=False, path_type=Path), default=Path("reports/paper"),
              show_default=True, help="Directory for figures, metrics.json, metrics.md and trajectories.")
@click.option("--engine", type=click.Choice(ENGINES), default="native", show_default=True,
              help="native: the C core (fast); python: the pure-Python oracle (about 10 s per controller).")
def reproduce(out_dir: Path, engine: str) -> None:
    """Reproduce the paper's Section 4: ST-NTSMC vs C-TSMC, Figures 2-5 and metrics."""
    from ntsmc.reproduce import CONTROLLERS, reproduce as run_reproduce

    with _progress() as prog:
        tasks = {name: prog.add_task(f"{name} (10 s at Ts = 1e-4 s)", total=1.0) for name in CONTROLLERS}

        def update(name: str, k: int, K: int) -> None:
            prog.update(tasks[name], completed=k / max(K, 1))

        rep = run_reproduce(out_dir, engine=engine, progress=update)  # type: ignore[arg-type]
    console.print(_metrics_table("Paper scenario (50)-(51), Table 1 gains", rep.metrics))
    disagree = [c for c in rep.claims if not c["holds"]]
    console.print(f"{len(rep.claims) - len(disagree)} of {len(rep.claims)} paper claims agree with the measurement "
                  f"(details in {out_dir / 'metrics.md'}).")
    console.print(f"wrote {len(rep.files)} files to {out_dir}/")


def _load_config(path: Path | None) -> tuple[dict[str, object], dict[str, object]]:
    if path is None:
        return {}, {}
    try:
        data = tomllib.loads(path.read_text())
    except (OSError, tomllib.TOMLDecodeError) as exc:
        raise click.BadParameter(f"cannot read {path}: {exc}", param_hint="--config") from None
    unknown = set(data) - {"gains", "scenario"}
    if unknown:
        raise click.BadParameter(f"unknown table(s) {sorted(unknown)}; allowed: [gains], [scenario]", param_hint="--config")
    gains = dict(data.get("gains", {}))
    alias = {k.replace("-", "_"): v for k, v in GAIN_FLAGS.items()}
    gains = {alias.get(k, k): v for k, v in gains.items()}
    scen = dict(data.get("scenario", {}))
    bad = set(scen) - SCENARIO_KEYS
    if bad:
        raise click.BadParameter(f"unknown [scenario] key(s) {sorted(bad)}; allowed: {sorted(SCENARIO_KEYS)}", param_hint="--config")
    return gains, scen


def _arm(scenario: object, key: str, table: object) -> object:
    """The scenario's `key` arm (plant or nominal) with the fields of a [scenario.<key>] table changed."""
    if not isinstance(table, dict):
        raise ValueError(f"[scenario] {key} must be a table of {', '.join(ARM_KEYS)}, got {table!r}")
    bad = sorted(set(table) - set(ARM_KEYS))
    if bad:
        raise ValueError(f"unknown [scenario.{key}] key(s) {bad}; allowed: {list(ARM_KEYS)}")
    try:
        return replace(getattr(scenario, key), **{k: float(v) for k, v in table.items()})
    except (TypeError, ValueError) as exc:
        raise ValueError(f"[scenario.{key}]: {exc}") from None


def _gain_options(fn):  # type: ignore[no-untyped-def]
    for flag in reversed(list(GAIN_FLAGS)):
        fn = click.option(f"--{flag}", GAIN_FLAGS[flag], type=str, default=None,
                          help=f"{flag} gain (a number, or one per joint as 'a,b').")(fn)  # fmt: skip
    return fn


@click.command()
@click.option("--law", type=click.Choice(LAW_NAMES), default="st-ntsmc", show_default=True)
@click.option("--scenario", "scenario_name", type=click.Choice(list(SCENARIOS)), default="paper", show_default=True)
@click.option("--config", type=click.Path(exists=True, dir_okay=False, path_type=Path), default=None,
              help="TOML file with [gains] and [scenario] tables; flags override it.")
@click.option("--T", "T", type=float, default=None, help="Duration (s).")
@click.option("--Ts", "Ts", type=float, default=None, help="Controller sample time (s).")
@click.option("--engine", type=click.Choice(ENGINES), default="native", show_default=True)
@click.option("--out", "out_file", type=click.Path(dir_okay=False, path_type=Path), default=Path("result.csv"),
              show_default=True, help="Result CSV (Parquet if named .parquet); metrics go to <name>.metrics.json.")
@_gain_options
def simulate(law: str, scenario_name: str, config: Path | None, T: float | None, Ts: float | None,
             engine: str, out_file: Path, **flag_gains: str | None) -> None:
    """Run one law on a named scenario and write the result CSV and its metrics."""
    gains, scen = _load_config(config)
    gains.update({k: _number_list(v) for k, v in flag_gains.items() if v is not None})
    allowed = LAW_GAINS[_law_family(law)]
    wrong = sorted(set(gains) - allowed)
    if wrong:
        raise click.BadParameter(f"{', '.join(wrong)} do(es) not apply to {law}; its gains are {sorted(allowed)}",
                                 param_hint="gains")
    if T is not None:
        scen["T"] = T
    if Ts is not None:
        scen["Ts"] = Ts
    scenario = get_scenario(scenario_name)
    payload = scen.pop("payload", None)
    try:
        for key in ("plant", "nominal"):  # partial tables: the scenario's arm with these fields changed
            if key in scen:
                scen[key] = _arm(scenario, key, scen[key])
        if payload is not None:
            base = scen.get("plant", scenario.nominal)  # payload on the (given) true arm, else on the nominal
            scen["plant"] = base.with_payload(float(payload))  # type: ignore[union-attr,arg-type]
        for key in ("q0", "qdot0"):
            if key in scen:
                scen[key] = tuple(scen[key])  # type: ignore[arg-type]
        scenario = scenario.with_(**scen)
        with _progress() as prog:
            task = prog.add_task(f"{law} on {scenario.name} ({scenario.T:g} s)", total=1.0)
            res = run(scenario, law, gains, engine=engine,  # type: ignore[arg-type]
                      progress=lambda k, K: prog.update(task, completed=k / max(K, 1)))
        metrics = joint_metrics(res, window_start=min(2.0, scenario.T / 2))
    except ValueError as exc:
        raise click.UsageError(str(exc)) from None
    res.save(out_file)  # CSV, or Parquet for a .parquet / .pq name
    mpath = out_file.with_suffix(".metrics.json")
    mpath.write_text(json.dumps({law: metrics}, indent=2) + "\n")
    console.print(_metrics_table(f"{law} on {scenario.name}", {law: metrics}))
    console.print(f"wrote {out_file} and {mpath}")
