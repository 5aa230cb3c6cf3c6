"""`ntsmc report`: the verification report in reports/ (HTML, JSON, JUnit).

The report is built from parts, each run on its own: a part that fails is
recorded with its error and the others still run, so the files always hold
what could be established. The verification part runs beside the others (its
checks in worker processes, see BESIDE); the rest run one after another in this
process. The reproduction goes through the native engine by default, and the
oracle part runs the Python oracle on the first ORACLE_SLICE_S seconds of the same
runs and requires every sample to equal the native and FMU runs bit for bit.
`report.json` is the source of truth; `index.html` (self-contained, figures
inline) and `junit.xml` (one test case per check) are views of it.

The rooms: ntsmc.report.parts (the parts and their context), ntsmc.report.assembly
(build_report: the parts run, the figures drawn, the files written), ntsmc.report.junit,
ntsmc.report.html, ntsmc.report.figures and ntsmc.report.certificate. The theorems' time
bounds the report shows are the domain's (ntsmc.theorems).
"""

from ntsmc.report.assembly import build_report
from ntsmc.report.junit import junit_xml
from ntsmc.report.parts import (
    BESIDE,
    PARTS,
    Part,
    PartFn,
    ReportContext,
    other_fmus,
    same_bits,
    trajectory_difference,
)

__all__ = [
    "BESIDE",
    "PARTS",
    "Part",
    "PartFn",
    "ReportContext",
    "build_report",
    "junit_xml",
    "other_fmus",
    "same_bits",
    "trajectory_difference",
]
