"""ntsmc.verification.mutation's bookkeeping: the kill rate counts killed and surviving mutants only."""

from __future__ import annotations

import json
from pathlib import Path

from ntsmc.verification.mutation import MUTANTS, markdown, merge, summarize


def _o(mid: str, status: str, **kw: object) -> dict[str, object]:
    return {
        "id": mid,
        "path": "p",
        "status": status,
        "seconds": 1.0,
        "killed_by": "",
        "verify_exit": None,
        "note": "",
        "equivalent": "",
        "detail": [],
        **kw,
    }


def test_the_kill_rate_leaves_out_stale_equivalent_and_non_compiling_mutants() -> None:
    s = summarize(
        [
            _o("a", "killed", killed_by="t::x"),
            _o("b", "survived"),
            _o("c", "stale"),
            _o("d", "ambiguous"),
            _o("e", "equivalent", equivalent="why"),
            _o("f", "build-error"),
        ]
    )
    assert (s["counted"], s["killed"], s["kill_rate"]) == (2, 1, 0.5)
    assert (
        s["survivors"] == ["b"] and s["stale"] == ["c", "d"] and s["equivalent"] == ["e"] and s["build_errors"] == ["f"]
    )
    md = markdown(s)
    assert "1 of 2 counted mutants killed (50.0 %)" in md and "Survivors: `b`" in md and "| why |" in md


def test_a_later_run_replaces_an_earlier_outcome(tmp_path: Path) -> None:
    first, second = MUTANTS[0].id, MUTANTS[1].id
    (tmp_path / "1.json").write_text(json.dumps({"outcomes": [_o(second, "survived"), _o(first, "killed")]}))
    (tmp_path / "2.json").write_text(json.dumps({"outcomes": [_o(second, "killed")]}))
    s = merge([tmp_path / "1.json", tmp_path / "2.json"])
    assert [o["id"] for o in s["outcomes"]] == [first, second]  # in the order of the list
    assert s["kill_rate"] == 1.0


def test_every_mutant_id_is_unique_and_changes_its_snippet() -> None:
    assert len({m.id for m in MUTANTS}) == len(MUTANTS)
    assert all(m.original != m.replacement for m in MUTANTS)


def test_every_mutant_snippet_occurs_once_in_its_file() -> None:
    # a snippet the code no longer has (stale) or has twice (ambiguous) is a mutant that silently never runs:
    # the kill rate would then be measured on fewer bugs than the list claims
    from ntsmc.verification.mutation import ROOT

    counts = {m.id: (ROOT / m.path).read_text().count(m.original) for m in MUTANTS}
    assert {k: n for k, n in counts.items() if n != 1} == {}
