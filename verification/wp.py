"""The functional properties of the controller's C proved deductively with Frama-C's WP plug-in.

|tau_i| <= tau_max_i after the saturation (S1) for every law, and the conditioned integrator's z_i within its box
[-Z_i, Z_i] (S4): both are the contract of the one clamp of fmu_src/core/ntsmc_actuator.c, which
ntsmc_act_saturate and ntsmc_act_conditioned apply to each joint. WP proves the contract (its postcondition and
that it assigns nothing) for every input meeting its precondition; EVA (verification/eva.py) checks that
precondition at every call in every one of its analyses, and that every output is finite.

WP runs in its real model (-wp-model real: floating-point values as real numbers). The model is exact for this
function, and the record says why: the body's only floating-point operations are comparisons and a negation (a
test here checks that the body has no other), each exact in IEEE 754 on finite operands. The infinite limit is the
postcondition's first disjunct. The prover is Z3 (the z3-solver package's) through Why3 (Debian's), configured in
a scratch file (WHY3CONFIG), so the user's Why3 setup is neither read nor changed.

    python -m ntsmc.verification.wp [--out DIR]

writes DIR/wp.json (default benchmarks/results/): the functions, their contracts, the goals and how many were
proved, by which prover, the seconds. It exits 1 unless every goal is proved. It takes a few seconds.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from ntsmc.atomic import write_text

ROOT = Path(__file__).resolve().parents[1]
CORE = ROOT / "fmu_src" / "core"
SOURCE = CORE / "ntsmc_actuator.c"
FUNCTIONS = ("clamp",)
# what each function's contract states, as the report and the certificates name it
PROPERTIES = {
    "clamp": (
        "|tau_i| <= tau_max_i after the saturation (S1), for every law and every joint, and z_i in [-Z_i, Z_i] "
        "after the conditioned integrator's step (S4)"
    ),
}
MODEL = "real"
MODEL_ARGUMENT = (
    "the body's only floating-point operations are comparisons and a negation, exact in IEEE 754 on finite "
    "operands, so the real model is exact for it; an infinite limit is the postcondition's first disjunct"
)
PROVER = "z3"
TIMEOUT_S = 20  # per goal; Z3 proves each in milliseconds here
_GOAL = re.compile(r"^\[wp\] \[(?P<prover>[^\]]+)\] Goal (?P<goal>\S+) : (?P<status>\w+)", re.M)
_PROVED = re.compile(r"Proved goals:\s+(\d+) / (\d+)")


def tools() -> dict[str, str]:
    """The path of each tool WP needs, or a RuntimeError naming what to install."""
    found = {t: shutil.which(t) for t in ("frama-c", "why3", "z3")}
    missing = [t for t, p in found.items() if p is None]
    if missing:
        raise RuntimeError(
            f"{', '.join(missing)} not on PATH: WP needs Frama-C, Why3 and Z3 (Debian: apt-get install frama-c-base "
            "why3, which ./run installs as root; z3 comes with the z3-solver package, on PATH inside ./run)"
        )
    return {t: str(p) for t, p in found.items()}


def command(functions: tuple[str, ...] = FUNCTIONS, source: Path = SOURCE, timeout: int = TIMEOUT_S) -> list[str]:
    """The frama-c command line of the proof."""
    return [
        "frama-c",
        f"-cpp-extra-args=-I{CORE}",
        str(source),
        "-wp",
        "-wp-fct",
        ",".join(functions),
        "-wp-model",
        MODEL,
        "-wp-prover",
        PROVER,
        "-wp-timeout",
        str(timeout),
    ]


def body(function: str, source: Path = SOURCE) -> str:
    """The C body of a static function of `source` (between its braces)."""
    text = source.read_text(encoding="utf-8")
    m = re.search(rf"\bstatic double {re.escape(function)}\([^)]*\)\s*\{{(?P<body>[^{{}}]*)\}}", text)
    if m is None:
        raise ValueError(f"{source.name}: no function `static double {function}(...)`")
    return m["body"]


def run(functions: tuple[str, ...] = FUNCTIONS, source: Path = SOURCE, timeout: int = TIMEOUT_S) -> dict[str, object]:
    """Run WP on `functions` of `source` (`timeout` s per goal); the record wp.json holds."""
    tools()
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        conf = Path(tmp) / "why3.conf"
        env = {**os.environ, "WHY3CONFIG": str(conf)}
        subprocess.run(["why3", "config", "detect"], env=env, capture_output=True, text=True, check=False)
        proc = subprocess.run(command(functions, source, timeout), env=env, capture_output=True, text=True, check=False)
    seconds = round(time.perf_counter() - t0, 1)
    log = proc.stdout + proc.stderr
    proved = _PROVED.search(log)
    goals = [{"goal": m["goal"], "prover": m["prover"], "status": m["status"]} for m in _GOAL.finditer(log)]
    version = subprocess.run(["frama-c", "-version"], capture_output=True, text=True, check=False).stdout.strip()
    z3 = subprocess.run(["z3", "-version"], capture_output=True, text=True, check=False).stdout.strip()
    return {
        "tool": f"Frama-C {version} WP, {z3}",
        "command": " ".join(command(functions, source, timeout)[1:]).replace(f"{ROOT}/", ""),
        "source": str(source.relative_to(ROOT)) if source.is_relative_to(ROOT) else str(source),
        "functions": list(functions),
        "properties": {f: PROPERTIES[f] for f in functions},
        "model": MODEL,
        "model_argument": MODEL_ARGUMENT,
        "goals": int(proved[2]) if proved else 0,
        "proved": int(proved[1]) if proved else 0,
        "by_goal": goals,
        "error": "" if proved else log.strip()[-500:],
        "seconds": seconds,
    }


def main(argv: list[str] | None = None) -> int:
    """Command line: run the proof and write DIR/wp.json."""
    ap = argparse.ArgumentParser(prog="python -m ntsmc.verification.wp", description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "results", help="directory of wp.json")
    args = ap.parse_args(argv)
    if args.out.exists() and not args.out.is_dir():
        print(f"error: --out {args.out}: not a directory (the record goes into it)", file=sys.stderr)
        return 2
    try:
        record = run()
    except RuntimeError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    write_text(args.out / "wp.json", json.dumps(record, indent=1) + "\n")  # its directories made as needed
    names = ", ".join(record["functions"])
    print(f"{record['proved']} of {record['goals']} goals proved ({names}), {record['seconds']} s")
    return 0 if record["goals"] and record["proved"] == record["goals"] else 1


if __name__ == "__main__":
    sys.exit(main())
