"""A parameter sweep: the steady-state speed of a scenario's swimmers as one key of it runs
over a range (`swarm analyze sweep SCENARIO field.frequency=5:40:8`).

    key, values = parse_sweep("field.frequency=5:40:8")    # 8 values from 5 to 40 Hz
    s = run_sweep(load("my-swimmer.toml"), key, values)
    s.rows()    # per value and group: mean velocity over the ok swimmers (a/tau, um/s), ...

Every value gives the scenario with that key set, as `--set KEY=VALUE` would (a field key
replaces the other members of its one-of group: sweeping field.frequency drops a given
dbdt). When only [field] keys change, every point runs in one engine batch (swimmers x
fields); otherwise one steady-state run per point. The result is a table and a figure of
the speed against the swept key."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import ScenarioError
from ..limits import check_swimmers
from ..outputs.tables import plural
from ..scenario.units_section import KEYS as UNIT_KEYS

MAX_POINTS = 10_000  # values of one sweep
UNITS = {"field.frequency": "Hz", "field.period": "τ", "field.omega": "1/τ", "field.dbdt": "Hmax/τ",
         **{f"units.{k}": unit for k, (_, unit, _) in UNIT_KEYS.items() if unit}}


def parse_sweep(text: str, where: str = "sweep") -> tuple[str, np.ndarray]:
    """(key, values) of `KEY=START:STOP:N` (N values evenly from START to STOP, both included);
    ScenarioError naming `where` for anything else."""
    from ..scenario.overrides import split_key

    if "=" not in str(text):
        raise ScenarioError(f"{where}: expected KEY=START:STOP:N (e.g. field.frequency=5:40:8), got {text!r}")
    key, spec = (s.strip() for s in str(text).split("=", 1))
    split_key(key)  # a malformed key is refused as --set refuses it
    parts = spec.split(":")
    if len(parts) != 3:
        raise ScenarioError(f"{where}: expected START:STOP:N after {key}=, got {spec!r}")
    try:
        start, stop = float(parts[0]), float(parts[1])
        n = int(parts[2])
    except ValueError:
        raise ScenarioError(f"{where}: START and STOP must be numbers and N a whole number, got {spec!r}") from None
    if not (np.isfinite(start) and np.isfinite(stop)):
        raise ScenarioError(f"{where}: START and STOP must be finite, got {spec!r}")
    if not 1 <= n <= MAX_POINTS:
        raise ScenarioError(f"{where}: N must be from 1 to {MAX_POINTS}, got {n}")
    if n > 1 and start == stop:
        raise ScenarioError(f"{where}: START and STOP are equal; give N = 1 or a range")
    return key, np.linspace(start, stop, n)


def point_raw(raw: dict, key: str, value: float) -> dict:
    """The scenario dict with `key` set to `value`; a [field] key drops the other members of
    its kind's one-of group (frequency replaces dbdt)."""
    from ..fields import registry
    from ..scenario.overrides import apply_overrides

    out = apply_overrides(raw, [f"{key}={value!r}"])
    parts = key.split(".")
    fld = out.get("field")
    if len(parts) == 2 and parts[0] == "field" and isinstance(fld, dict) and fld.get("kind") in registry.kinds():
        for group in registry.get(fld["kind"]).ONE_OF:
            if parts[1] in group:
                for other in group:
                    if other != parts[1]:
                        fld.pop(other, None)
    return out


def point_scenarios(sc, key: str, values: np.ndarray, from_dict) -> list:
    """One scenario per value, each parsed by `from_dict` (swarm.scenario.from_dict: the loader
    sits above the analyses, so the workflow hands it down); an invalid point's error is
    prefixed with `key = value`."""
    out = []
    for v in values:
        try:
            p = from_dict(point_raw(sc.raw, key, float(v)), sc.text, sc.path)
        except ScenarioError as e:
            raise ScenarioError(f"sweep {key} = {v:.6g}: {e}") from None
        p.require_swimmers()
        p.require_field()
        if p.field.period is None:
            raise ScenarioError(f"sweep {key} = {v:.6g}: the field has no period (a sweep measures steady states)")
        out.append(p)
    return out


@dataclass
class Sweep:
    """The steady states of every point: `key`, its `values`, the point scenarios and their
    SteadyState results (one per point, the point's swimmers in group order)."""

    key: str
    values: np.ndarray
    scenarios: list
    steady: list

    @property
    def unit(self) -> str:
        return UNITS.get(self.key, "")

    def rows(self) -> list[dict]:
        """Per value and group: swimmers, ok swimmers, mean and sd of the velocity over the ok
        ones (a/tau and um/s), the field's period (tau, s) and frequency (Hz)."""
        from ..status import Status

        rows = []
        for v, sc, st in zip(self.values, self.scenarios, self.steady):
            u, period = st.units, float(sc.field.period)
            for g in sc.groups:
                vel = np.asarray(st.velocity[g.slice])[np.asarray(st.status[g.slice]) == Status.OK]
                mean = float(vel.mean()) if vel.size else float("nan")
                sd = float(vel.std()) if vel.size else float("nan")
                rows.append({self.key: float(v), "group": g.name, "swimmers": g.count, "ok": int(vel.size),
                             "velocity": mean, "velocity_sd": sd, "velocity_um_s": float(u.velocity_um_s(mean)),
                             "velocity_sd_um_s": float(u.velocity_um_s(sd)), "period": period,
                             "period_s": float(u.time_s(period)), "frequency_hz": float(u.frequency_hz(period))})
        return rows


def run_sweep(sc, key: str, values, from_dict, device: str | None = None, progress=None, executor=None) -> Sweep:
    """The steady states of `sc` at every value of `key` (see the module's docstring), each
    point with its own settings ([solver], run.headstart), on `device` when given; from_dict
    parses the points (point_scenarios)."""
    from ..engine import steady_state
    from ..population import Population

    values = np.asarray(values, float)
    points = point_scenarios(sc, key, values, from_dict)
    n = points[0].population.size
    common = dict(progress=progress, executor=executor, allow_unsafe=any(p.allow_unsafe for p in points))
    if key.startswith("field."):  # only the field differs: swimmers x fields in one batch
        check_swimmers(n * len(points), f"sweep: {plural(n, 'swimmer')} at {plural(len(points), 'value')} of {key}")
        pop = Population.concat([sc.population] * len(points))
        both = steady_state(pop, [p.field for p in points], points[0].settings.with_(device=device),
                            field_index=np.repeat(np.arange(len(points), dtype=np.int32), n), units=points[0].units,
                            **common)
        steady = [both.subset(slice(i * n, (i + 1) * n)) for i in range(len(points))]
    else:
        steady = [steady_state(p.population, p.field, p.settings.with_(device=device), units=p.units, **common)
                  for p in points]
    return Sweep(key, values, points, steady)
