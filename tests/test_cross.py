"""Every binary an FMU carries: what it exports and needs, and that it runs the closed loop.

The FMUs carry x86_64-linux, x86_64-windows, aarch64-linux, x86_64-darwin and aarch64-darwin
binaries (FMI 3.0; FMI 2.0: linux64, win64 and darwin64), all but the first cross-built by
fmu_src/cross.cmake when their toolchain is installed. For each binary: it exports exactly the FMI
API of its version (macOS: plus the two symbols zig's linker adds, ntsmc.binary.LINKER_EXPORTS),
and it needs nothing beyond the platform's C runtime (Linux: libc, libm, glibc <= 2.17; Windows:
KERNEL32 and msvcrt, no libgcc or libwinpthread DLL; macOS: libSystem). The macOS binaries are
checked structurally only, here and in tests/test_darwin.py: no emulator runs them. The C
closed-loop driver (fmu_src/tests/fmi_loop.c), cross-built with the binaries, runs the controller
and plant binaries of the Windows and aarch64 Linux platforms for 10 s at Ts = 1e-4 for every law,
under wine (Windows) and qemu-user (aarch64), and the trajectory is compared with the x86_64
Linux run.

Tolerance: the platforms' libm differ in the last bits (mingw-w64 brings its own pow, exp, sin
and cos), and a sliding-mode loop can amplify such differences. How far is measured, not
guessed: the host loop is run again with every pow/exp/log/sin/cos/sincos result moved by one ulp
(fmu_src/tests/ulp_shim.c, LD_PRELOAD), and the cross run must agree with the host run within
max(1e-9 rad, 10 x that one-ulp spread) in q over the whole 10 s. The factor 10 allows a libm
that is off by a few ulps in several functions; 1e-9 rad is the floor where the loop does not
amplify. Measured one-ulp spreads (FMI 3): 0 for ntsmc-sat and ntsmc-smooth (the boundary layer
contracts them), 2.6e-7 rad for ST-NTSMC, 1.2e-6 for C-TSMC and 2.4e-5 for ntsmc-sign, whose
discontinuous sign(s) turns a flipped sign into a different chattering sequence.

A platform whose toolchain or emulator is not installed is skipped with the reason and the
Debian package to install (`./run` installs them when run as root with apt).
"""

from __future__ import annotations

import os
import shutil
import subprocess
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description

from ntsmc.binary import (
    GLIBC_FLOOR,
    LINKER_EXPORTS,
    MACHINE,
    PLATFORMS,
    RUNTIME_LIBRARIES,
    fmi_api,
    folder_system,
    platform_binary,
)
from ntsmc.build import BuildPaths, ensure_built

T, TS, EVERY = 10.0, 1e-4, 100  # the paper's experiment; every 100th step (1001 rows per law) is compared
LAWS = {0: "st-ntsmc", 1: "ntsmc-sign", 2: "ntsmc-sat", 3: "ntsmc-smooth", 4: "c-tsmc"}
FLOOR_RAD = 1e-9  # agreement where the loop does not amplify ulp-level differences
ULP_FACTOR = 10.0  # a libm a few ulps off, in several functions, vs the measured one-ulp spread
CROSS = {
    "x86_64-windows": ("x86_64-windows", "win64"),
    "aarch64-linux": ("aarch64-linux", ""),
    "x86_64-darwin": ("x86_64-darwin", "darwin64"),
    "aarch64-darwin": ("aarch64-darwin", ""),
}
BINARY_CASES = [(m, v, folder) for m in ("controller", "plant") for v in (2, 3) for folder in PLATFORMS[v]]
LOOP_CASES = [("x86_64-windows", 3), ("x86_64-windows", 2), ("aarch64-linux", 3)]


@pytest.fixture(scope="module")
def built() -> BuildPaths:
    return ensure_built()


def _cross_name(folder: str) -> str | None:
    return next((name for name, folders in CROSS.items() if folder in folders), None)


def _require_cross(built: BuildPaths, folder: str) -> dict[str, object]:
    name = _cross_name(folder)
    if name is None:
        return {}
    rec = built.cross_platforms().get(name, {})
    if not rec.get("built"):
        pytest.skip(f"{name} binaries were not built: {rec.get('reason', 'no record of the cross build')}")
    return rec


def _fmu(built: BuildPaths, model: str, v: int) -> Path:
    return built.fmu_dir / f"ntsmc_{model}_fmi{v}.fmu"


# ---- what each binary exports and needs ------------------------------------------------


@pytest.mark.parametrize("model,v,folder", BINARY_CASES, ids=[f"{m}-fmi{v}-{f}" for m, v, f in BINARY_CASES])
def test_binary_exports_only_the_fmi_api_and_needs_only_the_c_runtime(
    built: BuildPaths, model: str, v: int, folder: str
) -> None:
    _require_cross(built, folder)
    b = platform_binary(_fmu(built, model, v), folder, f"ntsmc_{model}")
    arm = built.cross_platforms().get("aarch64-darwin", {})
    if folder == "darwin64" and not (arm.get("built") and arm.get("fmi2") == "darwin64"):
        assert b.machine == "x86_64"  # built without llvm-lipo: x86_64 only, as the record notes
    else:
        assert b.machine == MACHINE[folder]
    system = folder_system(folder)
    assert set(b.exported) == fmi_api(v) | LINKER_EXPORTS[system]
    assert {lib.lower() for lib in b.libraries} <= {lib.lower() for lib in RUNTIME_LIBRARIES[system]}, b.libraries
    assert b.libraries, "a binary that loads no C runtime at all is not one the platform's loader made"
    assert not b.other_versions, b.other_versions  # e.g. GCC_*: libgcc is linked in
    if system == "linux":
        assert b.glibc_versions and max(b.glibc_versions) <= GLIBC_FLOOR, b.glibc_versions


@pytest.mark.parametrize("v", (2, 3))
def test_pe_reader_agrees_with_objdump(built: BuildPaths, v: int, tmp_path: Path) -> None:
    """ntsmc.binary's PE export/import reader against binutils' own reading of the same DLL."""
    _require_cross(built, "x86_64-windows")
    objdump = shutil.which("x86_64-w64-mingw32-objdump")
    if objdump is None:
        pytest.skip("x86_64-w64-mingw32-objdump is not installed (Debian: apt-get install binutils-mingw-w64-x86-64)")
    folder = "x86_64-windows" if v == 3 else "win64"
    fmu = _fmu(built, "controller", v)
    b = platform_binary(fmu, folder, "ntsmc_controller")
    with zipfile.ZipFile(fmu) as z:
        z.extract(b.path, tmp_path)
    text = subprocess.run([objdump, "-p", str(tmp_path / b.path)], capture_output=True, text=True, check=True).stdout
    dlls = [line.split(":", 1)[1].strip() for line in text.splitlines() if "DLL Name:" in line]
    table = text[text.index("[Ordinal/Name Pointer] Table") :].split("\n\n")[0].splitlines()[1:]
    names = [line.split()[-1] for line in table if line.strip()]
    assert dlls == list(b.libraries)
    assert sorted(names) == list(b.exported)


# ---- running every binary ----------------------------------------------------------------


def _vr(md: object, name: str) -> int:
    return next(int(x.valueReference) for x in md.modelVariables if x.name == name)


def _loop_args(built: BuildPaths, v: int, folder: str, dest: Path, suffix: str) -> list[str]:
    """The driver's arguments for the FMI v FMUs' folder binaries, extracted into dest."""
    args = [str(v)]
    mds = {}
    for model in ("controller", "plant"):
        fmu = _fmu(built, model, v)
        md = read_model_description(str(fmu))
        mds[model] = md
        inner = f"binaries/{folder}/ntsmc_{model}{suffix}"
        with zipfile.ZipFile(fmu) as z:
            (dest / f"ntsmc_{model}{suffix}").write_bytes(z.read(inner))
        args += [f"ntsmc_{model}{suffix}", md.guid if v == 2 else md.instantiationToken]
    c, p = mds["controller"], mds["plant"]
    state = ["q[1]", "q[2]", "qdot[1]", "qdot[2]"]
    args += [
        str(_vr(c, "law")),
        ",".join(str(_vr(c, n)) for n in state),
        f"{_vr(c, 'tau[1]')},{_vr(c, 'tau[2]')}",
        f"{_vr(p, 'tau[1]')},{_vr(p, 'tau[2]')}",
        ",".join(str(_vr(p, n)) for n in state),
        repr(T),
        repr(TS),
        str(EVERY),
        ",".join(map(str, LAWS)),
    ]
    args[1], args[3] = f"./{args[1]}", f"./{args[3]}"  # dlopen: a path, not a library name
    return args


def _table(out: str) -> np.ndarray:
    rows = np.array([[float(x) for x in line.split()] for line in out.splitlines() if line.strip()])
    assert rows.shape == (len(LAWS) * (int(round(T / TS)) // EVERY + 1), 8), rows.shape
    return rows


def _run(cmd: list[str], cwd: Path, env: dict[str, str] | None = None) -> np.ndarray:
    proc = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True, env=env, timeout=600)
    assert proc.returncode == 0, f"$ {' '.join(cmd)}\n{proc.stdout[-2000:]}\n{proc.stderr[-4000:]}"
    return _table(proc.stdout)


def _host_loop(built: BuildPaths, v: int, work: Path, preload: Path | None = None) -> np.ndarray:
    work.mkdir(parents=True, exist_ok=True)
    args = _loop_args(built, v, "x86_64-linux" if v == 3 else "linux64", work, ".so")
    env = dict(os.environ, LD_PRELOAD=str(preload)) if preload else None
    return _run([str(built.tests_dir / "ntsmc_fmi_loop"), *args], work, env)


@pytest.fixture(scope="module")
def host_runs(built: BuildPaths, tmp_path_factory: pytest.TempPathFactory) -> dict[int, tuple[np.ndarray, np.ndarray]]:
    """Per FMI version: (the x86_64 Linux loop, the same loop with libm moved by one ulp)."""
    shim = built.tests_dir / "libntsmc_ulp_shim.so"
    runs = {}
    for v in (2, 3):
        base = tmp_path_factory.mktemp(f"host{v}")
        runs[v] = (_host_loop(built, v, base / "plain"), _host_loop(built, v, base / "ulp", shim))
    return runs


def _tolerances(plain: np.ndarray, ulp: np.ndarray) -> dict[int, float]:
    spread = {law: float(np.abs(plain[plain[:, 0] == law, 2:4] - ulp[ulp[:, 0] == law, 2:4]).max()) for law in LAWS}
    return {law: max(FLOOR_RAD, ULP_FACTOR * s) for law, s in spread.items()}


def test_host_driver_reproduces_the_python_cosimulation(host_runs: dict) -> None:
    """The C driver couples the FMUs as ntsmc.fmu.cosimulate does: the same q, bit for bit."""
    from ntsmc import fmu as nfmu
    from ntsmc.scenarios import paper_scenario

    plain = host_runs[3][0]
    for law in (0, 4):
        ref = nfmu.cosimulate(LAWS[law], 3, paper_scenario())
        rows = plain[plain[:, 0] == law]
        np.testing.assert_array_equal(rows[:, 2:4], ref.q[rows[:, 1].astype(int)])


def test_one_ulp_of_libm_moves_the_loop_measurably(host_runs: dict) -> None:
    """The shim is in effect (the loop changes), and the laws with continuous switching (sat, smooth)
    contract a one-ulp change of libm: their q stays within the 1e-9 rad floor over 10 s."""
    plain, ulp = host_runs[3]
    assert not np.array_equal(plain, ulp)
    tol = _tolerances(plain, ulp)
    assert tol[2] == tol[3] == FLOOR_RAD, tol


def _wine() -> str:
    for cand in ("wine64", "wine"):
        if shutil.which(cand):
            return str(shutil.which(cand))
    if Path("/usr/lib/wine/wine64").is_file():  # Debian's wine64 package without the `wine` wrapper
        return "/usr/lib/wine/wine64"
    pytest.skip("wine is not installed (Debian: apt-get install wine64)")


def _qemu() -> tuple[str, str]:
    qemu = shutil.which("qemu-aarch64") or shutil.which("qemu-aarch64-static")
    if qemu is None:
        pytest.skip("qemu-user is not installed (Debian: apt-get install qemu-user)")
    sysroot = "/usr/aarch64-linux-gnu"
    if not Path(sysroot, "lib", "ld-linux-aarch64.so.1").exists():
        pytest.skip(f"the aarch64 C library is not in {sysroot} (Debian: apt-get install libc6-dev-arm64-cross)")
    return qemu, sysroot


@pytest.mark.parametrize("name,v", LOOP_CASES, ids=[f"{n}-fmi{v}" for n, v in LOOP_CASES])
def test_closed_loop_under_emulation_matches_x86_64_linux(
    built: BuildPaths, host_runs: dict, name: str, v: int, tmp_path: Path
) -> None:
    rec = _require_cross(built, CROSS[name][0])
    folder = CROSS[name][0] if v == 3 else CROSS[name][1]
    out = Path(str(rec["out"]))
    if name == "x86_64-windows":
        wine = _wine()
        shutil.copy(out / "tests" / "ntsmc_fmi_loop.exe", tmp_path)
        args = _loop_args(built, v, folder, tmp_path, ".dll")
        # created once (about 6 s), then reused; outside the checkout: its dosdevices/z: links to /
        prefix = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "ntsmc" / "wine-prefix"
        prefix.parent.mkdir(parents=True, exist_ok=True)
        env = dict(os.environ, WINEPREFIX=str(prefix), WINEDEBUG="-all", WINEDLLOVERRIDES="mscoree,mshtml=")
        rows = _run([wine, "ntsmc_fmi_loop.exe", *args], tmp_path, env)
    else:
        qemu, sysroot = _qemu()
        args = _loop_args(built, v, folder, tmp_path, ".so")
        rows = _run([qemu, "-L", sysroot, str(out / "tests" / "ntsmc_fmi_loop"), *args], tmp_path)
    plain, ulp = host_runs[v]
    tol = _tolerances(plain, ulp)
    np.testing.assert_array_equal(rows[:, :2], plain[:, :2])
    for law in LAWS:
        dq = float(np.abs(rows[rows[:, 0] == law, 2:4] - plain[plain[:, 0] == law, 2:4]).max())
        assert dq <= tol[law], f"{name} FMI {v} {LAWS[law]}: max |q - q_x86_64-linux| = {dq:.3g} > {tol[law]:.3g} rad"
