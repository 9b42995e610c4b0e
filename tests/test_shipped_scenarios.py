"""Every shipped scenario without a [design]/[optimize]/[analysis] section runs as `swarm run` would."""

import numpy as np
import pytest

from swarm.workflows.run import run_scenario
from swarm.scenario import load, shipped_dir
from swarm.status import Status

RUNNABLE = [f for f in sorted(shipped_dir().glob("*.toml")) if not load(f).sections]


def test_the_issue_scenarios_are_shipped():
    names = {f.stem for f in RUNNABLE}
    assert {"paper-triangle-optimum", "paper-cosine-optimum", "paper-independent-control", "swarm-1000",
            "quasi-static-sweep"} <= names


@pytest.mark.parametrize("path", RUNNABLE, ids=lambda p: p.stem)
def test_shipped_scenario_runs(path, tmp_path):
    sc = load(path)
    res = run_scenario(sc, out_dir=str(tmp_path), progress=False)
    st = res.status()
    assert st.size == sc.population.size
    assert np.mean(st == Status.OK) >= 0.99
    for kind, p in res.written.items():
        assert (tmp_path / p.split("/")[-1]).stat().st_size > 0, kind
    assert not list(tmp_path.glob(".*tmp*"))  # no temporary leftovers
    out = res.to_json()
    assert len(out["swimmers"]) == sc.population.size
    if sc.name == "paper-triangle-optimum":
        assert abs(out["swimmers"][0]["velocity"] - 0.48274) < 1e-4
    if sc.name == "paper-cosine-optimum":
        assert abs(out["swimmers"][0]["velocity"] - 0.408) < 1e-3
    if sc.name == "swarm-1000":
        v = np.array([s["velocity"] for s in out["swimmers"]])
        a, b = v[:500], v[500:]
        # the field addresses family A; the optimum sits on a cliff, so the spread knocks
        # a good part of A off the fast state while B stays nearly still
        assert np.percentile(a, 75) > 0.4 and np.percentile(np.abs(b), 95) < 0.05
