"""Which swimmers and samples a recording logs, and the lanes it draws them in."""

import numpy as np
import pytest

from swarm.outputs.recording.layout import (LANE_SPACING, clean_positions, entity_key, lay_out, resolve_groups,
                                    select_samples, select_swimmers, spread)


def test_select_samples_keeps_at_most_max_and_the_last():
    assert select_samples(10, None, None).tolist() == list(range(10))
    assert select_samples(10, 100, None).tolist() == list(range(10))
    idx = select_samples(1001, 100, None)
    assert idx.size <= 100 and idx[0] == 0 and idx[-1] == 1000
    assert np.unique(np.diff(idx[:-1])).size == 1  # one stride
    assert select_samples(10, None, 4).tolist() == [0, 4, 8, 9]
    assert select_samples(1, 5, None).tolist() == [0]
    with pytest.raises(ValueError, match="decimate"):
        select_samples(10, None, 1.5)


def test_select_swimmers_shares_the_budget_among_groups():
    groups = resolve_groups([("big", slice(0, 900)), ("small", slice(900, 1000)), ("one", [1000])], 1001)
    sel = select_swimmers(groups, 50, None)
    sizes = [g.logged.size for g in sel]
    assert sum(sizes) <= 50 and min(sizes) >= 1
    assert sizes[0] > sizes[1] >= sizes[2]
    assert sel[0].logged[0] == 0 and sel[0].logged[-1] == 899
    assert all(np.all(np.isin(g.logged, g.members)) for g in sel)
    assert [g.logged.size for g in select_swimmers(groups, None, None)] == [900, 100, 1]
    picked = select_swimmers(groups, 50, [5, 950])
    assert [g.logged.tolist() for g in picked] == [[5], [950], []]
    few = select_swimmers(groups, 2, None)  # fewer swimmers than groups: one from each of 2 groups
    assert [g.logged.size for g in few] == [1, 0, 1]
    with pytest.raises(ValueError, match="max_swimmers"):
        select_swimmers(groups, 0, None)


def test_groups_and_keys():
    assert resolve_groups(None, 3)[0][1].tolist() == [0, 1, 2]
    with pytest.raises(ValueError, match="no swimmers"):
        resolve_groups([("A", slice(5, 5))], 3)
    taken = set()
    assert entity_key("swarm A/1", taken) == "swarm_A_1"
    assert entity_key("swarm A/1", taken) == "swarm_A_1_2"
    assert entity_key("///", taken) == "group"
    assert spread(np.arange(10), 3).tolist() == [0, 4, 9]


def test_clean_positions_holds_unreached_samples():
    x = np.tile(np.array([-5.0, 0.0, 6.0]), (6, 2, 1))
    x[3:, 1] = 0.0
    x[4, 0, 2] = np.nan
    out, valid = clean_positions(x)
    assert valid.tolist() == [4, 3]
    np.testing.assert_array_equal(out[3:, 1], np.tile([-5.0, 0.0, 6.0], (3, 1)))
    np.testing.assert_array_equal(out[4:, 0], np.tile([-5.0, 0.0, 6.0], (2, 1)))


def test_lanes_of_a_large_swarm_never_overlap():
    rng = np.random.default_rng(0)
    t, n = 40, 700
    drift = np.linspace(0, 3, t)[:, None] * rng.uniform(0.5, 1.5, n)[None, :]
    x = np.stack([drift - 12 + rng.uniform(-1, 1, (t, n)), drift, drift + 15], axis=2)
    lanes = lay_out(x, [400, 300])
    assert lanes.columns > 1
    gx = x + lanes.lane_x[None, :, None]
    # swimmers sharing a lane height are in different columns whose extents do not meet
    for y in np.unique(lanes.lane_y):
        members = np.flatnonzero(lanes.lane_y == y)
        spans = sorted((gx[:, j, 0].min() - 1, gx[:, j, 2].max() + 1) for j in members)
        assert all(b[0] > a[1] for a, b in zip(spans, spans[1:]))
    heights = np.unique(lanes.lane_y)
    assert np.min(np.diff(heights)) >= LANE_SPACING
    xmin, xmax, ymin, ymax = lanes.bounds
    assert 0.5 < (xmax - xmin) / (ymax - ymin) < 4.0  # a grid, not one endless column
    # the second group starts below the first one's last lane
    assert lanes.lane_y[400:].max() < lanes.lane_y[:400].min()
