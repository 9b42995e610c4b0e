"""The "Orbit from rest" tab of a steady run's recording: the summary's lines on the check
(swarm.orbits) as markdown, and per swimmer of the whole run its verdict and both velocities.

Callers pass plain arrays and texts, so this module knows rerun and nothing of the check."""

from __future__ import annotations

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

ENTITY = "/orbits"


def orbit_views() -> list:
    return [rrb.TextDocumentView(origin=ENTITY, name="Orbit from rest")]


def log_orbits(rec, lines: list[str], index, verdict, velocity, velocity_from_rest):
    """/orbits (the lines as markdown) and /orbits/swimmers (population index, verdict, the
    reported velocity and the velocity from rest in a/tau, nan where not followed)."""
    head, *rest = lines
    items = [f"- {ln.strip()}" for ln in rest if not ln.startswith("    ")]
    code = [ln[4:] for ln in rest if ln.startswith("    ")]  # the pulse's [field] table
    text = "# Orbit from rest\n\n" + head + "\n\n" + "\n".join(items)
    if code:
        text += "\n\n```toml\n" + "\n".join(code) + "\n```"

    rec.log(ENTITY, rr.TextDocument(text + "\n", media_type=rr.MediaType.MARKDOWN), static=True)
    rec.log(f"{ENTITY}/swimmers", rr.AnyValues(index=np.asarray(index, np.int64), verdict=[str(v) for v in verdict],
                                                velocity=np.asarray(velocity, float),
                                                velocity_from_rest=np.asarray(velocity_from_rest, float)), static=True)
