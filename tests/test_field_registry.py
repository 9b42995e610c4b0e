"""The field registry: a waveform kind declared once (swarm.fields.registry) is what the
scenario [field], the design library and the optimization space read. A kind of this test's
own, the worked example of docs/pages/how-to/extending.md, is registered through the registry alone and
used by `swarm validate`, `swarm run`, `swarm design` and `swarm optimize`; docs/pages/reference/fields.md
documents every registered kind and parameter."""

import json
import re
from pathlib import Path

import numpy as np
import pytest
import tomllib

import swarm
from swarm.addressing import parse_design
from swarm.cli import main
from swarm.errors import ScenarioError
from swarm.fields import SLEW_LIMIT, SPACE, Field, Param, registry
from swarm.optimize import Space, parse_optimize
from swarm.scenario import loads
from test_settings_flow import SWIMMERS  # two swimmers, groups A and B

DOCS = Path(__file__).resolve().parents[1] / "docs"

SKEW_FIELD = '[field]\nkind = "skew"\nhi = 0.9\nlo = 0.4\ndbdt = 0.59\nrise = 0.5\n'


def example_block() -> str:
    """The Python block of docs/pages/how-to/extending.md that defines the example kind."""
    blocks = re.findall(r"```python\n(.*?)```", (DOCS / "pages" / "how-to" / "extending.md").read_text(), re.S)
    return next(b for b in blocks if "class Skew(Field)" in b)


@pytest.fixture
def skew():
    """The docs' example kind, registered for one test and removed afterwards."""
    ns = {"__name__": "extending_example"}
    try:
        exec(compile(example_block(), "docs/pages/how-to/extending.md", "exec"), ns)
        yield ns["Skew"]
    finally:
        registry.unregister("skew")
    assert "skew" not in registry.kinds()


def test_the_example_kind_runs_as_a_scenario_field(skew, tmp_path, capsys):
    path = tmp_path / "skew.toml"
    path.write_text('[scenario]\nname = "skew"\n' + SWIMMERS + SKEW_FIELD)
    assert main(["validate", str(path)]) == 0
    assert "field skew, period" in capsys.readouterr().out
    assert main(["run", str(path), "--json", "--out", str(tmp_path / "out")]) == 0
    out = json.loads(capsys.readouterr().out)
    sc = loads(path.read_text())
    direct = swarm.steady_state(sc.population, skew(0.9, 0.4, 0.59, 0.5), settings=sc.settings)
    assert [s["velocity"] for s in out["swimmers"]] == direct.velocity.tolist()
    assert np.all(direct.velocity != 0)


@pytest.mark.parametrize("old, new, message", [
    ("rise = 0.5", "rise = 2.0", r"^field\.rise: must lie in \(0, 1\], got 2\.0"),
    ("lo = 0.4\n", "", r"^field\.lo: missing \(required\)"),
    ("rise = 0.5", "rise = 'slow'", r"^field\.rise: expected a number"),
    ("rise = 0.5", "rise = -1", r"^field\.rise: must be positive"),
    ("rise = 0.5", "rise = 0.5\ncolour = 1", r"^field\.colour: unknown key"),
    ('kind = "skew"', 'kind = "skw"', r"^field\.kind: must be one of 'triangle', 'cosine', 'schedule', 'samples', "
                                      r"'skew', got 'skw'"),
])
def test_the_example_kind_errors_name_the_key(skew, old, new, message):
    with pytest.raises(ScenarioError, match=message):
        loads('[scenario]\nname = "skew"\n' + SWIMMERS + SKEW_FIELD.replace(old, new))


DESIGN = """
[design]
waveforms = [ {kind = "triangle", hi = 1.02, lo = 0.55, dbdt = 0.59},
              {kind = "skew", hi = 0.9, lo = 0.45, dbdt = 0.59, rise = [0.5, 1.0]} ]
targets = { A = 10.0, B = 20.0 }
tolerance = 0.05
max_rounds = 1
"""


def test_the_example_kind_is_a_design_waveform(skew, tmp_path, capsys):
    data = tomllib.loads(DESIGN)["design"]
    spec = parse_design(data)
    lib = spec.library
    assert [w.kind for w in lib] == ["triangle", "skew", "skew"]
    assert [w.schedulable for w in lib] == [True, False, False]
    assert [w.label for w in lib][1:] == ["skew 0.9/0.45 @0.59 x0.5", "skew 0.9/0.45 @0.59 x1"]
    assert lib[2].params == {"hi": 0.9, "lo": 0.45, "dbdt": 0.59, "rise": 1.0}
    assert lib[1].period == pytest.approx(0.45 / 0.59 * 3) and lib[2].period == pytest.approx(0.45 / 0.59 * 2)
    bad = {**data, "waveforms": [data["waveforms"][0], {**data["waveforms"][1], "rise": [0.5, -1.0]}]}
    with pytest.raises(ScenarioError, match=r"^design\.waveforms\[1\]\.rise: must be positive"):
        parse_design(bad)
    bad = {**data, "waveforms": [data["waveforms"][0], {**data["waveforms"][1], "phase": 1.0}]}
    with pytest.raises(ScenarioError, match=r"^design\.waveforms\[1\]\.phase: unknown key"):
        parse_design(bad)
    path = tmp_path / "design.toml"
    path.write_text('[scenario]\nname = "skew-design"\n' + SWIMMERS + DESIGN)
    assert main(["validate", str(path)]) == 0
    capsys.readouterr()
    code = main(["design", str(path), "--json", "--out", str(tmp_path / "out"), "--no-progress"])
    out = capsys.readouterr()
    assert code in (0, 1, 3), out.err  # 1, 3: missed in one round, or out of reach (only triangles schedule)
    matrix = json.loads(out.out)["matrix"]
    assert [w["kind"] for w in matrix["waveforms"]] == ["triangle", "skew", "skew"]
    assert matrix["waveforms"][2]["rise"] == 1.0 and matrix["waveforms"][2]["period"] == pytest.approx(lib[2].period)
    assert np.all(np.isfinite(matrix["velocity"])) and matrix["velocity"][1][2] > 0.3  # skew x1 moves B


OPTIMIZE = """
[optimize]
field_class = "skew"
objective = "velocity"
vary = { l1 = [5, 50], c1 = [1, 20], hi = [0.6, 1.0], lo = [0.0, 0.5], rise = [0.2, 1.0] }
fixed = { l2 = 17.0, c2 = 9.8 }
start = { l1 = 13.2, c1 = 8.1, hi = 0.9, lo = 0.4, rise = 0.5 }
population = 4
generations = 1
seed = 0
"""


def test_the_example_kind_is_an_optimization_space(skew, tmp_path, capsys):
    spec = parse_optimize(tomllib.loads(OPTIMIZE)["optimize"])
    space = spec.space
    assert space.names == ("l1", "c1", "hi", "lo", "rise")
    assert space.fixed["dbdt"] == SLEW_LIMIT  # neither varied nor fixed: the slew limit
    p, violation = space.parameters(space.values(space.x0))
    f = space.field(p, (0, 0))
    assert isinstance(f, skew) and (f.hi, f.lo, f.dbdt, f.rise) == (0.9, 0.4, SLEW_LIMIT, 0.5)
    assert violation[0, 0] == 0
    with pytest.raises(ScenarioError, match=r"optimize\.vary\.rise: bounds \[0, 2\] leave the allowed domain \(0, 1\]"):
        Space("skew", {"l1": [5, 50], "l2": [5, 50], "c1": [1, 20], "c2": [1, 20], "hi": [0.6, 1], "lo": [0, 0.5],
                       "rise": [0, 2]})
    path = tmp_path / "opt.toml"
    path.write_text('[scenario]\nname = "skew-opt"\n' + OPTIMIZE)
    code = main(["optimize", str(path), "--json", "--no-recording", "--out", str(tmp_path / "out"), "--no-progress"])
    out = capsys.readouterr()
    assert code == 0, out.err
    info = json.loads(out.out)
    assert info["field_class"] == "skew"
    written = tomllib.loads(Path(info["scenario_file"]).read_text())
    assert written["field"]["kind"] == "skew" and written["field"]["dbdt"] == SLEW_LIMIT
    assert info["best"]["velocity"] == info["best"]["search_velocity"]  # the written scenario reproduces it


def test_the_registry_checks_a_declaration():
    class NoBounds(Field):
        kind = "no-bounds"
        PARAMS = (Param("hi"),)
        USES = ("scenario", SPACE)

    with pytest.raises(ValueError, match="needs bounds"):
        registry.register(NoBounds)

    class Again(Field):
        kind = "triangle"

    with pytest.raises(ValueError, match="already registered"):
        registry.register(Again)
    assert "no-bounds" not in registry.kinds() and registry.get("triangle").__name__ == "Triangle"


@pytest.mark.parametrize("where, make, message", [
    ("scenario", lambda: loads('[scenario]\nname = "c"\n[field]\nkind = "cosine"\nhmin = 0.2\nhmax = 0.9\n'),
     r"^field: give exactly one of dbdt, omega and frequency"),
    ("scenario", lambda: loads('[scenario]\nname = "c"\n[field]\nkind = "cosine"\nhmin = 0.2\nhmax = 0.9\n'
                               'dbdt = 0.5\nomega = 1.0\n'), r"^field\.omega: give one of dbdt, omega and frequency, not both"),
    ("library", lambda: parse_design({"waveforms": [{"kind": "cosine", "hmin": 0.2, "hmax": 0.9}],
                                      "targets": {"A": 1.0}}),
     r"^design\.waveforms\[0\]: give exactly one of dbdt and omega"),
    ("space", lambda: Space("cosine", {"l1": [5, 50], "l2": [5, 50], "c1": [1, 20], "c2": [1, 20], "hmin": [0, 1],
                                       "hmax": [0, 1], "omega": [0.5, 5]}, {"dbdt": 0.5}),
     r"^optimize\.fixed\.dbdt: give one of dbdt and omega, not both|^optimize\.vary\.omega: give one of"),
])
def test_one_rule_for_dbdt_or_omega_everywhere(where, make, message):
    with pytest.raises(ScenarioError, match=message):
        make()


def test_fields_page_documents_every_kind_and_parameter():
    page = (DOCS / "pages" / "reference" / "fields.md").read_text()
    for kind in registry.kinds():
        cls = registry.get(kind)
        assert registry.reference(cls) in page, f"docs/pages/reference/fields.md: the section of {kind!r} is missing or out of date " \
                                                f"(write it with swarm.fields.registry.reference)"
        for p in cls.PARAMS:
            assert f"| `{p.name}` |" in page
    sections = re.findall(r"^## (\S+)$", page, re.M)
    assert [s for s in sections if s in registry.kinds()] == list(registry.kinds())
