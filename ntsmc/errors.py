"""The exceptions a caller of ntsmc may catch, apart from the ValueError of a bad argument.

Each is raised by one part of the package and named here once, so that a caller (a script, a notebook, the
command line) catches it without importing the part that raises it: the ValueErrors of a bad input
(`ConfigError`, `SpecError`, `InvalidRequest`, `DatabaseBusy`, `NotPositiveDefinite`, `BundleError`), the end
of a run that stopped being finite (`Diverged`), an output that could not be written (`WriteError`) and a
native tool that failed (`BuildError`, `FMUError`).
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from ntsmc.result import SimulationResult

__all__ = [
    "BuildError",
    "BundleError",
    "ConfigError",
    "DatabaseBusy",
    "Diverged",
    "FMUError",
    "InvalidRequest",
    "NotPositiveDefinite",
    "SpecError",
    "WriteError",
]


class NotPositiveDefinite(ValueError):
    """A matrix that a solve M x = b needs is refused by the rule of ntsmc.linalg: an entry not finite, M not
    symmetric within its tolerance, or a Cholesky pivot not above its tolerance (singular or indefinite). The
    message is the C core's for the same matrix (ntsmc_linalg.h).

    M of a chain with positive masses and lengths is positive definite at every finite state, so within a closed
    loop this is the state having stopped being finite: `ntsmc.simulate.simulate` reports it as Diverged, as the
    C core's solve makes the native loop do. A nominal model M₀ fed from outside (a plant's outputs, the laws'
    ExternalModel) is refused with it as the controller FMUs refuse it."""


class Diverged(FloatingPointError):
    """The closed loop stopped being finite at time `t`; `result` holds the rows before it (None if unknown)."""

    def __init__(self, message: str, t: float, result: "SimulationResult | None") -> None:
        super().__init__(message)
        self.t = t
        self.result = result


class WriteError(OSError):
    """An output that could not be written: 'cannot write <path>: <reason>' (the old file is kept)."""

    def __init__(self, path: str | Path, why: str, errno: int | None = None) -> None:
        super().__init__(errno, why)
        self.path = Path(path)

    def __str__(self) -> str:
        return f"cannot write {self.path}: {self.strerror}"


class ConfigError(ValueError):
    """A user's file that cannot be used as it is; the message names the file and the key."""


class SpecError(ValueError):
    """A campaign spec that cannot be run; the message names the key and what is allowed."""


class DatabaseBusy(ValueError):
    """Another campaign holds the database's lock."""


class InvalidRequest(ValueError):
    """A value of a request (ntsmc.jobs) that is valid alone but not with the rest of it: `field` names the
    request's field, the message the value and what is allowed."""

    def __init__(self, field: str, message: str) -> None:
        super().__init__(message)
        self.field = field


class BundleError(ValueError):
    """A destination the release bundle may not be written to (a file, or a directory with files of someone
    else)."""


class BuildError(RuntimeError):
    """The native build could not run or failed; the message carries the tool's output tail."""


class FMUError(RuntimeError):
    """An FMU refused a call; the message carries the FMU's own log messages."""
