"""The layout of the kernel modules: each imports on its own, the import graph of kernels/
has no cycle, the values the kernels share with the host have one home (or are held equal
here), and the outputs of the run kernels come from one declaration (kernels/structs.py)."""

import ast
import subprocess
import sys
from dataclasses import fields
from pathlib import Path

import numpy as np
import pytest
import warp as wp

import swarm
from swarm.engine import Chunk, FieldBank, SteadyState, Trajectory, batch
from swarm.engine.chunk import SWIMMER_AXIS, output_shapes
from swarm.kernels import field as kfield
from swarm.kernels import integrator, model as kmodel, structs
from swarm.kernels.structs import SIMULATE_OUTPUTS, STEADY_OUTPUTS, Output, out_struct
from swarm.solve import ButcherTableau, Settings
from swarm.solve.tableaux import MAX_STAGES, METHOD_KINDS, METHODS

ROOT = Path(__file__).resolve().parents[1]
KERNELS = ROOT / "kernels"
MODULES = sorted(p.stem for p in KERNELS.glob("*.py") if p.stem != "__init__")


def kernel_imports(path: Path) -> set[str]:
    """The kernels/ modules that `path` imports (relative imports `.name`)."""
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.level == 1:
            if node.module:
                out.add(node.module.split(".")[0])
            else:
                out.update(a.name for a in node.names)
    return out & set(MODULES)


def test_the_kernel_modules_are_the_expected_ones():
    assert {"integrator", "esdirk", "rosenbrock", "driver", "periodic", "runs", "structs", "model",
            "field"} <= set(MODULES)
    assert "stepper" not in MODULES


def test_the_import_graph_of_kernels_has_no_cycle():
    graph = {m: kernel_imports(KERNELS / f"{m}.py") for m in MODULES}
    state = {}

    def visit(m, path):
        if state.get(m) == "done":
            return
        assert state.get(m) != "open", f"import cycle in kernels/: {' -> '.join(path + [m])}"
        state[m] = "open"
        for n in sorted(graph[m]):
            visit(n, path + [m])
        state[m] = "done"

    for m in MODULES:
        visit(m, [])
    assert graph["runs"] >= {"driver", "integrator", "periodic", "structs"}
    assert "driver" not in graph["esdirk"] | graph["rosenbrock"] | graph["integrator"]


@pytest.mark.parametrize("name", MODULES)
def test_every_kernel_module_imports_first_in_a_fresh_interpreter(name):
    p = subprocess.run([sys.executable, "-c", f"import swarm.kernels.{name} as m; print(m.__name__)"],
                       capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert p.returncode == 0, p.stderr[-2000:]
    assert p.stdout.strip() == f"swarm.kernels.{name}"


def test_status_codes_are_the_hosts():
    for s in swarm.Status:
        assert getattr(integrator, s.name) == int(s), s.name
    codes = {getattr(integrator, s.name) for s in swarm.Status}
    assert len(codes) == len(swarm.Status)


def test_piece_kinds_and_reach_are_the_field_tables():
    from swarm.fields import table

    assert (kfield.LINEAR, kfield.COSINE, kfield.BIG) == (table.LINEAR, table.COSINE, table.BIG)
    assert kfield.LINEAR != kfield.COSINE


def test_mobility_scale_is_the_host_models():
    from swarm import model

    assert kmodel.MOBILITY_SCALE == model.MOBILITY_SCALE == 1.0e6


def test_method_kinds_index_the_hosts_names():
    assert (integrator.ESDIRK, integrator.ROSENBROCK) == (METHOD_KINDS.index("esdirk"),
                                                            METHOD_KINDS.index("rosenbrock"))
    from swarm.engine import solver_structs

    for name, m in METHODS.items():
        tab, _ = solver_structs(Settings(method=name), "cpu")
        want = integrator.ROSENBROCK if name.startswith("rodas") else integrator.ESDIRK
        assert tab.kind == want, name


def _explicit(s: int) -> ButcherTableau:
    """An s-stage method whose stages all sit at the step's start (valid data, s stages)."""
    b = np.zeros(s)
    b[0] = 1.0
    return ButcherTableau(f"explicit{s}", np.zeros((s, s)), b, b.copy(), np.zeros(s), 1, 1)


def test_the_host_refuses_a_tableau_longer_than_the_kernels_hold():
    assert integrator.MAX_STAGES == MAX_STAGES
    assert integrator.Stages._shape_ == (MAX_STAGES, 3)
    Settings(method=_explicit(MAX_STAGES))  # as many as the kernels hold: fine
    with pytest.raises(ValueError, match=rf"solver.method: 'explicit{MAX_STAGES + 1}' has {MAX_STAGES + 1} "
                       rf"stages; the kernels hold at most {MAX_STAGES}"):
        Settings(method=_explicit(MAX_STAGES + 1))
    assert max(m.stages for m in METHODS.values()) <= MAX_STAGES


def test_the_host_refuses_a_method_of_unknown_kind():
    class Other:
        name, kind, stages = "other", "explicit", 2

    with pytest.raises(ValueError, match="solver.method: 'other' is of kind 'explicit'"):
        Settings(method=Other())


# --- outputs: one declaration ------------------------------------------------------


@pytest.mark.parametrize("struct,outputs", [(structs.SteadyOut, STEADY_OUTPUTS),
                                            (structs.SimulateOut, SIMULATE_OUTPUTS)])
def test_out_structs_are_the_declaration(struct, outputs):
    assert list(struct.vars) == [o.name for o in outputs]
    for o in outputs:
        t = struct.vars[o.name].type
        assert wp.types.is_array(t) and t.dtype == o.dtype and t.ndim == len(o.axes), o.name


@pytest.mark.parametrize("cls,outputs", [(SteadyState, STEADY_OUTPUTS), (Trajectory, SIMULATE_OUTPUTS)])
def test_results_hold_every_declared_output(cls, outputs):
    names = [f.name for f in fields(cls)]
    assert [n for n in names if n in {o.name for o in outputs}] == [o.name for o in outputs]
    for o in outputs:
        assert f"{o.name}: " in cls.__doc__, o.name


def _chunk(kind, m, samples=0):
    pop = swarm.Population(l1=[13.2] * m, l2=[17.0] * m, c1=[8.1] * m, c2=[9.8] * m)
    f = swarm.fields.Triangle(1.02, 0.55, 0.59)
    params = {"sample_t": np.linspace(0, 1, samples)} if kind == "simulate" else {}
    return Chunk(kind=kind, lo=0, design=pop.arrays(), bank=FieldBank.of([f.table]), settings=Settings(),
                 device="cpu", params=params, inputs={})


def test_output_shapes_and_swimmer_axes_come_from_the_declaration():
    shapes = output_shapes(_chunk("steady", 5))
    assert shapes == {o.name: (np.dtype(np.float64 if o.dtype == wp.float64 else np.int32),
                               (5, 3) if o.name == "final_x" else (5,)) for o in STEADY_OUTPUTS}
    shapes = output_shapes(_chunk("simulate", 4, samples=7))
    assert shapes["x"] == (np.dtype(np.float64), (7, 4, 3)) and shapes["status"][1] == (4,)
    assert SWIMMER_AXIS["x"] == 1 and all(SWIMMER_AXIS[o.name] == 0 for o in STEADY_OUTPUTS)


def _fake(outputs, m, samples=3):
    rng = np.random.default_rng(0)
    return {o.name: rng.integers(0, 5, o.shape(m, samples)).astype(o.numpy_dtype) for o in outputs}


def test_subset_keeps_every_field_of_a_steady_state():
    m = 6
    r = SteadyState.from_outputs(_fake(STEADY_OUTPUTS, m), period=np.arange(m, dtype=float))
    assert r.accelerated.dtype == bool
    idx = np.array([4, 1])
    s = r.subset(idx)
    for f in fields(SteadyState):
        v, w = getattr(r, f.name), getattr(s, f.name)
        if f.name in ("units", "population"):
            assert w is v  # None: a result built by hand holds no population
        else:
            assert np.array_equal(w, v[idx]), f.name
    assert np.array_equal(r.subset(r.velocity > 2).status, r.status[r.velocity > 2])
    assert r.subset(3).final_x.shape == (1, 3)
    one = SteadyState.from_outputs(_fake(STEADY_OUTPUTS, m), period=1.5)
    assert one.subset([0]).period == 1.5


def test_subset_keeps_every_field_of_a_trajectory():
    m = 5
    r = Trajectory(t=np.arange(3.0), **_fake(SIMULATE_OUTPUTS, m))
    s = r.subset([3, 0])
    assert np.array_equal(s.t, r.t) and np.array_equal(s.x, r.x[:, [3, 0]])
    for o in SIMULATE_OUTPUTS:
        if o.name != "x":
            assert np.array_equal(getattr(s, o.name), getattr(r, o.name)[[3, 0]]), o.name
    hand = Trajectory(t=r.t, x=r.x, status=r.status, final_x=r.final_x, steps=r.steps)  # counts left out
    assert hand.subset([1]).rhs_evals is None


def test_a_new_per_swimmer_steady_output_is_one_declaration():
    """One more Output row gives the out struct its field, the chunk its array and the result
    its field, documented and kept by subset: only the kernel line that writes it is left."""
    energy = Output("energy", wp.float64, "elastic energy at the end of the last cycle")
    outputs = STEADY_OUTPUTS + (energy,)
    struct = out_struct("SteadyOutWithEnergy", outputs)
    assert struct.vars["energy"].type.dtype == wp.float64
    s = struct()
    s.energy = wp.zeros(4, dtype=wp.float64, device="cpu")  # the kernel's field, fillable by name
    assert {o.name: o.shape(4) for o in outputs}["energy"] == (4,)

    from dataclasses import dataclass

    @dataclass(repr=False, kw_only=True)
    class WithEnergy(SteadyState):
        __doc__ = batch.results_doc("Steady state with energy.", outputs)
        __annotations__ = batch.output_fields(outputs)
        _outputs = outputs

    r = WithEnergy.from_outputs(_fake(outputs, 4), period=1.0)
    assert "energy: elastic energy" in WithEnergy.__doc__
    assert np.array_equal(r.subset([2, 3]).energy, r.energy[[2, 3]])
    assert "energy=" in repr(r)
