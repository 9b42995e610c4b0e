"""The controller's setup from a parsed scenario with [design] and [control] sections: the
targeted families, the design members' addressing matrices at the reference gains (one
engine batch), the reference members of the gain posterior and the open-loop plan."""

from __future__ import annotations

import numpy as np

from ..addressing.matrix import addressing_matrix
from ..errors import ScenarioError
from ..population import Population
from .controller import Setup
from .estimate import GainPosterior, reference_gains
from .spec import DEFAULT_GAIN_SD, ControlSpec


def gain_sd(sc) -> float:
    """The gain's prior sd: [uncertainty] field.amplitude, else DEFAULT_GAIN_SD."""
    u = sc.uncertainty
    return float(u.amplitude) if u is not None and u.amplitude > 0 else DEFAULT_GAIN_SD


def build_setup(sc, device: str | None = None) -> Setup:
    design, control = sc.sections.get("design"), sc.sections.get("control")
    if design is None:
        raise ScenarioError("design: missing (swarm control plays the schedule of a [design] section)")
    if not isinstance(control, ControlSpec):
        raise ScenarioError("control: missing (a [control] section is required for swarm control)")
    sc.require_swimmers()
    design.check_groups([g.name for g in sc.groups])
    if design.start != "rest":
        raise ScenarioError("design.start: swarm control plays from rest only (start = 'rest')")
    groups = [g for g in sc.groups if g.name in design.targets]
    settings = sc.settings.with_(device=device, headstart=design.headstart)
    members = Population.concat([sc.population[g.start:g.stop] for g in groups])
    family = np.concatenate([np.full(g.stop - g.start, i) for i, g in enumerate(groups)])
    sd = gain_sd(sc)
    gains = reference_gains(sd, control.grid)
    n, w = members.size, len(design.library)
    keys = [(float(g), 1.0) for g in gains]
    m = addressing_matrix(Population.concat([members] * gains.size), None, design.library, settings, progress=False,
                          coils=(keys, np.repeat(np.arange(gains.size), n)), allow_unsafe=True)
    rates = np.where(m.ok, m.displacement, np.nan).reshape(gains.size, n, w)
    if np.isnan(rates).any():
        bad = np.argwhere(np.isnan(rates))[0]
        raise ScenarioError(f"swimmers: member {int(bad[1])} of {groups[family[bad[1]]].name} reaches no periodic "
                            f"state under waveform #{int(bad[2])} at gain {gains[bad[0]]:.4g}; the controller "
                            "needs every design member's rate")
    pick = np.concatenate([np.flatnonzero(family == f)[:control.reference_members] for f in range(len(groups))])
    track_a = control.tracking_error_um / float(sc.units.length_um(1.0))
    post = GainPosterior(members[pick], family[pick], len(groups), sd, control.grid, settings, track_a)
    setup = Setup(design.library, [g.name for g in groups], np.array([design.targets[g.name] for g in groups]),
                  np.array([design.band(g.name) for g in groups]), design.fraction, design, control, gains, rates,
                  family, post)
    setup.plan0 = setup.initial_plan()
    return setup
