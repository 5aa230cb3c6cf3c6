"""One-line key evidence per record, for terminal and report summaries.

Each check computes its headline from its own evidence (Record.headline); this module
only reads it, so a record and its line in a table cannot disagree.
"""

from __future__ import annotations

from typing import Any


def headline(record: dict[str, Any]) -> str:
    """The key evidence of a record in one line ('error: …' for a check that could not run)."""
    e = record.get("evidence", {})
    if isinstance(e, dict) and "error" in e:
        return f"error: {e['error']}".splitlines()[0]
    return str(record.get("headline", ""))
