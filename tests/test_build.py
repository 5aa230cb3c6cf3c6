"""ntsmc.build: the shared core library's exports, incremental and concurrent builds,
build errors with the compiler's output, and the C smoke test of the paper scenario."""

from __future__ import annotations

import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from ntsmc import build
from ntsmc.build import ensure_built
from ntsmc.errors import BuildError

HEADER = build.SOURCE_DIR / "core" / "ntsmc_core.h"

needs_nm = pytest.mark.skipif(shutil.which("nm") is None, reason="binutils' nm is not installed")


def _api_names() -> set[str]:
    """Every function the headers declare (the core's, the actuator's and the plant loop's)."""
    text = "".join(
        (HEADER.parent / name).read_text() for name in ("ntsmc_core.h", "ntsmc_actuator.h", "ntsmc_plant_loop.h")
    )
    return set(re.findall(r"^\w[\w\s\*]*?\b(ntsmc_\w+)\s*\(", text, flags=re.M))


def _exported(lib: Path) -> set[str]:
    out = subprocess.run(["nm", "-D", "--defined-only", str(lib)], capture_output=True, text=True, check=True).stdout
    return {line.split()[-1] for line in out.splitlines() if line.strip()}


@pytest.fixture
def core_copy(tmp_path: Path) -> tuple[Path, Path]:
    """A private copy of the core sources (without the FMUs) and a build dir for it."""
    src = tmp_path / "src"
    src.mkdir()
    shutil.copy(build.SOURCE_DIR / "CMakeLists.txt", src)
    shutil.copytree(build.SOURCE_DIR / "core", src / "core")
    (src / "fmi").mkdir()  # the glibc symbol versions the Linux core library binds to (fmu_src/CMakeLists.txt)
    shutil.copy(build.SOURCE_DIR / "fmi" / "glibc_compat.h", src / "fmi")
    return src, tmp_path / "build"


@needs_nm
def test_shared_library_exports_exactly_the_api() -> None:
    names = _exported(ensure_built().core_lib)
    api = _api_names()
    assert len(api) >= 14  # the header parse found the declarations
    assert names == api


def test_second_call_does_not_rebuild(core_copy: tuple[Path, Path]) -> None:
    src, bld = core_copy
    first = ensure_built(source_dir=src, build_dir=bld)
    assert first.rebuilt and first.core_lib.is_file()
    stamp = first.core_lib.stat().st_mtime_ns
    second = ensure_built(source_dir=src, build_dir=bld)
    assert not second.rebuilt
    assert second.core_lib.stat().st_mtime_ns == stamp


def test_source_change_or_missing_output_rebuilds(core_copy: tuple[Path, Path]) -> None:
    src, bld = core_copy
    ensure_built(source_dir=src, build_dir=bld)
    with open(src / "core" / "ntsmc_core.c", "a") as fh:
        fh.write("/* edited */\n")
    assert ensure_built(source_dir=src, build_dir=bld).rebuilt
    assert not ensure_built(source_dir=src, build_dir=bld).rebuilt
    paths = ensure_built(source_dir=src, build_dir=bld)
    paths.core_lib.unlink()
    again = ensure_built(source_dir=src, build_dir=bld)
    assert again.rebuilt and again.core_lib.is_file()
    assert ensure_built(source_dir=src, build_dir=bld, force=True).rebuilt


def test_compile_error_raises_with_compiler_output(core_copy: tuple[Path, Path]) -> None:
    src, bld = core_copy
    core_c = src / "core" / "ntsmc_core.c"
    good = core_c.read_text()
    core_c.write_text(good + "\n#error deliberately broken\n")
    with pytest.raises(BuildError, match="deliberately broken"):
        ensure_built(source_dir=src, build_dir=bld)
    core_c.write_text(good)
    assert ensure_built(source_dir=src, build_dir=bld).rebuilt  # the failed build left no stale stamp


def test_warnings_are_errors(core_copy: tuple[Path, Path]) -> None:
    src, bld = core_copy
    core_c = src / "core" / "ntsmc_core.c"
    core_c.write_text(
        core_c.read_text() + "\nint ntsmc_extra(int a);\nint ntsmc_extra(int a) { int unused_local; return a; }\n"
    )
    with pytest.raises(BuildError, match="unused_local"):
        ensure_built(source_dir=src, build_dir=bld)


def test_concurrent_callers_build_once(core_copy: tuple[Path, Path]) -> None:
    src, bld = core_copy
    code = (
        "import sys; from pathlib import Path; from ntsmc.build import ensure_built; "
        "p = ensure_built(source_dir=Path(sys.argv[1]), build_dir=Path(sys.argv[2])); print(p.rebuilt)"
    )
    procs = [
        subprocess.Popen(
            [sys.executable, "-c", code, str(src), str(bld)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
        )
        for _ in range(3)
    ]
    results = [p.communicate(timeout=300) for p in procs]
    assert all(p.returncode == 0 for p in procs), [r[1] for r in results]
    assert sorted(r[0].strip() for r in results) == ["False", "False", "True"]


def test_cli_is_one_line_when_up_to_date(
    core_copy: tuple[Path, Path], monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    src, bld = core_copy
    monkeypatch.setattr(build, "SOURCE_DIR", src)
    monkeypatch.setattr(build, "BUILD_DIR", bld)
    assert build.main([]) == 0
    first = capsys.readouterr().out
    assert "core library" in first and str(bld) in first
    assert build.main([]) == 0
    assert capsys.readouterr().out.strip().count("\n") == 0


def test_missing_sources_is_a_build_error(tmp_path: Path) -> None:
    with pytest.raises(BuildError, match="CMakeLists.txt"):
        ensure_built(source_dir=tmp_path, build_dir=tmp_path / "b")


def test_smoke_program_tracks_the_paper_reference(core_copy: tuple[Path, Path]) -> None:
    src, bld = core_copy
    out_dir = ensure_built(source_dir=src, build_dir=bld).out_dir
    exe = out_dir / ("ntsmc_smoke.exe" if sys.platform == "win32" else "ntsmc_smoke")
    proc = subprocess.run([str(exe)], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    lines = proc.stdout.splitlines()
    assert [ln.split()[0] for ln in lines] == ["st-ntsmc", "ntsmc-sign", "ntsmc-sat", "ntsmc-smooth", "c-tsmc"]
    assert all("t = 10.0000" in ln for ln in lines)


# ---- FMI headers, cross builds -----------------------------------------------------------

FMI_HEADERS = (
    "fmi2FunctionTypes.h",
    "fmi2Functions.h",
    "fmi2TypesPlatform.h",
    "fmi3FunctionTypes.h",
    "fmi3Functions.h",
    "fmi3PlatformTypes.h",
)


def test_fmi_headers_are_the_vendored_ones() -> None:
    include = build.SOURCE_DIR / "include"
    assert build.fmi_include_dir() == include
    for name in FMI_HEADERS:
        text = (include / name).read_text()
        assert "Modelica Association Project" in text and "BSD" in text, name  # the standard's, with its license
    assert "2-Clause BSD" in (include / "LICENSE.txt").read_text()
    ensure_built()
    cache = (build.BUILD_DIR / "cmake" / "CMakeCache.txt").read_text()
    (line,) = [ln for ln in cache.splitlines() if ln.startswith("FMI_INCLUDE_DIR:")]
    assert Path(line.split("=", 1)[1]) == include
    assert "fmpy" not in line


@pytest.fixture
def fmu_copy(tmp_path: Path) -> tuple[Path, Path]:
    """A private copy of all native sources and a build dir for it."""
    src = tmp_path / "src"
    shutil.copytree(build.SOURCE_DIR, src, ignore=shutil.ignore_patterns("__pycache__"))
    return src, tmp_path / "build"


def test_without_cross_builds_the_fmus_carry_the_host_binary_and_say_why(
    fmu_copy: tuple[Path, Path], monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    import zipfile

    src, bld = fmu_copy
    monkeypatch.setenv("NTSMC_CROSS", "OFF")
    monkeypatch.setattr(build, "SOURCE_DIR", src)
    monkeypatch.setattr(build, "BUILD_DIR", bld)
    assert build.main([]) == 0
    printed = capsys.readouterr().out
    assert "x86_64-windows  skipped: NTSMC_CROSS=OFF" in printed and "aarch64-linux   skipped" in printed
    paths = ensure_built(source_dir=src, build_dir=bld)
    assert {k: v["built"] for k, v in paths.cross_platforms().items()} == {
        "x86_64-windows": False,
        "aarch64-linux": False,
        "x86_64-darwin": False,
        "aarch64-darwin": False,
    }
    with zipfile.ZipFile(paths.fmu_dir / "ntsmc_controller_fmi3.fmu") as z:
        folders = {n.split("/")[1] for n in z.namelist() if n.startswith("binaries/") and n.count("/") == 2}
    assert folders == {"x86_64-linux"}
    assert build.main([]) == 0  # up to date: one line, still naming what was skipped
    assert "skipped: NTSMC_CROSS=OFF" in capsys.readouterr().out


def test_an_unknown_cross_setting_is_a_build_error(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("NTSMC_CROSS", "sometimes")
    with pytest.raises(BuildError, match="NTSMC_CROSS must be AUTO, ON or OFF"):
        ensure_built()


def test_installed_package_builds_into_the_user_cache(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    from ntsmc import __version__

    monkeypatch.delenv("NTSMC_BUILD_DIR", raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert build.user_cache_dir() == tmp_path / "xdg" / "ntsmc" / __version__
    monkeypatch.setenv("XDG_CACHE_HOME", "relative/ignored")  # the XDG spec: only absolute paths count
    assert build.user_cache_dir() == Path.home() / ".cache" / "ntsmc" / __version__
    monkeypatch.setenv("NTSMC_BUILD_DIR", str(tmp_path / "explicit"))
    assert build.user_cache_dir() == tmp_path / "explicit"
