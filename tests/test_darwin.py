"""The macOS binaries of every FMU, checked without a Mac.

fmu_src/cross.cmake cross-builds them with zig's C compiler (the ziglang wheel): FMI 3.0
x86_64-darwin and aarch64-darwin, FMI 2.0 darwin64, a universal file of the same two builds joined
by LLVM's llvm-lipo (x86_64 only where the build had no llvm-lipo: its record notes it). No macOS
runner or emulator is available, so they are not run here; what can be known from the files is
checked: each (each architecture of a universal one) is a 64-bit Mach-O dylib of the folder's CPU,
for macOS 11 or newer, whose install name is not the path
it was built at, that loads nothing but /usr/lib/libSystem.B.dylib (the C runtime, libm included)
and exports exactly the FMI API of its version plus the two symbols zig's linker synthesizes
(ntsmc.binary.LINKER_EXPORTS); the arm64 ones carry the code signature Apple silicon requires.
ntsmc.binary reads the files itself; LIEF's reading of the same files must agree with it. A
missing zig is a skip with the reason in AUTO mode and a build error with NTSMC_CROSS=ON.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import zipfile
from pathlib import Path

import pytest
from click.testing import CliRunner
from fmpy.validation import validate_fmu

from ntsmc import build
from ntsmc.binary import (
    LINKER_EXPORTS,
    MH_DYLIB,
    RUNTIME_LIBRARIES,
    MachOImage,
    fmi_api,
    macho_images,
    macho_slices,
)
from ntsmc.build import BuildPaths, ensure_built
from ntsmc.cli import main
from ntsmc.fmu import model_identifier

DARWIN = {3: ("x86_64-darwin", "aarch64-darwin"), 2: ("darwin64",)}
MIN_MACOS = (11, 0, 0)  # toolchains/<arch>-darwin.cmake's zig target: the first macOS of Apple silicon


@pytest.fixture(scope="module")
def built() -> BuildPaths:
    paths = ensure_built()
    for name in ("x86_64-darwin", "aarch64-darwin"):
        rec = paths.cross_platforms().get(name, {})
        if not rec.get("built"):
            pytest.skip(f"{name} binaries were not built: {rec.get('reason', 'no record of the cross build')}")
    return paths


def _universal(built: BuildPaths) -> bool:
    """Whether darwin64 holds arm64 beside x86_64 (the build found llvm-lipo)."""
    return built.cross_platforms()["aarch64-darwin"].get("fmi2") == "darwin64"


def _builds(built: BuildPaths, folder: str) -> list[str]:
    """The cross builds whose binaries binaries/<folder> holds, in the file's order."""
    if folder == "darwin64":
        return ["x86_64-darwin", "aarch64-darwin"] if _universal(built) else ["x86_64-darwin"]
    return [folder]


def _fmus(built: BuildPaths) -> list[Path]:
    return sorted(built.fmu_dir.glob("*.fmu"))


def _version(fmu: Path) -> int:
    return 2 if fmu.stem.endswith("_fmi2") else 3


def _identifier(fmu: Path) -> str:
    return model_identifier(fmu)  # the integer-coded twin's binary is the controller's


def _dylib(fmu: Path, folder: str) -> bytes:
    with zipfile.ZipFile(fmu) as z:
        return z.read(f"binaries/{folder}/{_identifier(fmu)}.dylib")


def test_every_fmu_carries_its_versions_darwin_binaries(built: BuildPaths) -> None:
    fmus = _fmus(built)
    assert len(fmus) >= 8  # the two-joint controller and plant and the n-joint controllers, FMI 2 and 3
    for fmu in fmus:
        with zipfile.ZipFile(fmu) as z:
            names = set(z.namelist())
        for folder in DARWIN[_version(fmu)]:
            assert f"binaries/{folder}/{_identifier(fmu)}.dylib" in names, (fmu.name, folder)


def test_every_darwin_binary_is_a_dylib_of_its_cpu_that_needs_only_libsystem_and_exports_the_fmi_api(
    built: BuildPaths,
) -> None:
    checked = 0
    for fmu in _fmus(built):
        v = _version(fmu)
        for folder in DARWIN[v]:
            images = macho_images(_dylib(fmu, folder))
            where = f"{fmu.name} {folder}"
            assert [i.machine for i in images] == [b.split("-")[0] for b in _builds(built, folder)], where
            for image in images:
                _check_image(image, fmu, v, where)
                checked += 1
    assert checked >= 8 * 3


def _check_image(image: MachOImage, fmu: Path, v: int, where: str) -> None:
    assert image.filetype == MH_DYLIB, where
    assert image.install_name == f"@rpath/{_identifier(fmu)}.dylib", where  # not the build path
    assert set(image.libraries) == RUNTIME_LIBRARIES["darwin"], (where, image.libraries)
    assert set(image.exported) == fmi_api(v) | LINKER_EXPORTS["darwin"], (where, image.exported)
    assert image.min_macos == MIN_MACOS, (where, image.min_macos)
    if image.machine == "aarch64":  # arm64 macOS loads signed code only (zig signs ad hoc)
        assert image.signed, where


def test_the_universal_darwin64_binary_is_the_two_builds_unchanged(built: BuildPaths) -> None:
    """lipo only wraps: each architecture of darwin64 is byte for byte that cross build's FMI 2.0 binary."""
    if not _universal(built):
        pytest.skip(str(built.cross_platforms()["aarch64-darwin"].get("note")))
    for fmu in _fmus(built):
        if _version(fmu) != 2:
            continue
        slices = macho_slices(_dylib(fmu, "darwin64"))
        for name, piece in zip(_builds(built, "darwin64"), slices, strict=True):
            out = Path(str(built.cross_platforms()[name]["out"]))
            assert piece == (out / "fmi2" / f"{_identifier(fmu)}.dylib").read_bytes(), (fmu.name, name)


def test_the_mach_o_reader_agrees_with_lief(built: BuildPaths) -> None:
    """ntsmc.binary's Mach-O reading against LIEF's (its own, independent parser) for every darwin binary."""
    lief = pytest.importorskip("lief", reason="LIEF (the test extra) is not installed")
    lief.logging.disable()
    cpu = {lief.MachO.Header.CPU_TYPE.X86_64: "x86_64", lief.MachO.Header.CPU_TYPE.ARM64: "aarch64"}
    for fmu in _fmus(built):
        for folder in DARWIN[_version(fmu)]:
            data = _dylib(fmu, folder)
            images = macho_images(data)
            fat = lief.MachO.parse(list(data))
            assert fat is not None and fat.size == len(images), (fmu.name, folder)
            for k, mine in enumerate(images):
                theirs = fat.at(k)
                assert cpu[theirs.header.cpu_type] == mine.machine
                assert int(theirs.header.file_type.value) == mine.filetype
                exported = sorted(s.name[1:] if s.name.startswith("_") else s.name for s in theirs.exported_symbols)
                assert exported == list(mine.exported), (fmu.name, folder)
                loaded = [
                    c.name
                    for c in theirs.commands
                    if isinstance(c, lief.MachO.DylibCommand) and c.command != lief.MachO.LoadCommand.TYPE.ID_DYLIB
                ]
                assert loaded == list(mine.libraries)
                assert tuple(theirs.build_version.minos) == mine.min_macos
                assert theirs.has_code_signature == mine.signed


def test_the_fmus_with_darwin_binaries_validate(built: BuildPaths) -> None:
    for fmu in _fmus(built):
        assert validate_fmu(str(fmu)) == [], fmu.name


def test_fmu_export_names_the_darwin_platforms(built: BuildPaths, tmp_path: Path) -> None:
    res = CliRunner().invoke(main, ["fmu", "export", str(tmp_path / "out")], env={"COLUMNS": "250"})
    assert res.exit_code == 0, res.output
    lines = [line.strip() for line in res.output.splitlines()]
    fmi3 = "binaries: x86_64-linux, x86_64-windows, aarch64-linux, x86_64-darwin, aarch64-darwin"
    fmi2 = "binaries: linux64, win64, darwin64"
    # controller, plant, the n-joint controller, the integer-coded twin, the two clocked controllers
    assert lines.count(fmi3) == 2 + 1 + 1 + 2
    assert lines.count(fmi2) == 2 + 3 + 1  # controller, plant, the controllers for 1, 3 and 6 joints, the twin
    assert not any("darwin binary" in line for line in lines), res.output  # no "no ... binary: why" for them


# ---- without zig -----------------------------------------------------------------------------


def _configure_without_zig(tmp_path: Path, cross: str) -> subprocess.CompletedProcess[str]:
    """CMake's configure step of fmu_src/ with no zig to be found: what cross.cmake decides."""
    cmake = build._find_cmake()
    path = os.pathsep.join(
        str(Path(p).parent) for p in (cmake, shutil.which("cc") or "/usr/bin/cc", shutil.which("ninja") or cmake)
    )
    if shutil.which("zig", path=path):
        pytest.skip(f"a zig on {path} cannot be hidden from cross.cmake")
    env = dict(os.environ, PATH=path)
    cmd = [cmake, "-S", str(build.SOURCE_DIR), "-B", str(tmp_path / "cmake"), f"-DNTSMC_OUT={tmp_path / 'out'}"]
    cmd += [f"-DNTSMC_CROSS={cross}", "-DNTSMC_ZIG="]
    return subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=300)


def test_without_zig_auto_skips_the_darwin_binaries_and_says_how_to_get_them(tmp_path: Path) -> None:
    proc = _configure_without_zig(tmp_path, "AUTO")
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    record = json.loads((tmp_path / "out" / "ntsmc-platforms.json").read_text())
    for name in ("x86_64-darwin", "aarch64-darwin"):
        assert record[name]["built"] is False
        assert "pip install ziglang" in record[name]["reason"], record[name]
        assert f"ntsmc: {name} binaries skipped: zig was not found" in proc.stdout


def test_without_zig_cross_on_is_a_configure_error_naming_the_platform(tmp_path: Path) -> None:
    proc = _configure_without_zig(tmp_path, "ON")
    assert proc.returncode != 0
    # the first cross platform that cannot be built stops the configure; without zig that may be
    # a Debian toolchain before it, so the darwin message is required only when those are there
    if "x86_64-windows cannot be built" in proc.stderr or "aarch64-linux cannot be built" in proc.stderr:
        pytest.skip("a Debian cross toolchain is missing too, and cross.cmake stops at the first")
    assert "NTSMC_CROSS=ON but x86_64-darwin cannot be built: zig was not found" in proc.stderr, proc.stderr[-2000:]


# ---- rebuilding on a Mac -------------------------------------------------------------------

REBUILD_FLAGS = ["-std=c99", "-O2", "-dynamiclib", "-fvisibility=hidden"]  # the Mac command of docs/fmus.md
REBUILD_CASES = [(m, v) for m in ("controller", "plant") for v in (3, 2)]


@pytest.mark.parametrize("model,v", REBUILD_CASES, ids=[f"{m}-fmi{v}" for m, v in REBUILD_CASES])
def test_the_readmes_mac_rebuild_from_sources_makes_a_dylib_exporting_the_fmi_api(
    built: BuildPaths, model: str, v: int, tmp_path: Path
) -> None:
    """The command of docs/fmus.md for a Mac user, from the FMU's sources/ and the FMI headers alone, with zig's
    cc standing in for Apple's (FMI 3.0 for arm64, FMI 2.0 for x86_64)."""
    from fmpy import read_model_description

    zig = build.find_zig()
    assert zig is not None  # the darwin binaries were built (the fixture), so zig is there
    fmu = built.fmu_dir / f"ntsmc_{model}_fmi{v}.fmu"
    with zipfile.ZipFile(fmu) as z:
        z.extractall(tmp_path)
    (conf,) = read_model_description(str(fmu)).buildConfigurations
    files = [f for fs in conf.sourceFileSets for f in fs.sourceFiles]
    target = "aarch64-macos.11.0" if v == 3 else "x86_64-macos.11.0"
    cache = str(built.out_dir.parent / "cmake" / "zig-cache")  # the build's: the libSystem stubs are compiled
    env = dict(os.environ, ZIG_GLOBAL_CACHE_DIR=cache, ZIG_LOCAL_CACHE_DIR=cache)
    out = tmp_path / f"ntsmc_{model}.dylib"
    cmd = [
        str(zig),
        "cc",
        "-target",
        target,
        *REBUILD_FLAGS,
        f"-DFMI_VERSION={v}",
        "-I.",
        f"-I{build.fmi_include_dir()}",
    ]
    proc = subprocess.run(
        [*cmd, *files, "-o", str(out)], cwd=tmp_path / "sources", capture_output=True, text=True, env=env
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    (image,) = macho_images(out.read_bytes())
    assert image.machine == target.split("-")[0]
    assert set(image.exported) == fmi_api(v) | LINKER_EXPORTS["darwin"]
    assert set(image.libraries) == RUNTIME_LIBRARIES["darwin"]
