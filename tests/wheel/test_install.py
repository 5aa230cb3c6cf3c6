"""ntsmc as an installed wheel: built by scikit-build-core from a copy of the sources, made manylinux by
auditwheel, installed into a new virtual environment, it works from any directory with no compiler, CMake
or zig on PATH, and builds nothing.

The wheel carries the native build (ntsmc/_prebuilt: the core library, the FMUs with every platform this
machine's toolchains built, the record of them) and the sources (ntsmc/_fmu_src). Its one top-level package
is ntsmc: the verification suite is ntsmc.verification. The installed ntsmc writes nothing inside its install
location (which may be read-only: the test checks that no file there is added or changed, since as root it
cannot make the directory truly unwritable); the FMUs, which `ntsmc report` certifies, are used from a copy
in the per-user cache.

One test, as building the wheel is the slow part (the whole native build, cross platforms included): it
is not in the suite's default run (pyproject.toml's norecursedirs) but a step of its own in .ci/run,
`./run pytest tests/wheel -n 0`. The new environment reuses this one's third-party packages (a .pth line
naming their directory: no site hooks, so this checkout's editable ntsmc is not visible) and the wheel is
installed with --no-deps; `pip install ntsmc-….whl` into an empty environment does the same plus
downloading the dependencies.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
import sysconfig
import venv
import zipfile
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
# what the wheel is built from: the package metadata, the Python packages, the native sources, their CMake file,
# the benchmark records the report shows
SOURCES = ("pyproject.toml", "CMakeLists.txt", "README.md", "LICENSE", "ntsmc", "verification", "fmu_src", "benchmarks")
# what must not be on PATH: a build at first use would need one of them
BUILD_TOOLS = ("cc", "gcc", "c99", "clang", "cmake", "zig")


def _run(cmd: list[str], cwd: Path, env: dict[str, str], timeout: float = 1800) -> subprocess.CompletedProcess[str]:
    proc = subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout)
    assert proc.returncode == 0, f"$ {' '.join(cmd)}\n{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}"
    return proc


def _snapshot(root: Path) -> dict[str, tuple[int, int]]:
    return {
        p.relative_to(root).as_posix(): (p.stat().st_size, p.stat().st_mtime_ns) for p in root.rglob("*") if p.is_file()
    }


@pytest.mark.skipif(sys.platform != "linux", reason="auditwheel and the manylinux tags are Linux's")
def test_the_manylinux_wheel_runs_with_no_compiler_and_builds_nothing(tmp_path: Path) -> None:
    src = tmp_path / "src"
    src.mkdir()
    for name in SOURCES:
        item = REPO / name
        if item.is_dir():
            shutil.copytree(item, src / name, ignore=shutil.ignore_patterns("__pycache__", "*.pyc", "_fmu_src"))
        else:
            shutil.copy2(item, src / name)
    env = dict(os.environ, PYTHONDONTWRITEBYTECODE="1", PIP_DISABLE_PIP_VERSION_CHECK="1")
    env.pop("NTSMC_BUILD_DIR", None)
    # NTSMC_WHEEL_CROSS sets the wheel build's cross platforms alone (AUTO, ON, OFF), leaving NTSMC_CROSS to the
    # checkout's own build, which ./run keeps up to date before the test starts
    if "NTSMC_WHEEL_CROSS" in os.environ:
        env["NTSMC_CROSS"] = os.environ["NTSMC_WHEEL_CROSS"]
    dist = tmp_path / "dist"
    given = os.environ.get("NTSMC_TEST_WHEEL")  # a wheel built before from this tree, to test again without the build
    if given:
        dist.mkdir()
        shutil.copy2(given, dist)
    else:
        _run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", str(dist), str(src)], tmp_path, env)
    (built,) = dist.glob("ntsmc-*.whl")

    # the manylinux policy the wheel meets (the build machine's glibc decides which), then the repair that tags it
    auditwheel = [sys.executable, "-m", "auditwheel"]
    shown = " ".join(_run([*auditwheel, "show", str(built)], tmp_path, env).stdout.split())
    policy = re.search(r'consistent with the following platform tag: "(manylinux_\d+_\d+_\w+)"', shown)
    assert policy, shown
    # the core library needs libc and libm only, which every policy allows: nothing to graft into the wheel
    assert set(re.findall(r"(lib[\w+-]+\.so\.\d+) with versions", shown)) == {"libc.so.6", "libm.so.6"}, shown
    assert "external shared libraries are required" not in shown, shown
    _run([*auditwheel, "repair", "--plat", policy[1], "-w", str(tmp_path / "wheelhouse"), str(built)], tmp_path, env)
    (wheel,) = (tmp_path / "wheelhouse").glob("ntsmc-*.whl")
    python_tag, abi_tag, platform_tags = wheel.name.removesuffix(".whl").split("-")[2:]
    assert (python_tag, abi_tag) == ("py3", "none") and policy[1] in platform_tags.split("."), wheel.name
    with zipfile.ZipFile(wheel) as z:
        names = set(z.namelist())
    assert {n.split("/")[0] for n in names} == {"ntsmc", "ntsmc-0.1.0.dist-info"}, sorted(names)[:20]
    for rel in (
        "_prebuilt/libntsmc_core.so",
        "_prebuilt/ntsmc-platforms.json",
        "_prebuilt/fmus/ntsmc_controller_fmi3.fmu",
        "_prebuilt/fmus/ntsmc_chain6_fmi2.fmu",
        "_fmu_src/CMakeLists.txt",
        "_fmu_src/core/ntsmc_core.c",
        "_fmu_src/include/fmi3Functions.h",
        "verification/runner.py",
    ):
        assert f"ntsmc/{rel}" in names, rel

    venv_dir = tmp_path / "venv"
    venv.EnvBuilder(with_pip=False).create(venv_dir)
    py = venv_dir / "bin" / "python"
    purelib = Path(
        _run([str(py), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"], tmp_path, env).stdout.strip()
    )
    (purelib / "ntsmc_test_deps.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    _run([sys.executable, "-m", "pip", "--python", str(py), "install", "--no-deps", "-q", str(wheel)], tmp_path, env)
    files = _run([sys.executable, "-m", "pip", "--python", str(py), "show", "-f", "ntsmc"], tmp_path, env).stdout
    listed = files.split("Files:", 1)[1].split()
    tops = {f.split("/")[0] for f in listed if not f.startswith("..") and ".dist-info/" not in f}
    assert tops == {"ntsmc"}, sorted(tops)  # the scripts (../../../bin/ntsmc) and the metadata aside
    package = purelib / "ntsmc"
    assert (package / "verification" / "__init__.py").is_file() and not (purelib / "verification").exists()

    # PATH: the environment's scripts and a directory of the few programs the commands may start, no compiler
    tools = tmp_path / "tools"
    tools.mkdir()
    for name in ("sh", "chromium"):
        found = shutil.which(name)
        if found:
            (tools / name).symlink_to(found)
    path = f"{venv_dir / 'bin'}{os.pathsep}{tools}"
    assert not [t for t in BUILD_TOOLS if shutil.which(t, path=path)], path
    cache, work = tmp_path / "cache", tmp_path / "elsewhere"
    work.mkdir()
    run_env = {k: v for k, v in os.environ.items() if not k.startswith(("NTSMC_", "PYTHON", "VIRTUAL_ENV", "CC"))}
    run_env.update(PATH=path, XDG_CACHE_HOME=str(cache), PYTHONDONTWRITEBYTECODE="1")
    before = _snapshot(package)
    ntsmc = str(venv_dir / "bin" / "ntsmc")
    outputs = []

    sim = _run([ntsmc, "simulate", "--law", "st-ntsmc", "--out", "run.csv"], work, run_env)
    outputs.append(sim)
    lines = (work / "run.csv").read_text().splitlines()
    assert lines[0].startswith("t,q1,q2") and len(lines) > 1000, lines[:2]  # 10 s at Ts = 1e-4

    export = _run([ntsmc, "fmu", "export", "fmus"], work, run_env)
    outputs.append(export)
    with zipfile.ZipFile(package / "_prebuilt" / "fmus" / "ntsmc_controller_fmi3.fmu") as z:
        shipped = {n.split("/")[1] for n in z.namelist() if n.startswith("binaries/") and n.count("/") == 2}
    record = json.loads((package / "_prebuilt" / "ntsmc-platforms.json").read_text())
    assert shipped == {"x86_64-linux"} | {r["fmi3"] for r in record.values() if r["built"]}, (shipped, record)
    carried = {f for line in export.stdout.splitlines() if "binaries:" in line for f in line.split(":")[1].split(", ")}
    assert {f.strip() for f in carried} >= shipped, export.stdout
    assert sorted(p.name for p in (work / "fmus").glob("*.fmu")) == [  # the arm's controllers and plants
        "ntsmc_controller_clocked_fmi3.fmu",
        "ntsmc_controller_fmi2.fmu",
        "ntsmc_controller_fmi3.fmu",
        "ntsmc_controller_int_fmi2.fmu",
        "ntsmc_controller_int_fmi3.fmu",
        "ntsmc_controller_n1_fmi2.fmu",
        "ntsmc_controller_n3_fmi2.fmu",
        "ntsmc_controller_n6_fmi2.fmu",
        "ntsmc_controller_n_clocked_fmi3.fmu",
        "ntsmc_controller_n_fmi3.fmu",
        "ntsmc_plant_fmi2.fmu",
        "ntsmc_plant_fmi3.fmu",
    ]

    # every part of the report runs from the installed package (its verification part is `ntsmc verify`'s checks,
    # run once here for both), the benchmarks' one on the records the wheel carries (ntsmc/_records/benchmarks, a
    # copy of benchmarks/results/)
    report = subprocess.run([ntsmc, "report", "--out", "report"], cwd=work, env=run_env, capture_output=True, text=True)
    outputs.append(report)
    parts = json.loads((work / "report" / "report.json").read_text())["parts"]
    assert [name for name, part in parts.items() if not part["ok"]] == [], report.stdout[-3000:]
    assert parts["verification"]["data"]["records"], parts["verification"]  # the checks ran and recorded
    shipped_records = sorted(p.stem for p in (REPO / "benchmarks" / "results").glob("*.json"))
    assert sorted(parts["benchmarks"]["data"]) == shipped_records, parts["benchmarks"]
    assert report.returncode == 0 and (work / "report" / "index.html").is_file(), report.stderr[-3000:]

    # nothing was built: no CMake tree or build stamp in the cache, no build announced; only the FMUs' copy there
    said = "\n".join(p.stdout + p.stderr for p in outputs)
    assert "ntsmc: building" not in said and "ntsmc: native build" not in said, said[-2000:]
    in_cache = {p.relative_to(cache / "ntsmc").as_posix() for p in (cache / "ntsmc").rglob("*") if p.is_file()}
    version_dirs = {p.split("/")[0] for p in in_cache}
    assert len(version_dirs) == 1, in_cache
    assert {p.split("/", 1)[1] for p in in_cache} == {
        ".ntsmc-build.lock",
        "ntsmc-prebuilt.json",
        *(f"fmus/{p.name}" for p in (package / "_prebuilt" / "fmus").glob("*.fmu")),
    }, in_cache
    assert _snapshot(package) == before  # nothing written into the install location
    print(f"wheel {wheel.name}: {wheel.stat().st_size / 1e6:.1f} MB; {policy[1]}")
