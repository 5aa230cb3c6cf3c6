"""The record every check returns.

A record is the JSON-ready dict {id, equations, claim, method, verdict, evidence,
corrected, headline, reading, subject, guarantees}:

* ``verdict`` is ``holds`` (the claim is right as printed, under the stated reading),
  ``corrected`` (right once the stated correction is made) or ``fails``;
  ``corrected`` is the correct statement (None when the claim holds);
* ``headline`` is the key evidence in one line, computed by the check from the
  evidence it returns (so a renamed evidence key fails the check, never blanks a table);
* ``reading`` says how the print was read: for a verdict against the paper, the
  reading it refutes and why no reasonable reading rescues the print; for a claim that
  holds only under a particular reading of an ambiguous print, that reading;
* ``subject`` is ``paper`` (a claim of Tran & Kang) or ``ntsmc`` (a guarantee of ntsmc
  itself, such as the C core's conformance);
* ``guarantees`` are ntsmc's own consistency checks made inside the check (the oracle
  agrees with the derivation, the simulation the evidence comes from was validated by an
  independent integration, ...), each True or False.

A paper verdict is a finding about the paper; a false guarantee, a failed ntsmc claim or
a check that could not run (``evidence.error``) is a failure of ntsmc (see
``ntsmc.verification.runner.failures``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

VERDICTS = ("holds", "corrected", "fails")
SUBJECTS = ("paper", "ntsmc")


class EvidenceError(RuntimeError):
    """The evidence a check draws on could not be validated (a simulation that does not converge,
    or disagrees with its independent re-integration): the check has no verdict."""


def jsonable(value: Any) -> Any:
    """Numbers, arrays and nested containers as plain JSON values (non-finite floats as strings)."""
    if isinstance(value, dict):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return jsonable(value.tolist())
    if isinstance(value, (np.bool_, bool)):
        return bool(value)
    if isinstance(value, (np.integer,)):
        return int(value)
    if isinstance(value, (np.floating, float)):
        v = float(value)
        return v if math.isfinite(v) else ("inf" if v > 0 else "-inf" if v < 0 else "nan")
    return value


def g3(x: Any) -> str:
    """A number in three significant digits (anything else as str), for headlines."""
    return f"{x:.3g}" if isinstance(x, (int, float)) and not isinstance(x, bool) else str(x)


@dataclass
class Record:
    """One verified claim (of the paper, or of ntsmc itself)."""

    id: str
    equations: list[str]
    claim: str
    method: str
    verdict: str
    evidence: dict[str, Any] = field(default_factory=dict)
    corrected: str | None = None
    headline: str = ""
    reading: str = ""
    subject: str = "paper"
    guarantees: dict[str, bool] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.verdict not in VERDICTS:
            raise ValueError(f"verdict must be one of {VERDICTS}, got {self.verdict!r}")
        if self.subject not in SUBJECTS:
            raise ValueError(f"subject must be one of {SUBJECTS}, got {self.subject!r}")
        if self.verdict != "holds" and not self.corrected:
            raise ValueError(f"check {self.id}: a verdict {self.verdict!r} needs the corrected statement")
        if not self.headline or "\n" in self.headline:
            raise ValueError(f"check {self.id}: the headline must be one non-empty line")
        if self.subject == "paper" and self.verdict != "holds" and not self.reading:
            raise ValueError(f"check {self.id}: a verdict against the paper needs the reading it refutes")

    def to_dict(self) -> dict[str, Any]:
        return {
            "id": self.id,
            "equations": list(self.equations),
            "claim": self.claim,
            "method": self.method,
            "verdict": self.verdict,
            "evidence": jsonable(self.evidence),
            "corrected": self.corrected,
            "headline": self.headline,
            "reading": self.reading,
            "subject": self.subject,
            "guarantees": {k: bool(v) for k, v in self.guarantees.items()},
        }
