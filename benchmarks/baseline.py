"""Side-by-side baselines for the benchmarks: the sources of an earlier commit, built in a temporary
directory, so that the current code and the previous one are timed in one run under the same load.

    core_sources(rev, dest)   fmu_src/core of `rev` (git show), for a C harness
    tree(rev, dest)           the whole tree of `rev` (git archive), for its CLI or its FMUs
    CommandRounds             whole commands of the current and a baseline tree, taking turns
    command_rounds(...)       CommandRounds of one command in the current tree and (with a baseline) the other
    bench_main(...)           the main() of every benchmark: arguments, work directory, results file
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import re
import shutil
import statistics
import subprocess
import sys
import tarfile
import tempfile
import time
from pathlib import Path
from typing import Any, Callable, NamedTuple

from ntsmc.atomic import write_text

ROOT = Path(__file__).resolve().parent.parent
# The default baseline: the last commit before the C core computed each libm value once per state, the
# result files were written by pyarrow and closed_loop reused its result memory (the "previous code" of
# the figures in benchmarks/results/ and the README).
DEFAULT = "df85382bdc567ba468d58d2987730811a6bc2ba3"


def load_average() -> list[float]:
    """The 1, 5 and 15 minute load averages (what `uptime` prints), [] where the system has none."""
    try:
        return [round(x, 2) for x in os.getloadavg()]
    except OSError:
        return []


def resolve(rev: str) -> str:
    """The commit hash of `rev`; SystemExit with git's message if it is not a commit of this clone."""
    proc = subprocess.run(
        ["git", "rev-parse", "--verify", f"{rev}^{{commit}}"], cwd=ROOT, capture_output=True, text=True
    )
    if proc.returncode != 0:
        raise SystemExit(f"baseline {rev!r} is not a commit of this repository: {proc.stderr.strip()}")
    return proc.stdout.strip()


def core_sources(rev: str, dest: Path) -> Path:
    """Write the C core of `rev` (ntsmc_core.c/.h, and ntsmc_actuator.c/.h and ntsmc_linalg.h where `rev` has
    them) into dest."""
    dest.mkdir(parents=True, exist_ok=True)
    for name in ("ntsmc_core.c", "ntsmc_core.h", "ntsmc_actuator.c", "ntsmc_actuator.h", "ntsmc_linalg.h"):
        proc = subprocess.run(["git", "show", f"{rev}:fmu_src/core/{name}"], cwd=ROOT, capture_output=True)
        if proc.returncode != 0 and name.startswith(("ntsmc_actuator", "ntsmc_linalg")):
            continue  # a revision before the actuator sources or the shared linear algebra
        proc.check_returncode()
        (dest / name).write_bytes(proc.stdout)
    return dest


def tree(rev: str, dest: Path) -> Path:
    """Extract the tracked files of `rev` into dest (git archive); returns dest."""
    dest.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryFile() as fh:
        subprocess.run(["git", "archive", "--format=tar", rev], cwd=ROOT, stdout=fh, check=True)
        fh.seek(0)
        with tarfile.open(fileobj=fh) as tar:
            tar.extractall(dest, filter="data") if hasattr(tarfile, "data_filter") else tar.extractall(dest)
    return dest


def cc() -> str:
    """The C compiler (cc or gcc); SystemExit if there is none."""
    found = shutil.which("cc") or shutil.which("gcc")
    if found is None:
        raise SystemExit("a C compiler (cc or gcc) is needed for the benchmark's C harness")
    return found


def cmake_opt(rev: str | None = None) -> str:
    """The optimisation flag (-O2, -O3) that fmu_src/CMakeLists.txt of `rev` (None: the working tree) gives
    GCC and Clang, so that a harness compiles each core as its own build did; -O2 if it names none."""
    if rev is None:
        text = (ROOT / "fmu_src" / "CMakeLists.txt").read_text()
    else:
        text = subprocess.run(
            ["git", "show", f"{rev}:fmu_src/CMakeLists.txt"], cwd=ROOT, capture_output=True, text=True, check=True
        ).stdout
    found = re.search(r"set\(NTSMC_OPT (-O[0-3s])\)", text)
    return found.group(1) if found else "-O2"


def compile_harness(harness: Path, core_dir: Path, exe: Path, opt: str = "-O2") -> Path:
    """harness.c linked with the core in core_dir (optimisation `opt`, the core's warnings), as exe."""
    subprocess.run(
        [
            cc(),
            "-std=c99",
            opt,
            "-Wall",
            "-Wextra",
            "-Wpedantic",
            "-Werror",
            f"-I{core_dir}",
            str(harness),
            str(core_dir / "ntsmc_core.c"),
            *([str(core_dir / "ntsmc_actuator.c")] if (core_dir / "ntsmc_actuator.c").is_file() else []),
            "-lm",
            "-o",
            str(exe),
        ],
        check=True,
    )
    return exe


# ---- whole commands, current and baseline tree, taking turns ----------------------------------------------------


def tree_env(tree_root: Path | None) -> dict[str, str]:
    """The environment of a command of the current tree (None) or of another one (its package first on the path,
    before the editable install)."""
    env = dict(os.environ)
    if tree_root is not None:
        env["PYTHONPATH"] = str(tree_root) + os.pathsep + env.get("PYTHONPATH", "")
    return env


def prepare_baseline(rev: str, work: Path) -> Path:
    """The tree of `rev` extracted under work, its C core and FMUs built and its modules compiled (outside timing)."""
    base = tree(rev, work / "baseline")
    print(f"building the baseline {rev[:10]} in {base} ...", flush=True)
    env = tree_env(base)
    subprocess.run([sys.executable, "-m", "ntsmc.build"], env=env, cwd=base, check=True, capture_output=True)
    subprocess.run([sys.executable, "-m", "compileall", "-q", str(base)], check=True, capture_output=True)
    return base


def cpu_children() -> float:
    """User + system CPU seconds of the finished child processes and theirs (0 where the system has no count)."""
    try:
        import resource
    except ImportError:  # not POSIX
        return 0.0
    ru = resource.getrusage(resource.RUSAGE_CHILDREN)
    return ru.ru_utime + ru.ru_stime


def timed(argv: list[str], env: dict[str, str], cwd: Path) -> tuple[float, float]:
    """(wall s, CPU s) of one run of the command; SystemExit with its stderr if it fails."""
    c0, t0 = cpu_children(), time.perf_counter()
    proc = subprocess.run(argv, env=env, cwd=cwd, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if proc.returncode != 0:
        raise SystemExit(f"{' '.join(argv)} failed ({proc.returncode}):\n{proc.stderr[-3000:]}")
    return wall, cpu_children() - c0


class CommandRounds:
    """Rounds in which each command (current tree, baseline tree) runs once in turn, so that their ratio compares
    runs made under the same machine load: wall and CPU seconds per command, and per round the seconds of the
    items (checks, report parts) that `items(key)` reads from that run's output."""

    def __init__(
        self, cmds: dict[str, tuple[list[str], dict[str, str]]], cwd: Path, items: Callable[[str], dict[str, float]]
    ) -> None:
        self.cmds, self.cwd, self.items = cmds, cwd, items
        self.walls: dict[str, list[float]] = {k: [] for k in cmds}
        self.cpus: dict[str, list[float]] = {k: [] for k in cmds}
        self.per_item: dict[str, dict[str, list[float]]] = {k: {} for k in cmds}
        self.load_before_after: list[list[float]] = []

    def run(self, rounds: int) -> CommandRounds:
        self.load_before_after = [load_average()]
        for r in range(rounds):
            for k, (argv, env) in self.cmds.items():
                wall, cpu = timed(argv, env, self.cwd)
                self.walls[k].append(wall)
                self.cpus[k].append(cpu)
                for name, seconds in self.items(k).items():
                    self.per_item[k].setdefault(name, []).append(seconds)
            print(
                f"round {r + 1}/{rounds}: "
                + ", ".join(f"{k} {self.walls[k][-1]:.1f} s ({self.cpus[k][-1]:.1f} s CPU)" for k in self.walls)
                + f"; load {load_average()}",
                flush=True,
            )
        self.load_before_after.append(load_average())
        return self

    def result(self, what: str, target_s: float, label: str, items_key: str) -> dict[str, Any]:
        """The JSON record: medians, every round, per-item medians, the target, and the report's headline rows
        (`label`: how the report names the command)."""
        med = {k: statistics.median(v) for k, v in self.walls.items()}
        med_cpu = {k: statistics.median(v) for k, v in self.cpus.items()}
        load = self.load_before_after[0]
        load_text = f"load {load[0]:g}" if load else "load not known"
        return {
            "what": what,
            "machine": f"{platform.machine()}, {os.cpu_count()} cores, CPython {platform.python_version()}",
            "load_average_before_after": self.load_before_after,
            "rounds": len(self.walls["current"]),
            "wall_s_median": med["current"],
            "cpu_s_median": med_cpu["current"],
            "wall_s_all": self.walls,
            "cpu_s_all": self.cpus,
            items_key: {k: {c: statistics.median(v) for c, v in per.items()} for k, per in self.per_item.items()},
            "target_s": target_s,
            "meets_target": med["current"] <= target_s,
            "baseline": None,
            "headline": [
                {"what": f"{label} (wall, {load_text})", "measured": med["current"], "unit": "s", "target": target_s},
                {"what": f"{label} (CPU, workers included)", "measured": med_cpu["current"], "unit": "s"},
            ],
        }

    def baseline_record(self, rev: str, commit: str) -> dict[str, Any]:
        """The baseline's medians and the current / baseline ratios."""
        med = {k: statistics.median(v) for k, v in self.walls.items()}
        med_cpu = {k: statistics.median(v) for k, v in self.cpus.items()}
        return {
            "rev": rev,
            "commit": commit,
            "wall_s_median": med["baseline"],
            "cpu_s_median": med_cpu["baseline"],
            "ratio_wall_current_over_baseline": med["current"] / med["baseline"],
            "ratio_cpu_current_over_baseline": med_cpu["current"] / med_cpu["baseline"],
        }

    def print_summary(
        self, command: str, target_text: str, item: str, baseline: dict[str, Any] | None, suffix: str = ""
    ) -> None:
        """print_tables, then (with the baseline's record, baseline_record) the current / baseline ratios and
        `suffix` on the same line."""
        self.print_tables(command, target_text, item)
        if baseline is not None:
            print(
                f"current / baseline: wall {baseline['ratio_wall_current_over_baseline']:.2f}, "
                f"CPU {baseline['ratio_cpu_current_over_baseline']:.2f}{suffix}"
            )

    def print_tables(self, command: str, target_text: str, item: str) -> None:
        """Markdown tables: the commands' medians, then the items' medians per command."""
        med = {k: statistics.median(v) for k, v in self.walls.items()}
        med_cpu = {k: statistics.median(v) for k, v in self.cpus.items()}
        print()
        print(f"| `{command}` (median of {len(self.walls['current'])}) | wall s | CPU s | target |")
        print("|---|---|---|---|")
        for k in self.walls:
            print(f"| {k} | {med[k]:.1f} | {med_cpu[k]:.1f} | {target_text if k == 'current' else ''} |")
        print(f"load average before / after: {self.load_before_after[0]} / {self.load_before_after[-1]}")
        print(f"\n| {item} | " + " | ".join(f"{k} median s" for k in self.per_item) + " |")
        print("|---|" + "---|" * len(self.per_item))
        for c in self.per_item["current"]:
            cells = " | ".join(f"{statistics.median(self.per_item[k].get(c, [0.0])):.2f}" for k in self.per_item)
            print(f"| {c} | {cells} |")


def command_rounds(
    work: Path,
    rev: str | None,
    argv: Callable[[str], list[str]],
    items: Callable[[str], dict[str, float]],
    rounds: int,
    warm: Callable[[list[str]], list[str]] | None = None,
) -> CommandRounds:
    """`rounds` rounds of the command argv("current") in this tree and, with a baseline `rev`, argv("baseline") in
    its tree (prepared under work first, outside the timing); `warm` gives each command's warm-up run, if any."""
    trees: dict[str, Path | None] = {"current": None}
    if rev is not None:
        trees["baseline"] = prepare_baseline(rev, work)
    cmds = {k: (argv(k), tree_env(root)) for k, root in trees.items()}
    if warm is not None:
        for cmd, env in cmds.values():  # warm: build check, bytecode, page cache
            timed(warm(cmd), env, work)
    return CommandRounds(cmds, work, items).run(rounds)


class Measured(NamedTuple):
    """What a benchmark's measurement gives bench_main: the results file's record (None: none to write), and
    what to print after it is written (the tables)."""

    result: dict[str, Any] | None
    show: Callable[[], None]


def bench_main(
    doc: str,
    name: str,
    measure: Callable[[argparse.Namespace, Path, str | None], Measured],
    *,
    rounds: int | None = None,
    rounds_help: str = "rounds; each runs every command once (medians reported)",
    baseline: str | None = None,
    baseline_help: str = "",
    baseline_optional: bool = True,
    options: Callable[[argparse.ArgumentParser], None] | None = None,
    indent: int = 2,
    final_newline: bool = True,
) -> None:
    """The main() of every benchmark: its arguments parsed, a work directory (removed afterwards) in which
    measure(args, work, baseline commit or None) runs, its record written to benchmarks/results/<name>.json
    (json.dumps with `indent`, each file in the format the docs read; atomically, so that a killed run leaves
    the last record), then shown.

    doc: the script's docstring (its first paragraph is the --help description). rounds: the default of
    --rounds (None: no such option); baseline: the default of --baseline (None: no baseline, measure gets None),
    with --no-baseline unless `baseline_optional` is False; options(parser) adds the script's own arguments.
    A Measured whose record is None writes nothing (a run that hands its figures to another process).
    """
    ap = argparse.ArgumentParser(description=doc.split("\n\n")[0])
    if rounds is not None:
        ap.add_argument("--rounds", type=int, default=rounds, help=rounds_help)
    if baseline is not None:
        ap.add_argument("--baseline", default=baseline, help=baseline_help)
        if baseline_optional:
            ap.add_argument("--no-baseline", action="store_true", help="time the current code only")
    if options is not None:
        options(ap)
    args = ap.parse_args()
    rev = None if baseline is None or getattr(args, "no_baseline", False) else resolve(args.baseline)
    work = Path(tempfile.mkdtemp(prefix=f"ntsmc-bench-{name}-"))
    try:
        measured = measure(args, work, rev)
    finally:
        shutil.rmtree(work, ignore_errors=True)
    if measured.result is None:
        measured.show()
        return
    dest = ROOT / "benchmarks" / "results" / f"{name}.json"
    write_text(dest, json.dumps(measured.result, indent=indent) + ("\n" if final_newline else ""))
    measured.show()
    print(f"wrote {dest.relative_to(ROOT)}")
