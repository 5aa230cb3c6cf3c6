"""What produced a result: ntsmc's version and git revision, the engine, the law, every gain and scenario value.

Every `*.metrics.json`, campaign export and report carries this record, so a number
found in a file months later can be traced to the code and inputs that made it.
"""

from __future__ import annotations

import math
import os
import platform
import re
import subprocess
import sys
from dataclasses import asdict, is_dataclass
from functools import lru_cache
from pathlib import Path
from typing import Any, Mapping

from ntsmc.registry import GAINS, Law, get_law

# The units of the result columns (CSV `t,q1,q2,…`; the same names in Parquet and NPZ)
COLUMN_UNITS = {
    "t": "s",
    "q": "rad",
    "qdot": "rad/s",
    "e": "rad",
    "edot": "rad/s",
    "s": "rad/s",
    "tau": "N.m",
    "z": "rad/s2",
}


def column_units(n_joints: int = 2) -> dict[str, str]:
    """Column name → unit for a result with n joints (`q1`, `q2`, …)."""
    out = {"t": COLUMN_UNITS["t"]}
    for name, unit in COLUMN_UNITS.items():
        if name != "t":
            out.update({f"{name}{j + 1}": unit for j in range(n_joints)})
    return out


def _installed_version(name: str = "ntsmc") -> str | None:
    """The Version of the first `name` metadata directory (*.dist-info, *.egg-info) on sys.path, None if none.

    The search importlib.metadata's path finder makes for `version(name)` (sys.path in order, each directory in
    its listing order), without importing importlib.metadata and the email parser (some tens of ms of a short
    command). None also when a directory has no readable Version or a zip archive comes first on sys.path: the
    caller then asks importlib.metadata.
    """
    for entry in sys.path:
        try:
            children = os.listdir(entry or ".")
        except NotADirectoryError:  # a zip archive: importlib.metadata reads those
            return None
        except (OSError, TypeError):
            continue
        for child in children:
            low = child.lower()
            if not low.endswith((".dist-info", ".egg-info")):
                continue
            if re.sub(r"[-_.]+", "_", low.rpartition(".")[0].partition("-")[0]) != name:
                continue
            for meta in ("METADATA", "PKG-INFO"):
                try:
                    text = (Path(entry or ".") / child / meta).read_text(encoding="utf-8")
                except OSError:
                    continue
                for line in text.splitlines():
                    if not line:
                        break  # the end of the headers
                    key, sep, value = line.partition(":")
                    if sep and key.lower() == "version":
                        return value.strip()
                return None
            return None
    return None


@lru_cache(maxsize=1)
def code_version() -> dict[str, str | None]:
    """ntsmc's version and, in a git checkout, its revision (with '+dirty' for uncommitted changes)."""
    ver: str | None = _installed_version()
    if ver is None:
        from importlib.metadata import PackageNotFoundError, version  # deferred: slow (the email parser)

        try:
            ver = version("ntsmc")
        except PackageNotFoundError:
            ver = None
    root = Path(__file__).resolve().parents[1]
    rev: str | None = None
    if (root / ".git").exists():
        try:
            rev = (
                subprocess.run(
                    ["git", "-C", str(root), "describe", "--always", "--dirty", "--abbrev=12"],
                    capture_output=True,
                    text=True,
                    timeout=5,
                    check=True,
                ).stdout.strip()
                or None
            )
        except (OSError, subprocess.SubprocessError):
            rev = None
    return {"ntsmc": ver, "git": rev, "python": platform.python_version(), "platform": sys.platform}


def finite_or_text(v: Any) -> Any:
    """A value with every +-inf (in lists and tables too) written as 'inf' / '-inf', so that it is strict JSON."""
    if isinstance(v, Mapping):
        return {k: finite_or_text(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [finite_or_text(x) for x in v]
    if isinstance(v, float) and math.isinf(v):
        return "inf" if v > 0 else "-inf"
    return v


def _plain(v: Any) -> Any:
    if callable(getattr(v, "as_record", None)):  # an object that says how a record shows it (a Scenario)
        return _plain(v.as_record())
    if is_dataclass(v) and not isinstance(v, type):
        return {k: _plain(x) for k, x in asdict(v).items()}
    if isinstance(v, Mapping):
        return {str(k): _plain(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_plain(x) for x in v]
    if hasattr(v, "tolist"):
        return v.tolist()
    return v


def provenance(
    *, engine: str, law: str | Law, gains: Mapping[str, Any], scenario: Any = None, **extra: Any
) -> dict[str, Any]:
    """The record: versions, engine, law (a name or its registry Law), the gains of the law (all of them,
    defaults filled in), the scenario."""
    spec = get_law(law)
    full = {**spec.defaults(), **dict(gains)}
    # a choice by its name, a limit that is off as the string "inf": strict JSON
    full = {
        k: GAINS[k].choice_name(v) if k in GAINS and GAINS[k].choices else finite_or_text(v) for k, v in full.items()
    }
    rec: dict[str, Any] = {**code_version(), "engine": engine, "law": spec.name, "gains": _plain(full)}
    if scenario is not None:
        rec["scenario"] = _plain(scenario)
    rec.update({k: _plain(v) for k, v in extra.items()})
    return rec
