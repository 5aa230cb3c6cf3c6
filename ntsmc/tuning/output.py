"""What a tuning run writes: the front as tables (CSV, Parquet, JSON), the tuned config, the figures.

The tuned config is a simulate config (`ntsmc simulate --config`) whose [gains] are the picked point's (every
gain of the law) and whose [bounds] are the certificate's perturbation bounds, so that
`ntsmc gains check --from tuned.toml` re-derives the certificate, and `ntsmc fmu export --gains tuned.toml`
writes FMUs with these gains as start values.
"""

from __future__ import annotations

import csv
import io
import json
import math
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from ntsmc.atomic import atomic_path, write_text
from ntsmc.registry import GAINS, get_law
from ntsmc.tuning.search import Evaluation, TuneResult

FRONT_FILES = ("front.csv", "front.parquet", "front.json", "tuned.toml", "front.png", "gains.png", "response.png")


def front_rows(result: TuneResult) -> list[dict[str, Any]]:
    """One flat row per front point: the searched gains, the objectives and the required margins."""
    rows = []
    for e in result.front_points():
        row: dict[str, Any] = {k: e.gains[k] for k in result.spec.names}
        row.update({o.name: e.objectives[o.name] for o in result.spec.objectives})
        row.update({f"margin_{cid}": e.margins[cid] for cid in result.spec.require})
        row["generation"] = e.generation
        rows.append(row)
    return rows


def _csv(rows: Sequence[Mapping[str, Any]]) -> str:
    buf = io.StringIO()
    if rows:
        w = csv.DictWriter(buf, fieldnames=list(rows[0]), lineterminator="\n")
        w.writeheader()
        for r in rows:
            w.writerow({k: repr(v) if isinstance(v, float) else v for k, v in r.items()})
    return buf.getvalue()


def full_gains(law: str, gains: Mapping[str, Any]) -> dict[str, Any]:
    """Every gain of the law: the given ones, Table 1's for the rest; choices by name, tuples as lists."""
    out: dict[str, Any] = {}
    for k, v in {**get_law(law).defaults(), **gains}.items():
        if GAINS[k].choices and not isinstance(v, str):
            v = GAINS[k].choice_name(float(v))
        out[k] = list(v) if isinstance(v, tuple) else v
    return out


def _toml_value(v: Any) -> str:
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, list):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    f = float(v)
    return "inf" if f == math.inf else repr(f)


def tuned_config(result: TuneResult, e: Evaluation, rule: str) -> str:
    """The TOML text of the tuned config for the evaluation `e` (a front point)."""
    spec = result.spec
    lines = [
        f"# ntsmc gains tune {spec.name} ({spec.spec_hash}), pick {rule}: {spec.law} on {spec.model}",
        "# objectives over the robustness set of "
        f"{spec.samples} plants: " + ", ".join(f"{o.label} = {e.objectives[o.name]:.6g}" for o in spec.objectives),
        "# certificate (worst margins): " + ", ".join(f"{cid} {m:.6g}" for cid, m in e.margins.items()),
        "# ntsmc gains check --from THIS_FILE re-derives it; ntsmc fmu export --gains THIS_FILE writes the FMUs",
        "",
        "[gains]",
    ]
    lines += [f"{k} = {_toml_value(v)}" for k, v in full_gains(spec.law, e.gains).items()]
    lines += ["", "[bounds]"] + [f"{k} = {_toml_value(v)}" for k, v in spec.bounds.items()]
    lines += ["", "[scenario]"]
    if spec.plant is not None:  # not a registry model: the checks and exports take the gains and Ts alone
        lines.append(f"# model: {spec.plant.text}, a user's plant (tuned on the Python engine)")
    elif spec.model != "arm":
        lines.append(f"model = {json.dumps(spec.model)}")
    lines.append(f"Ts = {spec.Ts!r}")
    return "\n".join(lines) + "\n"


def write_outputs(result: TuneResult, out: Path, chosen: int, rule: str, *, figures: bool = True) -> dict[str, Path]:
    """Write the front tables, the tuned config of front point `chosen` and (figures=True) the figures into out/."""
    out.mkdir(parents=True, exist_ok=True)
    rows = front_rows(result)
    paths = {name: out / name for name in FRONT_FILES}
    write_text(paths["front.csv"], _csv(rows))
    doc = result.to_dict()
    doc["pick"] = {"rule": rule, "index": chosen}
    write_text(paths["front.json"], json.dumps(doc, indent=1, default=_json_default) + "\n")
    _parquet(rows, paths["front.parquet"])
    write_text(paths["tuned.toml"], tuned_config(result, result.front_points()[chosen], rule))
    if figures:
        from ntsmc.tuning.figures import front_figure, gains_figure, response_figure  # here: matplotlib is heavy

        front_figure(result, chosen, paths["front.png"])
        gains_figure(result, chosen, paths["gains.png"])
        response_figure(result, chosen, paths["response.png"])
    else:
        for k in ("front.png", "gains.png", "response.png"):
            paths.pop(k)
    return paths


def _json_default(v: Any) -> Any:
    if isinstance(v, np.generic):
        return v.item()
    if isinstance(v, Path):
        return str(v)
    raise TypeError(f"not JSON: {type(v).__name__}")


def _parquet(rows: Sequence[Mapping[str, Any]], path: Path) -> None:
    import pyarrow as pa  # here: pyarrow is heavy and only the tables need it
    import pyarrow.parquet as pq  # here: as above

    table = pa.Table.from_pylist([dict(r) for r in rows]) if rows else pa.table({})
    with atomic_path(path) as tmp:
        pq.write_table(table, tmp)
