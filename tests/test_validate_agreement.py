"""One validation path: whatever a command refuses about its input, `swarm validate` refuses
first with the same message; what validate passes, the command takes. tests/fuzzing.py runs
each case of its hostile corpus by validate and then by its command (design, optimize, run)
in a child process and compares the verdicts."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))
import fuzzing  # noqa: E402


def verdicts(cases):
    outcomes = fuzzing.run_cases(cases)
    assert [o["id"] for o in outcomes] == [c["id"] for c in cases]
    return outcomes


def disagreements(outcomes):
    return [{k: o[k] for k in ("id", "problem", "stderr")} for o in outcomes if o["problem"]]


def test_validate_refuses_what_the_command_refuses_with_the_same_message():
    cases = [c for c in fuzzing.hostile_cases() if c["says"] is not None]
    outcomes = verdicts(cases)
    assert not disagreements(outcomes), json.dumps(disagreements(outcomes), indent=1)
    for c, o in zip(cases, outcomes):
        said = o["stderr"].split("\n", 1)[0]
        assert o["rc"] == 2 and said.startswith(f"validate: swarm validate: error: {c['says']}"), (c["id"], said)


@pytest.mark.slow
def test_what_validate_passes_the_command_takes():
    # a seed of 2^128 - 1 (fresh members and the envelope derive other seeds from it), a name
    # of 200 characters (the written scenarios add to it), a field gain within float64 range
    cases = [c for c in fuzzing.hostile_cases() if c["says"] is None]
    outcomes = verdicts(cases)
    assert not disagreements(outcomes), json.dumps(disagreements(outcomes), indent=1)
    assert all(o["rc"] in (0, 3) for o in outcomes)


def test_correlation_tables_are_matrices_drawn_as_written():
    outcomes = verdicts(fuzzing.correlation_cases(24, seed=1))
    assert not disagreements(outcomes), json.dumps(disagreements(outcomes), indent=1)
    # the draw covers both verdicts: tables validate refuses and tables it passes and draws
    assert {o["rc"] for o in outcomes} == {0, 2}
