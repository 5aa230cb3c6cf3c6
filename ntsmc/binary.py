"""What an FMU's binaries need and offer: exported symbols, libraries and glibc versions.

Read straight from the ELF (Linux), PE (Windows) and Mach-O (macOS) files, no
binutils needed, so the same facts are available to the tests, the report and
any machine that only has Python.
"""

from __future__ import annotations

import re
import struct
import zipfile
from dataclasses import dataclass
from pathlib import Path

from ntsmc.build import fmi_include_dir

PLATFORM_DIR = {2: "linux64", 3: "x86_64-linux"}  # binaries/<dir>/ of the x86_64 Linux build, FMI 2.0 / 3.0
GLIBC_FLOOR = (2, 17)  # the oldest glibc the Linux binaries must load on

# Every binaries/<folder> an FMU of ntsmc can carry, per FMI version, and what is in it. FMI 2.0
# names no folder for aarch64 (win32/64, linux32/64, darwin32/64 only), so its FMUs carry no
# aarch64 Linux binary, and its darwin64 holds a universal macOS binary (x86_64 and arm64; x86_64
# only where the build had no llvm-lipo, which its record notes).
PLATFORMS: dict[int, tuple[str, ...]] = {
    3: ("x86_64-linux", "x86_64-windows", "aarch64-linux", "x86_64-darwin", "aarch64-darwin"),
    2: ("linux64", "win64", "darwin64"),
}
MACHINE = {
    "x86_64-linux": "x86_64",
    "linux64": "x86_64",
    "x86_64-windows": "x86_64",
    "win64": "x86_64",
    "aarch64-linux": "aarch64",
    "x86_64-darwin": "x86_64",
    "darwin64": "aarch64+x86_64",  # universal: what PlatformBinary.machine says of both CPUs
    "aarch64-darwin": "aarch64",
}
# the only libraries a binary may need: the platform's C runtime (and, on Windows, the kernel;
# on macOS libSystem is the C runtime, libm included)
RUNTIME_LIBRARIES = {
    "linux": {"libc.so.6", "libm.so.6"},
    "windows": {"kernel32.dll", "msvcrt.dll"},
    "darwin": {"/usr/lib/libSystem.B.dylib"},
}
# What a binary exports beyond the FMI API, and why. zig's Mach-O linker exports the two symbols it
# synthesizes for every dylib, its Mach header and the C++ ABI's DSO handle (Apple's ld64 keeps them
# private; zig ignores -exported_symbols_list): nothing of the FMU's own code.
LINKER_EXPORTS: dict[str, frozenset[str]] = {
    "linux": frozenset(),
    "windows": frozenset(),
    "darwin": frozenset({"_mh_dylib_header", "__dso_handle"}),
}
_BINARY_SUFFIX = {"linux": ".so", "windows": ".dll", "darwin": ".dylib"}


def elf_dynamic(data: bytes) -> tuple[list[tuple[str, bool, int]], set[str]]:
    """(dynamic symbols as (name, defined, binding), required version names) of an ELF64 LE shared object."""
    if not (data[:4] == b"\x7fELF" and data[4] == 2 and data[5] == 1):
        raise ValueError("not an ELF64 little-endian file")
    (shoff,) = struct.unpack_from("<Q", data, 0x28)
    shentsize, shnum = struct.unpack_from("<HH", data, 0x3A)
    secs = [struct.unpack_from("<IIQQQQIIQQ", data, shoff + i * shentsize) for i in range(shnum)]

    def strz(sec: tuple, off: int) -> str:
        start = sec[4] + off
        return data[start : data.index(b"\0", start)].decode()

    symbols: list[tuple[str, bool, int]] = []
    versions: set[str] = set()
    for sec in secs:
        stype, offset, size, link = sec[1], sec[4], sec[5], sec[6]
        if stype == 11:  # SHT_DYNSYM
            for j in range(size // 24):
                name, info, other, shndx = struct.unpack_from("<IBBH", data, offset + 24 * j)
                if name and (other & 3) == 0:  # default visibility
                    symbols.append((strz(secs[link], name), shndx != 0, info >> 4))
        elif stype == 0x6FFFFFFE:  # SHT_GNU_verneed
            pos = offset
            while True:
                _, cnt, _, aux, nxt = struct.unpack_from("<HHIII", data, pos)
                apos = pos + aux
                for _ in range(cnt):
                    _, _, _, vname, anext = struct.unpack_from("<IHHII", data, apos)
                    versions.add(strz(secs[link], vname))
                    apos += anext
                if nxt == 0:
                    break
                pos += nxt
    return symbols, versions


def elf_machine(data: bytes) -> str:
    """The architecture of an ELF64 LE file: x86_64, aarch64 or the raw e_machine number."""
    if not (data[:4] == b"\x7fELF" and data[4] == 2 and data[5] == 1):
        raise ValueError("not an ELF64 little-endian file")
    (machine,) = struct.unpack_from("<H", data, 0x12)
    return {62: "x86_64", 183: "aarch64"}.get(machine, str(machine))


def elf_needed(data: bytes) -> list[str]:
    """The DT_NEEDED libraries of an ELF64 LE shared object."""
    (shoff,) = struct.unpack_from("<Q", data, 0x28)
    shentsize, shnum = struct.unpack_from("<HH", data, 0x3A)
    secs = [struct.unpack_from("<IIQQQQIIQQ", data, shoff + i * shentsize) for i in range(shnum)]
    needed = []
    for sec in secs:
        if sec[1] == 6:  # SHT_DYNAMIC
            strtab = secs[sec[6]]
            for j in range(sec[5] // 16):
                tag, val = struct.unpack_from("<qQ", data, sec[4] + 16 * j)
                if tag == 0:
                    break
                if tag == 1:  # DT_NEEDED
                    start = strtab[4] + val
                    needed.append(data[start : data.index(b"\0", start)].decode())
    return needed


def pe_exports_imports(data: bytes) -> tuple[str, list[str], list[str]]:
    """(machine, exported names, imported DLL names) of a PE32+ (64-bit Windows) DLL."""
    if data[:2] != b"MZ":
        raise ValueError("not a PE file (no MZ header)")
    (pe,) = struct.unpack_from("<I", data, 0x3C)
    if data[pe : pe + 4] != b"PE\0\0":
        raise ValueError("not a PE file (no PE signature)")
    machine, nsec = struct.unpack_from("<HH", data, pe + 4)
    (opt_size,) = struct.unpack_from("<H", data, pe + 20)
    opt = pe + 24
    (magic,) = struct.unpack_from("<H", data, opt)
    if magic != 0x20B:
        raise ValueError("not a PE32+ (64-bit) file")
    export_rva, _ = struct.unpack_from("<II", data, opt + 112)
    import_rva, _ = struct.unpack_from("<II", data, opt + 120)
    sections = [struct.unpack_from("<8sIIII", data, opt + opt_size + 40 * i) for i in range(nsec)]

    def offset(rva: int) -> int:
        for _, vsize, vaddr, rawsize, rawptr in sections:
            if vaddr <= rva < vaddr + max(vsize, rawsize):
                return rawptr + rva - vaddr
        raise ValueError(f"RVA {rva:#x} is in no section")

    def cstr(rva: int) -> str:
        start = offset(rva)
        return data[start : data.index(b"\0", start)].decode()

    exports: list[str] = []
    if export_rva:
        nnames, names_rva = struct.unpack_from("<I4xI", data, offset(export_rva) + 24)
        exports = [cstr(struct.unpack_from("<I", data, offset(names_rva) + 4 * i)[0]) for i in range(nnames)]
    imports: list[str] = []
    if import_rva:
        pos = offset(import_rva)
        while True:
            desc = struct.unpack_from("<IIIII", data, pos)
            if not any(desc):
                break
            imports.append(cstr(desc[3]))
            pos += 20
    return {0x8664: "x86_64", 0xAA64: "aarch64"}.get(machine, hex(machine)), exports, imports


MACHO_CPU = {0x01000007: "x86_64", 0x0100000C: "aarch64"}  # CPU_TYPE_X86_64, CPU_TYPE_ARM64
MH_DYLIB = 6  # the Mach-O file type of a dynamic library
_LC_DYLIBS = {0xC, 0x80000018, 0x8000001F, 0x20, 0x80000023}  # LC_(LOAD|LOAD_WEAK|REEXPORT|LAZY_LOAD|LOAD_UPWARD)_DYLIB


@dataclass(frozen=True)
class MachOImage:
    """One architecture of a Mach-O file (a thin file has one, a universal one several)."""

    machine: str  # x86_64 / aarch64 or the raw CPU type
    filetype: int  # MH_DYLIB for an FMU binary
    install_name: str  # LC_ID_DYLIB
    libraries: tuple[str, ...]  # the LC_LOAD_DYLIB (and weak, re-export, lazy, upward) names
    exported: tuple[str, ...]  # the export trie's names, sorted, without the C compiler's leading underscore
    min_macos: tuple[int, int, int]  # LC_BUILD_VERSION's minos (or LC_VERSION_MIN_MACOSX); (0, 0, 0) if neither
    signed: bool  # has an LC_CODE_SIGNATURE (arm64 macOS runs signed code only)


def _uleb128(data: bytes, pos: int) -> tuple[int, int]:
    value = shift = 0
    while True:
        byte = data[pos]
        pos += 1
        value |= (byte & 0x7F) << shift
        shift += 7
        if byte < 0x80:
            return value, pos


def _export_trie(data: bytes, start: int, size: int) -> list[str]:
    """The names of a dyld export trie: each node is a ULEB128 terminal size, the terminal's bytes,
    a child count and per child a NUL-terminated edge label and the ULEB128 offset of its node."""
    names: list[str] = []
    pending = [(0, b"")] if size else []
    seen: set[int] = set()
    while pending:
        node, prefix = pending.pop()
        if node in seen or node >= size:
            raise ValueError(f"export trie node at {node:#x} is out of the trie or visited twice")
        seen.add(node)
        terminal, pos = _uleb128(data, start + node)
        if terminal:
            names.append(prefix.decode())
        pos += terminal
        children = data[pos]
        pos += 1
        for _ in range(children):
            end = data.index(b"\0", pos)
            label = data[pos:end]
            child, pos = _uleb128(data, end + 1)
            pending.append((child, prefix + label))
    return names


def _macho_image(data: bytes, base: int) -> MachOImage:
    magic, cpu, _, filetype, ncmds, _, _ = struct.unpack_from("<IiIIIII", data, base)
    if magic != 0xFEEDFACF:
        raise ValueError("not a 64-bit little-endian Mach-O image (magic %#x)" % magic)
    pos = base + 32
    install_name = ""
    libraries: list[str] = []
    exported: list[str] = []
    min_macos = (0, 0, 0)
    signed = False

    def cstr(at: int) -> str:
        return data[at : data.index(b"\0", at)].decode()

    for _ in range(ncmds):
        cmd, size = struct.unpack_from("<II", data, pos)
        if cmd == 0xD:  # LC_ID_DYLIB
            install_name = cstr(pos + struct.unpack_from("<I", data, pos + 8)[0])
        elif cmd in _LC_DYLIBS:
            libraries.append(cstr(pos + struct.unpack_from("<I", data, pos + 8)[0]))
        elif cmd in (0x22, 0x80000022):  # LC_DYLD_INFO(_ONLY): export_off, export_size at +40
            off, n = struct.unpack_from("<II", data, pos + 40)
            exported += _export_trie(data, base + off, n)
        elif cmd == 0x80000033:  # LC_DYLD_EXPORTS_TRIE
            off, n = struct.unpack_from("<II", data, pos + 8)
            exported += _export_trie(data, base + off, n)
        elif cmd in (0x32, 0x24):  # LC_BUILD_VERSION (minos at +12), LC_VERSION_MIN_MACOSX (at +8)
            (v,) = struct.unpack_from("<I", data, pos + (12 if cmd == 0x32 else 8))
            min_macos = (v >> 16, (v >> 8) & 0xFF, v & 0xFF)
        elif cmd == 0x1D:  # LC_CODE_SIGNATURE
            signed = True
        pos += size
    return MachOImage(
        MACHO_CPU.get(cpu, hex(cpu)),
        filetype,
        install_name,
        tuple(libraries),
        tuple(sorted(n[1:] if n.startswith("_") else n for n in exported)),
        min_macos,
        signed,
    )


def macho_slices(data: bytes) -> list[bytes]:
    """The Mach-O files inside a universal ("fat") file, in its order; a thin file is its own one slice."""
    if data[:4] == b"\xca\xfe\xba\xbe":  # FAT_MAGIC: big-endian header and fat_arch entries
        (count,) = struct.unpack_from(">I", data, 4)
        entries = [struct.unpack_from(">iiIII", data, 8 + 20 * i) for i in range(count)]
        return [data[offset : offset + size] for _, _, offset, size, _ in entries]
    return [data]


def macho_images(data: bytes) -> list[MachOImage]:
    """The images of a Mach-O file: one for a thin 64-bit file, one per architecture for a universal one."""
    return [_macho_image(s, 0) for s in macho_slices(data)]


@dataclass(frozen=True)
class PlatformBinary:
    """One binaries/<folder>/<model identifier>.<suffix> of an FMU."""

    folder: str
    path: str  # inside the .fmu
    machine: str  # x86_64 / aarch64
    exported: tuple[str, ...]
    libraries: tuple[str, ...]  # DT_NEEDED (ELF), imported DLLs (PE) or loaded dylibs (Mach-O)
    glibc_versions: tuple[tuple[int, ...], ...]  # empty for Windows and macOS
    other_versions: tuple[str, ...]  # non-glibc symbol versions needed (e.g. GCC_*)


def folder_system(folder: str) -> str:
    """The operating system of a binaries/<folder>: linux, windows or darwin."""
    return (
        "windows"
        if folder.startswith("win") or folder.endswith("-windows")
        else ("darwin" if "darwin" in folder else "linux")
    )


def fmu_platforms(fmu: str | Path, model_identifier: str) -> list[str]:
    """The binaries/<folder> of an .fmu that hold the model's binary (x86_64-linux, win64, ...), sorted."""
    with zipfile.ZipFile(fmu) as z:
        names = set(z.namelist())
    folders = {n.split("/")[1] for n in names if n.startswith("binaries/") and n.count("/") == 2}
    return sorted(f for f in folders if f"binaries/{f}/{model_identifier}{_BINARY_SUFFIX[folder_system(f)]}" in names)


def platform_binary(fmu: str | Path, folder: str, model_identifier: str) -> PlatformBinary:
    """Read binaries/<folder>/<model_identifier>.so|.dll|.dylib from an .fmu archive."""
    system = folder_system(folder)
    inner = f"binaries/{folder}/{model_identifier}{_BINARY_SUFFIX[system]}"
    with zipfile.ZipFile(fmu) as z:
        data = z.read(inner)
    if system == "windows":
        machine, exported, imports = pe_exports_imports(data)
        return PlatformBinary(folder, inner, machine, tuple(sorted(exported)), tuple(imports), (), ())
    if system == "darwin":  # a universal file: the architectures joined by "+", what any of them exports or needs
        images = macho_images(data)
        machine = "+".join(sorted(i.machine for i in images))
        exported_macho = tuple(sorted({name for i in images for name in i.exported}))
        libraries = tuple(dict.fromkeys(lib for i in images for lib in i.libraries))
        return PlatformBinary(folder, inner, machine, exported_macho, libraries, (), ())
    symbols, versions = elf_dynamic(data)
    glibc = tuple(sorted(tuple(int(x) for x in n.split("_")[1].split(".")) for n in versions if n.startswith("GLIBC_")))
    exported_elf = tuple(sorted(name for name, defined, bind in symbols if defined and bind in (1, 2)))
    return PlatformBinary(
        folder,
        inner,
        elf_machine(data),
        exported_elf,
        tuple(elf_needed(data)),
        glibc,
        tuple(sorted(v for v in versions if not v.startswith("GLIBC_"))),
    )


def fmi_api(fmi: int) -> set[str]:
    """Every function the FMI 2.0 / 3.0 header declares (the vendored standard headers, fmu_src/include/)."""

    header = (fmi_include_dir() / f"fmi{fmi}Functions.h").read_text()
    return set(re.findall(rf"FMI{fmi}_Export\s+fmi{fmi}\w+TYPE\s+(fmi{fmi}\w+)\s*;", header))


@dataclass(frozen=True)
class BinaryFacts:
    """The Linux binary of one FMU."""

    path: str  # inside the .fmu
    glibc_versions: tuple[tuple[int, ...], ...]
    other_versions: tuple[str, ...]  # e.g. GCC_* (none when libgcc is static)
    exported: tuple[str, ...]

    @property
    def glibc_floor(self) -> str:
        """The newest glibc symbol version the binary needs: the oldest glibc it loads on."""
        return "GLIBC_" + ".".join(map(str, max(self.glibc_versions))) if self.glibc_versions else "none"


def binary_facts(fmu: str | Path, fmi: int, model_identifier: str) -> BinaryFacts:
    """Read binaries/<platform>/<model_identifier>.so from an .fmu archive."""
    inner = f"binaries/{PLATFORM_DIR[fmi]}/{model_identifier}.so"
    with zipfile.ZipFile(fmu) as z:
        data = z.read(inner)
    symbols, versions = elf_dynamic(data)
    glibc = tuple(sorted(tuple(int(x) for x in n.split("_")[1].split(".")) for n in versions if n.startswith("GLIBC_")))
    exported = tuple(sorted(name for name, defined, bind in symbols if defined and bind in (1, 2)))
    return BinaryFacts(inner, glibc, tuple(sorted(v for v in versions if not v.startswith("GLIBC_"))), exported)
