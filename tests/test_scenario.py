"""Scenario files: every key validated with its path, distributions, overrides."""

import numpy as np
import pytest

from swarm.errors import ScenarioError
from swarm.scenario import load, loads, shipped_dir, write_scenario

BASE = """
[scenario]
name = "t"
[[swimmers]]
name = "A"
l1 = 13.2
l2 = 17.0
c1 = 8.1
c2 = 9.8
[field]
kind = "triangle"
hi = 1.02
lo = 0.55
dbdt = 0.59
phi0 = 0.3
"""


def with_(extra="", replace=None):
    text = BASE
    for old, new in (replace or {}).items():
        assert old in text
        text = text.replace(old, new)
    return text + extra


@pytest.mark.parametrize("text,match", [
    (with_(replace={'name = "t"': ""}), r"^scenario.name: missing"),
    (with_(replace={"c1 = 8.1": 'c1 = "soft"'}), r"^swimmers\[0\].c1: expected a number"),
    (with_(replace={"c1 = 8.1": "c1 = -8.1"}), r"^swimmers\[0\].c1: .*c1 = -8.1 must be positive"),
    (with_(replace={"c2 = 9.8": "c2 = 9.8\nstiffness = 3"}), r"^swimmers\[0\].stiffness: unknown key"),
    (with_("[[swimmers]]\nname = \"B\"\nl1 = 13\nl2 = 17\nc1 = 6\nc2 = {normal = [6.9, -1]}\n"),
     r"^swimmers\[1\].c2.normal: standard deviation"),
    (with_("[[swimmers]]\nname = \"A\"\nl1 = 13\nl2 = 17\nc1 = 6\nc2 = 7\n"), r"^swimmers\[1\].name: 'A' is already"),
    (with_(replace={"dbdt = 0.59": "dbdt = 0.8"}), r"^field: exceeds the in-vivo safety limits.*dh/dt"),
    (with_(replace={'kind = "triangle"': 'kind = "square"'}), r"^field.kind: must be one of"),
    (with_(replace={"dbdt = 0.59": ""}), r"^field: give exactly one of dbdt, period and frequency \(neither is given\)"),
    (with_("[solver]\norder = 5\n"), r"^solver.order: must be one of"),
    (with_("[run]\nmode = \"fast\"\n"), r"^run.mode: must be one of"),
    (with_("[output]\nrecording = \"x.txt\"\n"), r"^output.recording: must end in .rrd"),
    (with_("[extra]\na = 1\n"), r"^extra: unknown key"),
    (with_(replace={"l1 = 13.2": "l1 = [13.2, 13.4]", "l2 = 17.0": "l2 = [17, 17, 17]"}),
     r"^swimmers\[0\]: lists must have equal lengths"),
    ("[scenario\nname=", r"not valid TOML"),
])
def test_invalid_files_name_the_key(text, match):
    with pytest.raises(ScenarioError, match=match):
        loads(text)


def test_unsafe_field_allowed_explicitly():
    sc = loads(with_(replace={"hi = 1.02": "hi = 1.3\nclip = 1.2\nallow_unsafe = true"}))  # h reaches 1.2
    assert sc.allow_unsafe and sc.field.violations()


def test_distributions_lists_and_grids():
    sc = loads(BASE.replace("c1 = 8.1", "c1 = {normal = [8.1, 0.1]}\ncount = 50\nseed = 4")
               + '[[swimmers]]\nname = "G"\nl1 = {linspace = [10, 14, 3]}\nl2 = 17\nc1 = {linspace = [5, 8, 4]}\n'
               'c2 = {uniform = [6, 7]}\ncount = 2\n'
               + '[[swimmers]]\nname = "L"\nl1 = [12, 13]\nl2 = 17\nc1 = [6, 7]\nc2 = 7\n')
    a, g, lst = sc.groups
    assert (a.count, g.count, lst.count) == (50, 24, 2)
    pop = sc.population
    c1 = pop.c1[a.slice]
    assert abs(c1.mean() - 8.1) < 0.05 and 0.05 < c1.std() < 0.15
    assert sorted(set(pop.l1[g.slice])) == [10, 12, 14] and len(set(pop.c1[g.slice])) == 4
    assert np.all((pop.c2[g.slice] >= 6) & (pop.c2[g.slice] <= 7))
    np.testing.assert_array_equal(pop.l1[lst.slice], [12, 13])
    again = loads(BASE.replace("c1 = 8.1", "c1 = {normal = [8.1, 0.1]}\ncount = 50\nseed = 4"))
    np.testing.assert_array_equal(again.population.c1, c1)  # seeded


def test_overrides_apply_before_validation():
    sc = loads(BASE, overrides=["solver.order=4", "swimmers[0].c1=7.5", "field.hi=1.0", "run.mode='steady'"])
    assert sc.settings.hydro_order == 4 and sc.population.c1[0] == 7.5 and sc.field.hi == 1.0
    with pytest.raises(ScenarioError, match=r"swimmers\[0\].c1: expected a number"):
        loads(BASE, overrides=["swimmers[0].c1=abc"])
    with pytest.raises(ScenarioError, match="index"):
        loads(BASE, overrides=["swimmers[3].c1=1"])


def test_schedule_segments_and_steady_needs_period():
    sc = loads(BASE.replace('kind = "triangle"\nhi = 1.02\nlo = 0.55\ndbdt = 0.59\nphi0 = 0.3',
                            'kind = "schedule"\ndbdt = 0.59\n[[field.segments]]\nhi = 1.02\nlo = 0.55\nperiods = 15\n'
                            '[[field.segments]]\nhi = 0.9\nlo = 0.45\nperiods = 20'))
    assert abs(sc.field.period - 54.4068) < 1e-4
    with pytest.raises(ScenarioError, match=r"field.segments\[0\].periods"):
        loads(BASE.replace('kind = "triangle"\nhi = 1.02\nlo = 0.55\ndbdt = 0.59\nphi0 = 0.3',
                           'kind = "schedule"\ndbdt = 0.59\n[[field.segments]]\nhi = 1.02\nlo = 0.55\nperiods = 0'))
    with pytest.raises(ScenarioError, match="run.mode: 'steady' needs a periodic field"):
        loads(BASE.replace('kind = "triangle"\nhi = 1.02\nlo = 0.55\ndbdt = 0.59\nphi0 = 0.3',
                           'kind = "samples"\nt = [0, 1]\nh = [0.5, 0.6]'))


def test_write_scenario_round_trip(tmp_path):
    import tomllib

    data = tomllib.loads(BASE)
    p = write_scenario(tmp_path / "s.toml", data, header="# written by a test")
    assert load(p).population.c1[0] == 8.1
    data["swimmers"][0]["c1"] = -1
    with pytest.raises(ScenarioError):
        write_scenario(tmp_path / "bad.toml", data)
    assert not (tmp_path / "bad.toml").exists()


def test_writer_round_trips_every_scenario():
    import tomllib

    from swarm.scenario import dumps

    nested = {"scenario": {"name": "n"}, "swimmers": [{"name": "A", "l1": {"normal": [13.0, 0.1]}, "l2": [1.0, 2.0]}],
              "field": {"kind": "schedule", "segments": [{"hi": 1.0, "lo": 0.5, "periods": 2}]},
              "design": {"waveforms": [{"kind": "triangle", "hi": 1.02}], "targets": {"A": 1.5}, "x y": "q\"uote"}}
    for d in [nested] + [tomllib.loads(f.read_text()) for f in shipped_dir().glob("*.toml")]:
        text = dumps(d)
        assert tomllib.loads(text) == d
        if "swimmers" in d:
            assert text.count("[[swimmers]]") == len(d["swimmers"])


def test_every_shipped_scenario_validates():
    files = sorted(shipped_dir().glob("*.toml"))
    assert len(files) >= 5
    for f in files:
        load(f)
