"""The phase table of the run kernels (kernels/phases.py) holds: every phase has its code in
the hundred of what it wants evaluated, the kernels' sources use no phase outside the table,
each dispatcher runs exactly its level's phases with the table's function and refuses any
other code (status UNKNOWN_PHASE), each phase hands over to the phases the table says, and
the docs' sequence of a try is the table's."""

import ast
import re
from pathlib import Path

import numpy as np
import pytest
import warp as wp

import swarm
from swarm.kernels import machine, phases
from swarm.kernels.driver import resume_try
from swarm.kernels.field import FieldTable
from swarm.kernels.integrator import Controls, Tableau
from swarm.kernels.model import Model
from swarm.kernels.phases import BASES, BY_NAME, CODES, DISPATCHERS, PHASES, RUN_PHASES, TRIES, WANTS
from swarm.kernels.runs import Cycles, resume_simulation, resume_steady
from swarm.kernels.structs import SimulateRun, SteadyRun
from swarm.solve.tableaux import METHOD_KINDS

ROOT = Path(__file__).resolve().parents[1]
KERNELS = ROOT / "kernels"
TREES = {p.stem: ast.parse(p.read_text()) for p in sorted(KERNELS.glob("*.py"))}
# the constants of machine.py that are not phases
NOT_PHASES = {"RATES", "JACOBIAN", "RUN_PHASES", "MAIN", "BEFORE", "SIDE", "INTEGRATORS"}


def functions() -> dict[str, ast.FunctionDef]:
    """Every top-level function of the modules that hold the phases, by name (the names are
    unique there)."""
    out = {}
    for module in {p.module for p in PHASES} | {"machine"}:
        tree = TREES[module]
        for node in tree.body:
            if isinstance(node, ast.FunctionDef):
                assert node.name not in out, f"{node.name} is defined twice in kernels/"
                out[node.name] = node
    return out


FUNCS = functions()
MACHINE_MODULES = {p.module for p in PHASES} | {"machine"}  # the modules that hold phases


def test_every_phase_has_its_code_in_the_hundred_of_what_it_wants():
    limits = dict(zip(BASES, list(BASES.values())[1:] + [100]))
    assert len(set(CODES.values())) == len(PHASES) == len(CODES)
    for p in PHASES:
        assert p.code // 100 == WANTS.index(p.wants), p.name
        assert BASES[p.level] <= p.code % 100 < limits[p.level], p.name
        assert (p.code % 100 < RUN_PHASES) == (p.level in ("end", "try")), p.name
        assert getattr(machine, p.name) == p.code, p.name  # machine.py's constant is the table's code
    assert (machine.RATES, machine.JACOBIAN, machine.RUN_PHASES) == (1, 2, RUN_PHASES)
    assert [p.name for p in PHASES if p.level == "end"] == ["DONE"] and machine.DONE == 0


def test_a_phase_placed_beyond_its_levels_room_is_refused(monkeypatch):
    crowd = tuple(phases.Phase(f"P{i}", phases.NOTHING, "simulation", "driver", "advance", "")
                  for i in range(RUN_PHASES, BASES["steady"] + 1))
    monkeypatch.setattr(phases, "PHASES", crowd)
    with pytest.raises(ValueError, match=r"phase P60: more than 10 phases of level 'simulation' want nothing"):
        phases._codes()


def _phase_names(node) -> list:
    """The upper-case names and the integer literals that `node` uses as a phase: compared with
    `phase`, returned first in a tuple, handed to nowhere(), or stored in Machine.then,
    main_next or main_done."""
    found = []
    for n in ast.walk(node):
        if isinstance(n, ast.Compare) and isinstance(n.left, ast.Name) and n.left.id == "phase":
            found += n.comparators
        elif isinstance(n, ast.Return) and isinstance(n.value, ast.Tuple):
            found.append(n.value.elts[0])
        elif isinstance(n, ast.Call) and isinstance(n.func, ast.Name) and n.func.id == "nowhere":
            found.append(n.args[0])
        elif isinstance(n, ast.Assign) and any(isinstance(t, ast.Attribute) and t.attr in ("then", "main_next",
                                                                                          "main_done")
                                               for t in n.targets):
            found.append(n.value)
    return [n for n in found if isinstance(n, ast.Constant) or (isinstance(n, ast.Name) and n.id.isupper())]


def test_every_phase_the_kernels_use_is_in_the_table():
    used = set()
    for module, tree in TREES.items():
        if module not in MACHINE_MODULES:  # the others take nothing from the machine
            assert not any(isinstance(n, ast.ImportFrom) and n.module in ("machine", "phases")
                           for n in ast.walk(tree)), module
            continue
        for n in _phase_names(tree):
            assert isinstance(n, ast.Name), f"kernels/{module}.py:{n.lineno} uses the code {n.value!r} as a phase"
            assert n.id in CODES, f"kernels/{module}.py:{n.lineno}: {n.id} is no phase of kernels/phases.py"
            used.add(n.id)
        for n in ast.walk(tree):  # and every upper-case name taken from machine.py is a phase or one of its others
            if isinstance(n, ast.ImportFrom) and n.module == "machine" and n.level == 1:
                for a in n.names:
                    assert not a.name.isupper() or a.name in CODES or a.name in NOT_PHASES, (module, a.name)
    assert used == set(CODES)  # and every phase of the table is used


def _branches(fn: ast.FunctionDef):
    """[(phases tested, function returned)] of a dispatcher's `if phase == X: return f(...)`
    branches, and its last statement."""
    out = []
    for stmt in fn.body[1:-1]:  # after the docstring
        assert isinstance(stmt, ast.If) and not stmt.orelse, ast.unparse(stmt)
        ret = stmt.body[0]
        assert len(stmt.body) == 1 and isinstance(ret, ast.Return) and isinstance(ret.value, ast.Call)
        tests = stmt.test.values if isinstance(stmt.test, ast.BoolOp) else [stmt.test]
        names = []
        for t in tests:
            if isinstance(t, ast.Call):  # try_phase(phase): the try's dispatcher
                names.append(t.func.id)
            else:
                assert isinstance(t.ops[0], ast.Eq) and t.left.id == "phase", ast.unparse(t)
                names.append(t.comparators[0].id)
        out.append((names, ret.value.func.id))
    return out, fn.body[-1]


@pytest.mark.parametrize("level", sorted(DISPATCHERS))
def test_each_dispatcher_runs_its_levels_phases_with_the_tables_function_and_refuses_the_rest(level):
    module, name = DISPATCHERS[level]
    fn = FUNCS[name]
    assert fn in TREES[module].body
    branches, last = _branches(fn)
    if level != "try":  # a run's dispatcher hands a try's phases to the try's own
        assert branches[0] == (["try_phase"], DISPATCHERS["try"][1])
        branches = branches[1:]
    ran = {}
    for names, function in branches:
        for n in names:
            assert n not in ran, f"{name} tests {n} twice"
            ran[n] = function
    assert ran == {p.name: p.function for p in PHASES if p.level == level}
    assert ast.unparse(last) == "return refuse(W, sw)", f"{name} must refuse an unknown phase, not run another"
    for p in PHASES:
        if p.function:
            assert p.function in FUNCS and FUNCS[p.function] in TREES[p.module].body, p.name


def _returned(name: str, seen=()) -> set:
    """The phases that function `name` returns by name, through the functions it returns the
    result of."""
    out = set()

    def of(e):
        if isinstance(e, ast.Tuple):
            return of(e.elts[0])
        if isinstance(e, ast.Name):
            return {e.id} & set(CODES)
        if isinstance(e, ast.Call) and isinstance(e.func, ast.Name):
            if e.func.id == "nowhere":
                return of(e.args[0])
            if e.func.id in FUNCS and e.func.id not in seen:
                return _returned(e.func.id, seen + (name,))
        return set()

    for n in ast.walk(FUNCS[name]):
        if isinstance(n, ast.Return) and n.value is not None:
            out |= of(n.value)
    return out


@pytest.mark.parametrize("phase", [p.name for p in PHASES if p.function], ids=str)
def test_each_phase_hands_over_to_the_phases_the_table_says(phase):
    p = BY_NAME[phase]
    assert _returned(p.function) == set(p.next)


def test_the_sequence_of_each_try_follows_the_tables_hand_overs():
    for kind, runs in TRIES.items():
        names = [r.phase for r in runs]
        assert names[-1] == "TRY_DONE" and BY_NAME[names[0]].wants == phases.JACOBIAN, kind
        for a, b in zip(names, names[1:]):
            assert b in BY_NAME[a].next, f"{kind}: {a} never hands over to {b}"
    # both begin where try_begin hands over
    assert {runs[0].phase for runs in TRIES.values()} == _returned("try_begin") - {"INTEGRATE"}


def _hooks():
    import importlib.util

    spec = importlib.util.spec_from_file_location("swarm_docs_hooks", ROOT / "docs" / "hooks.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_the_kernels_page_shows_each_try_as_the_tables_sequence():
    assert "\n<!-- swarm:phases -->\n" in (ROOT / "docs" / "pages" / "explanation" / "kernels.md").read_text()
    text = _hooks().phases()
    table = re.findall(r"^\| `(\w+)` \| (\d+) \| ([^|]+) \|", text, re.M)
    assert [(n, int(c)) for n, c, _ in table] == list(CODES.items())
    evaluates = {"nothing": "nothing", "the rates": "rates", "the rates and their Jacobian": "jacobian"}
    assert [evaluates[w.strip()] for _, _, w in table] == [p.wants for p in PHASES]
    assert {kind.lower() for kind in TRIES} == set(METHOD_KINDS)  # a try's sequence for every kind of method
    tries = re.split(r"^#### (\w+): one try", text, flags=re.M)[1:]
    assert tries[::2] == list(TRIES)
    for kind, body in zip(tries[::2], tries[1::2]):
        shown = re.findall(r"^(\d+)\. `(\w+)` \((\d+); ", body, re.M)
        assert [(int(i), n, int(c)) for i, n, c in shown] == [(i, r.phase, CODES[r.phase])
                                                                for i, r in enumerate(TRIES[kind], 1)], kind


def test_a_rosenbrock_try_costs_the_evaluations_its_sequence_says():
    """The page's Rosenbrock sequence against the kernel's own counts: one Jacobian per try
    and a rate evaluation per ROS_STAGE (stages - 1) and at ROS_END, after the one at the start."""
    seq = TRIES["Rosenbrock"]
    assert [r.phase for r in seq] == ["ROS_BEGIN", "ROS_STAGE", "ROS_END", "TRY_DONE"]
    pop = swarm.Population(l1=[13.2, 13.0], l2=17.0, c1=[8.1, 6.0], c2=[9.8, 6.9])
    tri = swarm.fields.Triangle(hi=1.02, lo=0.55, dbdt=0.59, phi0=0.3)
    for method in ("rodas5p", "rodas4"):
        stages = swarm.solve.tableaux.METHODS[method].stages
        tr = swarm.simulate(pop, tri, 0.0, tri.period, samples=11, method=method)
        assert np.all(tr.status == swarm.Status.OK)
        assert np.array_equal(tr.jac_evals, tr.steps)
        assert np.array_equal(tr.rhs_evals, 1 + tr.steps * ((stages - 1) + 1)), method


# --- an unknown phase is refused ------------------------------------------------------------

wp.set_module_options({"enable_backward": False})


@wp.kernel
def dispatch_kernel(level: int, phase: int, f: FieldTable, tab: Tableau, ctl: Controls, sim: SimulateRun,
                    steady: SteadyRun, xs: wp.array3d(dtype=wp.float64), W: machine.Work, C: wp.array(dtype=Cycles),
                    out: wp.array(dtype=wp.int32)):
    """What the dispatcher of `level` (0 a try's, 1 a simulation's, 2 a steady state's) does
    with `phase`: the phase it returns (out[0])."""
    r = wp.vec3d()
    J = wp.mat33d()
    g = wp.vec3d()
    nxt = int(-1)
    if level == 0:
        nxt, x12, x23, h2 = resume_try(phase, W, 0, r, J, g, f, Model(), tab, ctl)
    elif level == 1:
        nxt, x12, x23, h2 = resume_simulation(phase, W, 0, r, J, g, f, tab, ctl, sim, xs)
    else:
        nxt, x12, x23, h2 = resume_steady(phase, W, C, 0, r, J, g, f, tab, ctl, steady)
    out[0] = nxt


@pytest.mark.parametrize("level", [0, 1, 2], ids=["try", "simulation", "steady"])
@pytest.mark.parametrize("phase", [999, 3, 53, 108, 161, 203, -1])
def test_an_unknown_phase_ends_the_run_with_its_status(level, phase):
    from swarm.engine.startup import init
    from swarm.kernels.runs import work

    init()
    assert phase not in CODES.values()
    W, C = work("steady", 1, "cpu")
    out = wp.full(1, -7, dtype=wp.int32, device="cpu")
    wp.launch(dispatch_kernel, dim=1, inputs=[level, phase, FieldTable(), Tableau(), Controls(), SimulateRun(),
                                              SteadyRun(), wp.zeros((1, 1, 3), dtype=wp.float64), W, C, out],
              device="cpu")
    assert out.numpy()[0] == machine.DONE
    assert W.its.numpy()[0, machine.MAIN]["status"] == swarm.Status.UNKNOWN_PHASE
    assert swarm.Status.UNKNOWN_PHASE.label == "unknown phase"
