"""The phases of the run kernels' machines (kernels/machine.py), each declared once.

A row gives a phase's name, what it wants evaluated before it runs (nothing, the rates, or the
rates and their Jacobian), the dispatcher that runs it (`level`: a try's or an integration's
phases run in driver.resume_try, a simulation's in runs.resume_simulation, a steady state's in
runs.resume_steady), the module and function that run it, one line of what it does, and the
phases it may hand over to (`next`: those its function returns by name; a phase it takes from
the run's record, such as Machine.then, is not among them).

The codes come from the table: a code's hundreds digit is the index of what the phase wants
(`WANTS`), its remainder the phase's place among the phases of its level that want the same,
counted from the level's base (`BASES`). So no phase can sit in the wrong hundred, and the
phases of a try (remainder below RUN_PHASES) are told from those of a run by their code.
machine.py turns every code into a wp.constant of the phase's name; the dispatchers refuse a
code that is not in the table (the run ends with status UNKNOWN_PHASE).

`TRIES` shows a try of each kind of method as the sequence of phases it runs (the docs'
page of the kernels is generated from it, docs/hooks.py; tests/test_phases.py holds it, the
codes and the dispatchers to the table and to the kernels' sources).
"""

from __future__ import annotations

from dataclasses import dataclass

NOTHING, RATES, JACOBIAN = "nothing", "rates", "jacobian"
WANTS = (NOTHING, RATES, JACOBIAN)  # a code // 100 is the index of what its phase wants

# where the codes of each level start in every hundred, and the dispatcher that runs its phases
# (DONE, the end of a run, is the one phase of "end": it is never dispatched)
BASES = {"end": 0, "try": 1, "simulation": 50, "steady": 60}
DISPATCHERS = {"try": ("driver", "resume_try"), "simulation": ("runs", "resume_simulation"),
               "steady": ("runs", "resume_steady")}
RUN_PHASES = BASES["simulation"]  # a code % 100 below it is a phase of a try (machine.try_phase)


@dataclass(frozen=True)
class Phase:
    name: str
    wants: str  # NOTHING, RATES or JACOBIAN: what is evaluated before the phase runs
    level: str  # a key of BASES
    module: str  # the kernels module of the function that runs it
    function: str
    does: str
    next: tuple[str, ...] = ()

    @property
    def code(self) -> int:
        return CODES[self.name]


PHASES = (
    Phase("DONE", NOTHING, "end", "runs", "", "the run is over: the kernel's loop ends and writes its outputs"),
    # a try and an integration (driver.py, rosenbrock.py, esdirk.py)
    Phase("TRY_DONE", NOTHING, "try", "driver", "try_done",
          "the try's outcome into the integrator and the step-size controller, then the next try",
          ("STEP_TRACK", "INTEGRATE", "ROS_BEGIN", "ESD_BEGIN", "SAMPLE_DONE")),
    Phase("INTEGRATE", NOTHING, "try", "driver", "integrate",
          "another try while the integrator is short of its target, else the phase after the integration",
          ("INTEGRATE", "ROS_BEGIN", "ESD_BEGIN", "SAMPLE_DONE")),
    Phase("ROS_STAGE", RATES, "try", "rosenbrock", "ros_stage",
          "the rates at a Rosenbrock stage's point: its value, then the next stage's point",
          ("ROS_STAGE", "ROS_END", "TRY_DONE")),
    Phase("ROS_END", RATES, "try", "rosenbrock", "ros_end",
          "the rates at the Rosenbrock try's new state: its error estimate", ("TRY_DONE",)),
    Phase("ESD_EXPLICIT", RATES, "try", "esdirk", "esd_stage_done",
          "the rates at an explicit ESDIRK stage: the next stage begins",
          ("ESD_EXPLICIT", "ESD_NEWTON", "ESD_END", "TRY_DONE")),
    Phase("ESD_NEWTON", RATES, "try", "esdirk", "esd_newton",
          "the rates at a Newton iterate of an implicit stage: the next iterate, damped into the domain",
          ("ESD_NEWTON", "ESD_CONVERGED", "TRY_DONE")),
    Phase("ESD_CONVERGED", RATES, "try", "esdirk", "esd_stage_done",
          "the rates at an implicit stage's converged iterate: the next stage begins",
          ("ESD_EXPLICIT", "ESD_NEWTON", "ESD_END", "TRY_DONE")),
    Phase("ESD_END", RATES, "try", "esdirk", "esd_end",
          "the rates at the ESDIRK try's new state: its error estimate", ("TRY_DONE",)),
    Phase("START", RATES, "try", "driver", "started",
          "the rates at the start of a run, then the phase the run set (Machine.then)"),
    Phase("ROS_BEGIN", JACOBIAN, "try", "rosenbrock", "ros_begin",
          "the Jacobian at a Rosenbrock try's start: the step's matrix, the first stage",
          ("ROS_STAGE", "ROS_END", "TRY_DONE")),
    Phase("ESD_BEGIN", JACOBIAN, "try", "esdirk", "esd_begin",
          "the Jacobian at an ESDIRK try's start: the iteration matrix, the first stage",
          ("ESD_EXPLICIT", "ESD_NEWTON", "ESD_END", "TRY_DONE")),
    # a simulation (driver.py)
    Phase("ADVANCE", NOTHING, "simulation", "driver", "advance",
          "a simulation's next try from a copy of the main integrator, or the simulation is done",
          ("INTEGRATE", "ROS_BEGIN", "ESD_BEGIN")),
    Phase("SAMPLES", NOTHING, "simulation", "driver", "samples",
          "the next sample inside the last accepted step: written, or integrated to from the step's start",
          ("INTEGRATE", "ROS_BEGIN", "ESD_BEGIN", "SAMPLES")),
    Phase("SAMPLE_DONE", NOTHING, "simulation", "driver", "sample_done",
          "a sample's integration is done: its state into the sample", ("ADVANCE", "SAMPLES")),
    # a steady state (runs.py)
    Phase("HEADSTART_DONE", NOTHING, "steady", "runs", "headstart_done",
          "the headstart is at t = 0: the cycles begin with its controller state", ("CYCLE",)),
    Phase("CYCLE", NOTHING, "steady", "runs", "cycle",
          "the next cycle from the same controller state, or the steady state is done", ("INTEGRATE", "DONE")),
    Phase("CYCLE_TRACK", NOTHING, "steady", "runs", "cycle_track",
          "a tracked cycle is at its end: the Jacobian there asked for", ("TRACK", "CYCLE_END")),
    Phase("CYCLE_END", NOTHING, "steady", "runs", "cycle_end",
          "a cycle is done: its displacement, whether it is periodic, the orbit's next state",
          ("JUMP", "CYCLE")),
    Phase("STEP_TRACK", NOTHING, "steady", "runs", "step_tracked",
          "the last accepted step into the variational matrix Y, then the phase that asked (Machine.then)"),
    Phase("JUMP", RATES, "steady", "runs", "jumped",
          "the rates after a Newton step on the period map: the next cycle", ("CYCLE",)),
    Phase("TRACK", JACOBIAN, "steady", "runs", "tracked",
          "the Jacobian at a tracked cycle's end: the cycle's last step enters Y", ("STEP_TRACK",)),
)


def _codes() -> dict[str, int]:
    """name -> code: WANTS.index(wants) * 100 + the level's base + the phase's place among the
    phases of its level that want the same; a level that outgrows its room is refused here."""
    limits = dict(zip(BASES, list(BASES.values())[1:] + [100]))
    codes, count = {}, {}
    for p in PHASES:
        if p.wants not in WANTS or p.level not in BASES:
            raise ValueError(f"phase {p.name}: wants {p.wants!r}, level {p.level!r}")
        if p.name in codes:
            raise ValueError(f"phase {p.name} is declared twice")
        k = count.get((p.level, p.wants), 0)
        count[(p.level, p.wants)] = k + 1
        if BASES[p.level] + k >= limits[p.level]:
            raise ValueError(f"phase {p.name}: more than {limits[p.level] - BASES[p.level]} phases of level "
                             f"{p.level!r} want {p.wants}")
        codes[p.name] = WANTS.index(p.wants) * 100 + BASES[p.level] + k
    return codes


CODES = _codes()
BY_NAME = {p.name: p for p in PHASES}


@dataclass(frozen=True)
class Run:
    """One entry of a try's sequence: a phase, and how often it runs there."""

    phase: str
    times: str = "once"


# a try of each kind as the sequence of phases it runs, from the Jacobian at its start to its
# outcome (a stage or an iterate outside the domain, or a Newton iteration that fails, ends it at
# TRY_DONE from any of its phases)
TRIES = {
    "Rosenbrock": (
        Run("ROS_BEGIN"), Run("ROS_STAGE", "once per stage after the first"), Run("ROS_END"), Run("TRY_DONE")),
    "ESDIRK": (
        Run("ESD_BEGIN"), Run("ESD_EXPLICIT", "once per explicit stage after the first"),
        Run("ESD_NEWTON", "per implicit stage: once per Newton iterate"),
        Run("ESD_CONVERGED", "per implicit stage: once, at its converged iterate"), Run("ESD_END"), Run("TRY_DONE")),
}
