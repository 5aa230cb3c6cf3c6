"""A serialized FMU state cannot smuggle bad values: SetFMUState / DeserializeFMUState validate what they
would restore exactly as SetReal and ExitInitializationMode do, and a format version and a CRC-32 over its
bytes reject anything the FMU did not write. A refused state leaves the instance unchanged.

Driven through fmpy's own FMI classes (an implementation independent of ntsmc's), FMI 2 and FMI 3.
"""

from __future__ import annotations

import math
import shutil
import struct
import tempfile
import zlib
from collections.abc import Iterator
from pathlib import Path

import pytest
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave, defaultCallbacks, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE
from fmpy.fmi3 import FMU3Slave

from ntsmc.fmu import locate

CHECKSUM_OFFSET = 12  # magic, size, format, then the CRC-32 (fmu_src/fmi/cosimulation.c, FMUStateData)
MARK = 9.123456789012345  # a value no variable has by chance, to find a parameter's bytes in the state


class Controller:
    """One controller instance in step mode with a distinctive k1[1], and the messages it logged."""

    def __init__(self, fmi: int) -> None:
        path = locate("controller", fmi)
        self.md = read_model_description(str(path))
        self.dir = extract(str(path), tempfile.mkdtemp(prefix="ntsmc-state-"))
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.messages: list[str] = []
        kw = dict(guid=self.md.guid, unzipDirectory=self.dir, instanceName="c",
                  modelIdentifier=self.md.coSimulation.modelIdentifier)
        if fmi == 2:
            self.fmu = FMU2Slave(**kw)
            self.fmu.instantiate(callbacks=self._fmi2_callbacks(), loggingOn=True)
            self.fmu.setupExperiment(startTime=0.0)
        else:
            self.fmu = FMU3Slave(**kw)
            self.fmu.instantiate(loggingOn=True, logMessage=self._fmi3_logger())
        self.fmi = fmi
        self.fmu.enterInitializationMode() if fmi == 2 else self.fmu.enterInitializationMode(startTime=0.0)
        self.set("k1[1]", MARK)
        self.fmu.exitInitializationMode()
        self.set("q[1]", 1.3)
        self.set("q[2]", 0.3)
        self.fmu.doStep(0.0, 1e-4)

    def _fmi2_callbacks(self) -> fmi2CallbackFunctions:
        def log(env: object, name: bytes, status: int, category: bytes, message: bytes) -> None:
            self.messages.append(message.decode(errors="replace"))

        self._keep = fmi2CallbackLoggerTYPE(log)
        cb = fmi2CallbackFunctions()
        cb.logger = self._keep
        cb.allocateMemory, cb.freeMemory = defaultCallbacks.allocateMemory, defaultCallbacks.freeMemory
        return cb

    def _fmi3_logger(self):  # type: ignore[no-untyped-def]
        from fmpy.fmi3 import fmi3LogMessageCallback

        def log(env: object, status: int, category: bytes, message: bytes) -> None:
            self.messages.append(message.decode(errors="replace"))

        self._keep = fmi3LogMessageCallback(log)
        return self._keep

    def set(self, name: str, value: float) -> None:
        if self.fmi == 2:
            self.fmu.setReal([self.vr[name]], [value])
        else:
            self.fmu.setFloat64([self.vr[name]], [value])

    def get(self, name: str) -> float:
        return (self.fmu.getReal if self.fmi == 2 else self.fmu.getFloat64)([self.vr[name]])[0]

    def serialize(self) -> bytes:
        state = self.fmu.getFMUState()
        data = bytes(self.fmu.serializeFMUState(state))
        self.fmu.freeFMUState(state)
        return data

    def restore(self, data: bytes) -> None:
        state = self.fmu.deserializeFMUState(data)
        self.fmu.setFMUState(state)
        self.fmu.freeFMUState(state)

    def close(self) -> None:
        self.fmu.terminate()
        self.fmu.freeInstance()
        shutil.rmtree(self.dir, ignore_errors=True)


@pytest.fixture(params=(2, 3), ids=("fmi2", "fmi3"))
def ctrl(request: pytest.FixtureRequest) -> Iterator[Controller]:
    c = Controller(request.param)
    yield c
    c.close()


def _with_checksum(data: bytes) -> bytes:
    """The same bytes with a correct CRC-32: a patch made by someone who knows the format."""
    raw = bytearray(data)
    raw[CHECKSUM_OFFSET:CHECKSUM_OFFSET + 4] = b"\0\0\0\0"
    raw[CHECKSUM_OFFSET:CHECKSUM_OFFSET + 4] = struct.pack("<I", zlib.crc32(bytes(raw)))
    return bytes(raw)


def _patch(data: bytes, old: float, new: float) -> bytes:
    at = data.find(struct.pack("<d", old))
    assert at > CHECKSUM_OFFSET and data.count(struct.pack("<d", old)) == 1, "the marked value must occur once"
    return _with_checksum(data[:at] + struct.pack("<d", new) + data[at + 8:])


def _refused(c: Controller, data: bytes, *words: str) -> None:
    before = [c.get(n) for n in ("tau[1]", "tau[2]", "s[1]", "z[1]", "k1[1]")]
    n = len(c.messages)
    with pytest.raises(Exception):  # fmpy raises on the Error status
        c.restore(data)
    text = " ".join(c.messages[n:])
    for w in words:
        assert w in text, text
    assert [c.get(n) for n in ("tau[1]", "tau[2]", "s[1]", "z[1]", "k1[1]")] == before  # the instance is unchanged


def test_an_unchanged_state_round_trips(ctrl: Controller) -> None:
    data = ctrl.serialize()
    tau = ctrl.get("tau[1]")
    ctrl.restore(data)
    assert ctrl.get("tau[1]") == tau and ctrl.get("k1[1]") == MARK
    assert _with_checksum(data) == data  # the stored checksum is the CRC-32 this test computes


def test_one_flipped_byte_is_refused(ctrl: Controller) -> None:
    data = bytearray(ctrl.serialize())
    at = data.find(struct.pack("<d", MARK))
    data[at + 3] ^= 0x10
    _refused(ctrl, bytes(data), "checksum")


@pytest.mark.parametrize("value, words", [(-9.0, ("k1[1]", "must be finite and > 0")),
                                          (math.nan, ("k1[1]", "finite"))])
def test_a_patched_gain_is_refused_even_with_a_valid_checksum(ctrl: Controller, value: float,
                                                             words: tuple[str, ...]) -> None:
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
    with pytest.raises(Exception):
        ctrl.fmu.deserializeFMUState(data[:-8])
    assert any("bytes" in m for m in ctrl.messages)


