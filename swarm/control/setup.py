"""The controller's setup from a parsed scenario with [design] and [control] sections: the
targeted families, the priors of the declared unknowns, the design members' addressing
matrices at every reference point (effective gain x height offset, one engine batch), the
reference members of the posterior and the open-loop plan."""

from __future__ import annotations

import dataclasses

import numpy as np

from ..addressing.matrix import addressing_matrix
from ..addressing.stress import DEFAULT_HEIGHT_ERROR
from ..errors import ScenarioError
from ..population import Population
from ..scenario.schema import offset_seed
from .controller import Setup
from .estimate import Posterior, Prior, build_axes
from .spec import DEFAULT_GAIN_SD, ControlSpec


REFERENCE_NOISE = 2**62  # the reference members' noise seeds: the environment's seed + this + the field's count


def gain_sd(sc) -> float:
    """The gain's prior sd: [uncertainty] field.amplitude, else DEFAULT_GAIN_SD."""
    u = sc.uncertainty
    return float(u.amplitude) if u is not None and u.amplitude > 0 else DEFAULT_GAIN_SD


def priors(sc, unknowns, members: Population, names: list) -> dict:
    """{unknown: Prior} of the declared unknowns (and the gain's, always), each from its
    [uncertainty] key; names: each member's family. An unknown that cannot be learned is
    refused, naming the key."""
    u = sc.uncertainty
    out = {"gain": Prior(1.0, gain_sd(sc))}
    if "height" in unknowns:
        if not np.all(np.isfinite(members.height)):
            who = names[int(np.flatnonzero(~np.isfinite(members.height))[0])]
            raise ScenarioError(f"control.unknowns: 'height' is the wall height, and {who} swims without a wall "
                                "(give [environment] wall = { height = ... })")
        out["height"] = Prior(0.0, u.height_error if u is not None and u.height_error > 0 else DEFAULT_HEIGHT_ERROR)
    if "magnetic" in unknowns:
        if u is None or not u.batch_magnetic > 0:
            raise ScenarioError("uncertainty.batch.m: missing; control.unknowns 'magnetic' needs the prior sd of a "
                                "family's common magnetic factor (e.g. [uncertainty] batch = { m = 0.05 })")
        out["magnetic"] = Prior(1.0, u.batch_magnetic)
    return out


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
    names = [g.name for g in groups]
    settings = sc.settings.with_(device=device, headstart=design.headstart)
    members = Population.concat([sc.population[g.start:g.stop] for g in groups])
    family = np.concatenate([np.full(g.stop - g.start, i) for i, g in enumerate(groups)])
    unknowns = control.unknowns
    prior = priors(sc, unknowns, members, [names[f] for f in family])
    axes = build_axes(unknowns, prior, control.grid, members.height)
    n, w = members.size, len(design.library)
    ne, nd = axes.shape
    keys = [(float(g), 1.0) for g in axes.gains]
    m = addressing_matrix(axes.placed(members), None, design.library, settings, progress=False,
                          coils=(keys, np.repeat(np.arange(ne), nd * n)), allow_unsafe=True)
    rates = np.where(m.ok, m.displacement, np.nan).reshape(ne, nd, n, w)
    if np.isnan(rates).any():
        bad = np.argwhere(np.isnan(rates))[0]
        raise ScenarioError(f"swimmers: member {int(bad[2])} of {names[family[bad[2]]]} reaches no periodic "
                            f"state under waveform #{int(bad[3])} at effective gain {axes.gains[bad[0]]:.4g}, "
                            f"height offset {axes.heights[bad[1]]:+.4g} a; the controller needs every design "
                            "member's rate")
    pick = np.concatenate([np.flatnonzero(family == f)[:control.reference_members] for f in range(len(groups))])
    um = float(sc.units.length_um(1.0))
    noise = sc.environment.noise(sc.units)
    if noise is not None:  # the reference's own noise: seeds far from every round's of the swimmers (seed + round)
        noise = dataclasses.replace(noise, seed=offset_seed(noise.seed, REFERENCE_NOISE))
    post = Posterior(members[pick], family[pick], names, unknowns, prior, axes, settings,
                     control.tracking_error_um / um, um, noise)
    setup = Setup(design.library, names, np.array([design.targets[g.name] for g in groups]),
                  np.array([design.band(g.name) for g in groups]), design.fraction, design, control, axes, rates,
                  family, post)
    setup.plan0 = setup.initial_plan()
    return setup
