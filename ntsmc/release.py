"""`ntsmc release DIR`: the release bundle, what a control engineer downloads instead of cloning ntsmc.

The bundle holds, under DIR:

* ``fmus/``: every FMU ntsmc builds, for every platform it carries: the two-joint controller and arm
  plant (FMI 2.0 and 3.0), the controller's integer-coded twins (the same binaries; law, anti_windup and
  discretisation declared as integers for the masters that ignore enumerations), the n-joint controllers
  (FMI 2.0 for n = 1, 3, 6; FMI 3.0 with arrays) and the plants beyond the arm (servo, chains), byte for
  byte the built files;
* ``certificates/<fmu>.json``: for each controller, the gain conditions of ntsmc.gains evaluated on the
  FMU's own start values (the certificate of its default gains, as the report's "Gain certificate of the
  FMUs' default parameters" and ``ntsmc gains check --from FMU`` give it): Theorem 9's (34), Theorem 4's
  2αλmin(β₁) > λ and the bounds the gains certify. A plant has no gains and no certificate;
* ``pages/<fmu>.md``: one short page per FMU in the manner of the Reference FMUs' readme.md: what it is,
  the variables to connect, the parameters with defaults, ranges and units (read from the FMU's
  modelDescription.xml, the ranges from ntsmc.registry where it defines the parameter), the coupling
  rule, the closed-loop plot and the certificate;
* ``plots/<loop>.svg``: one closed loop per plant (the arm, the servo, the chains), ST-NTSMC (28)-(30)
  on the plant's default scenario through the native engine;
* ``closed_loop.ssp``: the arm's closed loop as an SSP 1.0 archive (ntsmc.ssp) holding the bundle's own
  FMI 2.0 FMUs;
* ``index.md``, ``index.html``: the FMUs with their platforms, FMI version, size and SHA-256;
* ``manifest.json``: the same facts for programs, and every file of the bundle with its size and SHA-256;
* ``SHA256SUMS``: every file but itself, in the format of ``sha256sum`` (``sha256sum -c SHA256SUMS``).

Every file is written atomically (ntsmc.atomic). DIR must be new, empty, or a previous bundle: a
directory whose manifest.json lists every file in it. A previous bundle's files are replaced, and the
ones the new bundle no longer has are removed; a file the manifest does not list is never touched, and
its presence refuses the whole run. A manifest marked incomplete is written before the first file, so a
run that was killed leaves a directory the next run may replace.
"""

from __future__ import annotations

import hashlib
import html
import json
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

from ntsmc.atomic import copy_file, write_text
from ntsmc.config import read_gain_file
from ntsmc.delay import delay_effect
from ntsmc.errors import BundleError
from ntsmc.fmt import file_tree, num, size
from ntsmc.fmu import (
    INTEGER_CODED,
    FMUInfo,
    all_fmus,
    controller_variant_filename,
    controller_variants,
    fmu_filename,
    info,
    integer_coded_fmus,
    missing_platforms,
    plant_variants,
    platforms,
)
from ntsmc.gains import evaluate
from ntsmc.provenance import code_version
from ntsmc.registry import (
    ARM_PARAMS,
    CHAIN_PARAMS,
    ENUMERATIONS,
    GAINS,
    SAMPLING,
    SERVO_PARAMS,
    TERMS49,
    Param,
    get_law,
    get_model,
)
from ntsmc.report.certificate import issued
from ntsmc.report.figures import closed_loop
from ntsmc.result import SimulationResult
from ntsmc.scenarios import model_scenario, run
from ntsmc.ssp import DEFAULT_SCENARIO, export_ssp

BUNDLE_KIND = "ntsmc-release-bundle"
FORMAT = 1  # of manifest.json: bumped when a key changes meaning
MANIFEST = "manifest.json"
SUMS = "SHA256SUMS"
INDEX_MD = "index.md"
INDEX_HTML = "index.html"
SSP_FILE = "closed_loop.ssp"
SSP_FMI = 2  # OSP libcosim loads FMI 2.0 only; Ecos loads both
FMU_DIR, PAGE_DIR, CERT_DIR, PLOT_DIR = "fmus", "pages", "certificates", "plots"
LOOP_LAW = "st-ntsmc"  # the law of every closed-loop plot: the paper's controller, (28)-(30)
ARRAY_LOOP = "chain3"  # the loop shown for the FMI 3.0 array controller (n a structural parameter): n = 3


Progress = Callable[[str], None]


@dataclass(frozen=True)
class BundleFMU:
    """One FMU of the bundle: its built file and the loop (a plant model of ntsmc.registry.MODELS) it is part of."""

    source: Path
    kind: str  # "controller" or "plant"
    loop: str

    @property
    def name(self) -> str:
        return self.source.name

    @property
    def stem(self) -> str:
        return self.source.stem

    @property
    def file(self) -> str:
        return f"{FMU_DIR}/{self.name}"

    @property
    def page(self) -> str:
        return f"{PAGE_DIR}/{self.stem}.md"

    @property
    def plot(self) -> str:
        return f"{PLOT_DIR}/{self.loop}.svg"

    @property
    def certificate(self) -> str | None:
        return f"{CERT_DIR}/{self.stem}.json" if self.kind == "controller" else None

    @property
    def twin_of(self) -> str | None:
        """The enumeration FMU whose binaries an integer-coded twin carries (None for every other FMU)."""
        head, sep, tail = self.name.rpartition(f"{INTEGER_CODED}_fmi")
        return f"{head}_fmi{tail}" if sep and self.kind == "controller" else None


def loop_of(path: Path) -> tuple[str, str]:
    """(kind, loop model) of one of ntsmc's FMU files by its name: ntsmc_controller[_nN]_fmiV, ntsmc_plant_fmiV,
    ntsmc_<plant>_fmiV. The two-joint controller and the plant close the arm's loop, the n-joint controller for
    n = 1 the servo's and for n ≥ 3 the n-link chain's, the FMI 3.0 array controller ARRAY_LOOP's."""
    name = path.stem.removeprefix("ntsmc_").rsplit("_fmi", 1)[0]
    if name in ("controller", "plant"):
        return name, "arm"
    if name == f"controller{INTEGER_CODED}":  # the integer-coded twin: the two-joint controller's loop
        return "controller", "arm"
    if name.startswith("controller_n"):
        joints = name.removeprefix("controller_n")
        if not joints:
            return "controller", ARRAY_LOOP
        return "controller", "servo" if joints == "1" else f"chain{joints}"
    return "plant", get_model(name).name


def bundle_fmus() -> list[BundleFMU]:
    """Every built FMU the bundle carries, in the order of the index: the two-joint FMUs, the controller's
    integer-coded twins, the n-joint controllers, the plants beyond the arm."""
    paths = all_fmus() + integer_coded_fmus() + controller_variants() + plant_variants()
    return [BundleFMU(p, *loop_of(p)) for p in paths]


def sha256(path: Path) -> str:
    """The SHA-256 of a file's bytes, in hex (as sha256sum prints it)."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def planned_files(fmus: Sequence[BundleFMU]) -> list[str]:
    """Every file of the bundle but manifest.json and SHA256SUMS, relative to DIR."""
    files = [f.file for f in fmus] + [f.page for f in fmus]
    files += [c for c in (f.certificate for f in fmus) if c is not None]
    files += sorted({f.plot for f in fmus})
    return sorted([*files, SSP_FILE, INDEX_MD, INDEX_HTML])


# ------------------------------------------------------------------ the destination


def _present(dest: Path) -> list[str]:
    """Every entry under dest that is not a directory (files, links, FIFOs, ...), relative and '/'-separated."""
    return sorted(p.relative_to(dest).as_posix() for p in dest.rglob("*") if p.is_symlink() or not p.is_dir())


def _is_temporary(rel: str, listed: set[str]) -> bool:
    """A temporary file ntsmc.atomic leaves beside a listed file when a run is killed: .<name>.<random>.part<suffix>."""
    head, _, name = rel.rpartition("/")
    if not name.startswith(".") or ".part" not in name:
        return False
    return any(f.rpartition("/")[0] == head and name.startswith(f".{f.rpartition('/')[2]}.") for f in listed)


def previous_bundle(dest: str | Path) -> dict[str, Any] | None:
    """The manifest of the bundle at `dest` that this run may replace, or None for a new or empty directory.

    BundleError when `dest` is a file, or a directory holding a file that no ntsmc bundle manifest there lists
    (nothing is deleted then).
    """
    dest = Path(dest)
    if not dest.exists() and not dest.is_symlink():
        return None
    if not dest.is_dir():
        raise BundleError(f"DIR {dest} is a file, not a directory; give a new or empty directory")
    present = _present(dest)
    if not present:
        return None
    old = _read_manifest(dest / MANIFEST)
    if old is None:
        raise BundleError(
            f"DIR {dest} is not empty ({present[0]}{' …' if len(present) > 1 else ''}) and holds no ntsmc bundle "
            "(no manifest.json of one); give a new or empty directory, or a previous bundle's"
        )
    listed = {str(f["path"]) for f in old["files"]} | {MANIFEST, SUMS}
    foreign = [p for p in present if p not in listed and not _is_temporary(p, listed)]
    if foreign:
        raise BundleError(
            f"DIR {dest} holds {len(foreign)} file(s) its bundle's manifest does not list ({foreign[0]}"
            f"{' …' if len(foreign) > 1 else ''}); ntsmc release never deletes them: move them, or give another "
            "directory"
        )
    return old


def _read_manifest(path: Path) -> dict[str, Any] | None:
    """A bundle manifest, or None when `path` is no readable manifest of an ntsmc bundle."""
    if path.is_symlink() or not path.is_file():
        return None
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    if not isinstance(data, dict) or data.get("kind") != BUNDLE_KIND or not isinstance(data.get("files"), list):
        return None
    if not all(isinstance(f, dict) and isinstance(f.get("path"), str) for f in data["files"]):
        return None
    return data


# ------------------------------------------------------------------ the pages

# The registry's parameters of each kind of FMU, by the base name of their FMI variables (k1[2] → k1)
_REGISTRY: dict[str, dict[str, Param]] = {
    "controller": {**ARM_PARAMS, **GAINS, **SAMPLING},
    "arm": {**ARM_PARAMS, **TERMS49},
    "servo": SERVO_PARAMS,
    "chain": CHAIN_PARAMS,
}

COUPLING_RULE = (
    "The controller has direct feedthrough: τ at t_k is computed from the q, q̇ set at t_k. A **Jacobi** master, "
    "one that steps every FMU from t_k and then exchanges the outputs (OSP libcosim, Ecos and, by its "
    "documentation, Simulink), hands the controller the q, q̇ of t_k−1: one sample of measurement delay. With "
    "such a master set the controller's parameter `compensate_delay = true`: it then predicts q(t_k), q̇(t_k) "
    "from the stale measurement by one RK4 step of its nominal model with the torque it held, plus a "
    "correction: of its last residuals (measured minus predicted), the one measured under the torque nearest "
    'the held one (docs/equations.md, "Stale measurement"). A **Gauss-Seidel** '
    "master, one that sets q(t_k) before it reads τ_k (fmpy's container with the plant → controller "
    "connections first, `ntsmc cosim`), need not: the controller sees that the inputs were set since its "
    "last step and predicts nothing, so the loop is the delay-free one bit for bit either way. With "
    "`discretisation = implicit` the controller predicts on a stale measurement whatever the switch says."
)


def registry_kind(f: BundleFMU) -> str:
    """Which registry table describes the FMU's parameters: the controller's, the arm's, the servo's or the chain's."""
    return "controller" if f.kind == "controller" else get_model(f.loop).kind


def parameter_range(kind: str, name: str, var_type: str, lo: str | None, hi: str | None) -> str:
    """What a parameter accepts: the registry's range where it defines the parameter, else the modelDescription's
    min and max; the controller's enumerations their items (ntsmc.registry.ENUMERATIONS)."""
    base = name.partition("[")[0]
    if kind == "controller" and base in ENUMERATIONS:
        return ENUMERATIONS[base].allowed
    p = _REGISTRY[kind].get(base)
    if p is not None and p.choices:
        return ", ".join(f"{i} {choice}" for i, choice in enumerate(p.choices))
    if p is not None:
        return p.range.text.removeprefix("must be ")
    if var_type == "Boolean":
        return "true, false"
    if lo is not None and hi is not None:
        return f"{lo} … {hi}"
    if lo is not None:
        return f">= {lo}"
    if hi is not None:
        return f"<= {hi}"
    return "any"


def _cell(value: object) -> str:
    """Text for one Markdown table cell: no pipe or newline breaks the row."""
    return " ".join(str(value).split()).replace("|", "\\|")


def _table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    return "\n".join(lines + ["| " + " | ".join(_cell(c) for c in row) + " |" for row in rows]) + "\n"


def _joints(fi: FMUInfo) -> str:
    """The joint count of an FMU: its inputs or outputs q[i], or the FMI 3.0 structural parameter n."""
    n = next((v for v in fi.variables if v.name == "n" and v.causality == "structuralParameter"), None)
    if n is not None:
        return f"n (structural parameter, {n.start} by default)"
    return str(sum(1 for v in fi.variables if v.name.startswith("q[")) or "")


def _loop_text(loop: str) -> str:
    m = get_model(loop)
    extra = ", ".join(f"{k} = {num(v, plain=True)}" for k, v in m.gains)
    return f"{m.title}, {loop} scenario (T = {num(m.T, 's', plain=True)}, Ts = {num(m.Ts, 's', plain=True)})" + (
        f", gains of Table 1 with {extra}" if extra else ", gains of Table 1"
    )


def plot_caption(loop: str) -> str:
    """What a closed-loop plot shows and how it was run."""
    return (
        f"ST-NTSMC (28)-(30) on the {_loop_text(loop)}. Run through the native engine: the C core these FMUs "
        "are built from, called through ctypes, which gives the Python oracle's trajectory bit for bit. Left: "
        "q_i (solid) and the reference q_d,i (dotted); right: |e_i| = |q_i − q_d,i|, upper envelope."
    )


def fmu_page(f: BundleFMU, fi: FMUInfo, facts: Mapping[str, Any], partners: Sequence[str]) -> str:
    """The Markdown page of one FMU (pages/<fmu>.md), from its modelDescription, the registry and its facts."""
    kind = registry_kind(f)
    out = [f"# {f.stem}\n\n"]
    what = fi.description or fi.model_name
    out.append(
        f"{what}. FMI {fi.fmi_version} co-simulation, model identifier `{fi.model_identifier}`, joints: "
        f"{_joints(fi)}. File [`{f.file}`](../{f.file}), {size(facts['size'])}, SHA-256 `{facts['sha256']}`.\n\n"
    )
    if f.twin_of is not None:
        out.append(
            f"The integer-coded twin of [`{f.twin_of}`]({Path(f.twin_of).stem}.md), for masters that ignore FMI "
            "enumerations (OSP libcosim, Ecos): the same binaries, value references, names, start values and "
            "instantiation token; `law`, `anti_windup` and `discretisation` are declared "
            f"{'Integer' if fi.fmi_version.startswith('2') else 'Int64'} holding the enumeration's codes.\n\n"
        )
    out.append(
        "Binaries: "
        + ", ".join(f"`{p}`" for p in facts["platforms"])
        + ". "
        + "".join(f"No `{p}`: {why}. " for p, why in facts["missing_platforms"].items())
        + "Every FMU also ships its C sources.\n\n"
    )
    rows = [
        [f"`{v.name}`", v.causality, v.type, v.unit or "", v.description or ""]
        for v in fi.variables
        if v.causality in ("input", "output")
    ]
    out.append("## Variables to connect\n\n")
    if partners:
        out.append(f"Close the loop with {' or '.join(f'[`{p}`]({Path(p).stem}.md)' for p in partners)}.\n\n")
    out.append(_table(["variable", "causality", "type", "unit", "description"], rows))
    params = [
        [
            f"`{v.name}`",
            v.type,
            "" if v.start is None else v.start,
            parameter_range(kind, v.name, v.type, v.min, v.max),
            v.unit or "",
            v.description or "",
        ]
        for v in fi.variables
        if v.causality in ("parameter", "structuralParameter")
    ]
    out.append("\n## Parameters\n\n")
    out.append(
        "Defaults are the FMU's start values; ranges are ntsmc's registry where it defines the parameter, "
        "the modelDescription's min and max otherwise. The FMU refuses a value outside them, and logs why.\n\n"
    )
    out.append(_table(["parameter", "type", "default", "range", "unit", "description"], params))
    out.append("\n## Coupling\n\n")
    has_comp = any(v.name == "compensate_delay" for v in fi.variables)
    if f.kind == "controller" and has_comp:
        out.append(COUPLING_RULE + "\n")
        ev = facts.get("coupling_evidence")
        if ev:
            out.append(
                f"\nMeasured by this release (`ntsmc.delay.delay_effect`, {ev['law']}, FMI {ev['fmi']}, the paper's "
                f"scenario, 10 s): a Jacobi master moves q by up to {num(max(ev['max_dq']), 'rad', plain=True)} "
                f"from the delay-free loop; with `compensate_delay = true` by "
                f"{num(max(ev['max_dq_compensated']), 'rad', plain=True)}, {num(ev['reduction'], plain=True)} "
                "times less.\n"
            )
    elif f.kind == "controller":
        out.append("This controller has no `compensate_delay`: couple it Gauss-Seidel (controller after the plant).\n")
    else:
        out.append(
            "The plant has no feedthrough; the rule is its controller's: under a Jacobi master (OSP libcosim, Ecos, "
            "Simulink) set the controller's `compensate_delay = true`, under a Gauss-Seidel master it need not "
            "(the controller's page says why).\n"
        )
    out.append("\n## Closed loop\n\n")
    out.append(f"![{f.loop} closed loop](../{f.plot})\n\n{plot_caption(f.loop)}\n")
    out.append("\n## Certificate\n\n")
    cert = facts.get("certificate")
    if cert is None:
        out.append("A plant has no gains: the gain certificate is its controller's.\n")
    else:
        out.append(
            f"The gain conditions on this FMU's default parameters ([`{cert['file']}`](../{cert['file']}); "
            f"`ntsmc gains check --from {f.file}` gives the same): "
            f"{'every evaluated condition passes' if cert['passed'] else 'a condition FAILS'}.\n\n"
        )
        out.append(
            _table(
                ["condition", "equations", "statement", "passes", "margin"],
                [
                    [
                        c["id"],
                        " ".join(c["equations"]),
                        c["statement"],
                        "yes" if c["passed"] else "no",
                        f"{num(c['margin'], plain=True)} ({c['margin_of']})",
                    ]
                    for c in cert["conditions"]
                ],
            )
        )
        certified = cert.get("certificates", {})
        if certified:
            out.append(
                "\nBounds these gains certify: "
                + "; ".join(f"{k} = {num(v, plain=True)}" for k, v in certified.items())
                + ".\n"
            )
    when = facts.get("report_certificate")
    out.append(
        f"\nThe FMU's own `documentation/index.html` carries the certificate of `ntsmc report` issued {when}.\n"
        if when
        else "\nThe FMU carries no `ntsmc report` certificate (`documentation/report.json`): this release was built "
        "from FMUs the report has not certified.\n"
        if f.kind == "controller" and f.loop == "arm"
        else ""
    )
    return "".join(out)


def index_markdown(manifest: Mapping[str, Any]) -> str:
    """index.md: the FMUs with their platforms, FMI version, size and SHA-256, then the SSP and the tree."""
    out = [
        "# ntsmc release bundle\n\n",
        f"ntsmc {manifest['ntsmc'].get('ntsmc')} (git {manifest['ntsmc'].get('git') or 'unknown'}), "
        f"generated {manifest['generated']}. Verified nonsingular terminal sliding-mode controllers (Tran & Kang "
        "2015) as FMI 2.0/3.0 co-simulation FMUs, with the plants to test them on. Check the files with "
        f"`sha256sum -c {SUMS}`.\n\n",
        "## FMUs\n\n",
    ]
    rows = [
        [
            f"[`{f['name']}`]({f['page']})",
            f["kind"],
            f["fmi_version"],
            f["joints"],
            ", ".join(f["platforms"]),
            size(f["size"]),
            f"`{f['sha256']}`",
        ]
        for f in manifest["fmus"]
    ]
    out.append(_table(["FMU", "kind", "FMI", "joints", "platforms", "size", "SHA-256"], rows))
    ssp = manifest["ssp"]
    out.append(
        f"\n## Closed loop as SSP\n\n[`{ssp['file']}`]({ssp['file']}) ({size(ssp['size'])}, SHA-256 "
        f"`{ssp['sha256']}`): the arm's loop, FMI {ssp['fmi']}, law {ssp['law']}, `SystemStructure.ssd` binding the "
        f"{ssp['scenario']} scenario; its FMUs are {', '.join(f'`{r}`' for r in ssp['fmus'])} of this bundle, "
        "byte for byte.\n"
    )
    out.append("\n## Files\n\n```\n" + bundle_tree(manifest) + "```\n")
    return "".join(out)


def bundle_tree(manifest: Mapping[str, Any], root: str = "DIR") -> str:
    """The bundle's files as a tree, each with its size where the manifest has it."""
    files = manifest["files"]
    return file_tree(root, [f["path"] for f in files], {f["path"]: f["size"] for f in files if "size" in f})


def index_html(manifest: Mapping[str, Any]) -> str:
    """index.html: the table of index.md as one self-contained page."""
    esc = html.escape
    rows = "".join(
        "<tr>"
        + f'<td><a href="{esc(f["file"])}">{esc(f["name"])}</a> (<a href="{esc(f["page"])}">page</a>)</td>'
        + "".join(f"<td>{esc(str(c))}</td>" for c in (f["kind"], f["fmi_version"], f["joints"]))
        + f"<td>{esc(', '.join(f['platforms']))}</td><td>{esc(size(f['size']))}</td>"
        + f"<td><code>{esc(f['sha256'])}</code></td></tr>\n"
        for f in manifest["fmus"]
    )
    ssp = manifest["ssp"]
    return (
        '<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8"><title>ntsmc release bundle</title>\n'
        "<style>body{font-family:sans-serif;margin:2em}table{border-collapse:collapse}"
        "td,th{border:1px solid #ccc;padding:.25em .5em;text-align:left}code{font-size:.8em}</style></head><body>\n"
        f"<h1>ntsmc release bundle</h1>\n<p>ntsmc {esc(str(manifest['ntsmc'].get('ntsmc')))}, generated "
        f"{esc(manifest['generated'])}. Check the files with <code>sha256sum -c {SUMS}</code>.</p>\n"
        "<table><tr><th>FMU</th><th>kind</th><th>FMI</th><th>joints</th><th>platforms</th><th>size</th>"
        f"<th>SHA-256</th></tr>\n{rows}</table>\n"
        f'<p>Closed loop as SSP: <a href="{esc(ssp["file"])}">{esc(ssp["file"])}</a> ({esc(size(ssp["size"]))}, '
        f"SHA-256 <code>{esc(ssp['sha256'])}</code>).</p>\n</body></html>\n"
    )


# ------------------------------------------------------------------ the bundle


def _run_loop(loop: str) -> SimulationResult:
    """ST-NTSMC on the loop model's default scenario, native engine."""
    return run(model_scenario(loop), LOOP_LAW, engine="native")


def _certificate(f: BundleFMU, path: Path, sha: str) -> dict[str, Any]:
    """The gain certificate of a controller FMU's start values (ntsmc.gains.evaluate of ntsmc.config.read_gain_file)."""
    result = evaluate(read_gain_file(path))
    return {
        "fmu": f.name,
        "sha256": sha,
        "what": "the gain conditions of ntsmc.gains evaluated on the FMU's default (start) parameters",
        "command": f"ntsmc gains check --from {f.file}",
        **result,
    }


def _write_json(path: Path, data: object) -> None:
    write_text(path, json.dumps(data, indent=1, ensure_ascii=False) + "\n")


def build_bundle(dest: str | Path, *, progress: Progress | None = None) -> dict[str, Any]:
    """Write the release bundle into `dest` (see the module docstring) and return its manifest.

    BundleError (a ValueError) for a destination it may not write (previous_bundle); FileNotFoundError when
    an FMU is not built; ntsmc.atomic.WriteError for a file that cannot be written (the old one is kept).
    """
    say = progress or (lambda _msg: None)
    dest = Path(dest)
    old = previous_bundle(dest)
    fmus = bundle_fmus()
    planned = planned_files(fmus)
    old_files = {str(e["path"]) for e in old["files"]} - {MANIFEST, SUMS} if old else set()
    # written first: a run killed from here on leaves a directory the next run recognises as its own
    pending = sorted(set(planned) | old_files)
    _write_json(
        dest / MANIFEST,
        {"kind": BUNDLE_KIND, "format": FORMAT, "complete": False, "files": [{"path": p} for p in pending]},
    )
    facts: dict[str, dict[str, Any]] = {}
    infos: dict[str, FMUInfo] = {}
    for f in fmus:
        say(f"copying {f.name}")
        out = copy_file(f.source, dest / f.file)
        fi = info(out)
        infos[f.name] = fi
        sha = sha256(out)
        facts[f.name] = {
            "name": f.name,
            "file": f.file,
            "kind": f.kind,
            "model_name": fi.model_name,
            "fmi_version": fi.fmi_version,
            "model_identifier": fi.model_identifier,
            "instantiation_token": fi.instantiation_token,
            "joints": _joints(fi),
            "platforms": platforms(out),
            "missing_platforms": missing_platforms(out),
            "size": out.stat().st_size,
            "sha256": sha,
            "page": f.page,
            "plot": f.plot,
            "loop": f.loop,
            "report_certificate": issued(out),
            "certificate": None,
        }
        if f.certificate is not None:
            say(f"certifying the default gains of {f.name}")
            cert = _certificate(f, out, sha)
            _write_json(dest / f.certificate, cert)
            facts[f.name]["certificate"] = {
                "file": f.certificate,
                "passed": cert["passed"],
                "evaluated": cert["evaluated"],
                "conditions": cert["conditions"],
                "certificates": cert["certificates"],
            }
    loops: dict[str, dict[str, Any]] = {}
    for loop in sorted({f.loop for f in fmus}):
        say(f"running the {loop} closed loop (native engine)")
        res = _run_loop(loop)
        fig = closed_loop(res, f"release-{loop}", f"ST-NTSMC, {get_model(loop).title}", plot_caption(loop))
        write_text(dest / PLOT_DIR / f"{loop}.svg", '<?xml version="1.0" encoding="utf-8"?>\n' + fig.svg + "\n")
        loops[loop] = {
            "law": LOOP_LAW,
            "engine": "native",
            "T": float(res.t[-1]),
            "Ts": float(res.meta["Ts"]),
            "final_abs_error": [float(abs(x)) for x in res.e[-1]],
            "plot": f"{PLOT_DIR}/{loop}.svg",
            "caption": plot_caption(loop),
        }
    for f in fmus:
        if f.kind == "controller" and f.loop == "arm" and f.twin_of is None:
            fmi = int(infos[f.name].fmi_version.split(".")[0])
            say(f"measuring the Jacobi delay and its compensation, FMI {fmi} ({LOOP_LAW}, 10 s, three loops)")
            ev = delay_effect(LOOP_LAW, fmi)
            facts[f.name]["coupling_evidence"] = {
                k: ev[k] for k in ("law", "fmi", "scenario", "max_dq", "max_dq_compensated", "reduction")
            }
    for f in fmus:
        if f.twin_of is not None and "coupling_evidence" in facts.get(f.twin_of, {}):
            # the same binaries in the same loop: the measurement of the FMU it twins is its own
            facts[f.name]["coupling_evidence"] = facts[f.twin_of]["coupling_evidence"]
    partners = _partners(fmus)
    for f in fmus:
        write_text(dest / f.page, fmu_page(f, infos[f.name], facts[f.name], partners[f.name]))
    say(f"writing {SSP_FILE} (FMI {SSP_FMI}, {LOOP_LAW}, scenario {DEFAULT_SCENARIO})")
    # the controller of the SSP is the integer-coded twin, as ntsmc.ssp packs it: its engines ignore enumerations
    ctrl = next(f for f in fmus if f.name == fmu_filename("controller", SSP_FMI, integer_coded=True))
    plant = next(f for f in fmus if f.name == fmu_filename("plant", SSP_FMI))
    ssp_path = export_ssp(
        dest / SSP_FILE, fmi=SSP_FMI, law=LOOP_LAW, controller_fmu=dest / ctrl.file, plant_fmu=dest / plant.file
    )
    manifest: dict[str, Any] = {
        "kind": BUNDLE_KIND,
        "format": FORMAT,
        "complete": True,
        "generated": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
        "ntsmc": code_version(),
        "fmus": [facts[f.name] for f in fmus],
        "ssp": {
            "file": SSP_FILE,
            "fmi": SSP_FMI,
            "law": LOOP_LAW,
            "law_id": get_law(LOOP_LAW).id,
            "scenario": DEFAULT_SCENARIO,
            "fmus": [ctrl.file, plant.file],
            "size": ssp_path.stat().st_size,
            "sha256": sha256(ssp_path),
        },
        "loops": loops,
    }
    # manifest.json and SHA256SUMS are listed without size and hash: neither can hold its own, and each holds
    # the other's (SHA256SUMS lists manifest.json)
    unsized = [{"path": MANIFEST}, {"path": SUMS}]
    say(f"writing {INDEX_MD}, {INDEX_HTML}")
    # the index shows every file, itself included, whose size is known only once it is written
    listed = _file_entries(dest, [p for p in planned if p not in (INDEX_MD, INDEX_HTML)])
    manifest["files"] = sorted(listed + unsized + [{"path": INDEX_MD}, {"path": INDEX_HTML}], key=_order)
    write_text(dest / INDEX_MD, index_markdown(manifest))
    write_text(dest / INDEX_HTML, index_html(manifest))
    manifest["files"] = sorted(_file_entries(dest, planned) + unsized, key=_order)
    manifest["total_size"] = sum(int(e["size"]) for e in manifest["files"] if "size" in e)
    for stale in sorted(old_files - set(planned)):  # a previous bundle's file this one no longer has
        path = dest / stale
        if path.is_file() or path.is_symlink():
            say(f"removing {stale} (a previous bundle's)")
            path.unlink()
    for p in _present(dest):  # a killed run's temporaries beside a listed file
        if _is_temporary(p, set(planned)):
            (dest / p).unlink()
    _remove_empty_dirs(dest)
    _write_json(dest / MANIFEST, manifest)
    sums = "".join(f"{e['sha256']}  {e['path']}\n" for e in _file_entries(dest, [*planned, MANIFEST]))
    write_text(dest / SUMS, sums)
    say(f"wrote {len(manifest['files'])} files into {dest}")
    return manifest


def _order(entry: Mapping[str, Any]) -> str:
    return str(entry["path"])


def _file_entries(dest: Path, paths: Sequence[str]) -> list[dict[str, Any]]:
    return [{"path": p, "size": (dest / p).stat().st_size, "sha256": sha256(dest / p)} for p in sorted(paths)]


def _remove_empty_dirs(dest: Path) -> None:
    """Remove the bundle's own folders (fmus/, pages/, …) left empty by a previous bundle's removed files."""
    for name in (FMU_DIR, PAGE_DIR, CERT_DIR, PLOT_DIR):
        d = dest / name
        if d.is_dir() and not d.is_symlink() and not any(d.iterdir()):
            d.rmdir()


def _partners(fmus: Sequence[BundleFMU]) -> dict[str, list[str]]:
    """For each FMU, the FMUs of the other kind in the same loop and FMI version (its counterparts to connect)."""

    def version(f: BundleFMU) -> str:
        return f.stem.rsplit("_fmi", 1)[1]

    return {
        f.name: [
            g.name
            for g in fmus
            if g.kind != f.kind and version(g) == version(f) and (g.loop == f.loop or _drives(g, f) or _drives(f, g))
        ]
        for f in fmus
    }


def _drives(ctrl: BundleFMU, plant: BundleFMU) -> bool:
    """The FMI 3.0 array controller (any n) drives every plant beyond the arm."""
    return ctrl.name == controller_variant_filename(None) and plant.kind == "plant" and plant.loop != "arm"
