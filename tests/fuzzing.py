"""Fuzzing the command line: mutated scenario files and random designs, run by `swarm
validate` and (when the work is small) `swarm run` in a child process, which reports one
outcome per case. A case passes when the command exits 0 or with a clean exit 2 (one
`error:` line on stderr, warnings aside) and never with a traceback, a signal or a time-out.

Mutations are data (so hypothesis can draw and shrink them, and a plain random.Random can
draw many): ("set", i, v) sets the i-th leaf (mod the number of leaves) to EXTREMES[v]
(numbers beyond float64, non-numeric and nested arrays, dates, grids whose product is
huge among them); ("delete", i), ("misspell", i), ("wrap", i, v) (a distribution table
around the leaf); text mutations ("truncate", i), ("bytes", i, v), ("nest", d),
("duplicate", i).

Agreement cases (--agree N): the hostile corpus (HOSTILE) and N mutated small design,
optimize and run scenarios, each run by `swarm validate` and then by its command: both must
refuse with the same message, or validate pass and the command not refuse its input.
Correlation cases (--correlations N): random correlation tables (and shared draws) in a
design's [uncertainty]; what validate passes must draw, under every stress case, members
with the correlations asked for.

Fault cases (FAULTS, drawn beside the scenario cases): special files given as the
scenario (/dev/zero, a FIFO without a writer, a folder), peers that are not Dask (a
silent socket, one that answers garbage, an HTTP server) given to --cluster, a Dask
scheduler killed mid-run, and bit flips in a checkpoint part (a damaged part must never
be reused with other numbers); and (`untrue` when the command's word is not what happened)
[cluster] security files of every kind (FIFOs, devices, NUL names, empty, garbage, truncated
and mismatched PEMs: validate must refuse them naming the key), a code change between two
runs with --resume (no part may be reused), a signal while a --cluster local:2 run closes
(the exit code and message must match the outputs on disk), and damaged recording headers
(inspect must never say complete, and exits 2).

    python tests/fuzzing.py --cases 1000 --seed 1      # the README figure
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import random
import signal
import subprocess
import sys
import tempfile
import time
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
BASES = ["paper-triangle-optimum.toml", "paper-cosine-optimum.toml", "paper-independent-control.toml",
         "design-paper-pair.toml", "quasi-static-sweep.toml"]
EXTREMES = [0, -1, 1, 2, 3, 0.5, 1.2, -0.0, 1e-320, 5e-324, 3e-20, 1e-15, 1e17, 9.2e18, 1e308, -1e308,
            float("inf"), float("-inf"), float("nan"), 2**31, 2**31 - 1, 2**32, 2**63 - 1, -2**63, 1e9,
            "", "x", "é☃\u202e", "y" * 100_000, True, False, [], [1.0, 2.0], [1.0, float("nan")], {},
            {"uniform": [1.0, 2.0]}, {"normal": [8.0, -0.0]}, {"linspace": [10.0, 14.0, 1e9]},
            {"linspace": [5.0, 20.0, 3]}, [[[[1]]]],
            10**400, -10**400, [1.0, 10**400], ["1.0", 2.0], [True, 1.0], [[1.0], [2.0]], "1.5",
            datetime.date(1979, 5, 27), [1.0, datetime.time(7, 32)], {"linspace": [0.8, 1.0, 100_000]},
            {"linspace": [0.1, 0.5, 10**12]}, 2**40, "normal\ntouch INJECTED"]
FAULTS = ("special", "peer", "bitflip", "killed", "security", "resume-code", "signal-close", "rrd-header")
FAULT_WEIGHTS = (4, 3, 4, 1, 3, 1, 1, 3)
SPECIAL_FILES = ("/dev/zero", "fifo", "folder", "/dev/null")
PEERS = ("silent", "garbage", "http")
TEXT_OPS = ("truncate", "bytes", "nest", "duplicate")
TEXT_BYTES = [b"\xff", b"\x00", b"\xc3\x28", b"\x1b[2J", b"\r", b"'''", b"[[", b"= = ="]
OPS = ("scale", "set", "delete", "misspell", "wrap", "truncate", "bytes", "nest", "duplicate")
WEIGHTS = (35, 25, 8, 6, 6, 5, 5, 4, 6)  # random_ops: most mutants stay close to a valid scenario
FACTORS = (0.0, 0.5, 0.9, 0.99, 1.01, 1.1, 2.0, 10.0, 1e3, -1.0)

# `swarm run` only where the work is small enough for a fuzz budget (validate always runs)
RUN_MAX_SWIMMERS = 16
RUN_MAX_SAMPLES = 200_000
RUN_MAX_STEPS = 2_000_000
RUN_MAX_CYCLES = 200
CASE_TIMEOUT_S = 120
MAX_MESSAGE = 2000  # characters in one error line


# --- mutations ----------------------------------------------------------------------

def _leaves(node, path=()):
    """(path, value) of every scalar or list of scalars, in a fixed order."""
    if isinstance(node, dict):
        for k in node:
            yield from _leaves(node[k], path + (k,))
    elif isinstance(node, list) and node and all(isinstance(x, dict) for x in node):
        for i, x in enumerate(node):
            yield from _leaves(x, path + (i,))
    else:
        yield path, node


def _parent(raw, path):
    node = raw
    for p in path[:-1]:
        node = node[p]
    return node, path[-1]


def _scaled(x, f):
    """x * f in x's own type; x as it was where the product has no such value (an int
    beyond float64, or an infinite or NaN product made an int)."""
    if isinstance(x, bool) or not isinstance(x, (int, float)):
        return x
    try:
        return type(x)(x * f)
    except (OverflowError, ValueError):
        return x


def mutate(base_text: str, ops) -> bytes:
    """The base scenario with the mutations `ops` applied, as file bytes."""
    raw = tomllib.loads(base_text)
    text_ops = []
    for op in ops:
        kind = op[0]
        if kind in TEXT_OPS:
            text_ops.append(op)
            continue
        leaves = list(_leaves(raw))
        if not leaves:
            continue
        path, value = leaves[op[1] % len(leaves)]
        if not path:
            continue
        parent, key = _parent(raw, path)
        if kind == "set":
            parent[key] = EXTREMES[op[2] % len(EXTREMES)]
        elif kind == "scale":
            f = FACTORS[op[2] % len(FACTORS)]
            if isinstance(value, bool) or not isinstance(value, (int, float, list)):
                continue
            parent[key] = [_scaled(x, f) for x in value] if isinstance(value, list) else _scaled(value, f)
        elif kind == "delete":
            del parent[key]
        elif kind == "misspell" and isinstance(key, str):
            parent[key[:-1] + ("x" if not key.endswith("x") else "y")] = parent.pop(key)
        elif kind == "wrap":
            forms = ({"uniform": [value, value]}, {"normal": [value, value]}, {"linspace": [value, value, value]},
                     [value] * 3, {"uniform": value})
            parent[key] = forms[op[2] % len(forms)]
    from swarm.scenario import dumps

    try:
        data = dumps(raw).encode()
    except Exception:  # noqa: BLE001 - a value the TOML writer cannot write: keep the text as it was
        data = base_text.encode()
    for op in text_ops:
        kind = op[0]
        at = op[1] % (len(data) + 1)
        if kind == "truncate":
            data = data[:at]
        elif kind == "bytes":
            data = data[:at] + TEXT_BYTES[op[2] % len(TEXT_BYTES)] + data[at:]
        elif kind == "nest":
            d = 1 + op[1] % 3000
            data += b"\nnested = " + b"[" * d + b"1" + b"]" * d + b"\n"
        elif kind == "duplicate":
            lines = data.split(b"\n")
            i = op[1] % max(1, len(lines))
            data = b"\n".join(lines[: i + 1] + lines[i:])
    return data


def random_ops(rng: random.Random, n: int | None = None) -> list:
    ops = []
    for _ in range(n if n is not None else rng.choices((1, 2, 3), (6, 3, 1))[0]):
        kind = rng.choices(OPS, WEIGHTS)[0]
        ops.append((kind, rng.randrange(10**6), rng.randrange(10**6)))
    return ops


DESIGN_KEYS = ("l1", "l2", "c1", "c2", "lmax1", "lmax2")


def design_scenario(values: dict, field: dict) -> bytes:
    """One swimmer group with the given design values (some keys may be missing) and field."""
    from swarm.scenario import dumps

    sw = {"name": "fuzz", **values}
    raw = {"scenario": {"name": "fuzz-design"}, "swimmers": [sw], "field": field,
           "solver": {"max_cycles": 8}}
    try:
        return dumps(raw).encode()
    except Exception:  # noqa: BLE001
        return b"[scenario]\nname = 'fuzz-design'\n"


FIELDS = [{"kind": "triangle", "hi": 1.02, "lo": 0.55, "dbdt": 0.59, "phi0": 0.3},
          {"kind": "cosine", "hmin": 0.1, "hmax": 1.0, "dbdt": 0.59},
          {"kind": "triangle", "hi": 1.2, "lo": 1.02, "dbdt": 0.59},
          {"kind": "triangle", "hi": 1.0, "lo": 1.0 - 1e-15, "dbdt": 0.59},
          {"kind": "schedule", "turning_points": [1.0, 0.5, 0.5 + 1e-13, 0.2], "dbdt": 0.59}]


# --- the child: runs cases in one interpreter, one JSON line per case -----------------

def _small(sc) -> bool:
    if sc.population is None or sc.field is None or sc.sections:
        return False
    s, r = sc.settings, sc.run
    if sc.population.size > RUN_MAX_SWIMMERS or s.max_cycles > RUN_MAX_CYCLES:
        return False
    if s.controller.max_steps > RUN_MAX_STEPS:
        return False
    if r.mode == "simulate":
        try:
            if r.sample_count(sc.field.period) > RUN_MAX_SAMPLES:
                return False
        except Exception:  # noqa: BLE001
            return False
    return True


def child(timeout: float):
    import traceback

    from swarm.scenario import load

    cases = json.load(sys.stdin)
    work = Path(tempfile.mkdtemp(prefix="swarm-fuzz-"))
    for case in cases:
        if case.get("agree") is not None:
            print(json.dumps({"start": case["id"], "cmd": "agree"}), flush=True)
            judged = (correlation_case if case["command"] == "correlation" else agree_case)(case, work, timeout)
            print(json.dumps({"done": case["id"], "cmd": "agree", **judged}), flush=True)
            continue
        if case.get("fault"):
            print(json.dumps({"start": case["id"], "cmd": case["fault"]}), flush=True)
            signal.setitimer(signal.ITIMER_REAL, timeout)
            tb = None
            try:
                rc, err = run_fault(case["fault"], int(case["data"] or "0", 16), work)
            except BaseException:  # noqa: BLE001 - a defect of the harness or of swarm: reported
                rc, err, tb = None, "", traceback.format_exc(limit=8)
            finally:
                signal.setitimer(signal.ITIMER_REAL, 0)
            problem = judge(rc, err, tb) if rc != "wrong" else \
                "wrong part reused" if case["fault"] == "bitflip" else "untrue outcome"
            print(json.dumps({"done": case["id"], "cmd": case["fault"], "rc": rc, "stderr": err[-2000:],
                              "traceback": tb, "problem": problem, "stderr_chars": len(err)}), flush=True)
            continue
        path = work / "case.toml"
        path.write_bytes(bytes.fromhex(case["data"]))
        for cmd in ("validate", "run"):
            if cmd == "run":
                try:
                    if not _small(load(path)):
                        continue
                except Exception:  # noqa: BLE001 - validate already judged this file
                    continue
            argv = [cmd, str(path)] + (["--out", str(work / "out"), "--no-progress", "--json"] if cmd == "run" else [])
            print(json.dumps({"start": case["id"], "cmd": cmd}), flush=True)
            rc, err, tb = run_main(argv, timeout)
            problem = judge(rc, err, tb)
            print(json.dumps({"done": case["id"], "cmd": cmd, "rc": rc, "stderr": err[-2000:],
                              "traceback": tb, "problem": problem, "stderr_chars": len(err)}),
                  flush=True)


def run_main(argv: list, timeout: float) -> tuple:
    """`swarm ARGV` in this process: (exit code, stderr, traceback or None); SIGALRM after
    `timeout` seconds kills the child (a hang)."""
    import contextlib
    import io
    import traceback

    from swarm.cli import main

    err, out = io.StringIO(), io.StringIO()
    signal.setitimer(signal.ITIMER_REAL, timeout)
    tb = None
    try:
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(out):
            rc = main(argv)
    except SystemExit as e:
        rc = e.code if isinstance(e.code, int) else 2
    except BaseException:  # noqa: BLE001 - any escape from main is a defect
        rc, tb = None, traceback.format_exc(limit=8)
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
    return rc, err.getvalue(), tb


# --- fault cases: special files, peers that are not Dask, a killed scheduler, bit flips --

def _swarm(args, timeout=90):
    """`swarm ARGS` in its own process: (exit code, stderr)."""
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    r = subprocess.run([sys.executable, "-m", "swarm", *map(str, args)], capture_output=True, text=True,
                       timeout=timeout, env=env, cwd=ROOT)
    return r.returncode, r.stderr


def peer(kind: str):
    """A listening socket on 127.0.0.1 that is not a Dask scheduler: "silent" (accepts, never
    answers), "garbage" (random bytes) or "http" (an HTTP server); (port, close)."""
    import http.server
    import socket
    import threading

    if kind == "http":
        srv = http.server.ThreadingHTTPServer(("127.0.0.1", 0), http.server.BaseHTTPRequestHandler)
        threading.Thread(target=srv.serve_forever, daemon=True).start()
        return srv.server_address[1], srv.shutdown
    sock = socket.socket()
    sock.bind(("127.0.0.1", 0))
    sock.listen(8)

    def serve(c):
        try:
            if kind == "garbage":
                c.sendall(os.urandom(8192))
            c.recv(1 << 16)
            time.sleep(30)
        except OSError:
            pass
        finally:
            c.close()

    def loop():
        while True:
            try:
                c, _ = sock.accept()
            except OSError:
                return
            threading.Thread(target=serve, args=(c,), daemon=True).start()

    threading.Thread(target=loop, daemon=True).start()
    return sock.getsockname()[1], sock.close


def free_port() -> int:
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


KILLED_SCENARIO = """[scenario]
name = "fuzz-killed"
[[swimmers]]
name = "A"
l1 = {normal = [13.2, 0.5]}
l2 = 17.0
c1 = 8.1
c2 = 9.8
count = 400
seed = 1
[field]
kind = "triangle"
hi = 1.02
lo = 0.55
dbdt = 0.59
[cluster]
chunk = 4
"""


def run_fault(kind: str, r: int, work: Path):
    """One fault case drawn by the number r: (exit code, stderr); exit code "wrong" when a
    damaged part was read back as other numbers, or when a command's word was untrue."""
    rng = random.Random(r)
    if kind in TRUTH_FAULTS:
        return TRUTH_FAULTS[kind](rng, r, work)
    tri = ROOT / "scenarios" / "paper-triangle-optimum.toml"
    if kind == "special":
        what = rng.choice(SPECIAL_FILES)
        path = {"fifo": work / f"fifo-{r}", "folder": work}.get(what, what)
        if what == "fifo" and not os.path.exists(path):
            os.mkfifo(path)
        return _swarm(["validate", path])
    if kind == "peer":
        port, close = peer(rng.choice(PEERS))
        try:
            return _swarm(["run", tri, "--cluster", f"tcp://127.0.0.1:{port}", "--no-progress", "--out", work / "o"])
        finally:
            close()
    if kind == "bitflip":
        import numpy as np

        from swarm.cluster import PartStore

        g = np.random.default_rng(r)
        result = {"velocity": g.normal(size=16), "status": g.integers(0, 5, 16).astype(np.int32),
                  "final_x": g.normal(size=(16, 3))}
        store = PartStore(work / "parts", resume=True)
        p = store.put("f" * 64, result)
        data = bytearray(p.read_bytes())
        for _ in range(rng.choice((1, 1, 1, 2, 8))):
            bit = rng.randrange(len(data) * 8)
            data[bit // 8] ^= 1 << (bit % 8)
        p.write_bytes(bytes(data))
        back = store.get("f" * 64)
        if back is not None and any(back[k].tobytes() != result[k].tobytes() for k in result):
            return "wrong", f"a part with flipped bits was reused: {sorted(back)}"
        return 0, ""
    if kind == "killed":
        port = free_port()
        folder = work / "k" / "fuzz-killed.parts"
        import shutil

        shutil.rmtree(work / "k", ignore_errors=True)
        sc = work / "killed.toml"
        sc.write_text(KILLED_SCENARIO)
        env = {**os.environ, "PYTHONPATH": str(ROOT)}
        quiet = dict(env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, cwd=work)
        sched = subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_scheduler", "--host", "127.0.0.1",
                                  "--port", str(port), "--no-dashboard"], **quiet)
        worker = subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_worker", f"tcp://127.0.0.1:{port}",
                                   "--nthreads", "1", "--no-dashboard"], **quiet)
        try:
            run = subprocess.Popen([sys.executable, "-m", "swarm", "run", str(sc), "--cluster",
                                    f"tcp://127.0.0.1:{port}", "--out", str(work / "k"), "--no-progress"],
                                   env=env, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
            t0, want = time.monotonic(), rng.randrange(0, 6)
            while len(list(folder.glob("*.parquet"))) < want and run.poll() is None and time.monotonic() - t0 < 60:
                time.sleep(0.05)
            sched.kill()
            _, err = run.communicate(timeout=90)
            return run.returncode, err
        finally:
            for p in (sched, worker):
                p.kill()
                p.wait()
    raise ValueError(kind)


# --- fault cases whose outcome must be true: security files, code changes, signals, headers

SECURITY_KINDS = ("good", "fifo", "/dev/null", "/dev/zero", "folder", "missing", "nul", "empty", "garbage",
                  "binary", "truncated", "mismatched", "key as cert", "huge")
SMALL_CLUSTER = KILLED_SCENARIO.replace("count = 400", "count = 24")


def _untrue(ok: bool, rc, err: str, why: str):
    """(rc, err) as the case's outcome when the command told the truth, else ("wrong", why)."""
    return (rc, err) if ok else ("wrong", f"{why}; exit {rc}; {err[-400:]}")


def fault_security(rng: random.Random, r: int, work: Path):
    """A [cluster] security file of a drawn kind for a drawn key; validate refuses all but
    "good" (exit 2 naming the key), never hangs on a FIFO."""
    from distributed.security import Security

    folder = work / f"tls-{r}"
    folder.mkdir(exist_ok=True)
    good, other = Security.temporary(), Security.temporary()
    files = {}
    for key, text in (("ca_file", good.tls_ca_file), ("cert", good.tls_scheduler_cert),
                      ("key", good.tls_scheduler_key)):
        files[key] = folder / f"{key}.pem"
        files[key].write_text(text)
    kind, key = rng.choice(SECURITY_KINDS), rng.choice(("ca_file", "cert", "key"))
    bad = folder / "bad.pem"
    if kind == "fifo":
        os.mkfifo(bad)
    elif kind in ("empty", "garbage", "binary", "truncated", "mismatched", "huge"):
        bad.write_bytes({"empty": b"", "garbage": os.urandom(rng.randrange(1, 4096)).hex().encode(),
                         "binary": os.urandom(512), "huge": b"A" * (2 << 20),
                         "truncated": files[key].read_bytes()[:rng.randrange(1, 600)],
                         "mismatched": other.tls_scheduler_key.encode()}[kind])
        if kind == "mismatched":
            key = "key"
    named = {"good": files[key], "/dev/null": "/dev/null", "/dev/zero": "/dev/zero", "folder": folder,
             "missing": folder / "none.pem", "nul": "ca\\u0000.pem", "key as cert": files["key"]}.get(kind, bad)
    if kind == "key as cert":
        key = "cert"
    sec = {k: str(v) for k, v in files.items()} | {key: str(named)}
    sc = work / f"tls-{r}.toml"
    sc.write_text(SMALL_CLUSTER.replace("[cluster]\nchunk = 4", '[cluster]\nchunk = 4\naddress = "tls://127.0.0.1:9"\n'
                                        "security = { " + ", ".join(f'{k} = "{v}"' for k, v in sec.items()) + " }"))
    rc, err = _swarm(["validate", sc])
    if kind == "good":
        return _untrue(rc == 0, rc, err, "good certificate files refused")
    return _untrue(rc == 2 and f"cluster.security.{key}:" in err, rc, err, f"a {kind} {key} not refused by its key")


def fault_resume_code(rng: random.Random, r: int, work: Path):
    """Two --resume runs of a copy of swarm with one of its modules changed between them:
    the second must reuse no part."""
    import shutil

    tree = work / f"tree-{r}"
    shutil.rmtree(tree, ignore_errors=True)
    skip = shutil.ignore_patterns("__pycache__")
    shutil.copytree(ROOT / "swarm", tree / "swarm", symlinks=True, ignore=skip)
    shutil.copytree(ROOT / "kernels", tree / "kernels", ignore=skip)
    sc, out = work / f"code-{r}.toml", work / f"code-{r}"
    sc.write_text(SMALL_CLUSTER)
    env = {**os.environ, "PYTHONPATH": str(tree)}
    argv = [sys.executable, "-m", "swarm", "run", str(sc), "--cluster", "local:2", "--out", str(out), "--no-progress",
            "--resume"]
    first = subprocess.run(argv, capture_output=True, text=True, env=env, cwd=tree, timeout=300)
    if first.returncode != 0:
        return first.returncode, first.stderr
    modules = sorted(p for p in (tree / "swarm").rglob("*.py") if "kernels" not in p.parts)
    with open(rng.choice(modules), "a") as f:
        f.write(f"\n# changed between runs ({r})\n")
    again = subprocess.run(argv, capture_output=True, text=True, env=env, cwd=tree, timeout=300)
    return _untrue(again.returncode == 0 and " 0 reused" in again.stderr, again.returncode, again.stderr,
                   "a part of other code was reused")


def fault_signal_close(rng: random.Random, r: int, work: Path):
    """SIGINT or SIGTERM at a drawn line of a --cluster local:2 run (before the work, or while
    the cluster closes after the outputs): the exit code and message must match the disk."""
    sc, out = work / f"sig-{r}.toml", work / f"sig-{r}"
    sc.write_text(SMALL_CLUSTER.replace("[cluster]", '[output]\ntable = "sig.csv"\n\n[cluster]'))
    sig = rng.choice((signal.SIGINT, signal.SIGTERM))
    marker = rng.choice(("worker thread(s)", "chunk(s) computed"))
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    p = subprocess.Popen([sys.executable, "-m", "swarm", "run", str(sc), "--cluster", "local:2", "--out", str(out),
                          "--no-progress"], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, env=env,
                         cwd=ROOT)
    seen = []
    for line in p.stderr:
        seen.append(line)
        if marker in line:
            p.send_signal(sig)
            break
    err = "".join(seen) + p.communicate(timeout=300)[1]
    written = (out / "sig.csv").is_file()
    said_none = "no partial output was written" in err
    if written:
        ok = not said_none and p.returncode == 0
    else:
        ok = said_none and p.returncode == {signal.SIGINT: 130, signal.SIGTERM: 143}[sig]
    return _untrue(ok, 0 if ok else p.returncode, "" if ok else err, f"outputs {'on' if written else 'not on'} disk")


def fault_rrd_header(rng: random.Random, r: int, work: Path):
    """A recording with a changed byte in its file header or in a message header (kind and
    length): inspect must not call it complete, exits 2, and shows no raw library log."""
    rrd = work / "fuzz-recording.rrd"
    if not rrd.is_file():
        rc, err = _swarm(["run", ROOT / "scenarios" / "paper-triangle-optimum.toml", "--set", "run.mode='simulate'",
                          "--set", "output.recording='fuzz-recording.rrd'", "--out", work, "--no-progress"])
        if rc != 0:
            return rc, err
    data = bytearray(rrd.read_bytes())
    starts, pos = [], 12
    while pos + 16 <= len(data):
        starts.append(pos)
        pos += 16 + int.from_bytes(data[pos + 8:pos + 16], "little")
    at = rng.randrange(12) if rng.random() < 0.4 else rng.choice(starts) + rng.randrange(16)
    data[at] ^= rng.randrange(1, 256)
    bad = work / f"header-{r}.rrd"
    bad.write_bytes(bytes(data))
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    p = subprocess.run([sys.executable, "-m", "swarm", "inspect", str(bad)], capture_output=True, text=True,
                       env=env, cwd=ROOT, timeout=120)
    ok = p.returncode == 2 and "complete    yes" not in p.stdout and "\x1b[" not in p.stderr + p.stdout \
        and "Traceback" not in p.stderr
    return _untrue(ok, 0 if ok else p.returncode, "" if ok else p.stdout[-300:] + p.stderr,
                   f"byte {at} changed")


TRUTH_FAULTS = {"security": fault_security, "resume-code": fault_resume_code, "signal-close": fault_signal_close,
                "rrd-header": fault_rrd_header}


def fault_cases(n: int, seed: int) -> list[tuple[str, str, int]]:
    rng = random.Random(seed * 7919 + 1)
    return [(f"fault{i}:{k}", k, rng.randrange(10**9))
            for i, k in enumerate(rng.choices(FAULTS, FAULT_WEIGHTS, k=n))]


# --- validate versus the command: what validate passes, the command never refuses -------

AGREE_DESIGN = """[scenario]
name = "agree-design"
[uncertainty]
spread = { l = 0.01, c = 0.03 }
[[swimmers]]
name = "A"
l1 = 13.2
l2 = 17.0
c1 = 6.48
c2 = 7.84
count = 6
seed = 1
[[swimmers]]
name = "B"
l1 = 13.0
l2 = 17.0
c1 = 2.4
c2 = 2.76
count = 6
seed = 2
[design]
waveforms = [ {kind = "triangle", hi = 1.0, lo = 0.45, dbdt = 0.59},
              {kind = "triangle", hi = 0.75, lo = 0.10, dbdt = 0.59} ]
targets = { A = 10.0, B = 20.0 }
tolerance = 0.1
criterion = "fraction"
fraction = 0.5
max_rounds = 1
validation_count = 4
envelope_members = 2
bound = false
"""
AGREE_OPTIMIZE = """[scenario]
name = "agree-optimize"
[solver]
max_cycles = 20
[uncertainty]
spread = { l = 0.01, c = 0.03 }
[optimize]
field_class = "triangle"
objective = "robust_share"
vary = { l1 = [5, 50], l2 = [5, 50], c1 = [1, 20], c2 = [1, 20], hi = [0.3, 1.5], lo = [0.0, 1.0] }
fixed = { dbdt = 0.59 }
start = [ { l1 = 13.6694, l2 = 16.8113, c1 = 7.0126, c2 = 8.0674, hi = 0.9857, lo = 0.4801 },
          { l1 = 12.801, l2 = 17.7588, c1 = 3.8183, c2 = 4.2224, hi = 0.8045, lo = 0.2718 } ]
population = 4
generations = 1
sigma = 0.02
[optimize.spread]
members = 4
recheck = 4
targets = [10.0, 20.0]
count = 4
"""
AGREE_RUN = """[scenario]
name = "agree-run"
[[swimmers]]
name = "A"
l1 = 13.2
l2 = 17.0
c1 = 6.48
c2 = 7.84
count = 2
[field]
kind = "schedule"
turning_points = [1.0, 0.45]
dbdt = 0.59
[run]
mode = "simulate"
cycles = 1
samples = 11
"""
AGREE_BASES = {"design": AGREE_DESIGN, "optimize": AGREE_OPTIMIZE, "run": AGREE_RUN}
# each command with the least work it can do
AGREE_OPTIONS = {"design": ["--no-progress"], "optimize": ["--no-progress", "--no-recording"],
                 "run": ["--no-progress", "--json"]}
SEED_MAX = str(2**128 - 1)
HOSTILE = [  # (base, --set options, the start of what validate says, None: it passes and so must the command)
    ("design", [f"swimmers[0].seed={SEED_MAX}"], None),
    ("design", [f"design.validation_seed={SEED_MAX}"], None),
    ("design", ["scenario.name='" + "n" * 200 + "'"], None),
    ("design", ["scenario.name='" + "\u00e9" * 150 + "'"], "scenario.name: a name of 300 bytes is too long"),
    ("design", ["uncertainty.correlation={l1-c1=0.7, l2-c1=-0.7}"],
     "uncertainty.correlation: these coefficients with the shared draws of the default stress case 'correlated'"),
    ("design", ["uncertainty.correlation={l1-l2=1.0, l1-c1=0.5, l2-c1=-0.5}"],
     "uncertainty.correlation: these coefficients are no correlation matrix (not positive semi-definite): "
     "l1-l2 = 1, l1-c1 = 0.5, l2-c1 = -0.5 (smallest eigenvalue -0.366)"),
    ("design", ["design.stress=[{name='mine', shared=[['l1', 'c1'], ['l2', 'c1']]}]"],
     "design.stress[0].shared: l1-c1, l2-c1 drawn together are no correlation matrix"),
    ("design", ["design.stress_defaults=false", "uncertainty.correlation={l1-c1=0.7, l2-c1=-0.7}",
                "design.stress=[{name='mine', shared=[['l1', 'l2']]}]"],
     "design.stress[0].shared: l1-l2 drawn together with the correlations of uncertainty"),
    ("design", ["design.validation_count=1000000000"], "design.validation_count: fresh members of the stress "
     "certificate"),
    ("design", ["design.envelope_members=1000000000"], "design.envelope_members: design members of the stress cases"),
    ("design", ["swimmers[0].l1={normal=[13.2, 3.0]}", "swimmers[0].count=2", "design.validation_count=1000"],
     "swimmers[0].l1: swimmers[0] (A) swimmer"),
    ("design", ['design.scenario_file="out/a\\u0007b.toml"'], "design.scenario_file: must not hold a control"),
    ("design", ["swimmers[0].seed=" + "9" * 5000], "--set swimmers[0].seed: a whole number of 5000 digits"),
    ("design", ["swimmers[" + "9" * 5000 + "].seed=1"], "--set swimmers[999999999999...]: an index of 5000 digits"),
    ("optimize", ["scenario.name='" + "n" * 200 + "'"], None),
    ("optimize", [f"optimize.spread.seed={SEED_MAX}"], None),
    ("optimize", ["uncertainty.correlation={l1-c1=0.7, l2-c1=-0.7}"],
     "uncertainty.correlation: these coefficients with the shared draws of the default stress case 'correlated'"),
    ("optimize", ["optimize.spread.recheck=1000000000"], "optimize.spread.recheck: the re-check's fresh members"),
    ("optimize", ["optimize.spread.count=1000000000"], "optimize.spread.count: the design scenario's swimmers"),
    ("run", ["field.gain=1e-200", "field.slew=1e-200"],
     "field.gain, slew: the slew rate played, dbdt x gain x slew = 0.59 x 1e-200 x 1e-200, is 0.0"),
    ("run", ["field.gain=1e300", "field.allow_unsafe=true"], None),
    ("run", ["field.slew=1e-320"], "field.gain, slew: at the slew rate played"),
]
LONG_INTEGER_FILE = ("design", "swimmers[0].seed: a whole number of 5000 digits is too long")


def agree(base: str, sets=(), cid: str | None = None, data: bytes | None = None, says: str | None = None) -> dict:
    """One agreement case: the scenario (the base's text, or `data`) with `sets`; `says`: the
    start of validate's error line as the corpus expects it (None: it passes)."""
    text = AGREE_BASES[base].encode() if data is None else data
    return {"id": cid or f"agree:{base}:{sets}"[:300], "agree": text.hex(), "command": base, "sets": list(sets),
            "says": says}


def hostile_cases() -> list[dict]:
    """The corpus of hostile input (HOSTILE), one agreement case each, and a file holding a
    whole number too long for Python's text conversion."""
    base, says = LONG_INTEGER_FILE
    return [agree(b, s, says=w) for b, s, w in HOSTILE] + [
        agree(base, (), f"agree:{base}:long integer in the file",
              AGREE_BASES[base].replace("seed = 1", "seed = " + "7" * 5000).encode(), says)]


def agreement_cases(n: int, seed: int) -> list[dict]:
    """n agreement cases: the agreement bases mutated as the scenario cases are."""
    rng = random.Random(seed * 104729 + 3)
    out = []
    for i in range(n):
        base = rng.choice(sorted(AGREE_BASES))
        ops = random_ops(rng)
        out.append(agree(base, (), f"agree{i}:{base}:{ops}", mutate(AGREE_BASES[base], ops)))
    return out


def _error_line(stderr: str) -> str | None:
    """What a clean exit 2 says, without the command's name ("KEY: why") and without the
    memory available at that moment (which changes between two commands)."""
    import re

    lines = [ln for ln in stderr.splitlines() if ": error: " in ln]
    said = lines[-1].split(": error: ", 1)[1] if lines else None
    return said and re.sub(r"[\d.]+ (TiB|GiB|MiB|KiB|bytes) are available", "... are available", said)


def agreement(v: tuple, c: tuple, command: str) -> str | None:
    """None when the command's verdict (rc, stderr, traceback) is validate's: both refuse
    with the same message, or validate passes and the command does not refuse its input
    (exit 0, or 3: a design whose certificate fails); else what differs."""
    for who, (rc, err, tb) in (("validate", v), (command, c)):
        problem = judge(0 if who == command and rc == 3 else rc, err, tb)
        if problem:
            return f"{who}: {problem}"
    said, did = _error_line(v[1]), _error_line(c[1])
    if v[0] == 0 and c[0] == 2:
        return f"disagree: validate passed, {command} refused: {did}"
    if v[0] == 2 and c[0] != 2:
        return f"disagree: validate refused ({said}), {command} exited {c[0]}"
    if v[0] == 2 and said != did:
        return f"disagree: validate said {said!r}, {command} {did!r}"
    return None


def agree_case(case: dict, work: Path, timeout: float) -> dict:
    """In the child: `swarm validate` and then the command on one agreement case."""
    path = work / "agree.toml"
    path.write_bytes(bytes.fromhex(case["agree"]))
    sets = [x for s in case["sets"] for x in ("--set", s)]
    v = run_main(["validate", str(path), *sets], timeout)
    cmd = case["command"]
    c = run_main([cmd, str(path), *sets, "--out", str(work / "agree-out"), *AGREE_OPTIONS[cmd]], timeout)
    problem = agreement(v, c, cmd)
    return {"rc": c[0], "stderr": f"validate: {v[1][-900:]}\n{cmd}: {c[1][-900:]}", "traceback": v[2] or c[2],
            "problem": problem, "stderr_chars": len(v[1]) + len(c[1])}


# --- correlation tables: accepted only as a correlation matrix, drawn as written ---------

CORRELATION_VALUES = (1.0, -1.0, 0.99, 0.9, 0.7, 0.5, 0.3, 0.0, -0.3, -0.5, -0.7, -0.9, -0.99, 1.0000001, 2.0)


def correlation_table(rng: random.Random) -> dict:
    """A random [uncertainty] with a correlation table (and sometimes shared draws)."""
    from swarm.scenario.uncertainty import UNCERTAIN

    names = [p for p in UNCERTAIN if p != "height"]  # the base has no wall, so no height spread
    pairs = {}
    for _ in range(rng.randrange(1, 7)):
        p, q = sorted(rng.sample(names, 2), key=names.index)
        pairs[f"{p}-{q}"] = rng.choice(CORRELATION_VALUES)
    table = {"spread": {"l": 0.01, "c": 0.03, "g": 0.01, "m": 0.03}, "correlation": pairs}
    if rng.random() < 0.3:
        shared = [p for p in names if all(p not in k for k in pairs)]
        if len(shared) >= 2:
            table["shared"] = [rng.sample(shared, 2)]
    return table


def correlation_cases(n: int, seed: int) -> list[dict]:
    """n agreement cases of the design base (whose stress set adds shared draws) with a random
    correlation table; `check_drawn` judges the members of those validate passes."""
    from swarm.scenario import dumps

    rng = random.Random(seed * 7907 + 5)
    out = []
    for i in range(n):
        raw = tomllib.loads(AGREE_DESIGN)
        raw["uncertainty"] = correlation_table(rng)
        out.append({**agree("design", (), f"corr{i}:{raw['uncertainty']}", dumps(raw).encode()),
                    "command": "correlation"})
    return out


def check_drawn(path: Path) -> str | None:
    """For a scenario validate passed: every group's members under every stress case are drawn
    (no error after validation), and 20,000 members of the scenario's own uncertainty show the
    correlations it asks for (within 0.05); else what is wrong."""
    import numpy as np

    from swarm.scenario import load

    sc = load(path)
    g = sc.group_specs[0]
    for c in sc.sections["design"].stress_set:
        g.members(12345, 8, c.adjust)
    u = sc.uncertainty
    f = u.draw(7, 20_000)
    for p, q, rho in u.correlation:
        if p in f and q in f:
            got = float(np.corrcoef(f[p], f[q])[0, 1])
            if abs(got - rho) > 0.05:
                return f"drawn with corr({p}, {q}) = {got:.3f}, asked {rho:g}"
    return None


def correlation_case(case: dict, work: Path, timeout: float) -> dict:
    """In the child: `swarm validate` on a correlation case, then `check_drawn` if it passed."""
    import traceback

    path = work / "correlation.toml"
    path.write_bytes(bytes.fromhex(case["agree"]))
    rc, err, tb = run_main(["validate", str(path)], timeout)
    problem = judge(rc, err, tb)
    if rc == 0 and problem is None:
        try:
            problem = check_drawn(path)
        except Exception:  # noqa: BLE001 - an error after validate passed is the defect looked for
            tb = traceback.format_exc(limit=8)
            problem = "disagree: members not drawn after validate passed"
    return {"rc": rc, "stderr": err[-2000:], "traceback": tb, "problem": problem, "stderr_chars": len(err)}


# --- the parent -------------------------------------------------------------------------

def judge(rc, stderr: str, tb) -> str | None:
    """None if the outcome is clean, else what was wrong."""
    if tb is not None:
        return "traceback"
    if "Traceback (most recent call last)" in stderr:
        return "traceback"
    if rc == 0:
        return None
    if rc != 2:
        return f"exit {rc}"
    lines = [ln for ln in stderr.strip().splitlines()
             if ln.strip() and ": warning: " not in ln and not ln.startswith(("cluster: ", "swarm: submitted"))]
    usage = any(ln.startswith("usage:") for ln in lines)
    errors = [ln for ln in lines if ": error: " in ln]
    if len(errors) != 1 or (len(lines) != 1 and not usage):
        return "unclean exit 2"
    if len(errors[0]) > MAX_MESSAGE:
        return "message too long"
    return None


def run_cases(cases: list[tuple[str, bytes]], timeout: float = CASE_TIMEOUT_S) -> list[dict]:
    """Run (id, file bytes) cases and (id, fault kind, number) fault cases through the
    child; one outcome per command run."""
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    todo = list(cases)
    outcomes = []
    while todo:
        payload = json.dumps([c if isinstance(c, dict) else {"id": c[0], "data": c[1].hex()} if len(c) == 2 else
                              {"id": c[0], "fault": c[1], "data": f"{c[2]:x}"} for c in todo])
        p = subprocess.Popen([sys.executable, __file__, "--child", str(timeout)], stdin=subprocess.PIPE,
                             stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True, env=env, cwd=ROOT)
        p.stdin.write(payload)
        p.stdin.close()
        current, finished = None, set()
        for line in p.stdout:
            msg = json.loads(line)
            if "start" in msg:
                current = (msg["start"], msg["cmd"])
            else:
                current = None
                finished.add(msg["done"])
                outcomes.append({"id": msg["done"], "cmd": msg["cmd"], "rc": msg["rc"],
                                 "problem": msg["problem"],
                                 "stderr": msg["stderr"], "traceback": msg["traceback"]})
        rc = p.wait()
        if current is not None:  # the child died inside this case
            sig = -rc if rc < 0 else None
            what = "hang" if sig == signal.SIGALRM else (f"signal {signal.Signals(sig).name}" if sig else f"child exit {rc}")
            outcomes.append({"id": current[0], "cmd": current[1], "rc": rc, "problem": what, "stderr": "",
                             "traceback": None})
            finished.add(current[0])
        ids = [c["id"] if isinstance(c, dict) else c[0] for c in todo]
        if current is None and rc != 0:
            raise RuntimeError(f"fuzz child failed outside a case (exit {rc})")
        last = max((ids.index(f) for f in finished), default=-1)
        todo = todo[last + 1:]
    return outcomes


def summary(outcomes: list[dict], n_cases: int, elapsed: float) -> dict:
    probs = [o for o in outcomes if o["problem"]]
    count = lambda pred: sum(1 for o in probs if pred(o["problem"]))  # noqa: E731
    return {"cases": n_cases, "validate": sum(o["cmd"] == "validate" for o in outcomes),
            "run": sum(o["cmd"] == "run" for o in outcomes),
            "exit_0": sum(o["rc"] == 0 for o in outcomes), "exit_2": sum(o["rc"] == 2 for o in outcomes),
            "tracebacks": count(lambda p: p == "traceback"), "hangs": count(lambda p: p == "hang"),
            "crashes": count(lambda p: p.startswith(("signal", "child exit"))),
            "unclean": count(lambda p: p.startswith(("unclean", "exit", "message"))),
            "wrong_parts": count(lambda p: p == "wrong part reused"),
            "untrue": count(lambda p: p == "untrue outcome"),
            "disagreements": count(lambda p: p.startswith("disagree")),
            "agree": sum(o["cmd"] == "agree" for o in outcomes),
            "faults": {k: sum(o["cmd"] == k for o in outcomes) for k in FAULTS}, "elapsed_s": round(elapsed, 1),
            "problems": [{k: o[k] for k in ("id", "cmd", "problem", "rc")} | {"detail": (o["traceback"] or o["stderr"])[-600:]}
                         for o in probs]}


def scenario_cases(n: int, seed: int) -> list[tuple[str, bytes]]:
    rng = random.Random(seed)
    texts = {b: (ROOT / "scenarios" / b).read_text() for b in BASES}
    out = []
    for i in range(n):
        base = rng.choice(BASES)
        ops = random_ops(rng)
        out.append((f"{i}:{base}:{ops}", mutate(texts[base], ops)))
    return out


def every_leaf_cases() -> list[tuple[str, bytes]]:
    """Every leaf of every base scenario set to every extreme value, one case each."""
    out = []
    for base in BASES:
        text = (ROOT / "scenarios" / base).read_text()
        for leaf in range(len(list(_leaves(tomllib.loads(text))))):
            out += [(f"{base}:{leaf}:{v}", mutate(text, [("set", leaf, v)])) for v in range(len(EXTREMES))]
    return out


def main():
    ap = argparse.ArgumentParser(description="fuzz swarm validate / swarm run with mutated scenarios")
    ap.add_argument("--cases", type=int, default=1000)
    ap.add_argument("--every-leaf", action="store_true",
                    help="instead of random mutations: every leaf of every base scenario set to every extreme value")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--faults", type=int, default=None,
                    help="fault cases (special files, peers, a killed scheduler, bit flips); default cases / 50")
    ap.add_argument("--agree", type=int, default=0, help="also: the hostile corpus and this many mutated "
                    "scenarios run by `swarm validate` and their command, whose verdicts must agree")
    ap.add_argument("--correlations", type=int, default=0,
                    help="also: this many random correlation tables (accepted only as correlation matrices)")
    ap.add_argument("--timeout", type=float, default=CASE_TIMEOUT_S)
    ap.add_argument("--json", metavar="FILE", help="also write the summary here")
    a = ap.parse_args()
    t0 = time.perf_counter()
    drawn = every_leaf_cases() if a.every_leaf else scenario_cases(a.cases, a.seed)
    cases = drawn + fault_cases(len(drawn) // 50 if a.faults is None else a.faults, a.seed)
    if a.agree:
        cases += hostile_cases() + agreement_cases(a.agree, a.seed)
    cases += correlation_cases(a.correlations, a.seed)
    s = summary(run_cases(cases, a.timeout), len(cases), time.perf_counter() - t0)
    text = json.dumps(s, indent=1)
    if a.json:
        Path(a.json).write_text(text)
    print(text)


if __name__ == "__main__":
    if len(sys.argv) > 2 and sys.argv[1] == "--child":
        child(float(sys.argv[2]))
    else:
        main()
