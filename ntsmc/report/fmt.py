"""Numbers and evidence for people: significant digits, ×10ⁿ exponents, units, no Python reprs.

The report page and the FMU certificate both format every number through `num`,
so a value reads the same in both (0.208, 4.2, 4.24 × 10⁵, 30,000).
"""

from __future__ import annotations

import math
from typing import Any

_SUPERSCRIPT = str.maketrans("-0123456789", "⁻⁰¹²³⁴⁵⁶⁷⁸⁹")


def num(v: Any, unit: str = "", digits: int = 3) -> str:
    """A number with `digits` significant digits (integers in full, with thousands separators) and its unit.

    None → "—"; booleans → "yes"/"no"; ±inf → "∞"; very large or small magnitudes use × 10ⁿ.
    Sequences of numbers are joined with ", "; anything else is its str.
    """
    if v is None:
        return "—"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, (list, tuple)):
        if v and all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in v):
            return ", ".join(num(x, digits=digits) for x in v) + (f" {unit}" if unit else "")
        return ", ".join(num(x, digits=digits) for x in v)
    if isinstance(v, int):
        text = f"{v:,}"
    elif isinstance(v, float):
        text = _float(v, digits)
    else:
        return str(v)
    return f"{text} {unit}" if unit else text


def _float(v: float, digits: int) -> str:
    if math.isnan(v):
        return "NaN"
    if math.isinf(v):
        return "∞" if v > 0 else "−∞"
    if v == 0.0:
        return "0"
    if v.is_integer() and abs(v) < 1e6:
        return f"{int(v):,}"
    exp = math.floor(math.log10(abs(v)))
    if -3 <= exp < 5:
        text = f"{v:.{digits}g}"
        if "e" in text:  # rounding crossed a power of ten (e.g. 99999.9 at 3 digits)
            return _sci(v, digits)
        return text.replace("-", "−")
    return _sci(v, digits)


def _sci(v: float, digits: int) -> str:
    mant, _, exp = f"{v:.{digits - 1}e}".partition("e")
    mant = mant.rstrip("0").rstrip(".") if "." in mant else mant
    return f"{mant.replace('-', '−')} × 10{str(int(exp)).translate(_SUPERSCRIPT)}"


def label(key: str) -> str:
    """An evidence key as a phrase: underscores become spaces (symbols and units are kept)."""
    return key.replace("_", " ").strip()


def flatten(value: Any, prefix: str = "", max_items: int = 8) -> list[tuple[str, str]]:
    """(path, formatted value) rows for a nested dict/list of evidence, for a two-column table.

    Nested dicts give paths "a › b"; a list of scalars is one row (cut after max_items,
    saying how many were left out); a list of dicts gives one path per index.
    """
    rows: list[tuple[str, str]] = []
    if isinstance(value, dict):
        if not value:
            return [(prefix, "(none)")] if prefix else []
        for k, v in value.items():
            path = f"{prefix} › {label(str(k))}" if prefix else label(str(k))
            rows += flatten(v, path, max_items)
        return rows
    if isinstance(value, (list, tuple)):
        if not value:
            return [(prefix, "(none)")]
        if all(not isinstance(x, (dict, list, tuple)) for x in value):
            shown = ", ".join(num(x) for x in value[:max_items])
            more = len(value) - max_items
            return [(prefix, shown + (f", … ({more} more)" if more > 0 else ""))]
        for i, v in enumerate(value[:max_items]):
            rows += flatten(v, f"{prefix} [{i + 1}]", max_items)
        if len(value) > max_items:
            rows.append((prefix, f"… ({len(value) - max_items} more entries)"))
        return rows
    if prefix == "seconds" or prefix.endswith("› seconds"):  # a check's own run time
        return [(prefix.replace("seconds", "run time"), num(value, "s"))]
    return [(prefix, num(value))]
