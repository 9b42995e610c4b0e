"""Every [solver] key of a scenario reaches every engine launch of every command.

The scenario sets each [solver] key to a value other than its default; each command is run
through the CLI with the real engine, and a spy on the engine's launch records the Settings
that each kernel launch received. They must all equal the Settings built from [solver]."""

import math

import pytest

from swarm.cli import main
from swarm.engine import launch
from swarm.solve import PIController, Settings

SOLVER = """
[solver]
tol = 2e-7
rtol = 1e-9
order = 4
method = "kvaerno3"
max_cycles = 31
max_steps = 500000
cycle_tol = 3e-7
device = "cpu"
threads = 1
"""

EXPECTED = Settings(method="kvaerno3", controller=PIController(atol=2e-7, rtol=1e-9, max_steps=500000), hydro_order=4,
                    max_cycles=31, cycle_tol=3e-7, device="cpu", threads=1)

SWIMMERS = """
[[swimmers]]
name = "A"
l1 = 13.2
l2 = 17.0
c1 = 8.1
c2 = 9.8

[[swimmers]]
name = "B"
l1 = 13.0
l2 = 17.0
c1 = 6.0
c2 = 6.9
"""

FIELD = """
[field]
kind = "triangle"
hi = 1.02
lo = 0.55
dbdt = 0.59
"""

SCENARIOS = {
    "run": SWIMMERS + FIELD,
    "design": SWIMMERS + """
[design]
waveforms = [ {kind = "triangle", hi = 1.02, lo = 0.55, dbdt = 0.59},
              {kind = "triangle", hi = 0.9,  lo = 0.45, dbdt = 0.59} ]
targets = { A = 10.0, B = 20.0 }
tolerance = 0.05
max_rounds = 2
""",
    "optimize": """
[optimize]
field_class = "triangle"
objective = "velocity"
vary = { l1 = [5, 50], c1 = [1, 20] }
fixed = { l2 = 17.0, c2 = 9.8, hi = 1.02, lo = 0.55, dbdt = 0.59 }
start = { l1 = 13.2, c1 = 8.1 }
population = 4
generations = 1
seed = 0
""",
    "control": SWIMMERS + """
[design]
waveforms = [ {kind = "triangle", hi = 1.02, lo = 0.55, dbdt = 0.59},
              {kind = "triangle", hi = 0.9,  lo = 0.45, dbdt = 0.59} ]
targets = { A = 5.0, B = 10.0 }
criterion = "fraction"
validate = false
bound = false

[control]
round_periods = 10
members = 2
grid = 3
cases = ["as designed"]
""",
    "phase-diagram": FIELD + "\n[analysis]\nresolution = 2\nc_ratio = [0.7, 0.9]\nl_ratio = [0.7, 0.8]\nl2 = 17.0\n",
    "curvature": SWIMMERS + FIELD + "\n[analysis]\npoints = 8\n",
}

COMMANDS = {
    "run": ["run"],
    "design": ["design"],
    "optimize": ["optimize", "--no-recording"],
    "control": ["control", "--simulate"],
    "phase-diagram": ["analyze", "phase-diagram"],
    "curvature": ["analyze", "curvature"],
}


@pytest.fixture
def launches(monkeypatch):
    """(kernel key, Settings) of every engine launch; the real launch runs underneath."""
    seen = []
    real = launch.launch_sharded

    def spy(kernel, *args, **kwargs):
        found = [a for a in (*args, *kwargs.values()) if isinstance(a, Settings)]
        seen.append((getattr(kernel, "key", str(kernel)), found))
        return real(kernel, *args, **kwargs)

    monkeypatch.setattr(launch, "launch_sharded", spy)
    return seen


@pytest.mark.parametrize("command", list(COMMANDS))
def test_every_solver_key_reaches_every_engine_launch(command, launches, tmp_path, capsys):
    path = tmp_path / f"{command}.toml"
    path.write_text(f'[scenario]\nname = "settings-{command}"\n' + SOLVER + SCENARIOS[command])
    extra = ["--out", str(tmp_path / "out")]
    if command in ("phase-diagram", "curvature"):
        extra += ["--png", "-", "--rrd", str(tmp_path / "out" / "a.rrd")]  # the recording runs the engine again
    code = main([*COMMANDS[command], str(path), "--json", *extra])
    assert code in (0, 1), capsys.readouterr().err  # design: 1 = missed after max_rounds, still ran
    assert launches, "the command launched no engine run"
    for kernel, found in launches:
        assert found == [EXPECTED], f"{command}: launch of {kernel} got {found}"


def test_expected_settings_differ_from_the_defaults_in_every_solver_key():
    d, e = Settings(), EXPECTED
    assert e.method != d.method and e.hydro_order != d.hydro_order and e.max_cycles != d.max_cycles
    assert e.cycle_tol != d.cycle_tol and e.threads != d.threads and e.device != d.device
    for k in ("atol", "rtol", "max_steps"):
        assert getattr(e.controller, k) != getattr(d.controller, k)


@pytest.mark.parametrize("solver, flag, runs", [
    ("", [], False),  # no solver.device: SWARM_DEVICE decides (here a CUDA device no machine has)
    ('[solver]\ndevice = "cpu"\n', [], True),  # the scenario's key beats the environment
    ("", ["--device", "cpu"], True),  # the option beats both
    ('[solver]\ndevice = "cuda"\n', ["--device", "cpu"], True),
])
def test_swarm_device_is_honoured_when_the_scenario_sets_no_device(solver, flag, runs, tmp_path, capsys,
                                                                    monkeypatch):
    monkeypatch.setenv("SWARM_DEVICE", "cuda:99")
    path = tmp_path / "device.toml"
    path.write_text('[scenario]\nname = "device"\n' + solver + SWIMMERS + FIELD)
    code = main(["run", str(path), "--json", "--out", str(tmp_path / "out"), *flag])
    err = capsys.readouterr().err
    if runs:
        assert code == 0, err
    else:
        assert code == 2 and "cuda:99" in err, err


def test_a_scenario_without_device_leaves_it_to_the_environment():
    from swarm.scenario import loads

    sc = loads('[scenario]\nname = "d"\n' + SWIMMERS + FIELD)
    assert sc.settings.device is None and sc.settings == Settings(headstart=sc.settings.headstart)


def test_the_solver_page_states_the_settings_defaults():
    from pathlib import Path

    page = (Path(__file__).resolve().parents[1] / "docs" / "pages" / "reference" / "solver.md").read_text()
    d = Settings()
    for key, value in (("tol", f"{d.controller.atol:g}"), ("rtol", repr(d.controller.rtol)),
                       ("order", str(d.hydro_order)), ("method", f'"{d.method.name}"'),
                       ("max_cycles", str(d.max_cycles)), ("max_steps", str(d.controller.max_steps)),
                       ("accelerate", str(d.accelerate).lower())):
        assert f"| `{key}` | `{value}` |" in page, key
    assert d.device is None and d.threads is None and d.cycle_tol is None


def test_the_settings_repr_names_the_method_and_reads_back():
    """Not the tableau's matrices: the method by the name Settings takes, and a repr that builds
    equal Settings."""
    from swarm.solve.settings import Newton

    s = Settings(method="kvaerno5", hydro_order=4)
    text = repr(s)
    assert text.startswith("Settings(method='kvaerno5', controller=PIController(atol=") and len(text) < 500
    assert "array" not in text and "Tableau" not in text
    assert eval(text, {"Settings": Settings, "PIController": PIController, "Newton": Newton, "inf": math.inf}) == s
