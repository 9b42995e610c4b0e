"""Running the [optimize] section of a scenario: the search, the best design and field as
runnable scenario files, the history table, the recording, and the check that the
written scenario reproduces the reported velocity."""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from ..engine import takes_executor
from ..errors import ScenarioError
from ..fields.registry import library_entry
from ..outputs.io import Outputs
from ..population import PARAMS
from ..scenario import Scenario, write_scenario
from ..scenario.schema import derived_name
from ..optimize.cmaes import Generation, SearchResult, search
from ..optimize.evaluation import Evaluation
from ..optimize.objective import evaluate_candidates, get as objective_of
from ..solve import Settings
from ..optimize.spec import SEED_RANGE, OptimizeSpec, check_size, seed_ok
from ..progress import Progress


@dataclass
class Best:
    """The best candidate seen (highest objective score at a repaired, feasible point)."""

    score: float = -np.inf
    generation: int = -1
    u: np.ndarray | None = None
    pairs: list = field(default_factory=list)  # per pair {"swimmer": {...}, "field": {...}}
    matrix: np.ndarray | None = None  # V[i, j], swimmer j under waveform i (robust: median over members)
    fractions: np.ndarray | None = None  # robust: share of each family's members that behave
    cases: list | None = None  # robust_share: the case names
    rank: float = -np.inf  # what orders candidates of equal score (robust_share: its fitness)
    shares: np.ndarray | None = None  # robust_share: (cases, K) share inside the band per case


@dataclass
class GenerationRecord:
    """One row of the history: scores are objective values, nan where nothing was feasible;
    best_params: the best point so far in physical parameters ({label: value}, the labels of
    Space.labels(): 'l1', ... or 'l1[0]', ... for K > 1), the points u in the search's unit cube."""

    generation: int
    evaluations: int
    best: float  # best score so far
    generation_best: float
    mean: float  # mean score of the feasible candidates
    sigma: float
    feasible: float  # fraction of candidates that were feasible and ran ok
    best_u: np.ndarray
    u: np.ndarray  # the generation's candidates (unit cube, clipped)
    score: np.ndarray
    best_params: dict = field(default_factory=dict)


@dataclass(repr=False)
class OptimizeResult:
    """Outcome of `optimize`: the best design/field, the search and its history."""

    scenario: Scenario
    spec: OptimizeSpec
    settings: Settings
    best: Best
    search: SearchResult
    records: list[GenerationRecord]
    elapsed_s: float
    written: dict = field(default_factory=dict)
    reproduced: np.ndarray | None = None  # V[i, j] from running the written scenario file(s)
    recheck: dict | None = None  # robust objectives: the best and the start on fresh members (swarm.optimize.recheck)
    orbits: list | None = None  # per written file and swimmer: the orbit from rest beside the collapsed one

    def __repr__(self) -> str:
        """One line: the search and its best (the scenario, settings and history stay in their fields)."""
        sp, b = self.spec, self.best
        pairs = "; ".join(", ".join(f"{k} = {v:.6g}" for part in ("swimmer", "field") for k, v in p.get(part, {}).items()
                                    if isinstance(v, (int, float)) and not isinstance(v, bool)) for p in b.pairs)
        return (f"OptimizeResult({sp.objective} over {sp.field_class} fields, K = {sp.k}: best score {b.score:.6g} in "
                f"generation {b.generation} of {self.generations} ({self.evaluations} evaluations, stop "
                f"{self.search.stop!r}, {self.elapsed_s:.3g} s); best: {pairs or '-'}; records: {len(self.records)} "
                f"generations; written: {sorted(self.written) or '-'})")

    @property
    def generations(self) -> int:
        return self.search.generations

    def history(self) -> dict[str, np.ndarray]:
        """The history as columns, one row per generation (what the history CSV holds):
        generation, evaluations, best, generation_best, mean, sigma, feasible, then the best
        point so far in physical parameters ('l1', ... or 'l1[0]', ... for K > 1)."""
        from ..optimize.record import history_table

        header, rows = history_table(self)
        data = np.array(rows, float).reshape(len(rows), len(header))
        return {h: (data[:, i].astype(int) if h in ("generation", "evaluations") else data[:, i])
                for i, h in enumerate(header)}

    def to_dataframe(self):
        """`history()` as a pandas DataFrame (pandas: pip install 'swarm-swimmers[notebook]')."""
        from ..frames import dataframe

        return dataframe(self.history())

    @property
    def evaluations(self) -> int:
        return self.search.evaluations

    def to_json(self) -> dict:
        """The object `swarm optimize --json` prints."""
        sp = self.spec
        m = self.reproduced if self.reproduced is not None else self.best.matrix
        best = objective_of(sp.objective).best_json(self, m)
        if self.orbits is not None:
            best["orbit_from_rest"] = self.orbits
        files = self.written.get("scenarios", [])
        return {"best": best, "swimmer_start": sp.swimmer_start, "objective": sp.objective, "field_class": sp.field_class, "k": sp.k,
                "generations": self.generations, "evaluations": self.evaluations,
                "best_generation": self.best.generation, "start_score": self.search.start_fitness,
                "stop": self.search.stop, "seed": sp.seed,
                "strategy": sp.strategy, "elapsed_s": self.elapsed_s,
                "scenario_file": self.written.get("design", files[0] if files else None), "scenario_files": files,
                "history_file": self.written.get("history"), "recording_file": self.written.get("recording")}

    def write(self, out_dir, recording: bool = True, verify: bool = True) -> dict:
        """The best scenario file(s), the history and the recording (see `write_outputs`)."""
        return write_outputs(self, out_dir, recording=recording, verify=verify)

    def text(self) -> str:
        """The summary `swarm optimize` prints: the search, the best design and field, the files."""
        sp, info = self.spec, self.to_json()
        lines = [f"optimize {self.scenario.name}: {sp.objective}, {sp.field_class} class, K = {sp.k}, "
                 f"{sp.strategy} population {sp.population}, seed {sp.seed}",
                 f"{info['generations']} generations ({info['stop']}), {info['evaluations']} candidates, "
                 f"{info['elapsed_s']:.1f} s; best in generation {info['best_generation']} (-1: the start); "
                 f"search score of the start {info['start_score']:.6f}, of the best {self.best.score:.6f}"]
        lines += objective_of(sp.objective).summary(self, info["best"])
        lines += orbit_notes(self)
        if self.written.get("design"):
            lines.append(f"wrote design scenario: {self.written['design']} (swarm design plans and validates it)")
        for k in ("scenario_files", "history_file", "recording_file"):
            v = info.get(k)
            if v:
                lines.append(f"wrote {k.replace('_file', '').replace('_files', '')}: "
                             f"{', '.join(v) if isinstance(v, list) else v}")
        return "\n".join(lines)


def orbit_notes(result: OptimizeResult) -> list[str]:
    """The summary's lines on the best design's orbits: which start was scored, and every
    swimmer of a written file whose orbit from rest is not the one from the collapsed start."""
    sp = result.spec
    lines = [f"scored the orbit reached from rest (swimmer_start = \"rest\")"] if sp.swimmer_start == "rest" else []
    for o in result.orbits or []:
        if o["verdict"] in ("other orbit", "not settled"):
            where = f"{o['swimmer']} under waveform {o['waveform']}" if sp.k > 1 else "the best design"
            lines.append(f"note: from rest, {where} {'is still changing after 40 cycles' if o['verdict'] == 'not settled' else 'settles on another orbit'}: "
                         f"{o['velocity_rest'] or float('nan'):.5g} a/tau, from the collapsed start {o['velocity_collapsed']:.5g} a/tau; "
                         f"`swarm run {o['file']}` says how a start-up pulse reaches the collapsed one")
    return lines


def check_overrides(changes: dict):
    """generations >= 1, population >= 4, seed in the search's range, strategy an evosax
    strategy name."""
    for name, low in (("generations", 1), ("population", 4)):
        v = changes.get(name)
        if v is not None and v < low:
            raise ScenarioError(f"--{name}: must be >= {low}, got {v}")
    if changes.get("seed") is not None and not seed_ok(changes["seed"]):
        raise ScenarioError(f"--seed: {SEED_RANGE}, got {changes['seed']}")
    if changes.get("strategy") is not None:
        from ..optimize import strategy_names

        if changes["strategy"] not in strategy_names():
            raise ScenarioError(f"--strategy: unknown evosax strategy {changes['strategy']!r} "
                                f"(known: {', '.join(strategy_names())})")


@takes_executor
def optimize(sc: Scenario, *, generations: int | None = None, seed: int | None = None,
             population: int | None = None, strategy: str | None = None, device: str | None = None,
             progress: bool | None = None, callback=None, out_dir=None, recording: bool = True) -> OptimizeResult:
    """Run the scenario's [optimize] section (the keyword arguments override its keys).

    Each generation is one engine launch over every candidate's K x K runs. Returns an
    OptimizeResult; nothing is written (see `write_outputs`), but with `out_dir` the files
    `write_outputs(result, out_dir, recording)` will write are checked before the search."""
    spec = sc.sections.get("optimize")
    if not isinstance(spec, OptimizeSpec):
        raise ScenarioError(f"{sc.path or sc.name}: no [optimize] section (nothing to optimize)")
    if out_dir is not None:
        output_paths(sc, out_dir, recording)
    changes = {k: v for k, v in dict(generations=generations, seed=seed, population=population,
                                     strategy=strategy).items() if v is not None}
    check_overrides(changes)
    spec = replace(spec, **changes)
    if "population" in changes:
        check_size(spec, "--population")
    settings = sc.settings.with_(device=device)
    space, best, records = spec.space, Best(), []
    objective = objective_of(spec.objective)
    evals = [0]

    def fitness(u):
        ev = evaluate_candidates(space, u, spec.objective, settings, spec.penalty, spec.spread, spec.swimmer_start)
        return ev.fitness, ev

    label = spec.objective.replace("_", " ")
    bar = Progress(spec.generations, f"optimize ({label})", progress, unit="gen")

    def keep_best(ev: Evaluation, u: np.ndarray, index: int):
        ok = ev.feasible
        if ok.any():
            rank = ev.fitness if objective.rank_by_fitness else ev.score
            i = int(np.flatnonzero(ok)[np.argmax(rank[ok])])
            if rank[i] > best.rank:
                best.score, best.rank, best.generation = float(ev.score[i]), float(rank[i]), index
                best.u = space.clip(u[i])[0][0]
                best.pairs = space.describe(ev.params, i)
                best.matrix = ev.matrix[i].copy()
                best.fractions = None if ev.fractions is None else ev.fractions[i].copy()
                best.shares, best.cases = (None, None) if ev.shares is None else (ev.shares[i].copy(), ev.cases)

    # elitism: the start is evaluated first and kept as the incumbent (generation -1), so the
    # search never returns a design worse than its start
    ev0 = evaluate_candidates(space, space.x0[None], spec.objective, settings, spec.penalty, spec.spread,
                              spec.swimmer_start)
    keep_best(ev0, space.x0[None], -1)
    start_score = float(ev0.score[0])

    def on_generation(g: Generation):
        ev: Evaluation = g.info
        evals[0] += g.u.shape[0]
        ok = ev.feasible
        keep_best(ev, g.u, g.index)
        gen_best = float(np.nanmax(ev.score)) if ok.any() else float("nan")
        mean = float(np.nanmean(ev.score[ok])) if ok.any() else float("nan")
        best_u = best.u if best.u is not None else space.clip(g.best_u)[0][0]
        rec = GenerationRecord(g.index, evals[0], best.score if best.u is not None else float("nan"), gen_best,
                               mean, g.sigma, float(ok.mean()), best_u, space.clip(g.u)[0], ev.score.copy(),
                               dict(zip(space.labels(), map(float, space.values(best_u[None]).ravel()))))
        records.append(rec)
        bar.update(1)
        bar.note(f"best {label} {best.score:.5f}" if best.u is not None else "no feasible yet")
        if callback is not None:
            callback(rec)

    t0 = time.perf_counter()
    try:
        result = search(fitness, space.x0, population=spec.population, generations=spec.generations,
                        seed=spec.seed, strategy=spec.strategy, sigma=spec.sigma, patience=spec.patience,
                        min_improvement=spec.min_improvement, callback=on_generation,
                        start_fitness=float(ev0.fitness[0]))
    finally:
        bar.close(stopped_early=True)  # an early stop ends the bar where the search ended
    elapsed = time.perf_counter() - t0
    if best.u is None:
        raise RuntimeError("optimize: no feasible candidate in any generation (check the bounds and the start)")
    result.start_fitness = start_score
    out = OptimizeResult(sc, spec, settings, best, result, records, elapsed)
    if objective.after_search is not None:
        objective.after_search(out, ev0)
    return out


# --- the best design as runnable scenario files -----------------------------------------


def _swimmer_table(name: str, sw: dict) -> dict:
    return {"name": name, **{k: sw[k] for k in PARAMS}}


def best_scenarios(result: OptimizeResult) -> list[tuple[str, dict, str]]:
    """(file name, scenario data, header) of each scenario file to write: one for the
    velocity objective; one per waveform for contrast, each with all K swimmers (running
    file i gives row i of the addressing matrix)."""
    sc, sp, best = result.scenario, result.spec, result.best
    # [units]: the same physical scale; [environment]: the same floor and noise the designs were scored in
    common = {k: dict(sc.raw[k]) for k in ("solver", "units", "environment") if k in sc.raw}
    run = {"mode": "steady", "headstart": result.settings.headstart}
    header = (f"# written by `swarm optimize` from scenario {sc.name!r}: objective {sp.objective}, "
              f"{sp.field_class} class, strategy {sp.strategy}, seed {sp.seed},\n"
              f"# best found in generation {best.generation} of {result.generations} "
              f"({result.evaluations} candidates evaluated)")
    if sp.swimmer_start == "rest":
        header += ("\n# scored from rest (swimmer_start = \"rest\"): `swarm run` reports the orbit from the collapsed "
                   "start and, under \"orbit from rest\", the one scored")
    if not objective_of(sp.objective).pairs:
        pair = best.pairs[0]
        data = {"scenario": {"name": derived_name(sc.name, "-best"),
                             "description": f"Best design and {sp.field_class} field found by swarm optimize: "
                                            f"v = {best.score:.5f} a/tau"},
                **common, "swimmers": [_swimmer_table("best", pair["swimmer"])], "field": dict(pair["field"]),
                "run": run}
        return [(f"{sc.name}-best.toml", data, header)]
    out = []
    swimmers = [_swimmer_table(f"S{j + 1}", p["swimmer"]) for j, p in enumerate(best.pairs)]
    for i, pair in enumerate(best.pairs):
        data = {"scenario": {"name": derived_name(sc.name, f"-best-w{i + 1}"),
                             "description": f"Selective set found by swarm optimize (score {best.score:.5f}): "
                                            f"waveform {i + 1} of {sp.k}, which should move S{i + 1} only"},
                **common, "swimmers": swimmers, "field": dict(pair["field"]), "run": run}
        out.append((f"{sc.name}-best-w{i + 1}.toml", data, header))
    return out


def design_scenario(result: OptimizeResult) -> tuple[str, dict, str]:
    """robust objectives: the best set as a runnable design scenario. One group per family
    with the nominal design and the spread (count and seed from [optimize.spread]), its
    waveform as the [field] of a steady run, and a [design] section with the K waveforms,
    the targets and criterion = "fraction", so `swarm design` and `swarm run` take it as is."""
    sc, sp, best = result.scenario, result.spec, result.best
    spread = sp.spread
    groups = []
    for j, p in enumerate(best.pairs):
        sw = p["swimmer"]
        g = {"name": f"S{j + 1}", **{k: sw[k] for k in ("l1", "l2", "c1", "c2")}}
        gap1, gap2 = sw["l1"] - sw["lmax1"], sw["l2"] - sw["lmax2"]
        if abs(gap1 - gap2) < 1e-12:
            if abs(gap1 - 4.0) > 1e-12:
                g["lmin"] = gap1
        else:  # members keep the bead gap l_i - lmax_i of the optimizer only with equal gaps
            g.update(lmax1=sw["lmax1"], lmax2=sw["lmax2"])
        if spread.given is None:
            g["spread"] = {"l": spread.l, "c": spread.c}
        g.update(count=spread.count, seed=spread.seed_of(j))
        groups.append(g)
    waves = [library_entry(sp.field_class, p["field"]) for p in best.pairs]
    targets = spread.design_targets(sp.k)
    found = objective_of(sp.objective).design_note(result)
    data = {"scenario": {"name": derived_name(sc.name, "-design"),
                         "description": f"Robust selective set found by swarm optimize ({found}; {spread.describe()}): "
                                        "family Si is moved by waveform i; `swarm design` plans the schedule"}}
    if "solver" in sc.raw:
        data["solver"] = dict(sc.raw["solver"])
    if spread.given is not None:
        data["uncertainty"] = dict(sc.raw["uncertainty"])
    if "units" in sc.raw:  # the same physical scale (the design's lengths and speeds in um follow it)
        data["units"] = dict(sc.raw["units"])
    if "environment" in sc.raw:  # the floor and the noise the designs were co-designed in
        data["environment"] = dict(sc.raw["environment"])
    data["swimmers"] = groups
    data["field"] = dict(waves[0])
    data["run"] = {"mode": "steady", "headstart": result.settings.headstart}
    data["design"] = {"waveforms": waves, "targets": {f"S{j + 1}": t for j, t in enumerate(targets)},
                      "tolerance": spread.design_tolerance, "criterion": "fraction", "fraction": spread.fraction}
    header = (f"# written by `swarm optimize` from scenario {sc.name!r}: objective {sp.objective}, seed {sp.seed};\n"
              f"# `swarm design {sc.name}-design.toml` plans and validates a schedule; `swarm run` gives the members' "
              "velocities under waveform 1")
    return f"{sc.name}-design.toml", data, header


def _finite(x) -> float | None:
    return float(x) if np.isfinite(x) else None


def reproduce(paths: list, device: str | None = None, start: str = "collapsed") -> tuple[np.ndarray, list]:
    """Run written scenario files as `swarm run` does (its check of the orbit from rest
    included): V[i, j] = velocity of swimmer j in file i from the collapsed start or, with
    start = "rest", from rest; and per file and swimmer the two orbits' velocities and the
    check's verdict. Without thermal noise (a file's [environment] temperature set to 0): the
    velocities the optimizer scored are the noiseless ones, on the file's wall."""
    from .run import run_scenario
    from ..scenario import load

    rows, orbits = [], []
    for i, p in enumerate(paths):
        res = run_scenario(load(p, ["environment.temperature=0"]), device=device, progress=False, write=False)
        o = res.orbits
        rows.append((o.velocity if start == "rest" else res.steady.velocity).copy())
        for j in range(res.steady.velocity.size):
            orbits.append({"file": str(p), "waveform": i + 1, "swimmer": f"S{j + 1}", "verdict": str(o.verdict[j]),
                           "velocity_collapsed": _finite(res.steady.velocity[j]), "velocity_rest": _finite(o.velocity[j])})
    return np.array(rows), orbits


def output_paths(sc: Scenario, out_dir, recording: bool = True) -> Outputs:
    """The files `write_outputs` will write into out_dir, checked now (before the search):
    OutputError names the first that cannot be written."""
    sp = sc.sections["optimize"]
    out, name = Path(out_dir), sc.name
    objective = objective_of(sp.objective)
    files = [f"{name}-best-w{i + 1}.toml" for i in range(sp.k)] if objective.pairs else [f"{name}-best.toml"]
    if objective.spread:
        files.append(f"{name}-design.toml")
    files.append(f"{name}-history.csv")
    if recording:
        files.append(f"{name}-optimize.rrd")
    return Outputs([out / f for f in files])


def runnable(path: Path, data: dict, header: str) -> tuple[dict, str]:
    """A written scenario's data with its outputs beside it, and its header with the command
    that replays it."""
    from .run import outputs_beside, replay_command

    return {**data, "output": outputs_beside(path)}, f"{header}\n# run it with `{replay_command(path)}`"


def write_outputs(result: OptimizeResult, out_dir, recording: bool = True, verify: bool = True) -> dict:
    """Write the best scenario file(s), the history CSV and the recording into out_dir
    (all or none of them); then run the written scenario(s) and store the velocities in
    `result.reproduced`. Returns {"scenarios": [...], "history": ..., "recording": ...}."""
    from ..optimize.record import history_table, write_history
    from ..outputs.recording.optimize import write_recording

    out = Path(out_dir)
    name = result.scenario.name
    written = {"scenarios": []}
    with output_paths(result.scenario, out_dir, recording):
        for fname, data, header in best_scenarios(result):
            written["scenarios"].append(str(write_scenario(out / fname, *runnable(out / fname, data, header))))
        if objective_of(result.spec.objective).spread:
            fname, data, header = design_scenario(result)
            written["design"] = str(write_scenario(out / fname, *runnable(out / fname, data, header)))
        written["history"] = str(write_history(out / f"{name}-history.csv", result))
        if recording:
            info = result.to_json()
            tab = objective_of(result.spec.objective).recording_tab(result, info)
            written["recording"] = str(write_recording(out / f"{name}-optimize.rrd", result, history_table(result),
                                                       info, tab))
    result.written = written
    if verify:
        result.reproduced, result.orbits = reproduce(written["scenarios"], result.settings.device,
                                                     result.spec.swimmer_start)
    return written
