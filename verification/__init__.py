"""Verification suite: each claim of Tran & Kang (2015) checked from the definitions.

``run()`` returns the list of records (see ntsmc.verification.record); ``ntsmc verify``
writes it as JSON, prints a summary and exits non-zero when ``failures()`` finds a
failure of ntsmc itself. The checks are listed once, in ``ntsmc.verification.runner.CHECKS``.
"""

from ntsmc.verification.record import SUBJECTS, VERDICTS, EvidenceError, Record
from ntsmc.verification.runner import CHECK_IDS, CHECKS, exit_code, failures, run, run_one

__all__ = [
    "CHECKS",
    "CHECK_IDS",
    "SUBJECTS",
    "VERDICTS",
    "EvidenceError",
    "Record",
    "exit_code",
    "failures",
    "run",
    "run_one",
]
