"""Property tests of the command line (hypothesis): mutated scenario files and random
designs never give a traceback, a signal or a time-out; every command exits 0 or with a
clean exit 2. The commands run in a child process (tests/fuzzing.py) with a time-out per
case. The fast profile runs in the default suite; the long one is marked slow."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

sys.path.insert(0, str(Path(__file__).resolve().parent))
import fuzzing  # noqa: E402

TEXTS = {b: (fuzzing.ROOT / "scenarios" / b).read_text() for b in fuzzing.BASES}

op = st.one_of(
    st.tuples(st.sampled_from(("scale", "set", "delete", "misspell", "wrap")), st.integers(0, 10**6),
              st.integers(0, 10**6)),
    st.tuples(st.sampled_from(fuzzing.TEXT_OPS), st.integers(0, 10**6), st.integers(0, 10**6)))
mutant = st.tuples(st.sampled_from(fuzzing.BASES), st.lists(op, min_size=1, max_size=3))

number = st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.floats(0.01, 60.0), st.integers(-3, 60))
design = st.fixed_dictionaries({k: number for k in ("l1", "l2", "c1", "c2")},
                               optional={k: number for k in ("lmax1", "lmax2")})


def check(cases):
    outcomes = fuzzing.run_cases(cases)
    bad = [o for o in outcomes if o["problem"]]
    assert not bad, json.dumps(fuzzing.summary(outcomes, len(cases), 0.0)["problems"], indent=1)
    return outcomes


def scenario_batch(batch):
    return [(f"{i}:{base}:{ops}", fuzzing.mutate(TEXTS[base], ops)) for i, (base, ops) in enumerate(batch)]


def design_batch(batch):
    return [(f"{i}:{d}:{f}", fuzzing.design_scenario(d, fuzzing.FIELDS[f])) for i, (d, f) in enumerate(batch)]


FAST = settings(max_examples=2, deadline=None, suppress_health_check=list(HealthCheck), database=None)
LONG = settings(max_examples=12, deadline=None, suppress_health_check=list(HealthCheck), database=None)


@FAST
@given(st.lists(mutant, min_size=8, max_size=8))
def test_mutated_scenarios_exit_cleanly(batch):
    check(scenario_batch(batch))


@FAST
@given(st.lists(st.tuples(design, st.integers(0, len(fuzzing.FIELDS) - 1)), min_size=6, max_size=6))
def test_random_designs_exit_cleanly(batch):
    outcomes = check(design_batch(batch))
    assert all(o["rc"] in (0, 2) for o in outcomes)


@pytest.mark.slow
@LONG
@given(st.lists(mutant, min_size=25, max_size=25))
def test_mutated_scenarios_exit_cleanly_long(batch):
    check(scenario_batch(batch))


@pytest.mark.slow
@LONG
@given(st.lists(st.tuples(design, st.integers(0, len(fuzzing.FIELDS) - 1)), min_size=20, max_size=20))
def test_random_designs_exit_cleanly_long(batch):
    check(design_batch(batch))


def test_judge_tells_clean_from_unclean():
    assert fuzzing.judge(0, "", None) is None
    assert fuzzing.judge(2, "swarm run: error: x: bad\n", None) is None
    assert fuzzing.judge(2, "swarm run: warning: w\nswarm run: error: x\n", None) is None
    assert fuzzing.judge(2, "line one\nswarm run: error: x\n", None) == "unclean exit 2"
    assert fuzzing.judge(1, "Traceback (most recent call last):\n", None) == "traceback"
    assert fuzzing.judge(None, "", "Traceback ...") == "traceback"
    assert fuzzing.judge(1, "", None) == "exit 1"


def test_child_reports_a_hang_and_goes_on():
    """A case that never ends is reported as a hang (the per-case alarm) and the next case
    still runs: the harness can see what it is meant to see."""
    hang = b"[scenario]\nname = 'hang'\n"  # validate is fast; the alarm is set far below it
    outcomes = fuzzing.run_cases([("a", hang), ("b", hang)], timeout=1e-6)
    assert [o["problem"] for o in outcomes] == ["hang", "hang"]


FOUND = [  # mutations the 1,000-case fuzz run found (tests/fuzzing.py --cases 1000 --seed 1), now clean
    ("paper-independent-control.toml", [("set", 52158, 176741)]),  # run.cycles = 2^32: engine traceback
    ("design-paper-pair.toml", [("set", 794558, 820268)]),  # a 100,000-character value echoed back
    ("paper-independent-control.toml", [("scale", 517593, 907535)]),  # every ramp listed as unsafe
    # and by later runs (--seed 78): run.cycles = 1e308, passed by validate, an engine traceback in run
    ("paper-independent-control.toml", [("set", 679890, 551797)]),
    # and by every leaf set to every extreme: run.samples_per_period = 2^31 - 1, whose recorded period
    # (one sample more) the engine refused with a traceback
    ("paper-triangle-optimum.toml", [("set", 20, 20)]),
]


def test_mutate_scales_an_int_beyond_float64_as_it_is():
    """A leaf set to an int beyond float64, then scaled: the mutation keeps the int (the
    harness itself failed on it, --seed 77)."""
    text = TEXTS["paper-triangle-optimum.toml"]
    huge = fuzzing.EXTREMES.index(10**400)
    for f in range(len(fuzzing.FACTORS)):
        assert str(10**400).encode() in fuzzing.mutate(text, [("set", 3, huge), ("scale", 3, f)])


def test_fuzz_findings_stay_fixed():
    check(scenario_batch(FOUND))


def test_fault_cases_exit_cleanly():
    """Special files as the scenario, peers that are not Dask, bit flips in a part: clean
    exits, and a damaged part is never read back as other numbers."""
    cases = [(f"f{i}", k, r) for i, (k, r) in enumerate([("special", 1), ("peer", 3), ("bitflip", 4),
                                                          ("bitflip", 5)])]
    outcomes = check(cases)
    assert {o["cmd"] for o in outcomes} == {"special", "peer", "bitflip"}


def test_security_files_and_damaged_recording_headers_are_told_truly():
    """Every kind of [cluster] security file is refused by validate naming its key (good files
    pass); a recording with a changed header byte is never complete and inspect exits 2."""
    kinds = fuzzing.SECURITY_KINDS
    picks = [r for r in range(400) if fuzzing.random.Random(r).choice(kinds) in ("good", "fifo", "nul", "mismatched")]
    cases = [(f"s{r}", "security", r) for r in picks[:4]] + [(f"h{r}", "rrd-header", r) for r in range(4)]
    outcomes = check(cases)
    assert {o["cmd"] for o in outcomes} == {"security", "rrd-header"}


@pytest.mark.slow
def test_code_changes_between_resumed_runs_and_signals_while_a_cluster_closes_are_told_truly():
    def draw(r):  # what fault_signal_close draws first: the signal, then the line it is sent at
        rng = fuzzing.random.Random(r)
        return rng.choice(("INT", "TERM")), rng.choice(("before", "closing"))

    picks = {draw(r): r for r in range(100, 0, -1)}  # one case of each signal at each moment
    check([("c1", "resume-code", 1)] + [(f"g{r}", "signal-close", r) for r in picks.values()])


@pytest.mark.slow
@LONG
@given(st.lists(st.tuples(st.sampled_from(fuzzing.FAULTS), st.integers(0, 10**9)), min_size=6, max_size=6))
def test_fault_cases_exit_cleanly_long(batch):
    check([(f"f{i}", k, r) for i, (k, r) in enumerate(batch)])


def test_new_extremes_are_refused_cleanly():
    """Numbers beyond float64, non-numeric and nested arrays, dates, huge grid products and
    a newline in a job-script value, set on every leaf of a shipped scenario."""
    text = TEXTS["paper-triangle-optimum.toml"]
    first = fuzzing.EXTREMES.index(10**400)
    cases = [(f"x{v}:{leaf}", fuzzing.mutate(text, [("set", leaf, v)]))
             for v in range(first, len(fuzzing.EXTREMES)) for leaf in (3, 7, 11)]
    check(cases)


def test_every_leaf_mode_sets_each_leaf_of_each_base_to_each_extreme():
    import tomllib

    cases = fuzzing.every_leaf_cases()
    leaves = sum(len(list(fuzzing._leaves(tomllib.loads(TEXTS[b])))) for b in fuzzing.BASES)
    assert len(cases) == leaves * len(fuzzing.EXTREMES) == len({name for name, _ in cases})
    name, text = cases[fuzzing.EXTREMES.index(10**400)]  # the first leaf of the first base, a 401-digit int
    assert name.endswith(f":0:{fuzzing.EXTREMES.index(10**400)}") and str(10**400).encode() in text
