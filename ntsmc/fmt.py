"""Numbers and evidence for people: significant digits, ×10ⁿ exponents, units, no Python reprs.

Every number ntsmc shows a person goes through `num`: the report page and the FMU
certificate in its typeset style (0.208, 4.2, 4.24 × 10⁵, 30,000), the terminal and the
Markdown files in its plain style (`plain=True`: printf's %g at the given digits, ASCII).
"""

from __future__ import annotations

import math
from typing import Any, Mapping, Sequence

_SUPERSCRIPT = str.maketrans("-0123456789", "⁻⁰¹²³⁴⁵⁶⁷⁸⁹")


def num(v: Any, unit: str = "", digits: int = 3, *, plain: bool = False, none: str = "—") -> str:
    """A number with `digits` significant digits (integers in full, with thousands separators) and its unit.

    None → `none`; booleans → "yes"/"no"; ±inf → "∞"; very large or small magnitudes use × 10ⁿ.
    Sequences of numbers are joined with ", "; anything else is its str. With plain, a float is
    f"{v:.{digits}g}" and an int str(v), for terminals and Markdown.
    """
    if v is None:
        return none
    if plain and isinstance(v, (int, float)) and not isinstance(v, bool):
        text = f"{v:.{digits}g}" if isinstance(v, float) else str(v)
        return f"{text} {unit}" if unit else text
    if plain and isinstance(v, (list, tuple)):
        return ", ".join(num(x, digits=digits, plain=True, none=none) for x in v) + (f" {unit}" if unit else "")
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


def size(n_bytes: int) -> str:
    """A file size for people, in decimal units: 812 B, 41.2 kB, 3.07 MB (three significant digits)."""
    for unit, scale in (("GB", 1e9), ("MB", 1e6), ("kB", 1e3)):
        if n_bytes >= scale:
            return f"{num(n_bytes / scale, digits=3, plain=True)} {unit}"
    return f"{n_bytes} B"


def file_tree(root: str, paths: Sequence[str], sizes: Mapping[str, int] | None = None) -> str:
    """The files at `paths` (relative, '/'-separated) under `root` drawn as `tree` does, folders first, with
    each file's size when `sizes` has it."""
    nested: dict[str, Any] = {}
    for path in paths:
        node = nested
        parts = path.split("/")
        for part in parts[:-1]:
            node = node.setdefault(part + "/", {})
        node[parts[-1]] = path

    def lines(node: Mapping[str, Any], prefix: str) -> list[str]:
        keys = sorted(node, key=lambda k: (not k.endswith("/"), k))
        out: list[str] = []
        for i, key in enumerate(keys):
            last = i == len(keys) - 1
            branch, more = ("└── ", "    ") if last else ("├── ", "│   ")
            value = node[key]
            if isinstance(value, dict):
                out += [prefix + branch + key, *lines(value, prefix + more)]
            else:
                shown = f"  ({size(sizes[value])})" if sizes is not None and value in sizes else ""
                out.append(prefix + branch + key + shown)
        return out

    return "\n".join([root.rstrip("/") + "/", *lines(nested, "")]) + "\n"
