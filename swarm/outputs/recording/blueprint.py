"""The layout a recording opens in: the swimmers in their lanes (3-D), the field h(t) and the
displacements over time, the configuration-space loops, and the run and scenario texts.
Commands add their own views: beside the configuration space (the phase diagram) or as tabs
beside Run and Scenario (the addressing matrix, an analysis summary). Time plots open on the
whole run, on the dimensionless timeline."""

from __future__ import annotations

import math

import rerun as rr
import rerun.blueprint as rrb

from .compat import time_panel
from .timelines import TAU

TIMELINE = TAU  # the timeline the time panel shows first (unless told otherwise)
FOV_Y = math.radians(55.0)  # vertical field of view of rerun's 3-D camera (approximately)


def top_down_eye(xmin: float, xmax: float, ymin: float, ymax: float, aspect: float, margin: float = 1.12):
    """An orbital camera above the z = 0 plane that frames the box [xmin, xmax] x [ymin, ymax]
    in a view of the given width / height."""
    cx, cy = (xmin + xmax) / 2, (ymin + ymax) / 2
    half_h = max((ymax - ymin) / 2, (xmax - xmin) / 2 / aspect) * margin
    dist = half_h / math.tan(FOV_Y / 2)
    return rrb.EyeControls3D(kind=rrb.Eye3DKind.Orbital, position=(cx, cy, dist), look_target=(cx, cy, 0.0),
                             eye_up=(0.0, 1.0, 0.0))


def whole_run() -> rrb.TimeAxis:
    """A time axis that shows the whole run, whatever the timeline and the time cursor."""
    inf = rrb.TimeRangeBoundary.infinite()
    return rrb.TimeAxis(view_range=rr.encodings.TimeRange(start=inf, end=inf))


def build(world_bounds, config_bounds, n_logged: int, has_scenario: bool, field_range=None,
          extra_views=(), side_views=(), timeline: str = TIMELINE) -> rrb.Blueprint:
    """The default blueprint; bounds are (xmin, xmax, ymin, ymax) of what each 3-D view shows.
    side_views open as tabs in front of the configuration space (the first one shown),
    extra_views as tabs after Run and Scenario."""
    world = rrb.Spatial3DView(
        origin="/world", name="Swimmers (lanes; x along the swimming axis)",
        eye_controls=top_down_eye(*world_bounds, aspect=1.9),
        line_grid=rrb.LineGrid3D(visible=False),
        background=[250, 250, 250],
    )
    config = rrb.Spatial3DView(
        origin="/config", name="Configuration space (x12, x23)",
        eye_controls=top_down_eye(*config_bounds, aspect=1.3),
        line_grid=rrb.LineGrid3D(visible=True, spacing=1.0, plane=rr.components.Plane3D.XY,
                                 color=[200, 200, 200, 160]),
        background=[250, 250, 250],
    )
    axis_y = None if field_range is None else rrb.ScalarAxis(range=field_range)
    field_plot = rrb.TimeSeriesView(origin="/plots/field", name="Field h(t)", axis_y=axis_y, axis_x=whole_run(),
                                    plot_legend=rrb.PlotLegend(visible=False))
    disp_plot = rrb.TimeSeriesView(origin="/plots/displacement", name="Displacement (a)", axis_x=whole_run(),
                                   plot_legend=rrb.PlotLegend(visible=n_logged <= 8))
    texts = [rrb.TextDocumentView(origin="/run", name="Run")]
    if has_scenario:
        texts.append(rrb.TextDocumentView(origin="/scenario", name="Scenario"))
    texts += list(extra_views)
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Vertical(world, rrb.Horizontal(field_plot, disp_plot), row_shares=[3, 2]),
            rrb.Vertical(rrb.Tabs(*side_views, config, active_tab=0) if side_views else config, rrb.Tabs(*texts),
                         row_shares=[3, 2]),
            column_shares=[1, 1] if side_views else [3, 2],
        ),
        rrb.BlueprintPanel(state="collapsed"),
        rrb.SelectionPanel(state="collapsed"),
        time_panel(timeline),
    )
