"""Export of a campaign database to CSV and Parquet, one row per run."""

from __future__ import annotations

import csv as csvmod
import json
from pathlib import Path
from typing import Any, Mapping, Sequence

from ntsmc.atomic import atomic_path, atomic_write
from ntsmc.campaign.store import RUN_COLUMNS, Store
from ntsmc.provenance import code_version

# --------------------------------------------------------------------------- export


def export_columns(rows: Sequence[Mapping[str, Any]]) -> dict[str, list[Any]]:
    """The stored rows as columns, with the gains JSON also spread into gain_<key>[_<joint>] columns."""
    # servo and chain rows (ntsmc.campaign.models) bring their own inputs and per-joint metrics; the arm's
    # columns are there when an arm row is (or no row at all)
    arm = not rows or any("model" not in r for r in rows)
    names = [n for n, _ in RUN_COLUMNS] if arm else []
    for r in rows:
        if "model" in r:
            names += [k for k in r if k not in names and k not in ("inputs", "joint_metrics")]
    cols: dict[str, list[Any]] = {n: [r.get(n) for r in rows] for n in names}
    gains = [json.loads(r["gains"]) for r in rows]
    gkeys: dict[str, int] = {}
    for g in gains:
        for k, v in g.items():
            gkeys[k] = max(gkeys.get(k, 0), len(v) if isinstance(v, list) else 0)
    for k in sorted(gkeys):
        if gkeys[k] == 0:
            cols[f"gain_{k}"] = [_gain_at(g.get(k), None) for g in gains]
        else:
            for j in range(gkeys[k]):
                cols[f"gain_{k}_{j + 1}"] = [_gain_at(g.get(k), j) for g in gains]
    return cols


def _gain_at(v: Any, j: int | None) -> float | None:
    if v is None:
        return None
    if j is None:
        return float(v) if not isinstance(v, list) else None
    return float(v[j]) if isinstance(v, list) else float(v)


def export(
    db: str | Path, csv: str | Path | None = None, parquet: str | Path | None = None, spec_hash: str | None = None
) -> dict[str, Any]:
    """Write the runs of `db` (all campaigns, or one) to CSV and/or Parquet; returns {'rows': n, 'files': [...]}."""
    if csv is None and parquet is None:
        raise ValueError("give csv and/or parquet: the file(s) to write")
    if not Path(db).is_file():
        raise ValueError(f"db must be an existing campaign database, got {str(db)!r}")
    for out in (csv, parquet):
        if out is not None and Path(out).resolve() == Path(db).resolve():
            raise ValueError(f"{out} is the campaign database itself; choose another output file")
    with Store(db, create=False) as store:
        if spec_hash is not None:
            store.campaign(spec_hash)  # ValueError listing the stored hashes: an unknown one exports nothing
        rows = store.rows(spec_hash)
        engines = {h: store.campaign(h).engine for h in {r["spec_hash"] for r in rows}}
    cols = export_columns(rows)
    # provenance of every row: the engine of its campaign and the code that exports it
    version = code_version()
    cols["engine"] = [engines[r["spec_hash"]] for r in rows]
    cols["ntsmc_version"] = [version["ntsmc"]] * len(rows)
    cols["ntsmc_git"] = [version["git"]] * len(rows)
    files = []
    if csv is not None:
        csv = Path(csv)
        with atomic_write(csv) as fh:
            w = csvmod.writer(fh)
            w.writerow(cols)
            for i in range(len(rows)):
                w.writerow(
                    ["" if c[i] is None else (repr(c[i]) if isinstance(c[i], float) else c[i]) for c in cols.values()]
                )
        files.append(csv)
    if parquet is not None:
        import pyarrow as pa  # deferred: pyarrow is slow to import
        import pyarrow.parquet as pq  # deferred: pyarrow is slow to import

        types = {n: t.split()[0] for n, t in RUN_COLUMNS}
        pa_type = {"TEXT": pa.string(), "INTEGER": pa.int64(), "REAL": pa.float64()}
        types.update(engine="TEXT", ntsmc_version="TEXT", ntsmc_git="TEXT", model="TEXT", friction="INTEGER")
        arrays = {n: pa.array(v, type=pa_type[types[n]] if n in types else pa.float64()) for n, v in cols.items()}
        parquet = Path(parquet)
        with atomic_path(parquet) as tmp:
            pq.write_table(pa.table(arrays), tmp)
        files.append(parquet)
    return {"rows": len(rows), "files": files}
