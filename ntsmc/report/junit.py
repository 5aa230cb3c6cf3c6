"""junit.xml of `ntsmc report`: one test case per report part, per verification check and per gain condition.

A view of report.json for CI dashboards: a part that failed is an error; a check's verdict on the paper is a
finding in the case's text, and only what ntsmc itself guarantees fails a case.
"""

from __future__ import annotations

import json
from xml.sax.saxutils import escape, quoteattr

from ntsmc.report.parts import Part
from ntsmc.verification.runner import failures as ntsmc_failures


def junit_xml(parts: list[Part]) -> str:
    """One test case per verification check, per gain condition and per report part."""
    cases: list[str] = []
    failures = errors = 0
    for p in parts:
        body = ""
        if not p.ok:
            errors += 1
            body = f"<error message={quoteattr((p.error or '').splitlines()[0][:200])}>{escape(p.error or '')}</error>"
        cases.append(
            f'<testcase classname="ntsmc.report" name={quoteattr(p.name)} time="{p.seconds:.3f}">{body}</testcase>'
        )
    ver = next((p for p in parts if p.name == "verification" and p.ok), None)
    for rec in ver.data.get("records", []) if ver else []:
        # A verdict on the paper is a finding, reported in the case's text; only what ntsmc itself
        # guarantees (a check that ran, conformance, internal consistency) can fail the case.
        finding = f"verdict on the paper: {rec.get('verdict')}: {rec.get('headline') or ''}\n"
        body = f"<system-out>{escape(finding + json.dumps(rec, default=str)[:4000])}</system-out>"
        own = ntsmc_failures([rec])
        if "error" in rec.get("evidence", {}):
            errors += 1
            body = f"<error message={quoteattr(str(rec['evidence']['error'])[:200])}/>" + body
        elif own:
            failures += 1
            body = f"<failure message={quoteattr('; '.join(own)[:300])}/>" + body
        cases.append(
            f'<testcase classname="ntsmc.verify" name={quoteattr(rec["id"])} '
            f'time="{rec.get("evidence", {}).get("seconds", 0)}">{body}</testcase>'
        )
    gains = next((p for p in parts if p.name == "gains" and p.ok), None)
    for fmu, conds in (gains.data.get("fmus", {}) if gains else {}).items():
        for c in conds.get("conditions", []):
            body = "" if c.get("passed") else f"<failure message={quoteattr(str(c.get('statement', ''))[:300])}/>"
            failures += 0 if c.get("passed") else 1
            cases.append(
                f'<testcase classname="ntsmc.gains.{escape(fmu)}" name={quoteattr(str(c.get("id")))}>{body}</testcase>'
            )
    return (
        '<?xml version="1.0" encoding="UTF-8"?>\n'
        f'<testsuites><testsuite name="ntsmc-report" tests="{len(cases)}" failures="{failures}" errors="{errors}">\n'
        + "\n".join(cases)
        + "\n</testsuite></testsuites>\n"
    )
