"""Controller FMUs whose start values are a gain file's gains, carrying the certificate of those gains.

`ntsmc fmu export DIR --gains tuned.toml`: the two-joint controller FMUs (FMI 2.0 and 3.0) are copied with
the start values of `law` and of every gain of the law (ntsmc.fmu.gain_start_values: the file's gains, Table 1
for the others) written into their modelDescription.xml, and with the certificate of those gains
(ntsmc.gains.evaluate on the file, as `ntsmc gains check --from` computes it) as
documentation/gains-certificate.json. The binaries are those built: an importer applies the start values of
the description, as `ntsmc gains check --from FMU` reads them.
"""

from __future__ import annotations

import json
import re
import zipfile
from pathlib import Path
from typing import Any, Mapping

from ntsmc.atomic import atomic_path
from ntsmc.fmu import gain_start_values, locate

CERTIFICATE_NAME = "documentation/gains-certificate.json"
_DESCRIPTION = "modelDescription.xml"


def _fmt(v: float | int) -> str:
    """A start value as xs:double or xs:int spells it (INF, not Python's inf)."""
    if isinstance(v, int):
        return str(v)
    f = float(v)
    return "INF" if f == float("inf") else "-INF" if f == float("-inf") else repr(f)


def set_start_values(xml: str, start: Mapping[str, float | int], fmi: int) -> str:
    """The description `xml` with the start attribute of each variable named in `start` replaced.

    FMI 3.0: the attribute of the variable's own element (<Float64 name="k1[1]" … start="9"/>); FMI 2.0: of
    the type element inside its <ScalarVariable>. ValueError naming a variable the description lacks.
    """
    out = xml
    for name, value in start.items():
        esc = re.escape(name)
        if fmi == 3:
            pat = re.compile(
                r'(<(?:Float64|Int32|Int64|Boolean|Enumeration)\s[^>]*?name="' + esc + r'"[^>]*?\sstart=")[^"]*(")',
                re.S,
            )
        else:
            pat = re.compile(
                r'(<ScalarVariable\s[^>]*?name="'
                + esc
                + r'"[^>]*>\s*<(?:Real|Integer|Boolean|Enumeration)\s[^>]*?start=")'
                r'[^"]*(")',
                re.S,
            )
        text = _fmt(value)
        out, n = pat.subn(lambda m, text=text: m.group(1) + text + m.group(2), out, count=1)
        if n != 1:
            raise ValueError(f"the controller FMU (FMI {fmi}) has no variable {name} with a start value")
    return out


def export_with_gains(
    dest: str | Path, law: str, gains: Mapping[str, Any], certificate: Mapping[str, Any]
) -> list[Path]:
    """Write the two-joint controller FMUs (FMI 2.0, 3.0) into `dest` with these gains as start values and
    `certificate` inside; return their paths."""
    start = gain_start_values(law, gains)
    out = []
    for fmi in (2, 3):
        src = locate("controller", fmi)
        target = Path(dest) / src.name
        with zipfile.ZipFile(src) as zin, atomic_path(target) as tmp, zipfile.ZipFile(tmp, "w") as zout:
            for info in zin.infolist():
                data = zin.read(info)
                if info.filename == _DESCRIPTION:
                    data = set_start_values(data.decode("utf-8"), start, fmi).encode("utf-8")
                if info.filename == CERTIFICATE_NAME:
                    continue  # a certificate of other gains
                zout.writestr(info, data)
            cert = json.dumps(certificate, indent=1, ensure_ascii=False) + "\n"
            zout.writestr(zipfile.ZipInfo(CERTIFICATE_NAME, date_time=(1980, 1, 1, 0, 0, 0)), cert)
        out.append(target)
    return out


def certificate_of(path: str | Path) -> dict[str, Any] | None:
    """The gains certificate inside an FMU written by export_with_gains (None if it carries none)."""
    with zipfile.ZipFile(path) as z:
        if CERTIFICATE_NAME not in z.namelist():
            return None
        return json.loads(z.read(CERTIFICATE_NAME).decode("utf-8"))
