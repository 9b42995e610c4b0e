"""Engine batches on a Dask cluster: real scheduler and worker processes on localhost.

Identical results to local threads (whatever chunk size or worker count), a worker killed
mid-run, an interrupted run resumed from its parts, fail-fast errors, job scripts."""

import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("distributed")

import swarm  # noqa: E402
from swarm.cli import main  # noqa: E402
from swarm.cluster import PartStore, executor, parse_cluster, parts_folder  # noqa: E402
from swarm.errors import ClusterError, ScenarioError  # noqa: E402
from swarm.fields import Triangle  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
import fuzzing  # noqa: E402
from fuzzing import free_port  # noqa: E402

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


def test_noisy_batches_run_at_once_on_the_cluster_give_the_local_results(dask2):
    """engine.concurrently inside an executing block: every call's chunks go to the cluster at once
    (from their own threads) and each result is the local one, bit for bit."""
    from swarm.engine import executing
    from swarm.engine.executors import concurrently
    from swarm.engine.noise import noisy_simulate

    dask2.chunk = 2
    pop = swarm.Population([13.2, 13.0, 12.8, 13.1, 12.9], 17.0, 8.1, [9.8, 9.6, 9.4, 9.7, 9.5])
    f = Triangle(1.02, 0.55, 0.59, phi0=0.3)
    calls = [lambda s=s: noisy_simulate(pop, f, 0.0, 2.0, 1e-9 * s, seed=s, samples=4, progress=False)
             for s in (1, 2, 3)]
    local = [c() for c in calls]
    before = dask2.submitted
    with executing(dask2):
        remote = concurrently(calls)
    for a, b in zip(local, remote):
        same(a, b, ("x", "status", "final_x", "steps"))
    assert dask2.submitted - before == 3 * -(-pop.size // dask2.chunk_size(pop.size))  # every chunk on the workers


def test_the_check_of_the_orbit_from_rest_runs_on_the_cluster(dask2):
    """swarm run's check (swarm.orbits) launches its stages through the run's executor: the same
    verdicts and velocities from rest as in this process."""
    from swarm.scenario import load
    from swarm.workflows.run import run_scenario

    sc = load("paper-cosine-optimum")
    local = run_scenario(sc, progress=False, write=False)
    before = dask2.submitted
    remote = run_scenario(sc, progress=False, write=False, executor=dask2)
    assert remote.orbits.verdict.tolist() == local.orbits.verdict.tolist() == ["other orbit"]
    np.testing.assert_array_equal(remote.orbits.velocity, local.orbits.velocity)
    np.testing.assert_array_equal(remote.orbits.pulse_reaches, local.orbits.pulse_reaches)
    assert dask2.submitted - before > 2  # the steady state, then the check's stages and the pulse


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

[run]
check_rest = false  # the chunk counts below are the steady state's alone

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
    # with --out the run also records a cycle of its recorded swimmers, on the cluster too
    from swarm.groups import proportional
    from swarm.workflows.run import DEFAULT_RECORD_SWIMMERS

    shown = len(proportional(sc.groups, DEFAULT_RECORD_SWIMMERS))
    recorded = -(-shown // ex.chunk_size(shown))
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
    assert f"{total + recorded - 11} chunk(s) computed, 11 reused" in r.stderr
    local = cli("run", str(path), "--json", "--out", str(tmp_path / "local"), "--no-progress")
    assert json.loads(r.stdout)["swimmers"] == json.loads(local.stdout)["swimmers"]
    assert (out / "cluster-resume.csv").read_text() == (tmp_path / "local" / "cluster-resume.csv").read_text()
    assert len(list(folder.glob("*.parquet"))) == total + recorded

    # other inputs (a changed solver tolerance) match no part: everything is recomputed
    again = cli("run", str(path), "--cluster", address, "--out", str(out), "--resume", "--json", "--no-progress",
                "--set", "solver.tol=1e-7")
    assert again.returncode == 0 and f"{total + recorded} chunk(s) computed, 0 reused" in again.stderr


def _tree_copy(folder: Path) -> Path:
    """A copy of this swarm (the package and its kernels) to change modules in."""
    import shutil

    skip = shutil.ignore_patterns("__pycache__")
    shutil.copytree(ROOT / "swarm", folder / "swarm", symlinks=True, ignore=skip)
    shutil.copytree(ROOT / "kernels", folder / "kernels", ignore=skip)
    return folder


def _in_tree(tree: Path, *args, timeout=300):
    env = {**os.environ, "PYTHONPATH": str(tree)}
    return subprocess.run([sys.executable, *args], capture_output=True, text=True, timeout=timeout, env=env,
                          cwd=tree)


def test_a_change_of_any_module_makes_every_part_key_another(tmp_path):
    """A chunk's key covers every module of the package, not only the kernels and the chunk
    runner: a reduction in swarm/analysis/loops.py that changes is a change of the part."""
    tree = _tree_copy(tmp_path)
    key = ("-c", "import numpy as np, swarm.cluster.parts as p; import swarm.analysis.loops as m; "
                 "assert m.__file__.startswith(%r); print(p.chunk_key(('fn', np.arange(3))))" % str(tree))
    first, same_code = _in_tree(tree, *key), _in_tree(tree, *key)
    assert first.returncode == 0, first.stderr
    with open(tree / "swarm" / "analysis" / "loops.py", "a") as f:
        f.write("\nCHANGED = 1  # another code of the reduction\n")
    changed = _in_tree(tree, *key)
    assert changed.returncode == 0, changed.stderr
    assert first.stdout == same_code.stdout and changed.stdout != first.stdout


@pytest.mark.slow
def test_a_resumed_run_of_changed_code_recomputes_every_chunk(tmp_path):
    tree = _tree_copy(tmp_path / "tree")
    path = tmp_path / "resume.toml"
    path.write_text(SCENARIO)
    out = tmp_path / "out"
    run = ("-m", "swarm", "run", str(path), "--cluster", "local:2", "--out", str(out), "--no-progress", "--resume")
    first = _in_tree(tree, *run)
    assert first.returncode == 0, first.stderr
    total = len(list((out / "cluster-resume.parts").glob("*.parquet")))
    again = _in_tree(tree, *run)
    assert again.returncode == 0 and f"0 chunk(s) computed, {total} reused" in again.stderr, again.stderr
    with open(tree / "swarm" / "analysis" / "loops.py", "a") as f:
        f.write("\nCHANGED = 1\n")
    changed = _in_tree(tree, *run)
    assert changed.returncode == 0 and f"{total} chunk(s) computed, 0 reused" in changed.stderr, changed.stderr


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


# --- hostile peers, a lost scheduler, damaged parts, job-script values, TLS -------------------

TRI = ROOT / "scenarios" / "paper-triangle-optimum.toml"


@pytest.mark.parametrize("key, value", [
    ("queue", '"normal\\ntouch INJECTED"'), ("account", '"lab\\ntouch INJECTED"'), ("queue", '"a;touch X"'),
    ("walltime", '"01:00:00\\ntouch X"'), ("memory", '"4GB\\n"'), ("directives", '["--gres=gpu:1\\ntouch X"]'),
    ("directives", '["--x=$(touch X)"]'),
])
def test_job_script_values_never_become_shell_lines(key, value, tmp_path):
    r = cli("cluster", "job-script", str(TRI), "--set", f'cluster={{kind = "slurm", {key} = {value}}}')
    assert r.returncode == 2 and r.stdout == "", r.stdout
    assert r.stderr.startswith(f"swarm cluster job-script: error: cluster.{key}") and r.stderr.count("\n") == 1
    assert not (ROOT / "INJECTED").exists() and not (tmp_path / "INJECTED").exists()


def test_job_script_checks_hold_for_the_api_and_the_script_itself():
    from swarm.cluster import ClusterSpec
    from swarm.cluster.connect import check_script

    with pytest.raises(ScenarioError, match=r"cluster\.queue"):
        ClusterSpec(kind="pbs", queue="q\nrm -rf ~")
    spec = ClusterSpec(kind="slurm", directives=("--gres=gpu:1",), queue="short")
    with pytest.raises(ClusterError, match="line 3 of the slurm job script"):
        check_script("#!/usr/bin/env bash\n#SBATCH -p short\ntouch INJECTED\n", spec)
    r = cli("cluster", "job-script", str(TRI), "--set", 'cluster={kind="slurm", directives=["--gres=gpu:1"]}')
    assert r.returncode == 0 and "#SBATCH --gres=gpu:1" in r.stdout.splitlines()
    assert "--tls-ca-file" in r.stdout  # the worker joins over TLS


def test_process_and_job_counts_are_bounded():
    r = cli("run", str(TRI), "--cluster", "local:100000", timeout=60)
    assert r.returncode == 2 and "--cluster local:100000: 100000 worker processes on" in r.stderr
    assert r.stderr.count("\n") == 1
    with pytest.raises(ScenarioError, match=r"cluster\.jobs: must be <= 10000"):
        parse_cluster({"kind": "slurm", "jobs": 100_000})
    with pytest.raises(ScenarioError, match=r"cluster\.cores: must be <= 4096"):
        parse_cluster({"kind": "slurm", "cores": 10**6})
    with pytest.raises(ScenarioError, match=r"cluster\.address local:\d+: \d+ worker processes"):
        parse_cluster({"address": f"local:{10**400}"})


@pytest.mark.parametrize("kind", [k if k != "garbage" else pytest.param(k, marks=pytest.mark.slow)
                                  for k in fuzzing.PEERS])
def test_a_peer_that_is_not_a_scheduler_is_one_line(kind, tmp_path):
    """A silent socket, one that answers garbage, an HTTP server: one line, nothing written (the
    connection's own time-outs end the wait; how long they take is the benchmarks' business)."""
    port, close = fuzzing.peer(kind)
    try:
        r = cli("run", str(TRI), "--cluster", f"tcp://127.0.0.1:{port}", "--out", str(tmp_path), "--no-progress",
                timeout=120)
        with pytest.raises(ClusterError, match=f"cannot reach a Dask scheduler at tcp://127.0.0.1:{port}"):
            executor(f"tcp://127.0.0.1:{port}")
    finally:
        close()
    assert r.returncode == 2, r.stderr
    assert r.stderr.count("\n") == 1 and f"tcp://127.0.0.1:{port}" in r.stderr, r.stderr
    assert "cannot reach a Dask scheduler" in r.stderr and "memory" not in r.stderr
    assert not list(tmp_path.iterdir())


def _scheduler(port, *extra, env=None, cwd=None):
    return subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_scheduler", "--host", "127.0.0.1",
                             "--port", str(port), "--no-dashboard", *extra], env=env, cwd=cwd,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


def _worker(address, *extra, env=None, cwd=None):
    return subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_worker", address, "--nthreads", "1",
                             "--no-dashboard", *extra], env=env, cwd=cwd, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)


def _stop(procs):
    for p in procs:
        if p.poll() is None:
            p.kill()
    for p in procs:
        p.wait(timeout=30)


def _env():
    return {**os.environ, "PYTHONPATH": str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", "")}


def test_a_scheduler_killed_mid_run_is_one_line_with_the_resume_command(tmp_path):
    import time

    text = SCENARIO.replace("count = 120", "count = 400")
    path = tmp_path / "lost.toml"
    path.write_text(text)
    port, out = free_port(), tmp_path / "out"
    folder = out / "cluster-resume.parts"
    procs = [_scheduler(port, env=_env(), cwd=tmp_path)]
    try:
        procs.append(_worker(f"tcp://127.0.0.1:{port}", env=_env(), cwd=tmp_path))
        run = subprocess.Popen([sys.executable, "-m", "swarm", "run", str(path), "--cluster",
                                f"tcp://127.0.0.1:{port}", "--out", str(out), "--no-progress"], env=_env(),
                               cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        while len(list(folder.glob("*.parquet"))) < 3 and run.poll() is None:  # the event: 3 chunks kept
            time.sleep(0.05)
        assert run.poll() is None, "the run ended before it kept 3 chunks: the case was not exercised"
        procs[0].kill()  # the scheduler dies mid-run
        _, err = run.communicate(timeout=120)
    finally:
        _stop(procs)
    lines = err.strip().splitlines()
    assert run.returncode == 2, err
    assert "Traceback" not in err and not any("distributed" in ln or "ERROR" in ln for ln in lines), err
    errors = [ln for ln in lines if ": error: " in ln]
    assert len(errors) == 1 and lines[-1] == errors[0]
    assert f"lost the Dask scheduler at tcp://127.0.0.1:{port}" in errors[0]
    kept = len(list(folder.glob("*.parquet")))
    assert kept >= 3 and f"the {kept} finished chunk(s) are kept in {folder}" in errors[0]
    assert errors[0].endswith(f"resume with: swarm run {path} --cluster tcp://127.0.0.1:{port} --out {out} "
                              "--no-progress --resume")
    assert not (out / "cluster-resume.csv").exists()


def test_flipped_bits_in_parts_are_never_reused(tmp_path):
    """300 single-bit flips anywhere in a part: each is recomputed (get -> None, counted as
    damaged) or, where the flip hit bytes the reader never looks at, read back identically."""
    rng = np.random.default_rng(1)
    r = {"velocity": rng.normal(size=40), "status": np.arange(40, dtype=np.int32),
         "final_x": rng.normal(size=(40, 3))}
    store = PartStore(tmp_path, resume=True)
    p = store.put("c" * 64, r)
    good = p.read_bytes()
    other = 0
    for k in range(300):
        bad = bytearray(good)
        bit = int(rng.integers(len(bad) * 8))
        bad[bit // 8] ^= 1 << (bit % 8)
        p.write_bytes(bytes(bad))
        back = store.get("c" * 64)
        if back is not None:
            for name in r:
                assert back[name].tobytes() == r[name].tobytes(), (k, bit, name)
            other += 1
    assert store.damaged == 300 - other and store.damaged > 200  # the rest hit bytes no reader looks at


def test_local_cluster_speaks_tls_and_a_damaged_part_is_recomputed_on_resume(dask2, tmp_path):
    assert dask2.client.scheduler.address.startswith("tls://")
    path = tmp_path / "resume.toml"
    path.write_text(SCENARIO)
    out = tmp_path / "out"
    first = cli("run", str(path), "--cluster", "local:2", "--out", str(out), "--no-progress")
    assert first.returncode == 0, first.stderr
    parts = sorted((out / "cluster-resume.parts").glob("*.parquet"))
    table = (out / "cluster-resume.csv").read_text()
    data = bytearray(parts[3].read_bytes())
    data[len(data) // 3:len(data) // 3 + 64] = bytes(b ^ 0x10 for b in data[len(data) // 3:len(data) // 3 + 64])
    parts[3].write_bytes(bytes(data))  # a damaged stretch of the file (the data pages, or their headers)
    again = cli("run", str(path), "--cluster", "local:2", "--out", str(out), "--no-progress", "--resume")
    assert again.returncode == 0, again.stderr
    assert f"1 chunk(s) computed, {len(parts) - 1} reused" in again.stderr
    assert "1 damaged part(s) recomputed" in again.stderr
    assert (out / "cluster-resume.csv").read_text() == table


def _popen(*args):
    env = {**os.environ, "PYTHONPATH": str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", "")}
    return subprocess.Popen([sys.executable, "-m", "swarm", *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, env=env, cwd=ROOT)


def _signal_on_line(p, stream, marker: str, sig) -> list[str]:
    """Read `stream` of `p` line by line; send `sig` the moment a line holds `marker`."""
    seen = []
    for line in stream:
        seen.append(line)
        if marker in line:
            p.send_signal(sig)
            break
    return seen


@pytest.mark.parametrize("sig, word", [(signal.SIGTERM, "terminated"), (signal.SIGINT, "interrupted")])
def test_a_signal_while_a_cluster_closes_after_the_outputs_ends_with_the_commands_code(tmp_path, sig, word):
    """The line "cluster: N chunk(s) computed" comes after the outputs were renamed into place
    and before the cluster closes: a signal then used to end the command with 143 / 130 and
    "no partial output was written", with the outputs already replaced."""
    path = tmp_path / "s.toml"
    path.write_text(SCENARIO)
    out = tmp_path / "out"
    p = _popen("run", str(path), "--cluster", "local:2", "--out", str(out), "--no-progress")
    seen = _signal_on_line(p, p.stderr, "chunk(s) computed", sig)
    rest_out, rest_err = p.communicate(timeout=300)
    err = "".join(seen) + rest_err
    assert (out / "cluster-resume.csv").is_file() and p.returncode == 0, (p.returncode, err)
    assert "no partial output was written" not in err
    assert f"{word} after its outputs were written in full; ended with its own exit code (0)" in err
    assert "group" in rest_out  # the summary was printed as without the signal


def test_sigterm_after_the_last_output_line_keeps_the_commands_exit_code(tmp_path):
    """The interpreter's shutdown (Dask's among it) takes a while after the last line; a
    SIGTERM then killed the process by the signal (the shutdown restores the default
    handler), where the command had ended with 0. (On the old code this failed in about half
    of the runs: the signal must land before the process is gone.)"""
    path = tmp_path / "s.toml"
    path.write_text(SCENARIO)
    p = _popen("run", str(path), "--cluster", "local:2", "--out", str(tmp_path / "out"), "--no-progress", "--json")
    seen = _signal_on_line(p, p.stdout, '"swimmers"', signal.SIGTERM)  # the one JSON line: the command's last
    _, err = p.communicate(timeout=300)
    assert json.loads(seen[-1]) and p.returncode == 0, (p.returncode, err)


def test_plain_tcp_to_another_host_warns_that_it_is_unauthenticated():
    import warnings

    from swarm.cluster.connect import UnauthenticatedLinkWarning, warn_if_unauthenticated

    with pytest.warns(UnauthenticatedLinkWarning, match="plain TCP, unauthenticated"):
        warn_if_unauthenticated("tcp://10.1.2.3:8786")
    with pytest.warns(UnauthenticatedLinkWarning):
        warn_if_unauthenticated("head.cluster.example:8786")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for a in ("tcp://127.0.0.1:8786", "localhost:8786", "tcp://[::1]:8786", "tls://10.1.2.3:8786"):
            warn_if_unauthenticated(a)


def _certificates(folder: Path, name: str) -> tuple:
    """A throwaway CA-signed certificate (Security.temporary()) written as PEM files."""
    from distributed.security import Security

    sec = Security.temporary()
    files = []
    for part, text in (("ca", sec.tls_ca_file), ("cert", sec.tls_scheduler_cert), ("key", sec.tls_scheduler_key)):
        f = folder / f"{name}-{part}.pem"
        f.write_text(text)
        files.append(f)
    return tuple(files)


def _security_cases(folder: Path) -> dict:
    """name -> (key at fault, the file it names, what the message says): every kind of
    file a [cluster] security key can name that is no usable PEM file."""
    ca, cert, key = _certificates(folder, "good")
    _, _, other_key = _certificates(folder, "other")
    fifo = folder / "fifo.pem"
    os.mkfifo(fifo)

    def write(name, data):
        f = folder / name
        f.write_bytes(data if isinstance(data, bytes) else data.encode())
        return str(f)

    return {"fifo": ("ca_file", str(fifo), "is a FIFO"), "device": ("cert", "/dev/null", "is a character device"),
            "endless": ("key", "/dev/zero", "is a character device"), "folder": ("cert", str(folder), "is a folder"),
            "nul": ("ca_file", "ca\0.pem", "NUL character"), "missing": ("key", str(folder / "no.pem"), "no such"),
            "empty": ("cert", write("empty.pem", ""), "is empty"),
            "blank": ("ca_file", write("blank.pem", "\n \n"), "is empty"),
            "garbage": ("ca_file", write("garbage.pem", "hello\nworld\n"), "no readable PEM certificate"),
            "binary": ("key", write("binary.pem", b"\x00\xff\xfe\x80"), "not text"),
            "truncated": ("cert", write("cut.pem", cert.read_text()[:300]), "no readable PEM certificate"),
            "truncated key": ("key", write("cutkey.pem", key.read_text()[:400]), "no readable PEM private key"),
            "key as cert": ("cert", str(key), "no readable PEM certificate"),
            "mismatched": ("key", str(other_key), "not the private key of the certificate"),
            "huge": ("ca_file", write("huge.pem", "A" * (2 << 20)), "too large")}, (str(ca), str(cert), str(key))


def test_every_kind_of_bad_security_file_is_refused_naming_its_key_and_file(tmp_path):
    cases, good = _security_cases(tmp_path)
    parse_cluster({"address": "tls://127.0.0.1:1", "security": dict(zip(("ca_file", "cert", "key"), good))})
    for name, (key, f, why) in cases.items():
        sec = dict(zip(("ca_file", "cert", "key"), good), **{key: f})
        with pytest.raises(ScenarioError) as e:
            parse_cluster({"address": "tls://127.0.0.1:1", "security": sec})
        msg = str(e.value)
        shown = repr(f) if "\0" in f else f
        assert msg.startswith(f"cluster.security.{key}: {shown}"), (name, msg)
        assert why in msg and "PEM lib" not in msg and "\n" not in msg, (name, msg)


def test_validate_refuses_a_fifo_as_a_certificate_at_once_and_a_run_does_too(tmp_path):
    cases, good = _security_cases(tmp_path)
    _, fifo, _ = cases["fifo"]
    sc = tmp_path / "tls.toml"
    sc.write_text(SCENARIO.replace("[cluster]\nchunk = 4", '[cluster]\nchunk = 4\naddress = "tls://127.0.0.1:9"\n'
                                   f'security = {{ ca_file = "{fifo}", cert = "{good[1]}", key = "{good[2]}" }}'))
    for cmd in ("validate", "run"):
        r = cli(cmd, str(sc), timeout=120)  # a blocking open of the FIFO would never return
        assert r.returncode == 2, (cmd, r.stderr)
        assert r.stderr.strip().splitlines()[-1].endswith(f"cluster.security.ca_file: {fifo}: is a FIFO, not a PEM "
                                                           "file (give a file on disk)"), (cmd, r.stderr)


def test_a_tcp_cluster_option_over_a_scenario_with_security_names_the_tls_mismatch(tmp_path):
    _, good = _security_cases(tmp_path)
    sc = tmp_path / "tls.toml"
    sc.write_text(SCENARIO.replace("[cluster]\nchunk = 4", '[cluster]\nchunk = 4\naddress = "tls://127.0.0.1:9"\n'
                                   f'security = {{ ca_file = "{good[0]}", cert = "{good[1]}", key = "{good[2]}" }}'))
    r = cli("run", str(sc), "--cluster", f"tcp://127.0.0.1:{free_port()}", "--no-progress", "--out", str(tmp_path))
    assert r.returncode == 2, r.stderr
    assert "not a tls:// address" in r.stderr and "security" in r.stderr, r.stderr
    assert "not as a Dask scheduler" not in r.stderr


@pytest.mark.slow
def test_tls_scheduler_runs_a_batch_identical_to_local_and_refuses_strangers(tmp_path):
    ca, cert, key = _certificates(tmp_path, "site")
    _, other_cert, other_key = _certificates(tmp_path, "stranger")
    port = free_port()
    address = f"tls://127.0.0.1:{port}"
    tls = ["--tls-ca-file", str(ca), "--tls-cert", str(cert), "--tls-key", str(key)]
    procs = [_scheduler(port, "--protocol", "tls", *tls, env=_env(), cwd=tmp_path)]
    try:
        procs.append(_worker(address, *tls, env=_env(), cwd=tmp_path))
        procs.append(_worker(address, "--tls-ca-file", str(ca), "--tls-cert", str(other_cert), "--tls-key",
                             str(other_key), env=_env(), cwd=tmp_path))  # a worker with another certificate
        sc = tmp_path / "tls.toml"
        sc.write_text(SCENARIO.replace("[cluster]\nchunk = 4", f'[cluster]\nchunk = 4\naddress = "{address}"\n'
                                       f'security = {{ ca_file = "{ca}", cert = "{cert}", key = "{key}" }}'))
        r = cli("run", str(sc), "--out", str(tmp_path / "tls"), "--no-progress")
        assert r.returncode == 0, r.stderr
        assert "1 worker thread(s)" in r.stderr  # the stranger worker was not let in
        local = cli("run", str(sc), "--out", str(tmp_path / "local"), "--no-progress", "--set", "cluster={}")
        assert local.returncode == 0, local.stderr
        assert (tmp_path / "tls" / "cluster-resume.csv").read_text() == \
            (tmp_path / "local" / "cluster-resume.csv").read_text()
        # a client with another certificate, and one with none, are refused in one line
        with pytest.raises(ClusterError, match=f"cannot reach a Dask scheduler at {address}"):
            executor(parse_cluster({"address": address, "security": {"ca_file": str(ca), "cert": str(other_cert),
                                                                     "key": str(other_key)}}))
        with pytest.raises(ClusterError, match="speaks TLS, and this client has no certificate"):
            executor(address)
    finally:
        _stop(procs)
