"""What differs between rerun releases, in one place: the rest of swarm calls these helpers and
never feature-tests rerun itself.

- The time panel's play state (`TimePanel(play_state=...)`) existed in some releases and is
  gone from the Python blueprint API in others; where it is missing the viewer's own default
  applies (a recording opened from a file starts at its beginning, the user presses play)."""

from __future__ import annotations

import inspect
from functools import lru_cache

import rerun.blueprint as rrb


@lru_cache(maxsize=None)
def _time_panel_keywords() -> frozenset[str]:
    return frozenset(inspect.signature(rrb.TimePanel.__init__).parameters)


def time_panel(timeline: str, state: str = "collapsed", playing: bool = True, loop_all: bool = True) -> rrb.TimePanel:
    """The time panel on `timeline`, playing and looping over the whole recording where this
    rerun release can say so in a blueprint."""
    kw = {"timeline": timeline, "state": state}
    known = _time_panel_keywords()
    if playing and "play_state" in known:
        kw["play_state"] = "playing"
    if loop_all and "loop_mode" in known:
        kw["loop_mode"] = "all"
    return rrb.TimePanel(**kw)
