"""The deductive proof of the torque limit and the integrator's box (verification/wp.py): WP proves the clamp's
contract, the proof is not vacuous (a false postcondition is not proved), the real model's argument holds for the
body (comparisons and a negation only), and both actuator steps apply the proved clamp to every joint.

Needs frama-c, why3 and z3 on PATH: ./run installs Debian's frama-c-base and why3 (as root with apt), z3 comes
with the z3-solver package; a missing one fails with what to install. A proof takes about a second.
"""

from __future__ import annotations

import json
import re
import shutil
from pathlib import Path

import pytest

from ntsmc.verification import wp

ROOT = Path(__file__).resolve().parents[1]
RECORD = ROOT / "benchmarks" / "results" / "wp.json"


@pytest.fixture(scope="module")
def proof() -> dict[str, object]:
    try:
        return wp.run()
    except RuntimeError as exc:
        pytest.fail(str(exc))


def test_wp_proves_every_goal_of_the_clamps_contract(proof: dict[str, object]) -> None:
    assert proof["error"] == "", proof["error"]
    assert proof["functions"] == ["clamp"]
    # the postcondition and the assigns clause, each a goal WP names
    names = [g["goal"] for g in proof["by_goal"]]
    assert any("clamp_ensures_within" in n for n in names), names
    assert any("clamp_assigns" in n for n in names), names
    assert proof["proved"] == proof["goals"] == len(names), proof["by_goal"]
    assert all(g["status"] == "Valid" for g in proof["by_goal"])


def test_wp_does_not_prove_a_false_bound(tmp_path: Path) -> None:
    # the same clamp with a postcondition off by the sign of its lower end: false for any t > 0 and v = -t
    src = wp.SOURCE.read_text(encoding="utf-8")
    good = "(-t <= \\result && \\result <= t)"
    assert good in src
    bad = tmp_path / "ntsmc_actuator.c"
    bad.write_text(src.replace(good, "(t <= \\result && \\result <= t)"), encoding="utf-8")
    seeded = wp.run(source=bad, timeout=3)  # a false goal runs to the prover's timeout
    assert seeded["goals"] >= 1 and seeded["proved"] < seeded["goals"], seeded["by_goal"]
    assert any("within" in g["goal"] and g["status"] != "Valid" for g in seeded["by_goal"]), seeded["by_goal"]


def test_the_clamp_body_has_only_comparisons_and_a_negation() -> None:
    """What makes the real model exact for it (wp.MODEL_ARGUMENT): no +, *, / and every - a unary one (after
    a comparison, a ?, a : or an opening parenthesis), no call."""
    body = re.sub(r"\s+", " ", wp.body("clamp")).strip()
    assert not re.search(r"[+*/]", body), body
    for m in re.finditer(r"-", body):
        assert re.search(r"[<>?:(] ?$", body[: m.start()]), body
    assert not re.search(r"\w\(", body.replace("return", "")), body


def test_the_saturation_and_the_integrators_box_are_the_proved_clamp() -> None:
    src = wp.SOURCE.read_text(encoding="utf-8")

    def fn(name: str) -> str:
        m = re.search(rf"NTSMC_EXPORT void {name}\([^)]*\)\s*\{{(.*?)\n\}}", src, re.S)
        assert m is not None, name
        return m[1]

    assert re.search(r"tau\[i\] = clamp\(u\[i\], tau_max\[i\]\)", fn("ntsmc_act_saturate"))
    assert re.search(r"z\[i\] = clamp\(z\[i\] \+ st, Z\[i\]\)", fn("ntsmc_act_conditioned"))
    assert len(re.findall(r"v > t \? t : \(v < -t \? -t : v\)", src)) == 1


def test_the_record_is_what_wp_gives_now(proof: dict[str, object]) -> None:
    record = json.loads(RECORD.read_text(encoding="utf-8"))
    for key in ("functions", "properties", "model", "model_argument", "goals", "proved", "source"):
        assert record[key] == proof[key], key
    assert [g["goal"] for g in record["by_goal"]] and sorted(g["goal"] for g in record["by_goal"]) == sorted(
        g["goal"] for g in proof["by_goal"]
    )


def test_a_missing_tool_is_named_with_what_to_install(monkeypatch: pytest.MonkeyPatch) -> None:
    real = shutil.which
    monkeypatch.setattr(wp.shutil, "which", lambda t: None if t == "why3" else real(t))
    with pytest.raises(RuntimeError, match="why3 not on PATH.*apt-get install"):
        wp.tools()


def test_each_controller_certificate_states_the_functional_proof() -> None:
    from ntsmc.report.certificate import certificate_section

    record = json.loads(RECORD.read_text(encoding="utf-8"))
    report = {"parts": {"benchmarks": {"data": {"wp": record}}}}
    html = certificate_section(report, "ntsmc_controller_fmi2.fmu")
    assert "Functional properties of the controller" in html, html
    assert f"Goals proved: {record['proved']} of {record['goals']}" in html and "<code>clamp</code>" in html
    assert "Functional properties" not in certificate_section(report, "ntsmc_plant_fmi2.fmu")


@pytest.mark.parametrize("tool", ["wp", "eva"])
def test_an_out_that_is_a_file_is_one_line_and_exit_2(
    tool: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from ntsmc.verification import eva

    target = tmp_path / "record.json"
    target.write_text("kept\n", encoding="utf-8")
    assert {"wp": wp.main, "eva": eva.main}[tool](["--out", str(target)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and str(target) in err[0] and "not a directory" in err[0], err
    assert target.read_text(encoding="utf-8") == "kept\n"
