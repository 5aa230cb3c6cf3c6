"""Branch coverage of the C core (fmu_src/core) by the tests that call it, measured with gcc --coverage and gcov.

Builds the core's shared library as CMake does (the same sources, -O3 -DNTSMC_SHARED_BUILD) with --coverage into a
scratch directory, runs the C-facing tests against it (NTSMC_CORE_LIB), and reads gcov's JSON: per file the
branches, how many were taken, and each branch never taken, with its line and source text and, where one is
known, the reason it is not covered (REASONS).

    python -m ntsmc.verification.coverage [--tests tests/test_native.py ...] [--out DIR]

writes DIR/coverage.json (default benchmarks/results/). A few minutes: the tests run once, in one process.
"""

from __future__ import annotations

import argparse
import gzip
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from ntsmc.atomic import atomic_path

ROOT = Path(__file__).resolve().parents[1]
CORE = ROOT / "fmu_src" / "core"
SOURCES = ("ntsmc_core.c", "ntsmc_actuator.c", "ntsmc_plants.c", "ntsmc_plant_loop.c", "ntsmc_layout.c")
# the tests that call the core library through ntsmc.native (the FMUs carry their own copy of the core)
TESTS = (
    "tests/test_native.py",
    "tests/test_actuator.py",
    "tests/test_linalg.py",
    "tests/test_joints.py",
    "tests/test_plants.py",
    "tests/test_core_refusals.py",
)
# Why a branch is not taken, by a piece of its source line (the first piece that matches). The library is built at
# -O3 as shipped: gcov counts the branches of every inlined copy of a function (the HOT ones are always inlined, at
# n = 2 and at any n), so an arm may be taken in one copy and not in another; each reason says which.
REASONS = {
    'msg != NULL && len > 0) snprintf(msg, len, "%s", text)': "refuse is inlined at each refusal; the arms not "
    "taken are those of the n > NTSMC_NMAX refusal, which no configuration reaches (see that line)",
    "unreachable": "unreachable: accepted pivots give det > 0 (the comment says so)",
    "k < NTSMC_ACT_ZOH_ITERATIONS": "the safeguarded Newton solve of the ZOH acceleration ends by its tolerance or "
    "by h = 0 before NTSMC_ACT_ZOH_ITERATIONS iterations at every point the tests reach; the count only bounds an "
    "iteration that would not converge",
    "nxt = slope > 0.0": "1 - d||eps'||/dm <= 0 needs ||eps'|| to grow faster than m, which no tested point does; "
    "the bisection arm guards it",
    "/* sign(0) = 0 */": "sign_of is inlined into each law's copy; the tests give an exactly-zero s to the copies of "
    "ntsmc_control at n = 2 and 3, ntsmc_integral_update and the explicit ST step, and one copy (gcov does not name "
    "which) never receives s = 0",
    "switch (k) {": "range_text is inlined twice in write_msg (scalar and vector message): no scalar is "
    "POSITIVE_OR_INF and no vector OPEN_UNIT, OPEN_1_2 or NON_NEGATIVE, and the return after the switch is for a "
    "value outside enum range_kind; in in_range the case POSITIVE_OR_INF is dead (the early return takes it), kept "
    "so that the switch names every kind",
    "} else if (det == 0.0 || !isfinite(det)) {": "det M of (48) = l1^2 l2^2 m2 (m1 + m2 sin^2 q2) > 0 at every "
    "finite q: the plant's unguarded solve fails only on a state no longer finite, which only the diverging "
    "closed-loop test produces, and only at some of the loop's RK4 stages; ntsmc_arm_accel and ntsmc_arm_rk4_memo "
    "see finite states (ntsmc_arm_rk4's copies hold the guard instead)",
    "if (!(det >= k->det_floor) || !(det > 0.0) || !isfinite(det)) return -1;": "the guard of ntsmc_arm_rk4, "
    "inlined at each of its four RK4 stages: tests/test_native.py (TestArmRK4Guard) refuses at the first stage "
    "by each test (an arm singular to working precision, a floor that underflows, a det that overflows), at the "
    "second by the first and at the fourth by a det that overflows there alone; a refusal at the third needs a "
    "singular det at a stage state the second accepted, and the second and third stages share their positions "
    "q + h/2 qdot up to h^2 terms, which no test separates",
    "return M[0] * M[3] - M[1] * M[2];": "ntsmc_la_det2 inlined into arm_accel_trig, where gcc places part of the "
    "tests of det that follow (the guard's, the unguarded solve's) on this line in some copies: as there, the arms "
    "not taken are the refusals that no test reaches in that copy",
    "memcmp(&m->amplitude": "in ntsmc_arm_rk4 and the closed loop the (49) terms are the same for the memo's "
    "whole life (one call, one loop), so the amplitude compares equal there; ntsmc_arm_rk4_memo's copy, across "
    "calls that change it, is tested both ways",
    "memcmp(&m->frequency": "as for the amplitude: constant within ntsmc_arm_rk4 and the closed loop",
    "if (next != st) memcpy": "the only caller that passes next == st is the arm's closed loop, which runs n = 2 "
    "and so never the any-n copy (control_any) of act_next",
    "p->anti_windup == NTSMC_AW_CONDITIONED && !unlimited": "the conditioned integrator is the ST law's: the "
    "registry refuses anti_windup = conditioned for the others, so their copies of act_next never pass the first "
    "test, and the tests give the ST law a finite limit whenever they condition it",
    "ntsmc_la_nominal_inverse(n, M0, Minv) == NTSMC_LA_OK": "act_next runs only after nominal_solve accepted the "
    "same M0, and the inverse refuses only what that check refuses: never false",
    "switch (law) {": "in control_any the switch never sees NTSMC_LAW_C_TSMC (that law returned above) nor a "
    "code outside 0..4 (every caller checks the law first)",
    "sw[i] = 0.0": "the C-TSMC/default arm of the switch: C-TSMC returns before it, and no checked law is outside 0..4",
    "if (p->n == N) {": "control_of is called only by ntsmc_closed_loop, whose check requires n = 2, so n is 2 there",
    "switch (p->law) {": "at n = 2 a law outside 0..4 would fall through to control_any; every caller passes a law "
    "that ntsmc_law_params_check accepted",
    "i < p->n && i < NMAX": "p->n <= NMAX (the callers check the law), so i < NMAX never ends the loop; it bounds "
    "st for an unchecked n",
    "for (k = 0; k <= n_steps; k++) {": "the loop leaves by its break at k == n_steps (the last row is computed, not "
    "applied), so k <= n_steps is never false",
    "if (det == 0.0 || !isfinite(det)) return -1;": "ntsmc_la_solve2 is inlined per caller: after an accepted "
    "Cholesky factor (ntsmc_la_nominal_solve) det > 0 and finite; for the arm's M det > 0 at every finite q, so "
    "only the diverging closed loop reaches a non-finite det and none an exact 0",
    "|| !(d > 0.0)": "d > NTSMC_LA_PIVOT_TOL |M_jj| >= 0 already gives d > 0 (M is finite here), so the second test "
    "never decides; it states d > 0 under the sqrt for a static analyser; in the chain's copy (ntsmc_plants.c) M "
    "is positive definite at every finite state and the first test fails only on a state no longer finite",
    "if (why != NTSMC_LA_OK) return why;": "in ntsmc_la_nominal_inverse at n != 2: it is called only on an M0 that "
    "ntsmc_la_nominal_solve accepted, so the Cholesky factor exists",
    "else if (why == NTSMC_LA_NOT_POSITIVE)": "ntsmc_la_message is called only with a refusal of ntsmc_la_cholesky, "
    "which is one of the three named; the last else is for any other code",
    "> NTSMC_LA_SYM_TOL * scale": "in the chain's solve (ntsmc_chain_accel) M is symmetric by construction "
    "(ntsmc_chain_terms writes M[a][b] and M[b][a] from one sum); the core's copy is tested with an asymmetric M0",
    "if (n > NTSMC_NMAX)": "NTSMC_PLANT_N_MAX == NTSMC_NMAX: ntsmc_chain_params_check has refused a chain longer "
    "than NTSMC_PLANT_N_MAX before, so this guard only matters if the plant's bound is raised",
    "if (ntsmc_control_step(&cfg->law": "the servo's M0 is its constant inertia (> 0) and a chain's M0 is accepted at "
    "every finite q; a non-finite chain state ends the loop at ntsmc_chain_rk4 first, unless a step's RK4 sum "
    "overflows with every stage finite, which no test produces",
    "for (i = 0; i < NMAX; i++) {": "ntsmc_chain_params_default gives the chain FMU its start values and is not "
    "exported by the shared library (no NTSMC_EXPORT), so no test of the library calls it",
    "if (p->n < 1 || p->n > NMAX) return -1;": "ntsmc_chain_accel is called only by ntsmc_chain_rk4 on a chain the "
    "plant loop's check accepted, so n is in 1..NTSMC_PLANT_N_MAX",
    "if (ntsmc_chain_accel(p, friction,": "a chain stage fails only on a stage state no longer finite; the "
    "diverging-chain test fails at the last stage, and the first three fail only if the RK4 sum of the previous "
    "step or an earlier stage's update overflows with every value finite, which no test produces",
}


def build(out: Path) -> Path:
    """The core's shared library with --coverage in `out` (its .gcno files beside it)."""
    lib = out / "libntsmc_core_cov.so"
    cmd = ["gcc", "-O3", "-fPIC", "-shared", "--coverage", "-DNTSMC_SHARED_BUILD", f"-I{CORE}"]
    cmd += [str(CORE / s) for s in SOURCES] + ["-lm", "-o", str(lib)]
    subprocess.run(cmd, check=True, cwd=out)
    return lib


def branches(out: Path) -> dict[str, dict[str, object]]:
    """gcov's branch counts per source file of the core, from the .gcda files in `out`."""
    gcda = sorted(str(p) for p in out.glob("*.gcda"))
    subprocess.run(["gcov", "--json-format", "--branch-probabilities", *gcda], check=True, cwd=out, capture_output=True)
    files: dict[str, dict[str, object]] = {}
    for gz in sorted(out.glob("*.gcov.json.gz")):
        data = json.loads(gzip.decompress(gz.read_bytes()))
        for f in data["files"]:
            path = Path(f["file"])
            if not path.is_absolute():
                path = (out / path).resolve()
            if CORE not in path.parents:
                continue
            text = path.read_text(encoding="utf-8").splitlines()
            entry = files.setdefault(str(path.relative_to(ROOT)), {"branches": 0, "taken": 0, "uncovered": []})
            for line in f["lines"]:
                br = line.get("branches", [])
                if not br:
                    continue
                taken = sum(1 for b in br if b["count"] > 0)
                entry["branches"] = int(entry["branches"]) + len(br)  # type: ignore[call-overload]
                entry["taken"] = int(entry["taken"]) + taken  # type: ignore[call-overload]
                if taken < len(br):
                    src = text[line["line_number"] - 1].strip()
                    reason = next((r for k, r in REASONS.items() if k in src), "")
                    entry["uncovered"].append(  # type: ignore[union-attr]
                        {"line": line["line_number"], "not_taken": len(br) - taken, "source": src, "reason": reason}
                    )
    return files


def run(tests: tuple[str, ...] = TESTS) -> dict[str, object]:
    """Build, run the tests, read the counts: the record coverage.json holds."""
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp)
        lib = build(out)
        env = dict(os.environ, NTSMC_CORE_LIB=str(lib))
        proc = subprocess.run(
            [sys.executable, "-m", "pytest", "-q", "-p", "no:randomly", "-n", "0", *tests],
            cwd=ROOT,
            env=env,
            capture_output=True,
            text=True,
            check=False,
        )
        files = branches(out)
    total = sum(int(f["branches"]) for f in files.values())  # type: ignore[call-overload]
    taken = sum(int(f["taken"]) for f in files.values())  # type: ignore[call-overload]
    return {
        "what": "branch coverage of fmu_src/core by the tests that call the core library (gcc --coverage, gcov)",
        "tests": list(tests),
        "tests_passed": proc.returncode == 0,
        "branches": total,
        "taken": taken,
        "percent": round(100.0 * taken / total, 1) if total else 0.0,
        "seconds": round(time.perf_counter() - t0, 1),
        "files": files,
    }


def main(argv: list[str] | None = None) -> int:
    """Command line: measure and write DIR/coverage.json."""
    ap = argparse.ArgumentParser(prog="python -m ntsmc.verification.coverage", description=__doc__.splitlines()[0])
    ap.add_argument("--tests", nargs="+", default=list(TESTS), help="the test files to run")
    ap.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "results", help="directory of coverage.json")
    args = ap.parse_args(argv)
    record = run(tuple(args.tests))
    args.out.mkdir(parents=True, exist_ok=True)
    with atomic_path(args.out / "coverage.json") as tmp:
        Path(tmp).write_text(json.dumps(record, indent=1) + "\n", encoding="utf-8")
    print(f"{record['taken']} of {record['branches']} branches taken ({record['percent']} %)")
    return 0 if record["tests_passed"] else 1


if __name__ == "__main__":
    sys.exit(main())
