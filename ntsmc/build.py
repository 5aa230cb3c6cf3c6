"""Build the native parts of ntsmc from fmu_src/: the C core's shared library
(used by `ntsmc.native` through ctypes), its smoke test, the C test drivers
and the FMUs, with their binaries cross-built for x86_64-windows,
aarch64-linux, x86_64-darwin and aarch64-darwin when those toolchains are
installed (fmu_src/cross.cmake; the macOS ones with zig's C compiler from the
``ziglang`` wheel, which this module hands to CMake as NTSMC_ZIG).

`ensure_built()` runs CMake (with Ninja when available, else Make), but only
when an output is missing or a file under fmu_src/ changed: a hash of every
source file, the generator and the cross compilers found is stored in
``ntsmc-build.json`` after a successful build. A file lock in the build
directory makes concurrent callers (pytest-xdist workers, two shells) wait for
one build instead of racing.

Where: in a checkout (fmu_src/ beside pyproject.toml; also its editable
install) the sources are the checkout's and the build goes to ``build/`` beside
them. An installed wheel carries its build: the core library, the FMUs and the
record of the cross platforms in ``ntsmc/_prebuilt`` (CMakeLists.txt installs
them there), which `ensure_built` returns without building anything
(`prebuilt`; the FMUs, which ``ntsmc report`` certifies, as a copy in the
per-user cache below). Only an installed package without them, or ``--force``,
builds the package data ``ntsmc/_fmu_src`` (which may be read-only) into a
per-user cache, ``$NTSMC_BUILD_DIR`` or ``$XDG_CACHE_HOME/ntsmc/<version>`` (default
``~/.cache/ntsmc/<version>``; Windows: ``%LOCALAPPDATA%/ntsmc/<version>``),
the lock with it.

A build says on stderr what it builds, from where into where, and how far it
got; the time it took is counted in `build_seconds`, which a command's rates
leave out (ntsmc.cli.options.Progress).

``NTSMC_CROSS`` = AUTO (default), ON (a missing cross toolchain is an error)
or OFF (host binaries only) is passed to CMake.

    python -m ntsmc.build [--force]
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import shutil
import subprocess
import sys
import time
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Iterator

from ntsmc import __version__
from ntsmc.errors import BuildError

PACKAGE_DIR = Path(__file__).resolve().parent
REPO_ROOT = PACKAGE_DIR.parent
PACKAGED_SOURCE_DIR = PACKAGE_DIR / "_fmu_src"  # the copy a wheel ships (CMakeLists.txt installs it)
PREBUILT_DIR = PACKAGE_DIR / "_prebuilt"  # a wheel's native build (CMakeLists.txt installs it)
# the committed benchmark records: benchmarks/results/ in a checkout, the copy a wheel ships when installed
BENCHMARK_RECORDS = (
    REPO_ROOT / "benchmarks" / "results"
    if (REPO_ROOT / "benchmarks" / "results").is_dir()
    else PACKAGE_DIR / "_records" / "benchmarks"
)


def _in_checkout() -> bool:
    return (REPO_ROOT / "fmu_src" / "CMakeLists.txt").is_file() and (REPO_ROOT / "pyproject.toml").is_file()


def _package_version() -> str:

    return __version__


def user_cache_dir() -> Path:
    """The per-user build directory of an installed ntsmc (see the module docstring)."""
    explicit = os.environ.get("NTSMC_BUILD_DIR")
    if explicit:
        return Path(explicit)
    if sys.platform == "win32":
        base = Path(os.environ.get("LOCALAPPDATA") or Path.home() / "AppData" / "Local")
    else:
        xdg = os.environ.get("XDG_CACHE_HOME")
        base = Path(xdg) if xdg and Path(xdg).is_absolute() else Path.home() / ".cache"
    return base / "ntsmc" / _package_version()


SOURCE_DIR = REPO_ROOT / "fmu_src" if _in_checkout() else PACKAGED_SOURCE_DIR
BUILD_DIR = REPO_ROOT / "build" if _in_checkout() else user_cache_dir()

_STAMP = "ntsmc-build.json"
_PREBUILT_STAMP = "ntsmc-prebuilt.json"  # which of the wheel's FMUs the cache holds copies of
_LOCK = ".ntsmc-build.lock"
_PLATFORMS = "ntsmc-platforms.json"  # written by fmu_src/cross.cmake
# Bumped when the way this module drives CMake changes, so old build trees are redone.
_DRIVER_VERSION = "2"
# the cross compilers fmu_src/cross.cmake looks for: installing one makes the next call rebuild
_CROSS_COMPILERS = ("x86_64-w64-mingw32-gcc-win32", "x86_64-w64-mingw32-gcc", "aarch64-linux-gnu-gcc")
_TAIL_LINES = 60  # enough of the compiler output to show the first error and its context
_BUILD_SECONDS = [0.0]  # wall time this process spent in native builds (build_seconds)


@dataclass(frozen=True)
class BuildPaths:
    """Where the native build put its outputs.

    out_dir: the shared core library and the smoke test; core_lib: the shared
    library loaded by `ntsmc.native`; fmu_dir: the packed .fmu files.
    rebuilt: whether this call ran the build (False when it was up to date).
    """

    out_dir: Path
    core_lib: Path
    fmu_dir: Path
    rebuilt: bool = False

    @property
    def tests_dir(self) -> Path:
        """The host's C test drivers (fmu_src/tests/): ntsmc_fmi_loop, ntsmc_alloc_probe."""
        return self.out_dir / "tests"

    def cross_platforms(self) -> dict[str, dict[str, object]]:
        """Per cross platform (x86_64-windows, aarch64-linux, x86_64-darwin, aarch64-darwin): built (bool)
        and, if not, the reason;
        if built, its binaries' directory ``out`` (fmi2/, fmi3/, tests/; not in a wheel's prebuilt record, whose
        build tree is gone). Empty when not recorded."""
        try:
            data = json.loads((self.out_dir / _PLATFORMS).read_text())
        except (OSError, ValueError):
            return {}
        if not isinstance(data, dict):
            return {}
        if self.out_dir == PREBUILT_DIR:
            data = {k: {f: v for f, v in rec.items() if f != "out"} for k, rec in data.items() if isinstance(rec, dict)}
        return data


def build_seconds() -> float:
    """Wall-clock seconds this process has spent building the native parts (0 when nothing was built):
    a command's rates subtract what it grew by while they were measured."""
    return _BUILD_SECONDS[0]


def prebuilt() -> BuildPaths | None:
    """The native build an installed wheel carries (``ntsmc/_prebuilt``), or None: in a checkout, whose
    build/ is kept up to date from fmu_src/ instead, and in a package installed without it.

    The core library is loaded where it is installed; the FMUs are used from a copy in the per-user cache
    (`_prebuilt_fmus`), as `ntsmc report` writes its certificate into them."""
    core_lib = PREBUILT_DIR / _lib_name()
    if _in_checkout() or not core_lib.is_file():
        return None
    return BuildPaths(PREBUILT_DIR, core_lib, _prebuilt_fmus(BUILD_DIR), rebuilt=False)


def _prebuilt_fmus(cache: Path) -> Path:
    """``<cache>/fmus``: the wheel's FMUs, copied there once (again when the installed ones change, by size and
    time), since nothing is written where ntsmc is installed (the location may be read-only)."""
    src = PREBUILT_DIR / "fmus"
    dest = cache / "fmus"
    want = {p.name: [p.stat().st_size, p.stat().st_mtime_ns] for p in sorted(src.glob("*.fmu"))}
    stamp = cache / _PREBUILT_STAMP

    def current() -> bool:
        try:
            return json.loads(stamp.read_text()) == want and all((dest / name).is_file() for name in want)
        except (OSError, ValueError):
            return False

    if current():
        return dest
    with _locked(cache / _LOCK):
        if not current():  # another process may have copied them while this one waited
            dest.mkdir(parents=True, exist_ok=True)
            for name in want:
                tmp = dest / f".{name}.tmp"
                shutil.copyfile(src / name, tmp)
                os.replace(tmp, dest / name)
            tmp = stamp.with_suffix(".tmp")
            tmp.write_text(json.dumps(want, indent=1))
            os.replace(tmp, stamp)
    return dest


def _lib_name() -> str:
    if sys.platform == "win32":
        return "ntsmc_core.dll"
    if sys.platform == "darwin":
        return "libntsmc_core.dylib"
    return "libntsmc_core.so"


def fmi_include_dir() -> Path:
    """The vendored FMI 2.0/3.0 headers (fmu_src/include/, the standard's own, with their license)."""
    return SOURCE_DIR / "include"


def _cross_setting() -> str:
    value = os.environ.get("NTSMC_CROSS", "AUTO").upper()
    if value not in ("AUTO", "ON", "OFF"):
        raise BuildError(f"NTSMC_CROSS must be AUTO, ON or OFF; got {value!r}")
    return value


def _find_cmake() -> str:
    found = shutil.which("cmake")
    if found:
        return found
    try:  # the PyPI wheel (a dependency of fmpy)
        import cmake  # deferred: the cmake wheel is slow to import

        candidate = Path(cmake.CMAKE_BIN_DIR) / ("cmake.exe" if sys.platform == "win32" else "cmake")
        if candidate.is_file():
            return str(candidate)
    except (ImportError, AttributeError):
        pass
    raise BuildError(
        "cmake was not found: install it (Debian: apt-get install cmake; or pip install cmake) "
        "and run `python -m ntsmc.build` again"
    )


def find_zig() -> Path | None:
    """zig of the ``ziglang`` wheel (its C compiler cross-builds the macOS binaries), or zig on PATH, or None."""
    try:
        import ziglang  # deferred: the zig wheel is slow to import

        cand = Path(ziglang.__file__).resolve().parent / ("zig.exe" if sys.platform == "win32" else "zig")
        if cand.is_file():
            return cand
    except ImportError:
        pass
    found = shutil.which("zig")
    return Path(found) if found else None


def _find_lipo() -> str | None:
    """LLVM's llvm-lipo, where fmu_src/cross.cmake looks for it (it makes FMI 2.0 darwin64 universal)."""
    found = shutil.which("llvm-lipo")
    if found:
        return found
    candidates = sorted(Path("/usr/lib").glob("llvm-*/bin/llvm-lipo"))
    return str(candidates[-1]) if candidates else None


def _zig_version(zig: Path | None) -> str:
    """For the build's hash: the size and modification time of the zig executable ("" for none), which a new
    ziglang wheel or another zig changes; a stat, where the wheel's version would cost every command the import
    of importlib.metadata (tens of ms)."""
    if zig is None:
        return ""
    try:
        st = zig.stat()
    except OSError:
        return "zig not readable"
    return f"{st.st_size}:{st.st_mtime_ns}"


def _find_generator() -> tuple[str, str | None]:
    """(CMake generator name, path of its make program or None for CMake's default lookup)."""
    ninja = shutil.which("ninja")
    if ninja is None:
        try:
            import ninja as ninja_pkg  # deferred: the ninja wheel is slow to import

            cand = Path(ninja_pkg.BIN_DIR) / ("ninja.exe" if sys.platform == "win32" else "ninja")
            ninja = str(cand) if cand.is_file() else None
        except (ImportError, AttributeError):
            ninja = None
    if ninja:
        return "Ninja", ninja
    make = shutil.which("make") or shutil.which("gmake")
    if make:
        return "Unix Makefiles", make
    if sys.platform == "win32":
        return "NMake Makefiles", None
    raise BuildError("neither ninja nor make was found: install one (Debian: apt-get install ninja-build make)")


def _check_compiler() -> None:
    if sys.platform == "win32" or os.environ.get("CC"):
        return  # CMake finds MSVC itself; an explicit CC is the user's choice
    if not any(shutil.which(c) for c in ("cc", "gcc", "clang")):
        raise BuildError("no C compiler was found (cc, gcc or clang): install one (Debian: apt-get install gcc)")


def source_hash(source_dir: Path, *extra: str) -> str:
    """SHA-256 over the relative path and content of every file under source_dir, plus extra strings."""
    h = hashlib.sha256()
    for path in sorted(p for p in source_dir.rglob("*") if p.is_file()):
        rel = path.relative_to(source_dir)
        if any(part.startswith(".") or part == "__pycache__" for part in rel.parts):
            continue
        h.update(rel.as_posix().encode())
        h.update(b"\0")
        h.update(path.read_bytes())
        h.update(b"\0")
    for item in extra:
        h.update(item.encode())
        h.update(b"\0")
    return h.hexdigest()


@contextmanager
def _locked(path: Path) -> Iterator[None]:
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "a+b") as fh:
        if sys.platform == "win32":
            import msvcrt  # platform-specific: only where it exists

            fh.seek(0)
            while True:
                try:
                    msvcrt.locking(fh.fileno(), msvcrt.LK_LOCK, 1)
                    break
                except OSError:
                    continue
            try:
                yield
            finally:
                fh.seek(0)
                msvcrt.locking(fh.fileno(), msvcrt.LK_UNLCK, 1)
        else:
            import fcntl  # platform-specific: only where it exists

            fcntl.flock(fh.fileno(), fcntl.LOCK_EX)
            try:
                yield
            finally:
                fcntl.flock(fh.fileno(), fcntl.LOCK_UN)


_STEP = re.compile(r"^\[(\d+)/(\d+)\]")  # Ninja's "[3/80] Building C object ..."; Make's "[ 4%] ..." is not


def _run(cmd: list[str], cwd: Path, progress: str | None = None) -> str:
    """Run one CMake step; with `progress`, report on stderr each tenth of the build steps Ninja counts
    ("ntsmc: <progress> 30 % (24/80)"), so that a build at first use is seen to advance."""
    lines: list[str] = []
    shown, total = -1, None  # the outer build's step count: the cross builds' own steps, echoed as they finish, differ
    try:
        with subprocess.Popen(
            cmd, cwd=cwd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, errors="replace"
        ) as proc:
            assert proc.stdout is not None
            for line in proc.stdout:
                lines.append(line.rstrip("\n"))
                step = _STEP.match(line) if progress else None
                if step and int(step[2]) > 0 and total in (None, step[2]):
                    total = step[2]
                    tenth = 10 * int(step[1]) // int(step[2])
                    if tenth > shown:
                        shown = tenth
                        print(f"ntsmc: {progress} {10 * tenth} % ({step[1]}/{step[2]})", file=sys.stderr, flush=True)
    except OSError as exc:
        raise BuildError(f"could not run {cmd[0]}: {exc}") from exc
    if proc.returncode != 0:
        tail = "\n".join(lines[-_TAIL_LINES:])
        raise BuildError(f"native build failed: `{' '.join(cmd)}` exited with {proc.returncode}:\n{tail}")
    return "\n".join(lines)


def _read_stamp(build_dir: Path) -> dict[str, object]:
    try:
        data = json.loads((build_dir / _STAMP).read_text())
    except (OSError, ValueError):
        return {}
    return data if isinstance(data, dict) else {}


def _up_to_date(stamp: dict[str, object], digest: str, out_dir: Path, core_lib: Path) -> bool:
    if stamp.get("hash") != digest or not core_lib.is_file():
        return False
    outputs = stamp.get("outputs")
    if not isinstance(outputs, list):
        return False
    return all((out_dir / str(rel)).is_file() for rel in outputs)


def _cached_generator(cmake_dir: Path) -> str | None:
    try:
        for line in (cmake_dir / "CMakeCache.txt").read_text().splitlines():
            if line.startswith("CMAKE_GENERATOR:INTERNAL="):
                return line.split("=", 1)[1]
    except OSError:
        return None
    return None


def ensure_built(force: bool = False, *, source_dir: Path | None = None, build_dir: Path | None = None) -> BuildPaths:
    """Build fmu_src/ into build/ if anything is missing or changed; return the output paths.

    force: rebuild even when up to date. source_dir/build_dir default to the
    repository's fmu_src/ and build/ (tests pass a copy); in an installed wheel, to its
    prebuilt artefacts, which are returned as they are unless `force`. Raises BuildError.
    """
    if source_dir is None and build_dir is None and not force:
        shipped = prebuilt()
        if shipped is not None:  # NTSMC_CROSS is a build's setting, and nothing is built
            return shipped
    t0 = time.monotonic()
    try:
        return _build(force, source_dir, build_dir)
    finally:
        _BUILD_SECONDS[0] += time.monotonic() - t0


def _build(force: bool, source_dir: Path | None, build_dir: Path | None) -> BuildPaths:
    src = Path(source_dir) if source_dir is not None else SOURCE_DIR
    bld = Path(build_dir) if build_dir is not None else BUILD_DIR
    if not (src / "CMakeLists.txt").is_file():
        raise BuildError(f"no CMakeLists.txt in {src}: ntsmc's native sources (fmu_src/) are missing")
    out_dir = bld / "out"
    fmu_dir = out_dir / "fmus"
    core_lib = out_dir / _lib_name()
    cross = _cross_setting()
    with _locked(bld / _LOCK):
        cmake = _find_cmake()
        generator, make_program = _find_generator()
        zig = find_zig()
        compilers = [f"{c}={shutil.which(c) or ''}" for c in _CROSS_COMPILERS]
        compilers.append(f"zig={zig or ''}:{_zig_version(zig)}")
        compilers.append(f"lipo={_find_lipo() or ''}")
        # ON builds what AUTO builds when every toolchain is there (and fails otherwise, below)
        digest = source_hash(
            src, _DRIVER_VERSION, generator, "OFF" if cross == "OFF" else "AUTO", _package_version(), *compilers
        )
        if not force and _up_to_date(_read_stamp(bld), digest, out_dir, core_lib):
            return _require_cross(BuildPaths(out_dir, core_lib, fmu_dir, rebuilt=False), cross)
        _check_compiler()
        print(
            f"ntsmc: building the C core and the FMUs (cross platforms: NTSMC_CROSS={cross}) from {src} "
            f"into {out_dir}; once, then only when a source changes (a few minutes)",
            file=sys.stderr,
            flush=True,
        )
        stamp_path = bld / _STAMP
        stamp_path.unlink(missing_ok=True)
        cmake_dir = bld / "cmake"
        cached = _cached_generator(cmake_dir)
        if cached is not None and cached != generator:
            shutil.rmtree(cmake_dir)  # CMake refuses to switch generators in one tree
        configure = [
            cmake,
            "-S",
            str(src),
            "-B",
            str(cmake_dir),
            "-G",
            generator,
            "-DCMAKE_BUILD_TYPE=Release",
            f"-DNTSMC_OUT={out_dir}",
            f"-DNTSMC_FMU_DIR={fmu_dir}",
            f"-DFMI_INCLUDE_DIR={src / 'include'}",
            f"-DNTSMC_FMU_VERSION={_package_version()}",
            f"-DNTSMC_CROSS={cross}",
        ]
        if make_program:
            configure.append(f"-DCMAKE_MAKE_PROGRAM={make_program}")
        # "" too: a zig found by an earlier configure must not stay in CMake's cache once it is gone
        configure.append(f"-DNTSMC_ZIG={zig or ''}")
        _run(configure, bld)
        # two jobs at most: the machine is shared, and the build is small
        _run([cmake, "--build", str(cmake_dir), "--parallel", "2"], bld, progress="native build")
        if not core_lib.is_file():
            raise BuildError(f"the build finished but {core_lib} is missing")
        outputs = sorted(p.relative_to(out_dir).as_posix() for p in out_dir.rglob("*") if p.is_file())
        tmp = stamp_path.with_suffix(".tmp")
        tmp.write_text(json.dumps({"hash": digest, "outputs": outputs}, indent=1))
        os.replace(tmp, stamp_path)
        print(f"ntsmc: native build done: {out_dir}", file=sys.stderr, flush=True)
        return _require_cross(BuildPaths(out_dir, core_lib, fmu_dir, rebuilt=True), cross)


def _require_cross(paths: BuildPaths, cross: str) -> BuildPaths:
    """With NTSMC_CROSS=ON every cross platform must have been built."""
    if cross == "ON":
        missing = {k: v.get("reason") for k, v in paths.cross_platforms().items() if not v.get("built")}
        if missing:
            raise BuildError("NTSMC_CROSS=ON but " + "; ".join(f"{k} was not built: {v}" for k, v in missing.items()))
    return paths


def main(argv: list[str] | None = None) -> int:
    """`python -m ntsmc.build [--force]`: build when needed and say what was built."""
    import argparse  # here: the library's users (every native run) do not load the argument parser

    ap = argparse.ArgumentParser(prog="python -m ntsmc.build", description=__doc__.split("\n\n")[0])
    ap.add_argument(
        "--force",
        action="store_true",
        help="rebuild even when the outputs are up to date (an installed wheel: into the per-user cache, "
        "while ntsmc keeps loading the wheel's prebuilt parts)",
    )
    args = ap.parse_args(argv)
    try:
        paths = ensure_built(force=args.force)
    except BuildError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    skipped = "; ".join(
        f"{name} skipped: {rec.get('reason')}" for name, rec in paths.cross_platforms().items() if not rec.get("built")
    )
    if paths.out_dir == PREBUILT_DIR:
        where = f"ntsmc native build: prebuilt in the installed package ({paths.out_dir}; FMUs from {paths.fmu_dir})"
        print(where + (f"; {skipped}" if skipped else ""))
        return 0
    if not paths.rebuilt:
        print(f"ntsmc native build up to date ({paths.out_dir})" + (f"; {skipped}" if skipped else ""))
        return 0
    print(f"ntsmc native build in {paths.out_dir}:")
    print(f"  core library  {paths.core_lib}")
    fmus = sorted(paths.fmu_dir.glob("*.fmu")) if paths.fmu_dir.is_dir() else []
    for fmu in fmus:
        print(f"  FMU           {fmu}")
    if not fmus:
        print("  FMUs          none (fmu_src/fmus.cmake not present or builds none)")
    for name, rec in paths.cross_platforms().items():
        state = "cross-built" if rec.get("built") else f"skipped: {rec.get('reason')}"
        print(f"  {name:<15} {state}" + (f"; {rec['note']}" if rec.get("note") else ""))
    return 0


if __name__ == "__main__":
    sys.exit(main())
