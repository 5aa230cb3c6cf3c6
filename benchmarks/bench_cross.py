"""Benchmark of the cross builds and of running every platform's binaries.

Measured side by side in one run, each a median over --repeat runs, wall and CPU (this
process's children):

(a) a from-scratch native build (ntsmc.build.ensure_built into a temporary directory) with the
    cross builds (NTSMC_CROSS=AUTO: x86_64-windows, aarch64-linux, x86_64-darwin and
    aarch64-darwin when their toolchains are installed), the same without zig (no macOS
    binaries: the difference is their cost, zig's cache of the libSystem stubs included, since a
    fresh build directory has a fresh zig cache) and without any (NTSMC_CROSS=OFF), and a rebuild
    when nothing changed;
(b) wine's start-up: the Windows closed-loop driver started without arguments (it prints its
    usage and exits), in a prefix that already exists;
(c) the 10 s closed loop at Ts = 1e-4 for all five laws (one driver process) natively, under wine
    (Windows binaries) and under qemu-user (aarch64 binaries), FMI 3.

Reports the 1-minute load average before and after, since the machine is shared. Writes
benchmarks/results/cross.json.

    .venv/bin/python benchmarks/bench_cross.py [--repeat 3]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Callable

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tests"))
sys.path.insert(0, str(ROOT / "benchmarks"))

import test_cross as tc  # noqa: E402  (the driver's arguments, as the tests build them)
from baseline import Measured, bench_main  # noqa: E402

from ntsmc import build  # noqa: E402
from ntsmc.build import BuildPaths, ensure_built  # noqa: E402


def _measure(fn: Callable[[], object], repeat: int) -> dict[str, float]:
    walls, cpus = [], []
    for _ in range(repeat):
        c0 = os.times()
        t0 = time.perf_counter()
        fn()
        walls.append(time.perf_counter() - t0)
        c1 = os.times()
        cpus.append((c1.children_user - c0.children_user) + (c1.children_system - c0.children_system))
    return {"wall_s": statistics.median(walls), "cpu_s": statistics.median(cpus), "runs": repeat}


def _fresh_build(cross: str, zig: bool = True) -> None:
    old = os.environ.get("NTSMC_CROSS")
    os.environ["NTSMC_CROSS"] = cross
    find_zig = build.find_zig
    if not zig:
        build.find_zig = lambda: None
    try:
        with tempfile.TemporaryDirectory() as d:
            ensure_built(build_dir=Path(d))
    finally:
        build.find_zig = find_zig
        if old is None:
            os.environ.pop("NTSMC_CROSS", None)
        else:
            os.environ["NTSMC_CROSS"] = old


def _wine() -> str | None:
    found = shutil.which("wine64") or shutil.which("wine")
    return found or ("/usr/lib/wine/wine64" if Path("/usr/lib/wine/wine64").is_file() else None)


def bench(args: argparse.Namespace, work: Path, rev: str | None) -> Measured:
    """The builds from scratch, the rebuild and the closed loop on every platform: benchmarks/results/cross.json."""
    load_before = os.getloadavg()[0]
    built: BuildPaths = ensure_built()
    cross = built.cross_platforms()
    results: dict[str, object] = {
        "build_from_scratch_with_cross": _measure(lambda: _fresh_build("AUTO"), args.repeat),
        "build_from_scratch_with_cross_but_macos": _measure(lambda: _fresh_build("AUTO", zig=False), args.repeat),
        "build_from_scratch_host_only": _measure(lambda: _fresh_build("OFF"), args.repeat),
        "rebuild_nothing_changed": _measure(ensure_built, args.repeat),
        "cross_platforms_built": sorted(k for k, v in cross.items() if v.get("built")),
    }
    host = work / "host"
    host.mkdir()
    host_args = tc._loop_args(built, 3, "x86_64-linux", host, ".so")
    loop = {"native": _measure(lambda: tc._run([str(built.tests_dir / "ntsmc_fmi_loop"), *host_args], host), 1)}
    wine = _wine()
    if wine and cross.get("x86_64-windows", {}).get("built"):
        win = work / "win"
        win.mkdir()
        shutil.copy(Path(str(cross["x86_64-windows"]["out"])) / "tests" / "ntsmc_fmi_loop.exe", win)
        win_args = tc._loop_args(built, 3, "x86_64-windows", win, ".dll")
        prefix = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "ntsmc" / "wine-prefix"
        env = dict(os.environ, WINEPREFIX=str(prefix), WINEDEBUG="-all", WINEDLLOVERRIDES="mscoree,mshtml=")
        subprocess.run([wine, "ntsmc_fmi_loop.exe"], cwd=win, env=env, capture_output=True)  # creates the prefix
        results["wine_start_up"] = _measure(
            lambda: subprocess.run([wine, "ntsmc_fmi_loop.exe"], cwd=win, env=env, capture_output=True), args.repeat
        )
        loop["wine"] = _measure(lambda: tc._run([wine, "ntsmc_fmi_loop.exe", *win_args], win, env), 1)
    qemu = shutil.which("qemu-aarch64")
    if qemu and cross.get("aarch64-linux", {}).get("built"):
        arm = work / "arm"
        arm.mkdir()
        arm_args = tc._loop_args(built, 3, "aarch64-linux", arm, ".so")
        exe = Path(str(cross["aarch64-linux"]["out"])) / "tests" / "ntsmc_fmi_loop"
        loop["qemu"] = _measure(lambda: tc._run([qemu, "-L", "/usr/aarch64-linux-gnu", str(exe), *arm_args], arm), 1)
    results["closed_loop_5_laws_10s"] = loop
    results["load_1min"] = {"before": load_before, "after": os.getloadavg()[0], "cores": os.cpu_count()}
    record = {"machine": platform.platform(), "python": platform.python_version(), **results}
    return Measured(record, lambda: print(json.dumps(record, indent=1)))


def main() -> None:
    bench_main(
        __doc__,
        "cross",
        bench,
        options=lambda ap: ap.add_argument("--repeat", type=int, default=3, help="builds of each kind (medians)"),
        indent=1,
    )


if __name__ == "__main__":
    main()
