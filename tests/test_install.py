"""ntsmc as an installed package: a wheel built from the sources, installed into a new virtual
environment, works from any directory.

The wheel carries the native sources (fmu_src/) as package data, ntsmc/_fmu_src; the installed
ntsmc builds them on first use into the per-user cache ($XDG_CACHE_HOME/ntsmc/<version>), where
the build lock lives too, and writes nothing inside its install location (which may be
read-only: the test checks that no file there is added or changed, since as root it cannot make
the directory truly unwritable).

To keep the test short the new environment reuses this one's third-party packages (a .pth
line naming their directory, no site hooks, so this checkout's editable ntsmc is not visible)
and the wheel is installed with --no-deps; `pip install .` into an empty environment does the
same plus downloading the dependencies.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import sysconfig
import venv
import zipfile
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
# what the wheel is built from: the package metadata, the Python packages and the native sources
SOURCES = ("pyproject.toml", "setup.py", "MANIFEST.in", "README.md", "LICENSE", "ntsmc", "verification", "fmu_src")


def _run(cmd: list[str], cwd: Path, env: dict[str, str], timeout: float = 900) -> subprocess.CompletedProcess[str]:
    proc = subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout)
    assert proc.returncode == 0, f"$ {' '.join(cmd)}\n{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}"
    return proc


def _snapshot(root: Path) -> dict[str, tuple[int, int]]:
    return {
        p.relative_to(root).as_posix(): (p.stat().st_size, p.stat().st_mtime_ns) for p in root.rglob("*") if p.is_file()
    }


@pytest.fixture(scope="module")
def installed(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    base = tmp_path_factory.mktemp("install")
    src = base / "src"
    src.mkdir()
    for name in SOURCES:
        item = REPO / name
        if item.is_dir():
            shutil.copytree(item, src / name, ignore=shutil.ignore_patterns("__pycache__", "*.pyc", "_fmu_src"))
        else:
            shutil.copy2(item, src / name)
    env = dict(os.environ, PYTHONDONTWRITEBYTECODE="1", PIP_DISABLE_PIP_VERSION_CHECK="1")
    env.pop("NTSMC_BUILD_DIR", None)
    _run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", str(base / "dist"), str(src)], base, env)
    (wheel,) = (base / "dist").glob("ntsmc-*.whl")
    venv_dir = base / "venv"
    venv.EnvBuilder(with_pip=False).create(venv_dir)
    py = venv_dir / "bin" / "python"
    purelib = Path(
        _run([str(py), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"], base, env).stdout.strip()
    )
    (purelib / "ntsmc_test_deps.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    _run([sys.executable, "-m", "pip", "--python", str(py), "install", "--no-deps", "-q", str(wheel)], base, env)
    return {"base": base, "wheel": wheel, "bin": venv_dir / "bin", "package": purelib / "ntsmc"}


def test_wheel_carries_the_native_sources_and_vendored_headers(installed: dict[str, Path]) -> None:
    with zipfile.ZipFile(installed["wheel"]) as z:
        names = set(z.namelist())
    for rel in (
        "CMakeLists.txt",
        "fmus.cmake",
        "cross.cmake",
        "core/ntsmc_core.c",
        "fmi/fmi3Functions.c",
        "include/fmi2Functions.h",
        "include/fmi3Functions.h",
        "include/LICENSE.txt",
        "tests/fmi_loop.c",
        "toolchains/x86_64-windows.cmake",
        "toolchains/zig-macos.cmake",
        "toolchains/aarch64-darwin.cmake",
    ):
        assert f"ntsmc/_fmu_src/{rel}" in names, rel


def test_installed_ntsmc_simulates_and_exports_from_another_directory(installed: dict[str, Path]) -> None:
    base = installed["base"]
    cache, work = base / "cache", base / "elsewhere"
    work.mkdir()
    env = {k: v for k, v in os.environ.items() if not k.startswith(("NTSMC_", "PYTHON", "VIRTUAL_ENV"))}
    env.update(
        PATH=f"{installed['bin']}{os.pathsep}{env.get('PATH', '')}",
        XDG_CACHE_HOME=str(cache),
        PYTHONDONTWRITEBYTECODE="1",
        # the host's binaries: what is tested here is the installed package's own build, in the user's cache;
        # the cross builds of the same sources (about 80 s more here) are tested on the checkout's build
        NTSMC_CROSS="OFF",
    )
    ntsmc = str(installed["bin"] / "ntsmc")
    where = _run(
        [str(installed["bin"] / "python"), "-c", "import ntsmc.build as b; print(b.SOURCE_DIR); print(b.BUILD_DIR)"],
        work,
        env,
    ).stdout.split()
    assert Path(where[0]) == installed["package"] / "_fmu_src"
    assert Path(where[1]).parent == cache / "ntsmc"
    before = _snapshot(installed["package"])

    _run([ntsmc, "simulate", "--law", "st-ntsmc", "--out", "run.csv"], work, env)
    header = (work / "run.csv").read_text().splitlines()[0]
    assert header.startswith("t,q1,q2"), header
    assert len((work / "run.csv").read_text().splitlines()) > 1000  # 10 s at Ts = 1e-4

    out = _run([ntsmc, "fmu", "export", "fmus"], work, env).stdout
    exported = sorted(p.name for p in (work / "fmus").glob("*.fmu"))
    assert exported == [
        "ntsmc_controller_fmi2.fmu",
        "ntsmc_controller_fmi3.fmu",
        "ntsmc_controller_n1_fmi2.fmu",
        "ntsmc_controller_n3_fmi2.fmu",
        "ntsmc_controller_n6_fmi2.fmu",
        "ntsmc_controller_n_fmi3.fmu",
        "ntsmc_plant_fmi2.fmu",
        "ntsmc_plant_fmi3.fmu",
    ]
    assert "binaries: x86_64-linux" in out and "binaries: linux64" in out, out

    build_dir = Path(where[1])
    assert (build_dir / ".ntsmc-build.lock").is_file()  # the lock lives where the user can write
    assert (build_dir / "out" / "fmus" / "ntsmc_controller_fmi3.fmu").is_file()
    assert _snapshot(installed["package"]) == before  # nothing written into the install location
