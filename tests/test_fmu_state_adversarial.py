"""A serialized FMU state patched by someone who knows its format (the CRC-32 recomputed) is either refused,
naming the field, with the instance unchanged, or is a state the FMU could have produced: never a crash,
never an instance that refuses what follows.

The layout of each controller FMU's state is printed by a C program built from the FMU's own sources for
that layout (fmu_src/tests/state_fields.c: every field's offset, size, type, count and range by
offsetof / sizeof). The tests check that the table covers every byte of the state once (fields and
alignment padding), then, for every controller layout (two-joint FMI 2 and FMI 3, the FMI 2 n-joint
variants, the FMI 3 array FMU at n = 1 and n = 8):

* every element of every field, and every padding byte, patched with a value it can never hold, is
  refused by DeserializeFMUState and by SetFMUState, the message naming the element, and the instance
  then gives the outputs it gave before;
* eight NaN bytes written at every offset of states taken in each machine state the state can carry
  never crash the host, and each patched state is refused or continues as a state of the FMU does;
* a state serialized at any reachable point (hypothesis: step counts, machine states, laws, options)
  restores into another instance that then continues bit for bit.

Driven through raw FMI calls on the FMU's binary (tests/fmi_driver.py), one instance per scan.
"""

from __future__ import annotations

import ctypes as ct
import json
import math
import struct
import subprocess
import zlib
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ntsmc.build import ensure_built
from ntsmc.fmu import locate, locate_controller

from fmi_driver import ERROR, FMU, OK, Instance, unzip

CHECKSUM = slice(12, 16)  # magic, size, format, then the CRC-32 (fmu_src/fmi/cosimulation.c, FMUStateData)
NAN8 = struct.pack("<d", math.nan)
H = 1e-4  # the communication step, = Ts: the implicit discretisation requires it


@dataclass(frozen=True)
class Layout:
    """One controller layout: its FMU, its field-table program, and n for the array FMU (else None)."""

    fmu: Callable[[], Path]
    probe: str
    n_array: int | None = None


LAYOUTS = {
    "fmi2": Layout(lambda: locate("controller", 2), "controller_fmi2"),
    "fmi3": Layout(lambda: locate("controller", 3), "controller_fmi3"),
    **{f"fmi2-n{n}": Layout(lambda n=n: locate_controller(n), f"controller_n{n}_fmi2") for n in (1, 3, 6)},
    "fmi3-array-n1": Layout(lambda: locate_controller(None), "controller_n_fmi3", 1),
    "fmi3-array-n8": Layout(lambda: locate_controller(None), "controller_n_fmi3", 8),
}

_TABLES: dict[str, dict] = {}
_FMUS: dict[Path, FMU] = {}


def field_table(layout: Layout) -> dict:
    """The JSON the layout's ntsmc_state_fields_<layout> prints (fmu_src/tests/state_fields.c)."""
    if layout.probe not in _TABLES:
        exe = ensure_built().tests_dir / f"ntsmc_state_fields_{layout.probe}"
        out = subprocess.run([str(exe)], capture_output=True, text=True, check=True, timeout=60).stdout
        _TABLES[layout.probe] = json.loads(out)
    return _TABLES[layout.probe]


def _fmu(layout: Layout, tmp: Path) -> FMU:
    path = layout.fmu()
    if path not in _FMUS:
        _FMUS[path] = unzip(path, tmp / path.stem)
    return _FMUS[path]


def with_checksum(raw: bytearray) -> bytes:
    """raw with a correct CRC-32: a patch made by someone who knows the format."""
    raw[CHECKSUM] = bytes(4)
    raw[CHECKSUM] = struct.pack("<I", zlib.crc32(bytes(raw)))
    return bytes(raw)


class Rig:
    """One controller instance of a layout, its joint count, and FMI calls by variable base name."""

    def __init__(self, fmu: FMU, n_array: int | None, name: str = "adv") -> None:
        self.inst = Instance(fmu, name=name, logging_on=True)
        assert self.inst.c, self.inst.messages
        self.array = n_array is not None
        self.n = n_array if n_array is not None else sum(1 for v in fmu.variables if v.name.startswith("q["))
        self.k = 0  # steps made

    # -- variables, by base name: q -> q[1..n] (scalar layouts) or the array q (FMI 3.0 arrays)
    def names(self, base: str) -> list[str]:
        return [f"{base}[{i + 1}]" for i in range(self.n)]

    def set(self, base: str, values: list) -> int:
        if self.array:
            t = self.inst.var[base].type
            return self.inst.set_vr(t, [self.inst.vr[base]], values, n_values=len(values))
        if len(values) == 1 and base in self.inst.var:
            return self.inst.set([base], values)
        return self.inst.set(self.names(base), values)

    def outputs(self) -> tuple[int, list[float]]:
        bases = ["tau", "s", "e", "edot", "z"]
        if self.array:
            vrs = [self.inst.vr[b] for b in bases]
            arr = (ct.c_uint * len(vrs))(*vrs)
            vals = (ct.c_double * (len(vrs) * self.n))()
            status = self.inst.lib["GetFloat64"](self.inst.c, arr, len(vrs), vals, len(vrs) * self.n)
            return status, list(vals)
        return self.inst.get([x for b in bases for x in self.names(b)], "Float64")

    def call(self, name: str) -> int:
        return self.inst.fn(f"fmi3{name}")(self.inst.c)

    def measurement(self, k: int) -> int:
        """q, q̇ of the k-th communication point: a smooth deterministic motion."""
        t = k * H
        q = [0.3 + 0.1 * i + 0.2 * math.sin(3 * t + i) for i in range(self.n)]
        qdot = [0.6 * math.cos(3 * t + i) for i in range(self.n)]
        return self.set("q", q) or self.set("qdot", qdot)

    # -- the machine states
    def configure(self) -> None:
        if self.array:
            assert self.call("EnterConfigurationMode") == OK, self.inst.text()
            assert self.inst.set(["n"], [self.n]) == OK, self.inst.text()
            assert self.call("ExitConfigurationMode") == OK, self.inst.text()

    def initialise(self, options: dict[str, object]) -> None:
        assert self.inst.enter_init(0.0) == OK, self.inst.text()
        if self.array:  # the built-in nominal model is the two-link arm: n joints feed M0 (identity), h0 (0)
            options = {"use_external_model": True, **options}
        for name, value in options.items():
            assert self.set(name, value if isinstance(value, list) else [value]) == OK, self.inst.text()

    def step(self, steps: int, read: bool = True) -> None:
        for _ in range(steps):
            assert self.measurement(self.k) == OK, self.inst.text()
            if read:
                assert self.outputs()[0] == OK, self.inst.text()
            assert self.inst.do_step(self.k * H, H) == OK, self.inst.text()
            self.k += 1

    # -- the FMU state
    def serialize(self) -> bytes:
        status, s = self.inst.get_state()
        assert status == OK, self.inst.text()
        status, data = self.inst.serialize(s)
        assert status == OK and self.inst.free_state(s) == OK, self.inst.text()
        return data

    def deserialize(self, data: bytes) -> tuple[int, ct.c_void_p]:
        return self.inst.deserialize(data)

    def free(self) -> None:
        self.inst.free()


# Options that make every internal field live: the implicit scheme's dhat, spred, primed, the delay
# compensation's prediction and residuals, a torque limit.
LIVE = {"discretisation": 1, "compensate_delay": True, "Ts": H}


def stepped_rig(fmu: FMU, layout: Layout, steps: int = 12, options: dict | None = None) -> Rig:
    rig = Rig(fmu, layout.n_array)
    rig.configure()
    rig.initialise(dict(LIVE if options is None else options))
    assert rig.inst.exit_init() == OK, rig.inst.text()
    rig.step(steps)
    return rig


@pytest.fixture(params=list(LAYOUTS), ids=list(LAYOUTS))
def layout(request: pytest.FixtureRequest) -> Layout:
    return LAYOUTS[request.param]


# ---- the field table -------------------------------------------------------------------------


def _element_name(f: dict, k: int) -> str:
    return f"{f['name']}[{k + 1}]" if f["count"] > 1 else f["name"]


def _padding(table: dict) -> list[int]:
    covered = bytearray(table["size"])
    for f in table["fields"]:
        for b in range(f["offset"], f["offset"] + f["size"] * f["count"]):
            covered[b] += 1
    return [b for b, c in enumerate(covered) if c == 0]


def test_the_field_table_covers_every_byte_once(layout: Layout, tmp_path: Path) -> None:
    """Fields in order, none overlapping, inside the state; what they leave is alignment padding (gaps of
    fewer than 8 bytes, zero in a serialized state): a field missing from the table would leave a gap of
    its size, a wrong count an overlap."""
    table = field_table(layout)
    fields = table["fields"]
    assert table["size"] == len(stepped_rig(_fmu(layout, tmp_path), layout, 2).serialize())
    end = 0
    for f in fields:
        assert f["offset"] >= end, f"{f['name']} overlaps the field before it"
        assert f["offset"] - end < 8, f"a gap of {f['offset'] - end} bytes before {f['name']}: an unlisted field"
        assert f["offset"] % f["size"] == 0, f"{f['name']} is not aligned"
        end = f["offset"] + f["size"] * f["count"]
    assert end <= table["size"] and table["size"] - end < 8
    assert len({f["name"] for f in fields}) == len(fields)
    padding = _padding(table)
    assert len(padding) + sum(f["size"] * f["count"] for f in fields) == table["size"]
    data = stepped_rig(_fmu(layout, tmp_path), layout, 5).serialize()
    assert all(data[b] == 0 for b in padding), "storeState zeroes the padding"


# ---- every field and every padding byte, patched ------------------------------------------------


def _patches(table: dict, data: bytes) -> Iterator[tuple[str, bytes]]:
    """(what the refusal must name, the patched state) for every element of every field and every
    padding byte, each with a value it can never hold in step mode."""
    for f in table["fields"]:
        for k in range(f["count"]):
            at = f["offset"] + k * f["size"]
            raw = bytearray(data)
            name = _element_name(f, k)
            if f["type"] == "f64":
                raw[at : at + 8] = NAN8
            elif f["type"] == "bool":
                raw[at] = 7
            elif f["type"] == "u64":  # nSteps: 2^63 steps of 1e-4 s do not end at the state's time
                raw[at : at + 8] = struct.pack("<Q", 1 << 63)
            elif f["range"] == "int":
                raw[at : at + 4] = struct.pack("<i", f["hi"] + 1)
            elif f["name"] == "machineState":  # the machine state: 3 is none (they are bits)
                raw[at : at + 4] = struct.pack("<i", 3)
            elif f["name"] == "checksum":
                raw[at : at + 4] = struct.pack("<I", struct.unpack("<I", data[at : at + 4])[0] ^ 1)
                yield "checksum", bytes(raw)
                continue
            else:  # magic, size, format
                raw[at : at + 4] = struct.pack("<I", struct.unpack("<I", data[at : at + 4])[0] + 1)
            yield name, with_checksum(raw)
    for b in _padding(table):
        raw = bytearray(data)
        raw[b] = 1
        yield f"padding byte {b}", with_checksum(raw)


def test_every_field_and_padding_byte_patched_is_refused(layout: Layout, tmp_path: Path) -> None:
    """DeserializeFMUState and SetFMUState (the patch written into a state the FMU returned) refuse each
    patch with a message naming the element; the instance gives the same outputs after each refusal."""
    table = field_table(layout)
    rig = stepped_rig(_fmu(layout, tmp_path), layout)
    data = rig.serialize()
    status, before = rig.outputs()
    assert status == OK
    status, good = rig.deserialize(data)
    assert status == OK
    count = 0
    for name, patched in _patches(table, data):
        n0 = len(rig.inst.messages)
        status, s = rig.deserialize(patched)
        assert status == ERROR and not s.value, f"{name}: accepted by DeserializeFMUState"
        said = rig.inst.since(n0)
        assert name in said, f"the refusal of a patched {name} does not name it: {said}"
        ct.memmove(good.value, patched, len(patched))
        n0 = len(rig.inst.messages)
        assert rig.inst.set_state(good) == ERROR, f"{name}: accepted by SetFMUState"
        assert name in rig.inst.since(n0), rig.inst.since(n0)
        ct.memmove(good.value, data, len(data))
        assert rig.outputs() == (OK, before), f"the instance changed after refusing {name}"
        count += 1
    assert count == sum(f["count"] for f in table["fields"]) + len(_padding(table))
    assert rig.inst.set_state(good) == OK and rig.inst.free_state(good) == OK
    rig.free()


# ---- eight NaN bytes at every offset ---------------------------------------------------------------


# The doubles whose value the API bounds: the clock (against the machine state), the prediction's step
# (the step size), the correction (from the residuals) and the outputs (from the inputs when clean, read
# only after they are computed again when not). Every other double is a declared variable a master sets
# (a parameter of -1e270 is accepted where the core's check has no upper bound; a Ts near the step size
# makes the implicit scheme refuse the step) or a state of the dynamics (z, dhat, spred, the prediction,
# residuals, held torques: a plant can drive them anywhere), bounded by no more than finiteness. A patch
# there may leave a state the FMU could have reached and then refuses to step from, as the API would.
BOUNDED_DOUBLES = {
    "time",
    "startTime",
    "stepBase",
    "stepSize",
    "delay.hPred",
    "delay.correction",
    "tau",
    "s",
    "e",
    "edot",
}


def _changed_fields(table: dict, old: bytes, new: bytes) -> set[str]:
    """The fields (or "padding") holding a byte that differs, the CRC-32 aside."""
    names = set()
    for b in (i for i in range(len(old)) if old[i] != new[i] and not CHECKSUM.start <= i < CHECKSUM.stop):
        f = next((f for f in table["fields"] if f["offset"] <= b < f["offset"] + f["size"] * f["count"]), None)
        names.add("padding" if f is None else f["name"] if f["type"] == "f64" else f"{f['type']} {f['name']}")
    return names


def _scan(rig: Rig, data: bytes, carry_on: Callable[[], bool]) -> tuple[int, list[int], list[int]]:
    """Every offset k: NaN bytes over data[k : k + 8], CRC recomputed (not where the patch covers it), then
    DeserializeFMUState and SetFMUState, and if accepted `carry_on` from there, then the original state
    restored. (refused, the offsets accepted, those of them whose state did not carry on)."""
    status, good = rig.deserialize(data)
    assert status == OK
    refused, accepted, stuck = 0, [], []
    for k in range(len(data) - 7):
        raw = bytearray(data)
        raw[k : k + 8] = NAN8
        patched = bytes(raw) if k + 8 > CHECKSUM.start and k < CHECKSUM.stop else with_checksum(raw)
        status, s = rig.deserialize(patched)
        if status != OK:
            refused += 1
            continue
        assert rig.inst.set_state(s) == OK, rig.inst.text()[-500:]
        assert rig.inst.free_state(s) == OK
        accepted.append(k)
        if not carry_on():
            stuck.append(k)
        assert rig.inst.set_state(good) == OK, rig.inst.text()[-500:]
    assert rig.inst.free_state(good) == OK
    return refused, accepted, stuck


def _carry_on_stepping(rig: Rig) -> Callable[[], bool]:
    """The same measurement, one step, the outputs at the new point: what a master does next."""
    k = rig.k

    def carry_on() -> bool:
        return (
            rig.measurement(k) == OK
            and rig.outputs()[0] == OK
            and rig.inst.do_step(k * H, H) == OK
            and rig.measurement(k + 1) == OK
            and rig.outputs()[0] == OK
        )

    return carry_on


def _carry_on_initialising(rig: Rig) -> Callable[[], bool]:
    def carry_on() -> bool:
        return (
            rig.measurement(0) == OK
            and rig.inst.exit_init() == OK
            and rig.outputs()[0] == OK
            and rig.inst.do_step(0.0, H) == OK
            and rig.outputs()[0] == OK
        )

    return carry_on


def _initialise(rig: Rig) -> bool:
    if rig.inst.enter_init(0.0) != OK:
        return False
    options = {"use_external_model": True, **LIVE} if rig.array else LIVE
    return all(rig.set(name, [value]) == OK for name, value in options.items())


def _carry_on_instantiated(rig: Rig) -> Callable[[], bool]:
    initialising = _carry_on_initialising(rig)

    def carry_on() -> bool:
        if rig.array and rig.call("EnterConfigurationMode") != OK:
            return False
        if rig.array and (rig.inst.set(["n"], [rig.n]) != OK or rig.call("ExitConfigurationMode") != OK):
            return False
        return _initialise(rig) and initialising()

    return carry_on


def _carry_on_configuring(rig: Rig) -> Callable[[], bool]:
    initialising = _carry_on_initialising(rig)

    def carry_on() -> bool:
        return (
            rig.inst.set(["n"], [rig.n]) == OK
            and rig.call("ExitConfigurationMode") == OK
            and _initialise(rig)
            and initialising()
        )

    return carry_on


def _carry_on_terminated(rig: Rig) -> Callable[[], bool]:
    def carry_on() -> bool:
        return rig.outputs()[0] == OK and rig.inst.reset() == OK

    return carry_on


MODES = ["instantiated", "configuration", "initialization", "step", "terminated"]
_UNCHECKED_IN = {
    "instantiated": {"after_init"},
    "configuration": {"after_init", "outside_configuration"},
    "initialization": {"after_init"},
    "step": set(),
    "terminated": set(),
}


def _rig_in(mode: str, fmu: FMU, layout: Layout) -> tuple[Rig, Callable[[], bool]]:
    rig = Rig(fmu, layout.n_array)
    if mode == "configuration":
        assert rig.call("EnterConfigurationMode") == OK and rig.inst.set(["n"], [rig.n]) == OK
        return rig, _carry_on_configuring(rig)
    rig.configure()
    if mode == "instantiated":
        return rig, _carry_on_instantiated(rig)
    rig.initialise(dict(LIVE))
    if mode == "initialization":
        assert rig.measurement(0) == OK and rig.outputs()[0] == OK  # clean outputs: checked against the inputs
        return rig, _carry_on_initialising(rig)
    assert rig.inst.exit_init() == OK, rig.inst.text()
    rig.step(12)
    rig.step(1, read=False)  # the measurement is now stale: the compensation's estimate is in use
    if mode == "terminated":
        assert rig.inst.terminate() == OK
        return rig, _carry_on_terminated(rig)
    return rig, _carry_on_stepping(rig)


# every machine state a layout's state can carry: only the FMI 3.0 array FMU has a configuration mode
SCANS = [(name, mode) for name, lay in LAYOUTS.items() for mode in MODES if mode != "configuration" or lay.n_array]


@pytest.mark.parametrize(("layout_name", "mode"), SCANS, ids=[f"{n}-{m}" for n, m in SCANS])
def test_nan_bytes_at_every_offset_never_crash_nor_stick(layout_name: str, mode: str, tmp_path: Path) -> None:
    """An accepted patch changed doubles only (every integer, flag, count, the padding and the CRC are
    checked; before initialization the fixed integer parameters are any integer, as their setters take),
    and leaves an instance that carries on (the same calls as from the unpatched state succeed)
    unless it changed only doubles the API bounds by no more than finiteness (a parameter or a z of
    -1e270: a state a master can reach, refused from as the API refuses it). A crash ends the test run:
    the offsets that crashed before are in tests/regressions."""
    layout = LAYOUTS[layout_name]
    fmu = _fmu(layout, tmp_path)
    rig, carry_on = _rig_in(mode, fmu, layout)
    data = rig.serialize()
    status, good = rig.deserialize(data)
    assert status == OK and rig.inst.set_state(good) == OK and rig.inst.free_state(good) == OK
    assert carry_on(), f"the unpatched state does not carry on: {rig.inst.text()[-500:]}"
    refused, accepted, stuck = _scan(rig, data, carry_on)
    rig.free()
    assert refused + len(accepted) == len(data) - 7
    table = field_table(layout)
    changed = {k: _changed_fields(table, data, data[:k] + NAN8 + data[k + 8 :]) for k in accepted}
    # the integers the setters accept as any value in this machine state (checked on leaving it)
    free = {f"i32 {f['name']}" for f in table["fields"] if f["checked"] in _UNCHECKED_IN[mode]}
    odd = {k: c - free for k, c in changed.items() if any(" " in x or x == "padding" for x in c - free)}
    assert not odd, f"accepted patches of fields other than doubles: {dict(list(odd.items())[:10])}"
    bounded = {k: changed[k] & BOUNDED_DOUBLES for k in stuck if changed[k] & BOUNDED_DOUBLES}
    assert not bounded, f"accepted patches of bounded doubles leave an instance that refuses: {bounded}"


# ---- any reachable state restores and continues bit for bit ------------------------------------------

HYPOTHESIS_LAYOUTS = ["fmi2", "fmi3", "fmi2-n3", "fmi3-array-n1", "fmi3-array-n8"]


@st.composite
def _histories(draw: st.DrawFn) -> dict:
    law = draw(st.integers(0, 4))
    return {
        "layout": draw(st.sampled_from(HYPOTHESIS_LAYOUTS)),
        "law": law,
        "discretisation": draw(st.sampled_from([0, 1] if law in (0, 1) else [0])),
        "tau_max": draw(st.sampled_from([math.inf, 40.0, 0.5])),
        "compensate_delay": draw(st.booleans()),
        "steps": draw(st.integers(0, 25)),
        "stale": draw(st.booleans()),  # one more step and no measurement: the estimate is in use
        "read_first": draw(st.booleans()),  # Jacobi (outputs read before the measurement is set)
        "where": draw(st.sampled_from(["initialization", "step", "terminated"])),
    }


def _drive(rig: Rig, h: dict) -> None:
    rig.configure()
    rig.initialise(
        {
            "law": h["law"],
            "discretisation": h["discretisation"],
            "compensate_delay": h["compensate_delay"],
            "Ts": H,
            "tau_max": [h["tau_max"]] * rig.n,
        }
    )
    if h["where"] == "initialization":
        assert rig.measurement(0) == OK
        return
    assert rig.inst.exit_init() == OK, rig.inst.text()
    for _ in range(h["steps"]):
        if h["read_first"]:
            assert rig.outputs()[0] == OK, rig.inst.text()
        assert rig.measurement(rig.k) == OK
        assert rig.outputs()[0] == OK, rig.inst.text()
        assert rig.inst.do_step(rig.k * H, H) == OK, rig.inst.text()
        rig.k += 1
    if h["stale"]:
        assert rig.inst.do_step(rig.k * H, H) == OK, rig.inst.text()
        rig.k += 1
        assert rig.outputs()[0] == OK, rig.inst.text()
    if h["where"] == "terminated":
        assert rig.inst.terminate() == OK


def _continue(rig: Rig, h: dict, steps: int) -> list:
    """What the instance gives from here: the outputs over `steps` more steps (or, terminated, once)."""
    if h["where"] == "terminated":
        return [rig.outputs()]
    if h["where"] == "initialization":
        assert rig.inst.exit_init() == OK, rig.inst.text()
    rows = []
    for _ in range(steps):
        assert rig.measurement(rig.k) == OK
        rows.append(rig.outputs())
        assert rig.inst.do_step(rig.k * H, H) == OK, rig.inst.text()
        rig.k += 1
        rows.append(rig.outputs())  # stale: the compensation's estimate when it is on
    return rows


@settings(max_examples=25)
@given(h=_histories())
def test_a_reachable_state_restores_and_continues_bit_for_bit(
    h: dict, tmp_path_factory: pytest.TempPathFactory
) -> None:
    """Serialized at any reachable point, the state is accepted by another instance, which then holds the same
    bytes and continues bit for bit (== on floats) with the instance it was taken from."""
    layout = LAYOUTS[h["layout"]]
    fmu = _fmu(layout, tmp_path_factory.getbasetemp())
    a, b = Rig(fmu, layout.n_array, "a"), Rig(fmu, layout.n_array, "b")
    try:
        _drive(a, h)
        data = a.serialize()
        status, s = b.deserialize(data)
        assert status == OK, b.inst.text()
        assert b.inst.set_state(s) == OK and b.inst.free_state(s) == OK, b.inst.text()
        assert b.serialize() == data
        b.k = a.k
        assert _continue(b, h, 8) == _continue(a, h, 8)
    finally:
        a.free()
        b.free()
