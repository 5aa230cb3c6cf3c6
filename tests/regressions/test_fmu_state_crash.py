"""A crafted FMU state must never crash the host (found by an adversarial scan of the serialized state).

The two-joint controller's state (FMI 2 and FMI 3, 5,808 bytes; 3,120 when found) holds, besides the parameter
law, the copy params.law that the core dispatches on and the joint count params.n it indexes its per-joint arrays with.
Eight NaN bytes written over bytes 77-84 (the padding after the two booleans, params.law and the first
byte of params.n), with the CRC-32 recomputed, were accepted by DeserializeFMUState and SetFMUState; the
next GetReal / GetFloat64 then ran the law for some two billion joints and ended the process with SIGSEGV.

Fixed in fmu_src/Controller/model.c and fmu_src/fmi/cosimulation.c: every field the state restores is
checked before anything reads it. The crafted state is restored in a child process, so that a crash fails
this test instead of ending the test run.
"""

from __future__ import annotations

import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

CHILD = textwrap.dedent(
    """
    import struct, sys, zlib
    sys.path.insert(0, sys.argv[1])
    from fmi_driver import unzip, Instance, OK, ERROR
    fmu = unzip(sys.argv[2], sys.argv[3])
    inst = Instance(fmu, logging_on=True)
    inst.init()
    assert inst.set(["q[1]", "q[2]"], [1.3, 0.3]) == OK
    assert inst.do_step(0.0, 1e-4) == OK
    before = inst.real(["tau[1]", "tau[2]"])
    status, s = inst.get_state()
    status, data = inst.serialize(s)
    assert len(data) == 5808, len(data)  # the layout the offsets below are of (STATE_FORMAT 7)
    raw = bytearray(data)
    raw[77:85] = struct.pack("<d", float("nan"))
    raw[12:16] = bytes(4)
    raw[12:16] = struct.pack("<I", zlib.crc32(bytes(raw)))
    status, patched = inst.deserialize(bytes(raw))
    if status == OK:
        status = inst.set_state(patched)
    print("restore", status)
    print("tau", inst.real(["tau[1]", "tau[2]"]) == before)
    print("errors", " | ".join(inst.errors()))
    """
)


@pytest.mark.parametrize("fmi", [2, 3])
def test_nan_over_the_law_copy_is_refused_without_a_crash(
    fmu_paths: dict[tuple[str, int], Path], tmp_path: Path, fmi: int
) -> None:
    tests = Path(__file__).resolve().parents[1]
    run = subprocess.run(
        [sys.executable, "-c", CHILD, str(tests), str(fmu_paths["controller", fmi]), str(tmp_path / "fmu")],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert run.returncode == 0, f"the child ended with {run.returncode}: {run.stderr[-2000:]}"
    lines = dict(line.split(" ", 1) for line in run.stdout.splitlines())
    assert lines["restore"] == "3", run.stdout  # Error
    assert lines["tau"] == "True", run.stdout  # the instance is unchanged and still computes its outputs
    assert "params.law" in lines["errors"] or "padding" in lines["errors"], run.stdout
