"""FMU state of the controller and plant FMUs: get/set and serialization round trips, bit for bit and
into another instance, and refusal of buffers that are not a state of the FMU.
"""

from __future__ import annotations

import math
from typing import Callable

import pytest

from fmi_driver import ALL, ERROR, IDS, OK, TS, Instance

# ---- FMU state ----------------------------------------------------------------------


def _drive(f: Instance, model: str, k0: int, n: int) -> list[list[float]]:
    """n steps from t = k0 Ts with deterministic inputs; the outputs after each."""
    rows = []
    for k in range(k0, k0 + n):
        if model == "controller":
            x = [1.0 + 0.1 * math.sin(k), 0.5, 0.2 * math.cos(k), -0.1]
            assert f.set(["q[1]", "q[2]", "qdot[1]", "qdot[2]"], x) == OK
            names = ["tau[1]", "tau[2]", "s[1]", "s[2]", "z[1]", "z[2]"]
        else:
            assert f.set(["tau[1]", "tau[2]"], [20.0 * math.sin(0.01 * k), 5.0]) == OK
            names = ["q[1]", "q[2]", "qdot[1]", "qdot[2]"]
        rows.append(f.real(names))
        assert f.do_step(k * TS, TS) == OK, f.text()
        rows.append(f.real(names))
    return rows


@pytest.mark.parametrize("model,v", ALL, ids=IDS)
def test_fmu_state_get_set_and_serialization_round_trip_bit_exactly(unzipped_fmu: Callable, model: str, v: int) -> None:
    with Instance(unzipped_fmu(model, v)) as f, Instance(unzipped_fmu(model, v), name="second") as g:
        f.init()
        g.init()
        _drive(f, model, 0, 150)
        st, s = f.get_state()
        assert st == OK
        first = _drive(f, model, 150, 300)
        assert f.set_state(s) == OK
        assert _drive(f, model, 150, 300) == first  # == on floats: bit for bit
        st, data = f.serialize(s)
        assert st == OK and len(data) > 0
        st, s2 = f.deserialize(data)
        assert st == OK
        assert f.serialize(s2) == (OK, data)
        assert g.set_state(s2) == OK  # into another instance
        assert _drive(g, model, 150, 300) == first
        st, s3 = f.get_state(s2)  # overwriting a state returned before
        assert st == OK and s3.value == s2.value
        n0 = len(f.messages)
        assert f.deserialize(data[:-1])[0] == ERROR and "bytes" in f.since(n0)
        assert f.deserialize(bytes(len(data)))[0] == ERROR  # zeros: not a state of this FMU
        assert f.free_state(s) == OK and f.free_state(s2) == OK
        assert s.value is None


def test_fmu_state_of_another_model_is_refused(unzipped_fmu: Callable) -> None:
    with Instance(unzipped_fmu("controller", 3)) as c, Instance(unzipped_fmu("plant", 3)) as p:
        c.init()
        p.init()
        st, s = p.get_state()
        st, data = p.serialize(s)
        assert st == OK
        n0 = len(c.messages)
        assert c.deserialize(data)[0] == ERROR
        assert "bytes" in c.since(n0)  # the sizes differ
        st, own = c.get_state()
        st, cdata = c.serialize(own)
        n0 = len(c.messages)
        assert c.deserialize(data + cdata[len(data) :])[0] == ERROR  # right size, plant's header
        assert "not a state of this FMU" in c.since(n0)
        p.free_state(s)
        c.free_state(own)
