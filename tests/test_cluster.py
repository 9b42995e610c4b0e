"""Engine batches on a Dask cluster: real scheduler and worker processes on localhost.

Identical results to local threads (whatever chunk size or worker count), a worker killed
mid-run, an interrupted run resumed from its parts, fail-fast errors, job scripts."""

import json
import os
import signal
import socket
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("distributed")

import swarm  # noqa: E402
from swarm.cli import main  # noqa: E402
from swarm.cluster import PartStore, executor, parse_cluster, parts_folder  # noqa: E402
from swarm.errors import ClusterError, ScenarioError  # noqa: E402
from swarm.fields import Triangle  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
STEADY = ("velocity", "displacement", "cycles", "status", "final_t", "final_x", "steps")
SIM = ("x", "status", "final_x", "steps")


def cli(*args, timeout=300):
    env = {**os.environ, "PYTHONPATH": str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", "")}
    return subprocess.run([sys.executable, "-m", "swarm", *args], capture_output=True, text=True, timeout=timeout,
                          env=env, cwd=ROOT)


def same(a, b, names):
    for k in names:
        np.testing.assert_array_equal(getattr(a, k), getattr(b, k), err_msg=k)


@pytest.fixture(scope="module")
def dask2():
    """A LocalCluster of 2 single-threaded worker processes, kernels loaded on both."""
    ex = executor("local:2")
    yield ex
    ex.close()


@pytest.fixture(scope="module")
def batch(mixed_batch):
    return mixed_batch(5, 90)


@pytest.mark.parametrize("chunk", [1, 7, 5000])
def test_two_workers_give_the_local_result(dask2, batch, chunk):
    pop, fields, fidx = batch
    ref = swarm.steady_state(pop, fields, field_index=fidx, threads=2)
    sim_ref = swarm.simulate(pop, fields, 0.0, 4.0, samples=17, field_index=fidx, threads=1)
    dask2.chunk = chunk
    seen = []
    r = swarm.steady_state(pop, fields, field_index=fidx, executor=dask2, progress=seen.append)
    s = swarm.simulate(pop, fields, 0.0, 4.0, samples=17, field_index=fidx, executor=dask2)
    same(r, ref, STEADY)
    same(s, sim_ref, SIM)
    assert sum(seen) == pop.size and len(seen) == -(-pop.size // dask2.chunk_size(pop.size))
    assert dask2.chunk_size(pop.size) <= chunk


def test_every_batch_of_a_workflow_runs_on_the_cluster(dask2):
    """Addressing matrix, phase diagram and an optimizer generation: the same on 2 workers."""
    from swarm.addressing import addressing_matrix, library, triangle
    from swarm.engine import executing
    from swarm.workflows import analyze

    dask2.chunk = 3
    pop = swarm.Population([13.2, 13.0, 11.0], [17.0, 17.0, 17.0], [8.1, 6.0, 7.0], [9.8, 6.9, 8.0])
    lib = library([triangle(1.02, 0.55, 0.59), triangle(0.9, 0.45, 0.59)])
    groups = [("A", slice(0, 1)), ("B", slice(1, 3))]
    before = dask2.submitted
    m_local = addressing_matrix(pop, groups, lib, progress=False)
    with executing(dask2):
        m_dask = addressing_matrix(pop, groups, lib, progress=False)
    np.testing.assert_array_equal(m_dask.velocity, m_local.velocity)
    pd_local = analyze.phase_diagram(None, resolution=(3, 2), log=lambda *_: None).diagram
    pd_dask = analyze.phase_diagram(None, resolution=(3, 2), log=lambda *_: None, executor=dask2).diagram
    for k in ("displacement", "velocity", "status", "regime"):
        np.testing.assert_array_equal(getattr(pd_dask, k), getattr(pd_local, k), err_msg=k)
    assert dask2.submitted > before  # the batches did go to the workers


def test_phase_diagram_parts_hold_cycle_events_not_samples(dask2, tmp_path):
    """The sampled cycles of a phase diagram are reduced to their events on the workers:
    the parts (and what travels back) are a few numbers per swimmer, and the diagram is the
    local one."""
    from swarm.analysis import phase
    from swarm.cluster.executor import DaskExecutor
    from swarm.cluster.parts import read_part
    from swarm.engine import executing

    ex = DaskExecutor(dask2.client, chunk=4, parts=PartStore(tmp_path / "pd.parts"))
    with executing(ex):
        pd = phase.phase_diagram(4, samples=501, progress=False)
    local = phase.phase_diagram(4, samples=501, progress=False)
    for k in pd.events:
        np.testing.assert_array_equal(pd.events[k], local.events[k], err_msg=k)
    np.testing.assert_array_equal(pd.regime, local.regime)
    parts = [read_part(f) for f in sorted((tmp_path / "pd.parts").glob("*.parquet"))]
    sampled = [r for r in parts if "t_collapse12" in r]
    assert sampled and len(parts) > len(sampled)  # steady-state parts and sampled-cycle parts
    for r in sampled:
        assert "x" not in r
        m = r["status"].shape[0]
        assert all(a.shape[0] == m and a.size <= 3 * m for a in r.values())  # per swimmer, no sample axis


def test_a_killed_worker_loses_nothing():
    rng = np.random.default_rng(8)
    n = 160
    pop = swarm.Population(rng.normal(13.2, 0.3, n), rng.normal(17, 0.3, n), rng.normal(8.1, 0.4, n),
                           rng.normal(9.8, 0.5, n))
    field = Triangle(1.02, 0.55, 0.59, phi0=0.3)
    ref = swarm.steady_state(pop, field, threads=2)
    with executor("local:2", chunk=1) as ex:
        pids = ex.client.run(os.getpid)
        victim = sorted(pids.values())[0]
        seen = []

        def on_chunk(m):
            seen.append(m)
            if len(seen) == 2:
                os.kill(victim, signal.SIGKILL)  # a worker process dies mid-run

        r = swarm.steady_state(pop, field, executor=ex, progress=on_chunk)
        after = set(ex.client.run(os.getpid).values())
    assert victim not in after  # the worker did die (its nanny started a new one)
    assert sum(seen) == n
    same(r, ref, STEADY)


SCENARIO = """
[scenario]
name = "cluster-resume"

[[swimmers]]
name = "A"
l1 = {normal = [13.2, 0.5]}
l2 = {normal = [17.0, 0.5]}
c1 = {normal = [8.1, 0.4]}
c2 = {normal = [9.8, 0.5]}
count = 120
seed = 3

[field]
kind = "triangle"
hi = 1.02
lo = 0.55
dbdt = 0.59

[output]
table = "cluster-resume.csv"

[cluster]
chunk = 4
"""


def test_interrupted_run_resumes_with_only_the_missing_chunks(dask2, tmp_path):
    from swarm.scenario import loads
    from swarm.workflows.run import run_scenario

    path = tmp_path / "resume.toml"
    path.write_text(SCENARIO)
    sc = loads(SCENARIO)
    out = tmp_path / "out"
    folder = parts_folder(out, sc.name)
    ex = executor(dask2.client, chunk=sc.sections["cluster"].chunk, parts=folder)
    total = -(-sc.population.size // ex.chunk_size(sc.population.size))
    done = []

    def interrupt(m):
        done.append(m)
        if len(done) == 11:
            raise KeyboardInterrupt  # the run is stopped after 11 finished chunks

    with pytest.raises(KeyboardInterrupt):
        run_scenario(sc, progress=interrupt, write=False, executor=ex)
    assert len(list(folder.glob("*.parquet"))) == 11
    assert not list(folder.glob("*.tmp"))  # no half-written part

    address = "local:2"  # a cluster of its own (the fixture's speaks TLS with a certificate only it holds)
    r = cli("run", str(path), "--cluster", address, "--out", str(out), "--resume", "--json", "--no-progress")
    assert r.returncode == 0, r.stderr
    assert f"{total - 11} chunk(s) computed, 11 reused" in r.stderr
    local = cli("run", str(path), "--json", "--out", str(tmp_path / "local"), "--no-progress")
    assert json.loads(r.stdout)["swimmers"] == json.loads(local.stdout)["swimmers"]
    assert (out / "cluster-resume.csv").read_text() == (tmp_path / "local" / "cluster-resume.csv").read_text()
    assert len(list(folder.glob("*.parquet"))) == total

    # other inputs (a changed solver tolerance) match no part: everything is recomputed
    again = cli("run", str(path), "--cluster", address, "--out", str(out), "--resume", "--json", "--no-progress",
                "--set", "solver.tol=1e-7")
    assert again.returncode == 0 and f"{total} chunk(s) computed, 0 reused" in again.stderr


def test_parts_round_trip_exactly_and_reject_other_inputs(tmp_path):
    store = PartStore(tmp_path, resume=True)
    r = {"x": np.random.default_rng(0).normal(size=(4, 3, 3)), "status": np.arange(3, dtype=np.int32),
         "v": np.array([np.nan, -0.0, 5e-324])}
    store.put("a" * 64, r)
    back = store.get("a" * 64)
    for k in r:
        assert back[k].dtype == r[k].dtype and back[k].shape == r[k].shape
        assert back[k].tobytes() == r[k].tobytes()
    (tmp_path / ("b" * 32 + ".parquet")).write_bytes((tmp_path / ("a" * 32 + ".parquet")).read_bytes())
    assert store.get("b" * 64) is None  # a part whose recorded key differs is not reused
    assert PartStore(tmp_path, resume=False).get("a" * 64) is None


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_unreachable_scheduler_fails_with_exit_2(tmp_path, capsys):
    sc = ROOT / "scenarios" / "paper-triangle-optimum.toml"
    r = cli("run", str(sc), "--cluster", f"tcp://127.0.0.1:{free_port()}", "--out", str(tmp_path), timeout=60)
    assert r.returncode == 2
    assert r.stderr.strip().count("\n") == 0 and "cannot reach a Dask scheduler" in r.stderr
    assert not list(tmp_path.iterdir())  # nothing written
    assert main(["run", str(sc), "--cluster", "local:zero"]) == 2
    assert "--cluster: expected local:N" in capsys.readouterr().err


def test_workers_without_swarm_are_reported(tmp_path):
    """A real scheduler and worker whose Python cannot import swarm."""
    block = tmp_path / "no_swarm.py"
    block.write_text("import sys\nsys.modules['swarm'] = None  # this worker has no swarm\n")
    port = free_port()
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    procs = [subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_scheduler", "--host", "127.0.0.1",
                               "--port", str(port), "--no-dashboard"], env=env, stdout=subprocess.DEVNULL,
                              stderr=subprocess.DEVNULL, cwd=tmp_path)]
    try:
        procs.append(subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_worker", f"tcp://127.0.0.1:{port}",
                                       "--nthreads", "1", "--no-dashboard", "--preload", str(block)], env=env,
                                      stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, cwd=tmp_path))
        with pytest.raises(ClusterError, match="cannot run swarm"):
            executor(f"tcp://127.0.0.1:{port}")
    finally:
        for p in procs:
            p.terminate()
        for p in procs:
            p.wait(timeout=30)


def test_cluster_section_errors_name_the_key():
    with pytest.raises(ScenarioError, match=r"cluster\.chunk"):
        parse_cluster({"chunk": 0})
    with pytest.raises(ScenarioError, match=r"cluster\.walltime"):
        parse_cluster({"kind": "slurm", "walltime": "soon"})
    with pytest.raises(ScenarioError, match=r"cluster\.cores: only meaningful"):
        parse_cluster({"cores": 4})
    with pytest.raises(ScenarioError, match=r"cluster\.address: give"):
        parse_cluster({"kind": "pbs", "address": "tcp://h:8786"})
    with pytest.raises(ScenarioError, match=r"cluster\.address"):
        parse_cluster({"address": "local:x"})


JOB = ["--set", 'cluster={kind = "slurm", cores = 12, memory = "24GiB", walltime = "03:30:00", jobs = 4, '
       'queue = "short", account = "lab"}']


def test_job_scripts_carry_the_requested_resources(capsys):
    path = ROOT / "scenarios" / "paper-triangle-optimum.toml"
    r = cli("cluster", "job-script", str(path), *JOB)
    assert r.returncode == 0, r.stderr
    lines = r.stdout.splitlines()
    assert lines[0].startswith("#!")
    for want in ("#SBATCH --cpus-per-task=12", "#SBATCH --mem=24G", "#SBATCH -t 03:30:00", "#SBATCH -p short",
                 "#SBATCH -A lab"):
        assert want in lines, want
    assert "--nthreads 12" in r.stdout and "dask_worker" in r.stdout
    assert main(["cluster", "job-script", str(path), *JOB, "--set", 'cluster.kind="pbs"', "--set",
                 "cluster.cores=8"]) == 0
    out = capsys.readouterr().out
    assert "#PBS -l select=1:ncpus=8:mem=24GB" in out and "#PBS -l walltime=03:30:00" in out
    assert main(["cluster", "job-script", str(ROOT / "scenarios" / "paper-triangle-optimum.toml")]) == 2
    assert "cluster.kind" in capsys.readouterr().err
