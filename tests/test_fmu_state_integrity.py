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
from typing import Callable

import pytest

from fmi_driver import ERROR, FMU, OK, Instance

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


def _patch(data: bytes, old: float, new: float) -> bytes:
    at = data.find(struct.pack("<d", old))
    assert at > CHECKSUM_OFFSET and data.count(struct.pack("<d", old)) == 1, "the marked value must occur once"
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
    _refused(ctrl, _patch(ctrl.serialize(), tau, math.nan), "tau[1]", "finite")


def test_another_format_is_refused(ctrl: Controller) -> None:
    raw = bytearray(ctrl.serialize())
    raw[8:12] = struct.pack("<I", 1)  # the format field: an older layout
    _refused(ctrl, _with_checksum(bytes(raw)), "format 1")


def test_a_truncated_state_is_refused(ctrl: Controller) -> None:
    data = ctrl.serialize()
    status, state = ctrl.inst.deserialize(data[:-8])
    assert status == ERROR and not state.value
    assert any("bytes" in m for m in ctrl.messages)
