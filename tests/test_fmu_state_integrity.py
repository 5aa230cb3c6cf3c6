"""A serialized FMU state cannot smuggle bad values: SetFMUState / DeserializeFMUState validate what they
would restore exactly as SetReal and ExitInitializationMode do, and a format version and a CRC-32 over its
bytes reject anything the FMU did not write. A refused state leaves the instance unchanged.

Driven through raw FMI calls on the FMU's binary (tests/fmi_driver.py, independent of ntsmc's own
importer), FMI 2 and FMI 3.
"""

from __future__ import annotations

import math
import struct
import zlib
from collections.abc import Iterator
from pathlib import Path
from typing import Callable

import pytest

from ntsmc.delay import HISTORY
from ntsmc.fmu import fmu_dir
from ntsmc.native import NMAX

from fmi_driver import ERROR, FMU, OK, Instance, unzip

CHECKSUM_OFFSET = 12  # magic, size, format, then the CRC-32 (fmu_src/fmi/cosimulation.c, FMUStateData)
MARK = 9.123456789012345  # a value no variable has by chance, to find a parameter's bytes in the state


class Controller:
    """One controller instance in step mode with a distinctive k1[1], and the messages it logged."""

    def __init__(self, fmu: FMU) -> None:
        self.inst = Instance(fmu, name="c", logging_on=True)
        assert self.inst.c, self.inst.messages
        assert self.inst.enter_init(0.0) == OK, self.inst.text()
        self.set("k1[1]", MARK)
        assert self.inst.exit_init() == OK, self.inst.text()
        self.set("q[1]", 1.3)
        self.set("q[2]", 0.3)
        assert self.inst.do_step(0.0, 1e-4) == OK, self.inst.text()

    @property
    def messages(self) -> list[str]:
        return [m for _, _, m in self.inst.messages]

    def set(self, name: str, value: float) -> None:
        assert self.inst.set([name], [value]) == OK, self.inst.text()

    def get(self, name: str) -> float:
        return self.inst.real([name])[0]

    def serialize(self) -> bytes:
        status, state = self.inst.get_state()
        assert status == OK, self.inst.text()
        status, data = self.inst.serialize(state)
        assert status == OK, self.inst.text()
        assert self.inst.free_state(state) == OK
        return data

    def restore(self, data: bytes) -> int:
        """DeserializeFMUState, SetFMUState, FreeFMUState: the first status that is not OK, else OK."""
        status, state = self.inst.deserialize(data)
        if status != OK:
            return status
        status = self.inst.set_state(state)
        assert self.inst.free_state(state) == OK
        return status

    def close(self) -> None:
        assert self.inst.terminate() == OK, self.inst.text()
        self.inst.free()


@pytest.fixture(params=(2, 3), ids=("fmi2", "fmi3"))
def ctrl(request: pytest.FixtureRequest, unzipped_fmu: Callable[[str, int], FMU]) -> Iterator[Controller]:
    c = Controller(unzipped_fmu("controller", request.param))
    yield c
    c.close()


def _with_checksum(data: bytes) -> bytes:
    """The same bytes with a correct CRC-32: a patch made by someone who knows the format."""
    raw = bytearray(data)
    raw[CHECKSUM_OFFSET : CHECKSUM_OFFSET + 4] = b"\0\0\0\0"
    raw[CHECKSUM_OFFSET : CHECKSUM_OFFSET + 4] = struct.pack("<I", zlib.crc32(bytes(raw)))
    return bytes(raw)


def _patch(data: bytes, old: float, new: float, occurrences: int = 1) -> bytes:
    """data with the first of the `occurrences` copies of `old` replaced by `new`, and a valid checksum."""
    at = data.find(struct.pack("<d", old))
    assert at > CHECKSUM_OFFSET and data.count(struct.pack("<d", old)) == occurrences, "the marked value's copies"
    return _with_checksum(data[:at] + struct.pack("<d", new) + data[at + 8 :])


def _refused(c: Controller, data: bytes, *words: str) -> None:
    before = [c.get(n) for n in ("tau[1]", "tau[2]", "s[1]", "z[1]", "k1[1]")]
    n = len(c.messages)
    assert c.restore(data) == ERROR
    text = " ".join(c.messages[n:])
    for w in words:
        assert w in text, text
    assert [c.get(n) for n in ("tau[1]", "tau[2]", "s[1]", "z[1]", "k1[1]")] == before  # the instance is unchanged


def test_an_unchanged_state_round_trips(ctrl: Controller) -> None:
    data = ctrl.serialize()
    tau = ctrl.get("tau[1]")
    assert ctrl.restore(data) == OK
    assert ctrl.get("tau[1]") == tau and ctrl.get("k1[1]") == MARK
    assert _with_checksum(data) == data  # the stored checksum is the CRC-32 this test computes


def test_one_flipped_byte_is_refused(ctrl: Controller) -> None:
    data = bytearray(ctrl.serialize())
    at = data.find(struct.pack("<d", MARK))
    data[at + 3] ^= 0x10
    _refused(ctrl, bytes(data), "checksum")


@pytest.mark.parametrize("value, words", [(-9.0, ("k1[1]", "must be finite and > 0")), (math.nan, ("k1[1]", "finite"))])
def test_a_patched_gain_is_refused_even_with_a_valid_checksum(
    ctrl: Controller, value: float, words: tuple[str, ...]
) -> None:
    _refused(ctrl, _patch(ctrl.serialize(), MARK, value), *words)


def test_a_nan_in_a_cached_output_is_refused(ctrl: Controller) -> None:
    tau = ctrl.get("tau[1]")
    assert math.isfinite(tau)
    # tau[1] is stored twice: the output, then the torque the compensation holds (after a fresh read)
    _refused(ctrl, _patch(ctrl.serialize(), tau, math.nan, occurrences=2), "tau[1]", "finite")


def test_another_format_is_refused(ctrl: Controller) -> None:
    raw = bytearray(ctrl.serialize())
    raw[8:12] = struct.pack("<I", 1)  # the format field: an older layout
    _refused(ctrl, _with_checksum(bytes(raw)), "format 1")


def test_a_truncated_state_is_refused(ctrl: Controller) -> None:
    data = ctrl.serialize()
    status, state = ctrl.inst.deserialize(data[:-8])
    assert status == ERROR and not state.value
    assert any("bytes" in m for m in ctrl.messages)


@pytest.mark.parametrize("previous", [2, 5])
def test_the_previous_format_is_refused(ctrl: Controller, previous: int) -> None:
    """Format 2 had no compensation state (compensate_delay); format 5 neither zeroed ModelData's padding nor
    kept the derived fields canonical: such states must not be read as the current format."""
    raw = bytearray(ctrl.serialize())
    raw[8:12] = struct.pack("<I", previous)
    _refused(ctrl, _with_checksum(bytes(raw)), f"format {previous}")


# ---- the compensation state (compensate_delay) ----------------------------------------------------------

STATE = ["q[1]", "q[2]", "qdot[1]", "qdot[2]"]
OUTPUTS = ["tau[1]", "tau[2]", "s[1]", "s[2]", "e[1]", "e[2]", "edot[1]", "edot[2]", "z[1]", "z[2]"]
H = 1e-4


def _compensating(fmu: FMU, name: str = "c") -> Instance:
    inst = Instance(fmu, name=name, logging_on=True)
    assert inst.enter_init(0.0) == OK, inst.text()
    assert inst.set(["compensate_delay"], [True]) == OK, inst.text()
    assert inst.exit_init() == OK, inst.text()
    return inst


def _jacobi(inst: Instance, k0: int, n: int) -> list[list[float]]:
    """n Jacobi steps from t = k0 H (doStep, read the outputs from the stale measurement, then set q, q̇),
    with a deterministic measurement; the outputs read at each step."""
    rows = []
    for k in range(k0, k0 + n):
        assert inst.do_step(k * H, H) == OK, inst.text()
        rows.append(inst.real(OUTPUTS))  # stale: the estimate
        t = (k + 1) * H
        x = [1.3 + 0.2 * t, 0.3 - 0.1 * t + 1e-3 * math.sin(40 * t), 0.2 + 3 * t, -0.1 + math.cos(40 * t)]
        assert inst.set(STATE, x) == OK, inst.text()
    return rows


@pytest.mark.parametrize("v", (2, 3))
def test_the_compensation_state_round_trips_and_reset_clears_it(unzipped_fmu: Callable[[str, int], FMU], v: int):
    """Held torque, prediction, residuals and flags are FMU state: restored from a serialized state taken
    while the measurement is stale, another instance continues bit for bit; after Reset the instance runs as
    a new one. (Without them in the state the estimate after the restore would differ.)"""
    fmu = unzipped_fmu("controller", v)
    with _compensating(fmu) as a, _compensating(fmu, "b") as b, _compensating(fmu, "fresh") as fresh:
        assert a.set(STATE, [1.3, 0.3, 0.0, 0.0]) == OK
        a.real(OUTPUTS)
        first = _jacobi(a, 0, 20)
        assert a.do_step(20 * H, H) == OK  # the measurement is now stale
        status, state = a.get_state()
        assert status == OK
        status, data = a.serialize(state)
        assert status == OK and a.free_state(state) == OK
        rest = [a.real(OUTPUTS)]
        rest += _jacobi(a, 21, 10)
        status, restored = b.deserialize(data)
        assert status == OK and b.set_state(restored) == OK and b.free_state(restored) == OK
        again = [b.real(OUTPUTS)]
        again += _jacobi(b, 21, 10)
        assert again == rest  # == on floats: bit for bit
        assert rest[0] != first[-1]  # the state carried a prediction that moved the outputs
        assert a.reset() == OK, a.text()
        assert a.enter_init(0.0) == OK and a.set(["compensate_delay"], [True]) == OK and a.exit_init() == OK
        for inst in (a, fresh):
            assert inst.set(STATE, [1.3, 0.3, 0.0, 0.0]) == OK
            inst.real(OUTPUTS)
        assert _jacobi(a, 0, 20) == _jacobi(fresh, 0, 20) == first


def _flag_offset(inst: Instance) -> tuple[bytes, int]:
    """A state with a stale measurement and the offset of the byte that says so: the only byte that differs
    from the state after q[1] is set to the value it already holds (a set, not a change, is what counts)."""
    st, s1 = inst.get_state()
    st, stale = inst.serialize(s1)
    assert st == OK and inst.free_state(s1) == OK
    (q1,) = inst.real(["q[1]"])
    assert inst.set(["q[1]"], [q1]) == OK
    st, s2 = inst.get_state()
    st, fresh = inst.serialize(s2)
    assert st == OK and inst.free_state(s2) == OK
    diff = [i for i in range(CHECKSUM_OFFSET + 4, len(stale)) if stale[i] != fresh[i]]
    assert len(diff) == 1 and stale[diff[0]] == 0 and fresh[diff[0]] == 1, diff
    return stale, diff[0]


@pytest.mark.parametrize("v", (2, 3))
def test_a_patched_compensation_value_is_refused(unzipped_fmu: Callable[[str, int], FMU], v: int) -> None:
    """A compensation flag that is not a boolean, or a non-finite held torque, is refused even with a valid
    checksum, and the instance is unchanged."""
    with _compensating(unzipped_fmu("controller", v)) as inst:
        assert inst.set(STATE, [1.3, 0.3, 0.0, 0.0]) == OK
        _jacobi(inst, 0, 3)
        assert inst.do_step(3 * H, H) == OK
        data, at = _flag_offset(inst)
        before = inst.real(OUTPUTS)
        patched = bytearray(data)
        patched[at] = 2
        n = len(inst.messages)
        status, state = inst.deserialize(_with_checksum(bytes(patched)))
        assert status == ERROR and not state.value
        assert "not a boolean" in inst.since(n)
        # the held torque: the tau read from the fresh measurement, stored twice (output and held torque)
        (tau,) = inst.real(["tau[1]"])
        st, s = inst.get_state()
        st, data = inst.serialize(s)
        assert st == OK and inst.free_state(s) == OK
        packed = struct.pack("<d", tau)
        first = data.find(packed)
        second = data.find(packed, first + 8)
        assert first > 0 and second > first, "tau[1] is stored as the output and as the held torque"
        n = len(inst.messages)
        bad = _with_checksum(data[:second] + struct.pack("<d", math.nan) + data[second + 8 :])
        status, state = inst.deserialize(bad)
        assert status == ERROR and "delay.tauHeld[1] = nan" in inst.since(n)
        assert inst.real(OUTPUTS) == before  # nothing was restored


# ---- every internal field, against what the API can produce (found by an adversarial scan) -------------

from test_fmu_state_adversarial import (  # noqa: E402
    LAYOUTS,
    LIVE,
    NAN8,
    Rig,
    _element_name,  # noqa: E402
    field_table,
    stepped_rig,
    with_checksum,
)
from test_fmu_state_adversarial import _fmu as layout_fmu  # noqa: E402


def _at(table: dict, name: str, k: int = 0) -> int:
    """The offset of element k (0-based) of the field `name` in the state."""
    (f,) = [f for f in table["fields"] if f["name"] == name]
    assert 0 <= k < f["count"]
    return f["offset"] + k * f["size"]


def _put(data: bytes, at: int, packed: bytes) -> bytes:
    raw = bytearray(data)
    raw[at : at + len(packed)] = packed
    return with_checksum(raw)


def _refuses(rig: Rig, data: bytes, *words: str) -> None:
    """data is refused by DeserializeFMUState, the message holding words; the instance gives the same outputs."""
    before = rig.outputs()
    n0 = len(rig.inst.messages)
    status, state = rig.deserialize(data)
    assert status == ERROR and not state.value
    said = rig.inst.since(n0)
    for w in words:
        assert w in said, said
    assert rig.outputs() == before


@pytest.fixture(params=["fmi2", "fmi3", "fmi3-array-n8"])
def implicit(request: pytest.FixtureRequest, tmp_path: Path) -> Iterator[tuple[Rig, dict]]:
    """A stepped controller with the implicit scheme and the delay compensation, and its field table."""
    layout = LAYOUTS[request.param]
    rig = stepped_rig(layout_fmu(layout, tmp_path), layout)
    yield rig, field_table(layout)
    rig.free()


@pytest.mark.parametrize(
    "field, element, value",
    [
        ("state", "primed", 7.0),  # a 0/1 flag of the implicit scheme, stored as a double
        ("state", "primed", 1e300),
        ("state", "dhat", math.nan),
        ("state", "spred", math.inf),
        ("delay.hPred", 0, 1e300),  # the step of the prediction: the step size
        ("delay.correction", 0, 1e300),  # follows from the residuals
        ("delay.xPred", 0, math.nan),
        ("delay.residual", 1, -math.inf),
    ],
)
def test_an_internal_value_the_api_cannot_produce_is_refused(
    implicit: tuple[Rig, dict], field: str, element: object, value: float
) -> None:
    """The implicit scheme's state (z, dhat, spred, primed for n joints) and the delay predictor's estimates:
    non-finite values, a primed flag other than 0 or 1, a prediction step other than the step size, a
    correction its residuals do not give; refused naming the element, for two joints and for n = 8."""
    rig, table = implicit
    n = rig.n
    k = {"primed": 3 * n, "dhat": n, "spred": 2 * n}.get(element, element)  # type: ignore[arg-type]
    (f,) = [f for f in table["fields"] if f["name"] == field]
    data = rig.serialize()
    _refuses(rig, _put(data, _at(table, field, k), struct.pack("<d", value)), _element_name(f, k))


def test_a_refused_matrix_element_is_named_by_its_field_index_and_its_fmi_name(implicit: tuple[Rig, dict]) -> None:
    """M0 is stored row by row with a stride of NMAX: a NaN over its element (i, j), checksum recomputed, is
    refused naming both the field's element M0[k] and the declared variable M0[i,j] at that offset, for elements
    past the first (k = (i − 1) NMAX + j − 1 ≥ 1), for two joints and for n = 8; the first one too."""
    rig, table = implicit
    n = rig.n
    data = rig.serialize()
    for i, j in sorted({(1, 1), (1, 2), (2, 1), (2, 2), (n, n), (n, 1)}):
        k = (i - 1) * NMAX + (j - 1)
        _refuses(rig, _put(data, _at(table, "M0", k), NAN8), f"M0[{k + 1}] (M0[{i},{j}]) = nan")


@pytest.mark.parametrize("name", ["fmi2", "fmi3-array-n8"])
def test_the_residual_history_counts_one_residual_per_fresh_step_up_to_its_length(tmp_path: Path, name: str) -> None:
    """Each doStep after the first, on a fresh measurement after a prediction over the same step, adds one residual
    to the history, until it holds HISTORY: its count in the FMU state is min(steps − 1, HISTORY) after every step,
    for two joints and for n = 8."""
    layout = LAYOUTS[name]
    table = field_table(layout)
    rig = stepped_rig(layout_fmu(layout, tmp_path), layout, steps=1)
    counts = []
    for steps in range(1, HISTORY + 4):
        if steps > 1:
            rig.step(1)
        counts.append(struct.unpack_from("<i", rig.serialize(), _at(table, "delay.nResiduals"))[0])
    rig.free()
    assert counts == [min(k - 1, HISTORY) for k in range(1, HISTORY + 4)], counts


def test_an_internal_flag_set_to_7_is_refused(implicit: tuple[Rig, dict]) -> None:
    rig, table = implicit
    data = rig.serialize()
    for flag in ("delay.measurementSet", "delay.tauFromStale", "delay.predValid"):
        _refuses(rig, _put(data, _at(table, flag), b"\x07"), flag, "not a boolean")
    _refuses(
        rig,
        _put(data, _at(table, "delay.nResiduals"), struct.pack("<i", HISTORY + 1)),
        "delay.nResiduals",
        f"0..{HISTORY}",
    )


def test_a_cached_output_is_refused_unless_it_is_what_the_state_gives(implicit: tuple[Rig, dict]) -> None:
    """With the outputs computed (isDirtyValues = 0) tau must be what the inputs, parameters and internal
    state give: recomputed and compared. With them stale the value is never read (computed again first), so
    a state holding another finite value is one the FMU could hold and is accepted."""
    rig, table = implicit
    assert rig.measurement(rig.k) == OK
    status, before = rig.outputs()
    assert status == OK
    clean = rig.serialize()
    assert struct.unpack_from("<i", clean, _at(table, "isDirtyValues"))[0] == 0
    tau1 = struct.unpack_from("<d", clean, _at(table, "tau"))[0]
    _refuses(rig, _put(clean, _at(table, "tau"), struct.pack("<d", tau1 + 1e3)), "tau[1]", "give")
    dirty = _put(clean, _at(table, "isDirtyValues"), struct.pack("<i", 1))
    status, state = rig.deserialize(_put(dirty, _at(table, "tau"), struct.pack("<d", tau1 + 1e3)))
    assert status == OK and rig.inst.set_state(state) == OK and rig.inst.free_state(state) == OK
    assert rig.outputs() == (OK, before)  # computed again from the same inputs


def test_a_step_counter_inconsistent_with_the_time_is_refused(implicit: tuple[Rig, dict]) -> None:
    """time = stepBase + nSteps stepSize, exactly as doStep computes it: 2^63 steps of 1e-4 s do not end at
    t = 1.2e-3 s, nor do nSteps + 1; before any step in step mode nSteps is 0 and the clock at the start."""
    rig, table = implicit
    data = rig.serialize()
    steps = struct.unpack_from("<Q", data, _at(table, "nSteps"))[0]
    assert steps == rig.k
    for bad in (1 << 63, steps + 1, 0):
        _refuses(rig, _put(data, _at(table, "nSteps"), struct.pack("<Q", bad)), "nSteps")
    _refuses(rig, _put(data, _at(table, "stepBase"), struct.pack("<d", 1.0)), "stepBase")


@pytest.mark.parametrize("mode", ["instantiated", "initialization", "step"])
def test_an_invalid_n_is_refused_in_every_machine_state_that_checks_it(tmp_path: Path, mode: str) -> None:
    """The FMI 3.0 array FMU's structural parameter n: once ExitConfigurationMode accepted it (instantiated,
    initialization and step mode) a state with n outside 1..8 is refused, naming n; in configuration mode the
    setter accepts any n (ExitConfigurationMode refuses it), so a state there may hold one."""
    layout = LAYOUTS["fmi3-array-n8"]
    fmu = layout_fmu(layout, tmp_path)
    table = field_table(layout)
    rig = Rig(fmu, 8)
    rig.configure()
    if mode != "instantiated":
        rig.initialise({"use_external_model": True})
    if mode == "step":
        assert rig.inst.exit_init() == OK
        rig.step(3)
    data = rig.serialize()
    for n in (0, 9, -1):
        n0 = len(rig.inst.messages)
        status, state = rig.deserialize(_put(data, _at(table, "n"), struct.pack("<i", n)))
        assert status == ERROR and f"n = {n}: it is out of its range 1..8" in rig.inst.since(n0)
    rig.free()
    configuring = Rig(fmu, 8)
    assert configuring.call("EnterConfigurationMode") == OK and configuring.inst.set(["n"], [9]) == OK
    status, state = configuring.deserialize(configuring.serialize())
    assert status == OK and configuring.inst.set_state(state) == OK
    assert configuring.call("ExitConfigurationMode") == ERROR  # as from the instance that set n = 9
    configuring.free()


def test_nan_over_the_law_copy_is_refused_naming_it(implicit: tuple[Rig, dict]) -> None:
    """The crafted state that crashed the host (tests/regressions/test_fmu_state_crash.py), field by field:
    NaN bytes over params.law and params.n, or params.law / params.n / ref.n other than law / n once
    initialization is over."""
    rig, table = implicit
    data = rig.serialize()
    at = _at(table, "params.law")
    _refuses(rig, _put(data, at, NAN8), "params.n = 2146959360")  # NaN's low half is 0: params.law = 0 is a law
    _refuses(rig, _put(data, at, struct.pack("<i", 3)), "params.law")
    _refuses(rig, _put(data, _at(table, "params.n"), struct.pack("<i", 1)), "params.n")
    _refuses(rig, _put(data, _at(table, "ref.n"), struct.pack("<i", 1)), "ref.n")


# ---- models without a field table (the plants): a refusal names the declared variable -----------------------


@pytest.mark.parametrize("v", (2, 3), ids=("fmi2", "fmi3"))
@pytest.mark.parametrize("model", ("servo", "chain3"))
def test_a_plants_cached_output_that_its_state_does_not_give_is_refused_naming_it(
    tmp_path: Path, model: str, v: int
) -> None:
    """A plant FMU keeps no field table: its state is checked by its declared variables, and its clean outputs are
    computed again from the state. The nominal model h0[1] an output holds, changed by someone who knows the
    format (checksum recomputed), is refused, the variable named, and the instance keeps its own values."""
    fmu = unzip(fmu_dir() / f"ntsmc_{model}_fmi{v}.fmu", tmp_path / model)
    with Instance(fmu, name="p", logging_on=True) as f:
        assert f.enter_init(0.0) == OK and f.exit_init() == OK, f.text()
        assert f.do_step(0.0, 1e-3) == OK, f.text()
        h0 = f.real(["h0[1]"])[0]  # a get: the outputs are clean, and the state says so
        status, state = f.get_state()
        assert status == OK, f.text()
        status, data = f.serialize(state)
        assert status == OK and f.free_state(state) == OK, f.text()
        packed = struct.pack("<d", h0)
        at = data.find(packed)
        assert at > CHECKSUM_OFFSET and data.count(packed) == 1, "h0[1]'s one copy in the state"
        bad = _with_checksum(data[:at] + struct.pack("<d", h0 + 1.0) + data[at + 8 :])
        n0 = len(f.messages)
        status, state = f.deserialize(bad)
        if status == OK:
            status = f.set_state(state)
            assert f.free_state(state) == OK
        said = " ".join(m for _, _, m in f.messages[n0:])
        assert status == ERROR, said
        assert f"the FMU state holds h0[1] (byte {at}:" in said, said
        assert f.real(["h0[1]"]) == [h0]


@pytest.mark.parametrize("v", (2, 3), ids=("fmi2", "fmi3"))
@pytest.mark.parametrize("model", ("plant", "servo", "chain3"))
def test_a_nan_over_any_declared_value_of_a_plants_state_is_refused_naming_it(
    tmp_path: Path, model: str, v: int
) -> None:
    """Every Float64 variable of a plant whose value the state holds once (its parameters, its state and outputs
    after a step: distinct doubles), set to NaN by someone who knows the format, is refused by its own name."""
    fmu = unzip(fmu_dir() / f"ntsmc_{model}_fmi{v}.fmu", tmp_path / model)
    with Instance(fmu, name="p", logging_on=True) as f:
        assert f.enter_init(0.0) == OK and f.exit_init() == OK, f.text()
        assert f.set([x.name for x in fmu.variables if x.kind == "input"][:1], [0.7]) == OK, f.text()
        assert f.do_step(0.0, 1e-3) == OK, f.text()
        names = [x.name for x in fmu.variables if x.type == "Float64" and x.kind != "independent"]
        values = f.real(names)
        status, state = f.get_state()
        assert status == OK, f.text()
        status, data = f.serialize(state)
        assert status == OK and f.free_state(state) == OK, f.text()
        tried = []
        for name, value in zip(names, values):
            packed = struct.pack("<d", value)
            if data.count(packed) != 1:
                continue  # a value the state holds more than once (0, 1, a shared default): its bytes are not its own
            at = data.find(packed)
            n0 = len(f.messages)
            status, bad = f.deserialize(_with_checksum(data[:at] + struct.pack("<d", math.nan) + data[at + 8 :]))
            assert status == ERROR, (name, f.since(n0))
            assert f"the FMU state holds {name} = nan; every value must be finite" in f.since(n0), (name, f.since(n0))
            tried.append(name)
        assert len(tried) >= 4, tried  # at least the state q, qdot of a joint (the plant's and the servo's)
        assert f.real(names) == values  # every refusal left the instance as it was


PLANT_MARK = 1.2345678901234567  # kg: a mass no other value of the plant's state has


@pytest.mark.parametrize("v", (2, 3), ids=("fmi2", "fmi3"))
def test_a_plants_parameters_are_checked_in_a_restored_state_once_initialization_is_over(
    tmp_path: Path, v: int
) -> None:
    """The plant (no field table) checks its parameters' ranges in a restored state as ExitInitializationMode
    does: a step-mode state whose m1 was made −1 (checksum recomputed) is refused naming m1, while an Instantiated
    state holding m1 = −1 (a set before initialization is the master's to make; ExitInitializationMode will
    refuse it) is one the FMU produces and restores."""
    fmu = unzip(fmu_dir() / f"ntsmc_plant_fmi{v}.fmu", tmp_path / "plant")
    with Instance(fmu, name="p", logging_on=True) as f:
        assert f.set(["m1"], [-1.0]) == OK, f.text()  # Instantiated: any value, checked when initialization ends
        status, state = f.get_state()
        assert status == OK, f.text()
        status, early = f.serialize(state)
        assert status == OK and f.free_state(state) == OK, f.text()
        status, back = f.deserialize(early)
        assert status == OK and f.set_state(back) == OK and f.free_state(back) == OK, f.text()
        assert f.set(["m1"], [PLANT_MARK]) == OK
        assert f.enter_init(0.0) == OK and f.exit_init() == OK, f.text()
        assert f.do_step(0.0, 1e-3) == OK, f.text()
        status, state = f.get_state()
        assert status == OK, f.text()
        status, data = f.serialize(state)
        assert status == OK and f.free_state(state) == OK, f.text()
        n0 = len(f.messages)
        status, bad = f.deserialize(_patch(data, PLANT_MARK, -1.0))
        assert status == ERROR and "m1" in f.since(n0), f.since(n0)
        assert f.real(["m1"]) == [PLANT_MARK]


@pytest.mark.parametrize("v", (2, 3), ids=("fmi2", "fmi3"))
@pytest.mark.parametrize("model", ("plant", "servo"))
def test_a_plants_boolean_patched_above_one_in_its_state_is_refused_naming_it(
    tmp_path: Path, model: str, v: int
) -> None:
    """A plant's Boolean parameter (friction) holds 0 or 1 in its state; the byte set to 7 by someone who knows
    the format (checksum recomputed) is refused by the variable's name, and the instance keeps its own values.
    The byte is found as the one that differs between the states of two instances that differ only in it."""
    fmu = unzip(fmu_dir() / f"ntsmc_{model}_fmi{v}.fmu", tmp_path / model)
    states = []
    for friction in (True, False):
        with Instance(fmu, name="p", logging_on=True) as f:
            assert f.enter_init(0.0) == OK, f.text()
            assert f.set(["friction"], [friction], "Boolean") == OK, f.text()
            assert f.exit_init() == OK, f.text()
            status, state = f.get_state()
            assert status == OK, f.text()
            status, data = f.serialize(state)
            assert status == OK and f.free_state(state) == OK, f.text()
            states.append(data)
    on, off = states
    (at,) = [k for k in range(CHECKSUM_OFFSET + 4, len(on)) if on[k] != off[k]]  # friction's one byte
    assert (on[at], off[at]) == (1, 0)
    with Instance(fmu, name="p", logging_on=True) as f:
        assert f.enter_init(0.0) == OK and f.exit_init() == OK, f.text()
        before = f.real(["q[1]"])
        n0 = len(f.messages)
        status, state = f.deserialize(_with_checksum(on[:at] + b"\x07" + on[at + 1 :]))
        assert status == ERROR and not state.value, f.since(n0)
        assert "the FMU state holds friction = 7, which is not a boolean" in f.since(n0), f.since(n0)
        assert f.real(["q[1]"]) == before


@pytest.mark.parametrize("v", (2, 3))
@pytest.mark.parametrize("model", ("controller", "plant"))
def test_the_state_right_after_reset_is_a_new_instances_byte_for_byte(
    unzipped_fmu: Callable[[str, int], FMU], model: str, v: int
) -> None:
    """Reset clears every byte of the model's data before it writes the start values: the serialized state
    taken right after Reset, of an instance that had run with a tuned parameter and a compensated or driven
    loop, is that of a new instance to the byte (a field the start values leave alone would keep what Reset
    wrote there), and so is the state after both enter and leave initialization."""
    fmu = unzipped_fmu(model, v)
    used, new = Instance(fmu, name="used", logging_on=True), Instance(fmu, name="new", logging_on=True)
    try:
        assert used.enter_init(0.0) == OK, used.text()
        inputs = STATE if model == "controller" else ["tau[1]", "tau[2]"]
        if model == "controller":
            assert used.set(["compensate_delay"], [True]) == OK and used.set(["k1[2]"], [MARK]) == OK, used.text()
        assert used.exit_init() == OK, used.text()
        for k in range(30):
            assert used.set(inputs, [1.3 - 0.01 * k, 0.3, 0.2 * k, -0.1][: len(inputs)]) == OK, used.text()
            assert used.do_step(k * H, H) == OK, used.text()
        assert used.reset() == OK, used.text()
        assert used.fingerprint()[CHECKSUM_OFFSET + 4 :] == new.fingerprint()[CHECKSUM_OFFSET + 4 :]
        for inst in (used, new):
            assert inst.enter_init(0.0) == OK and inst.exit_init() == OK, inst.text()
        assert used.fingerprint() == new.fingerprint()
    finally:
        used.free()
        new.free()


@pytest.mark.parametrize("layout_name", ["fmi2", "fmi3", "fmi3-array-n8"])
def test_clean_outputs_the_state_cannot_compute_are_refused(layout_name: str, tmp_path: Path) -> None:
    """A state with its outputs marked computed (isDirtyValues = 0) holds outputs its inputs define: the
    external nominal model M0 = 0 (its n x n elements), finite but not positive definite, checksum
    recomputed, gives no outputs, and the state is refused saying so (the same M0 with the outputs marked stale is
    restored: a master may set such an input, and the law refuses it at the next read, as it does here)."""
    layout = LAYOUTS[layout_name]
    rig = stepped_rig(layout_fmu(layout, tmp_path), layout, options={**LIVE, "use_external_model": True})
    table = field_table(layout)
    try:
        assert rig.outputs()[0] == OK, rig.inst.text()  # the outputs of the current inputs, computed
        data = rig.serialize()
        assert struct.unpack_from("<i", data, _at(table, "isDirtyValues"))[0] == 0
        zero = data  # the n x n elements in use, rows NMAX apart
        for k in (i * NMAX + j for i in range(rig.n) for j in range(rig.n)):
            zero = _put(zero, _at(table, "M0", k), struct.pack("<d", 0.0))
        _refuses(rig, zero, "isDirtyValues = 0", "do not define")
        stale = _put(zero, _at(table, "isDirtyValues"), struct.pack("<i", 1))
        status, state = rig.deserialize(stale)
        assert status == OK and rig.inst.set_state(state) == OK and rig.inst.free_state(state) == OK, rig.inst.text()
        n0 = len(rig.inst.messages)
        assert rig.outputs()[0] == ERROR and "M0" in rig.inst.since(n0), rig.inst.since(n0)
    finally:
        rig.free()
