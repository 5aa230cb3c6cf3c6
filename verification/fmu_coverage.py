"""Branch coverage of the FMUs' own C (the FMI wrapper and each model's model.c) by the test suite.

The core (fmu_src/core) is measured by verification/coverage.py through the shared library; the FMUs compile
the wrapper fmu_src/fmi (cosimulation.c, fmi2Functions.c, fmi3Functions.c and their headers) and one model
folder each, under the defines of their variant. Here a copy of the tree is built with gcc --coverage (every
FMU target, host platform only, -O3 as shipped), the suite's FMU-facing tests run in that copy on those
binaries, and gcov reads each target's counts.

A line's branches are counted once per distinct compiled form: targets whose copy of a line has the same number
of branches (the same defines and inlining) share them, and a branch is taken if any of those targets took it;
a line compiled differently by another variant is counted again, as the code it is. Every line with a branch not
taken is listed with its source text and the targets that compile it.
"""

from __future__ import annotations

import argparse
import gzip
import json
import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from ntsmc.atomic import atomic_path
from ntsmc.verification.mutation import copy_tree, out_and_jobs_refusal

ROOT = Path(__file__).resolve().parents[1]
# the suite (its FMU tests, the masters, the twins, the memory checks: every test that loads an FMU binary)
TESTS = ("tests",)


# Why a branch is not taken, by a piece of its source line (the first piece that is a substring of the stripped line
# wins; the more specific pieces come first). The FMUs are built at -O3 with link-time optimisation as shipped: a
# small function is inlined at each call, gcov counts every inlined copy on the function's own line, and a line is
# counted once per distinct compiled form across the targets (see the module docstring), so an arm may be taken in
# one copy or variant and not in another; the reasons say which. tests/test_fmu_wrapper_paths.py takes the arms a
# master reaches cheaply from outside (FMI 2.0's status queries, NULL arrays and pointers, instantiation without a
# logger, the plants' refusals, the clock calls); what is listed here is not reachable that way.
REASONS = {
    # ---- out of memory: malloc / calloc never fail in the tests
    "if (c) memcpy(c, s, n);": "copyString's malloc never returns NULL in the tests: out of memory is refused by "
    "createModelInstance (Instantiate: out of memory), which no test can provoke without an allocator of its own",
    "!(comp->instanceName = copyString(instanceName))": "calloc of the instance and malloc of its name never fail in "
    "the tests: the out-of-memory refusal is for a host that has run out",
    "} else if (!(b = newState(comp, f))) {": "newState fails only when calloc does (out of memory), which no test "
    "provokes; the refusal is logged by newState",
    "if (!b) {": "calloc of an FMU state block never fails in the tests: the out-of-memory refusal is for a host that "
    "has run out",
    # ---- the macros' arms that the argument makes constant
    "BEGIN(ANY_STATE);": "ANY_STATE names every machine state, so invalidState never refuses these functions; the "
    "macro's NULL-instance arm is taken by the NULL sweep of tests/test_fmi_every_fmu.py",
    "if (!comp) return true;": "invalidState is called only through BEGIN, which has returned fmi*Error for a NULL "
    "instance already",
    "if (!comp || !comp->logger || !comp->logCategories[category]) return;": "every log call has an instance (before "
    "instantiation the stack instance of createModelInstance), so the !comp arm is never taken; no logger and a "
    "category switched off are",
    "j + 2 < sizeof escaped": "the escaped buffer is twice the text buffer and each character becomes at most two, "
    "so it never fills before the text ends",
    # ---- switches over an enum: the return after the switch is for a value outside it
    "switch (s) {": "stateName is inlined at each message that names a machine state; each copy sees only the states "
    "in which its refusal is tested (most refusals happen in one or two states), and the return after the switch "
    "is for a value outside ModelState, which the wrapper never stores",
    "switch (t) {": "typeName is inlined at each type-mismatch message; each copy sees only the types the tests "
    "mismatch there (a model has no Int32 or Boolean variable of some kinds), and the return after the switch is "
    "for a value outside VariableType",
    "switch (type) {": "the FMI functions pass one of the four VariableType values; the arm for another value is the "
    "compiler's, and in some variants a type has no variable to read (no Int32 in FMI 3.0, enumerations only in "
    "the controllers)",
    "switch (fd->type) {": "formatElement formats a field only when its range refuses it, and the U32 and U64 fields "
    "(the header's magic, size, format, checksum, nSteps) have RANGE_NONE: their arms and the default never run",
    "switch (v->kind) {": "settable runs only after the access table refused the variable in the current state, so "
    "its cases for kinds the table never refuses in a tested state, and the return after the switch (a value "
    "outside VariableKind), are not taken",
    # ---- settable: reached only after the access table said no
    "if ((int)comp->state & early) return true;": "settable is called only when the access table refused the "
    "variable in this state, and the table's states are the ones settable accepts, so its accepting returns are "
    "never taken",
    "if ((int)comp->state & (always | EventMode | ClockActivationMode)) return true;": "as for the other accepting "
    "returns of settable: called only when the access table refused the state, it never accepts",
    "if ((int)comp->state & always) return true;": "as for the other accepting returns of settable: called only when "
    "the access table refused the state, it never accepts",
    "if (comp->state == ConfigurationMode) return true;": "as for the other accepting returns of settable: a "
    "structural parameter reaches it only outside configuration mode",
    "is clocked by the sample clock: it can be set in initialization mode": "no test sets a tunable parameter or an "
    "input of a clocked controller in step mode or Terminated, where the access table refuses them (tests/"
    "test_clocks.py sets them in event mode, where clockedRefused answers)",
    "if (v->kind == Input) {": "no test sets a tunable parameter or an input of a clocked controller in step mode or "
    "Terminated, the only states in which the access table sends them to settable",
    # ---- inlined helpers
    "if (p == NULL) {": "nullPointer is inlined into each of its callers in cosimulation.c and gcov counts every copy "
    "on this line without naming the caller: the copies whose NULL arm is not taken are behind a NULL check of "
    "their FMI function (the FMI functions' own NULL refusals are tested by name in tests/test_fmi_every_fmu.py "
    "and tests/test_fmu_wrapper_paths.py)",
    "r.vr = caller ? caller->vr : vr[i];": "callerOf is inlined at each refusal of getValues and setValues; caller is "
    "non-NULL only when the array wrapper (the n-joint FMI 3.0 controllers) calls, so each copy in the other "
    "variants takes one arm, and a copy in the array variants only the arm of the refusals tested through it",
    "return a && a->type == (uint8_t)type ? a : NULL;": "accessOf is inlined into getValues and setValues: a is NULL "
    "only for a reference past the table, which some copies never see because the caller's loop refused it first, "
    "and in the clocked variants a type has no variable in some copies",
    "if (h != comp->stepSize || comp->nSteps == 0) {": "advanceTime is inlined into doStep and activatePartition: in "
    "activatePartition's copy h is always the clock interval Ts and nSteps is at least 1 after the first tick, so "
    "the restart of the step count is not taken there",
    "return fabs(a - b) <= TIME_TOLERANCE * (fabs(b) > 1.0 ? fabs(b) : 1.0);": "sameTime is inlined at each tick "
    "check; the clocked tests run within the first second, so in some copies the tick time is never above 1 s",
    "s->startTime, s->stepBase, s->stepSize, (unsigned long long)s->nSteps, why);": "stateName is inlined into "
    "validClock's refusal: the tests refuse clocks in Instantiated, initialization and step mode, so its cases for "
    "the other states and the return after the switch are not taken",
    # ---- the state checks' inner conditions
    "if (!v || !v->name) {": "every value reference below N_VARIABLES has a named variable in the model's table "
    "(the tables are dense): the ACCESS_UNKNOWN arm is for a gap no model has",
    "if (v && v->name && v->kind != Independent && v->offset == offset) return v;": "modelVariable gives a named "
    "variable for every reference below N_VARIABLES, so the first two tests are never false",
    "offset < headerFields[i].offset + headerFields[i].size) {": "the header fields are contiguous from offset 0 and "
    "scanned in order, so an offset never lies before the field being tested",
    "if (offset >= base && offset < sizeof(FMUStateData)) {": "stateFieldName is called with offsets inside the state "
    "(a field of the table, or a byte of the canonical comparison after the header), so the padding arm after "
    "ModelData is not taken",
    "if (n == 0) { /* no table": "the controllers have a field table (MODEL_STATE_FIELDS), so in their variant the "
    "arm for a model without one is never taken",
    "for (vr = 0; vr < N_VARIABLES; vr++) {": "the state tests of the models without a field table patch declared "
    "values only, so the search always finds the variable and never falls through to the model's own bytes",
    "if (v->kind != Independent && at >= v->offset && at < v->offset + size) {": "the variables of a model without a "
    "field table are laid out in value reference order, so a byte searched for is never before the variable tested",
    "if (!isfinite(x) && !(v->maybeInf && x == (double)INFINITY)) {": "the models without a field table (the plants) "
    "declare no variable that may be +inf, so the maybeInf test is never true; their non-finite values are refused "
    "(tests/test_fmu_state_integrity.py)",
    "} else if (v->type == BooleanType && *at > 1u) {": "a plant's boolean patched above 1 is refused (tests/"
    "test_fmu_state_integrity.py); the plants declare no Int32 or String value, so a variable that is neither a "
    "double nor a boolean never reaches this test",
    "if (s->stepSize != 0.0 || s->time != s->startTime || s->stepBase != s->startTime)": "the tests patch the clock of "
    "a state before its first step in time and stepSize; a patched stepBase alone is caught by the same refusal "
    "and not tested separately",
    "else if (!(s->stepBase <= s->time) || !(s->stepBase >= s->startTime - tol))": "a stepBase after the time fails "
    "the earlier test time = stepBase + nSteps * stepSize first (nSteps >= 1, stepSize > 0), so the first test "
    "of this line is never true",
    "if (n > 0 ? !validFields(": "the controllers have a field table (n > 0), so in their variant the arm for a "
    "model without one (validDeclared) is never taken",
    "if (n == 0) {": "the controllers have a field table, so in their variant storeState always copies field by field",
    # ---- the clock
    "if (vr >= N_VARIABLES || !comp->access[vr].clocked) return false;": "clockedRefused is called only after "
    "accessOf found the reference in the table, so vr >= N_VARIABLES is never true",
    "if (!atNextTick(comp, comp->time)) {": "clockTick's callers check the tick first (fmi3SetClock refuses an "
    "activation off the tick, activatePartition checks activationTime), so the refusal is never reached",
    "if (status != OK) return status;": "the outputs and the step at a tick fail only when the law does (a non-finite "
    "nominal model or output), which no clocked test produces; the plain controller's refusals are tested",
    "if (status != OK) { /* a refused activation": "clockTick fails only when the law does, which no Scheduled "
    "Execution test produces, so the restore of a refused activation is not run",
    "if (!isfinite(activationTime) || !atNextTick(comp, activationTime)) {": "no test passes a non-finite "
    "activationTime; it is refused by the same message as an activation off the next tick, which is tested",
    "if (status > Warning) return (fmi3Status)status;": "clockTick fails only when the law does, which no clocked test "
    "produces",
    "if (comp) comp->interfaceType = EventModeCoSimulation;": "no test refuses the instantiation of a clocked "
    "controller with eventModeUsed = true (a wrong token or instance name); the refusal is createModelInstance's, "
    "tested through the other FMUs",
    "if (comp) comp->interfaceType = ScheduledExecution;": "no test refuses the Scheduled Execution instantiation of "
    "a clocked controller; the refusal is createModelInstance's, tested through the other FMUs",
    "if (status <= Warning) COMP->state = COMP->interfaceType": "no test has the clocked controller's "
    "ExitInitializationMode refuse an invalid parameter; the refusal is exitInitializationMode's, tested through "
    "the plain controllers",
    "if (status >= Error) return status; /* logged there: outputs it could not compute": "the compiler tests status "
    ">= Error only where status is not OK (the line before has tested that), and no model's calculateValues "
    "returns Warning or Discard, so the arm that goes on after a status short of Error is never taken; the Error "
    "arm is (tests/test_fmu_wrapper_paths.py, a get whose outputs cannot be computed)",
    "comp->state == InitializationMode && checkParameters(comp, f) != OK": "a read of an output in initialization "
    "mode after an invalid Ts is refused (tests/test_fmu_wrapper_paths.py); in the plants' copies no parameter "
    "the setters accept fails checkParameters there",
    "if (!(Ts > 0.0) || !isfinite(Ts)) {": "Ts <= 0 is refused here (tests/test_fmu_wrapper_paths.py); a non-finite "
    "Ts never reaches it: setValues refuses a non-finite value and a restored state a non-finite double",
    # ---- the models
    "ok = ok && isfinite(M(M0)[i][j])": "the chain's nominal model is finite at every finite state, and doStep refuses "
    "a step that leaves a non-finite state, so calculateValues never meets a non-finite M0",
    "if (!ok) {": "the chain's nominal model is finite at every finite state (doStep keeps the state finite), so the "
    "refusal of a non-finite nominal model is never reached",
    "if (!plantFinite(x, 2 * CHAIN_N)) {": "a torque that drives the chain to infinity makes its inertia matrix lose "
    "positive definiteness first (ntsmc_chain_rk4 refuses, tested), so the finite check after it never refuses",
    "if (!isfinite(M(M0)) || !isfinite(M(h0))) {": "the servo's nominal model is finite at every finite state, and "
    "doStep refuses a step that leaves a non-finite state (tested)",
    "if (M(n) < 1 || M(n) > NTSMC_NMAX) {": "n is fixed in the scalar layouts and checked by "
    "fmi3ExitConfigurationMode (tested) and by the FMU state checks in the array layout, so checkParameters never "
    "sees an n out of range",
    "if (!(M(Ts) > 0.0) || !isfinite(M(Ts))) {": "Ts <= 0 is refused here (tests/test_fmu_wrapper_paths.py); a "
    "non-finite Ts never reaches it: setValues refuses a non-finite value and a restored state a non-finite double",
    "if (!isfinite(u[i]) || !isfinite(s[i]) || !isfinite(e[i]) || !isfinite(ed[i])) {": "u is computed from s, e and "
    "edot, so a non-finite s, e or edot makes u non-finite first and the || stops there; the overflow of u is tested",
    "if (predicting(&comp->modelData) && !d->measurementSet && d->predValid) {": "a predicting controller with a "
    "stale measurement and no valid prediction exists only before its first step, and every test of the "
    "compensation sets q and qdot before it reads or steps",
    "if (d->predValid && fabs(h - d->hPred) <= 1e-6 * h) {": "the tests step a compensating controller at one step "
    "size, so a fresh measurement never follows a prediction over another step",
    "if (!isfinite(next->xPred[i]) || !isfinite(next->correction[i])) {": "the prediction is computed from finite "
    "inputs, a finite held torque and the finite nominal model; the non-finite arm is a defence no test reaches",
    "if (ntsmc_control_step(&M(params), Ts, elapsedTime(comp)": "ntsmc_control_step fails only on a nominal M0 that "
    "calculateValues refused already (with the message) before doStep advances the state",
    "if (!isfinite(next[i])) {": "the controller state after a successful control step from finite inputs is "
    "finite in every tested case; the refusal is a defence against an overflow no test produces",
    "if (m->params.law == NTSMC_LAW_ST_NTSMC || m->params.discretisation == NTSMC_DISC_IMPLICIT) {": "no test restores "
    "a stepped state of NTSMC sign with the implicit discretisation (the law other than ST-NTSMC that has a state)",
    "} else if (primed == 0.0 || primed == 1.0) {": "no test restores a stepped explicit-scheme state whose primed "
    "flag is neither 0 nor 1; such a state keeps the start value and the canonical comparison refuses it",
}


def _env(tree: Path) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k != "NTSMC_CORE_LIB"}
    env.update(
        PATH=os.pathsep.join([str(Path(sys.executable).parent), env.get("PATH", "")]),  # the venv's tools (z3)
        PYTHONPATH=str(tree),  # the copy's ntsmc, which builds and finds the copy's FMUs
        NTSMC_CROSS="OFF",  # the host binaries only: the others cannot run here
        CFLAGS="--coverage",
        LDFLAGS="--coverage",
        HYPOTHESIS_PROFILE="ci",
        PYTHONDONTWRITEBYTECODE="1",
    )
    return env


def _gcov(objdir: Path, work: Path) -> list[dict]:
    """gcov's JSON records of the sources compiled into one target (its .gcda files)."""
    gcda = sorted(str(p) for p in objdir.rglob("*.gcda"))
    if not gcda:
        return []
    work.mkdir(parents=True, exist_ok=True)
    subprocess.run(
        ["gcov", "--json-format", "--branch-probabilities", *gcda], check=True, cwd=work, capture_output=True
    )
    out = []
    for gz in sorted(work.glob("*.gcov.json.gz")):
        out.extend(json.loads(gzip.decompress(gz.read_bytes()))["files"])
        gz.unlink()
    return out


def reason_for(source: str) -> str:
    """The reason of REASONS for a stripped source line: that of the first key it contains, else ""."""
    return next((r for k, r in REASONS.items() if k in source), "")


def measure(tree: Path, work: Path) -> dict[str, object]:
    """The counts of every FMU target of the built copy `tree`, merged as the module docstring says."""
    src_root = (tree / "fmu_src").resolve()
    groups: dict[tuple[str, int, int], dict[str, object]] = {}
    targets: dict[str, dict[str, int]] = {}
    for objdir in sorted((tree / "build").rglob("*.dir")):
        name = objdir.name.removesuffix(".dir")
        if not name.startswith("ntsmc_") or not name.endswith(("_fmi2", "_fmi3")) or "state_fields" in name:
            continue  # the FMU targets, not the test programs built from the same sources
        total = taken_total = 0
        for f in _gcov(objdir, work / name):
            path = Path(f["file"])
            path = path if path.is_absolute() else (objdir / path).resolve()
            if src_root not in path.parents or path.parent.name in ("core", "tests"):
                continue  # the core is verification/coverage.py's, the test drivers are not the FMU's
            rel = path.relative_to(src_root).as_posix()
            for line in f["lines"]:
                br = line.get("branches", [])
                if not br:
                    continue
                key = (rel, int(line["line_number"]), len(br))
                g = groups.setdefault(key, {"taken": set(), "targets": []})
                g["taken"] |= {i for i, b in enumerate(br) if b["count"] > 0}  # type: ignore[operator]
                g["targets"].append(name)  # type: ignore[union-attr]
                total += len(br)
                taken_total += sum(1 for b in br if b["count"] > 0)
        targets[name] = {"branches": total, "taken": taken_total}
    files: dict[str, dict[str, object]] = {}
    for (rel, line, nbr), g in sorted(groups.items()):
        entry = files.setdefault(rel, {"branches": 0, "taken": 0, "uncovered": []})
        ntaken = len(g["taken"])  # type: ignore[arg-type]
        entry["branches"] = int(entry["branches"]) + nbr  # type: ignore[call-overload]
        entry["taken"] = int(entry["taken"]) + ntaken  # type: ignore[call-overload]
        if ntaken < nbr:
            text = (src_root / rel).read_text(encoding="utf-8").splitlines()[line - 1].strip()
            entry["uncovered"].append(  # type: ignore[union-attr]
                {
                    "line": line,
                    "not_taken": nbr - ntaken,
                    "source": text,
                    "targets": sorted(g["targets"]),  # type: ignore[arg-type]
                    "reason": reason_for(text),
                }
            )
    return {"targets": targets, "files": files}


def run(tests: tuple[str, ...] = TESTS, jobs: int = 2, progress=print) -> dict[str, object]:
    """Copy the tree, build it with --coverage, run the tests there, read the counts: the record."""
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="ntsmc-fmu-coverage-") as tmp:
        tree = Path(tmp) / "tree"
        copy_tree(tree)
        env = _env(tree)
        progress("building the FMUs with --coverage (host platform)")
        built = subprocess.run([sys.executable, "-m", "ntsmc.build"], cwd=tree, env=env, capture_output=True, text=True)
        if built.returncode != 0:
            raise RuntimeError(f"the coverage build failed:\n{(built.stderr or built.stdout)[-2000:]}")
        progress(f"running {' '.join(tests)} on them (minutes)")
        proc = subprocess.run(
            [sys.executable, "-m", "pytest", "-q", "-rfEs", "-p", "no:cacheprovider", "-n", str(jobs), *tests]
            # the record being made is checked by the first; the second runs the docs' commands in a git checkout
            + ["--ignore=tests/test_fmu_coverage.py", "--ignore=tests/test_docs_commands.py"],
            cwd=tree,
            env=env,
            capture_output=True,
            text=True,
            check=False,
        )
        counts = measure(tree, Path(tmp) / "gcov")
    files = counts["files"]
    total = sum(int(f["branches"]) for f in files.values())  # type: ignore[union-attr, call-overload]
    taken = sum(int(f["taken"]) for f in files.values())  # type: ignore[union-attr, call-overload]
    summary = proc.stdout.strip().splitlines()[-1] if proc.stdout.strip() else ""
    failures = re.findall(r"^(?:FAILED|ERROR) (\S+)", proc.stdout, flags=re.MULTILINE)
    skips = re.findall(r"^SKIPPED \[\d+\] (.+)$", proc.stdout, flags=re.MULTILINE)
    return {
        "what": "branch coverage of the FMUs' wrapper and model sources (fmu_src/fmi, fmu_src/<Model>) by the "
        "suite, every FMU target built with gcc --coverage (gcov)",
        "tests": list(tests),
        "tests_passed": proc.returncode == 0,
        "tests_summary": summary,
        "tests_failed": failures,
        "tests_skipped": sorted(set(skips)),  # where and why, as pytest reports them
        "branches": total,
        "taken": taken,
        "percent": round(100.0 * taken / total, 1) if total else 0.0,
        "uncovered_lines": sum(len(f["uncovered"]) for f in files.values()),  # type: ignore[union-attr, arg-type]
        "explained": sum(1 for f in files.values() for u in f["uncovered"] if u["reason"]),  # type: ignore[union-attr, index, attr-defined]
        "seconds": round(time.perf_counter() - t0, 1),
        "targets": counts["targets"],
        "files": files,
    }


def main(argv: list[str] | None = None) -> int:
    """Command line: measure and write DIR/fmu_coverage.json."""
    ap = argparse.ArgumentParser(prog="python -m ntsmc.verification.fmu_coverage", description=__doc__.splitlines()[0])
    ap.add_argument("--tests", nargs="+", default=list(TESTS), help="the test files to run")
    ap.add_argument("--jobs", type=int, default=2, help="test worker processes (default 2)")
    ap.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "results", help="directory of fmu_coverage.json")
    args = ap.parse_args(argv)
    refusal = out_and_jobs_refusal(args.out, args.jobs, "fmu_coverage.json goes into it")
    if refusal:
        print(refusal, file=sys.stderr)
        return 2
    try:
        record = run(tuple(args.tests), args.jobs)
    except RuntimeError as exc:
        print(exc, file=sys.stderr)
        return 1
    args.out.mkdir(parents=True, exist_ok=True)
    with atomic_path(args.out / "fmu_coverage.json") as tmp:
        Path(tmp).write_text(json.dumps(record, indent=1) + "\n", encoding="utf-8")
    print(f"{record['taken']} of {record['branches']} branches taken ({record['percent']} %)")
    print(f"tests: {record['tests_summary']}")
    return 0 if record["tests_passed"] else 1


if __name__ == "__main__":
    sys.exit(main())
