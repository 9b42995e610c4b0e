#!/usr/bin/env bash
# One prepared run of the CUDA checks and the CUDA benchmark on a fresh GPU machine.
#
#   OUT=/path/to/folder bash benchmarks/gpu.sh                        # on the GPU machine, repo root as cwd
#   OUT=/tmp/dry bash benchmarks/gpu.sh --device cpu --sizes 200,400 --compare 200 --box-sizes 200 --no-install
#
# Steps, each with its own timeout taken from one overall budget (--budget, default 270 s):
#   1. install the project: pip install -e ".[test]" (tolerated to fail when it is already
#      importable or no index is reachable; then --no-deps --no-build-isolation; then the
#      source tree on PYTHONPATH). With WHEELHOUSE=DIR, packages come from DIR only. With the
#      static report, also nvidia-cuda-nvcc (ptxas; tolerated to fail).
#   2. python -m pytest tests/test_cuda.py (CPU/CUDA parity; skipped where no GPU is found)
#   3. swarm bench --device DEVICE for each size of --sizes, one call per size (a size that
#      runs out of time leaves the smaller ones reported), heterogeneous swimmers around the
#      triangle optimum under one triangle field, float64
#   4. the first --compare swimmers on DEVICE and on the CPU side by side (velocity
#      difference, statuses)
#   5. swarm bench --device DEVICE --designs box for --box-sizes (the paper's design box:
#      fast and slow swimmers in one launch), if time is left
#   6. the register cap, if time is left: for each cap of --caps (comma-separated; default
#      255 with --device cuda, as many as the compiler likes, none otherwise; --caps none: no such
#      runs) swarm bench --device DEVICE at --cap-size swimmers (default 100000) with
#      SWARM_CUDA_MAX_REGISTERS=cap, beside the run of that size under the kernels' own cap of
#      128 (bench-SIZE when SIZE is one of --sizes; "max_registers": null in the report), and
#      the static report of those kernels: whether more resident warps outweigh the rest
#   7. swarm bench --device cuda --static: the static GPU report (registers, stack, spills and
#      occupancy per kernel for sm_80 and sm_90, from ptxas; needs no GPU), beside the
#      measured times; it compiles on the CPU while steps 2-5 run. On by default with
#      --device cuda; --static / --no-static to choose
#   8. $OUT/gpu-report.json: everything above in one JSON object (written last, atomically);
#      logs of every step beside it. Progress on stderr.
# Exit code: 0 when every step ran (whatever the timings), 1 when a step failed or timed out.

set -u
DEVICE=cuda
SIZES=1000,10000,100000,1000000
COMPARE=10000
BOX_SIZES=100000
BUDGET=270
INSTALL=1
STATIC=
CAPS=
CAP_SIZE=100000
PYTHON=${PYTHON:-python}

usage() { sed -n '2,32p' "$0" | sed 's/^# \{0,1\}//'; }
while [ $# -gt 0 ]; do
    case "$1" in
        --device) DEVICE=$2; shift 2 ;;
        --sizes) SIZES=$2; shift 2 ;;
        --compare) COMPARE=$2; shift 2 ;;
        --box-sizes) BOX_SIZES=$2; shift 2 ;;
        --budget) BUDGET=$2; shift 2 ;;
        --no-install) INSTALL=0; shift ;;
        --static) STATIC=1; shift ;;
        --no-static) STATIC=0; shift ;;
        --caps) CAPS=$2; shift 2 ;;
        --cap-size) CAP_SIZE=$2; shift 2 ;;
        -h|--help) usage; exit 0 ;;
        *) echo "gpu.sh: error: unknown argument $1 (see --help)" >&2; exit 2 ;;
    esac
done
[ -z "$STATIC" ] && { [ "$DEVICE" = cuda ] && STATIC=1 || STATIC=0; }
[ -z "$CAPS" ] && [ "$DEVICE" = cuda ] && CAPS=255
[ "$CAPS" = none ] && CAPS=
IFS=, read -r -a CAP_LIST <<< "$CAPS"
for c in "${CAP_LIST[@]}" "$CAP_SIZE"; do  # whole numbers (the cap's range is checked by swarm itself)
    case "$c" in ''|*[!0-9]*) echo "gpu.sh: error: --caps and --cap-size take whole numbers, got '$c'" >&2; exit 2 ;; esac
done
if [ -z "${OUT:-}" ]; then echo "gpu.sh: error: set OUT to the output folder" >&2; exit 2; fi
mkdir -p "$OUT" || { echo "gpu.sh: error: cannot create $OUT" >&2; exit 2; }
START=$(date +%s)
STEPS="$OUT/steps.tsv"   # name, exit code, seconds, log file
: > "$STEPS"
log() { echo "gpu.sh: $*" >&2; }
left() { echo $(( BUDGET - ($(date +%s) - START) )); }

# run NAME MAX_SECONDS LOG CMD...: at most MAX_SECONDS, never past the budget
run() {
    local name=$1 max=$2 logf=$3; shift 3
    local t=$(left)
    [ "$t" -gt "$max" ] && t=$max
    if [ "$t" -lt 5 ]; then
        log "$name: skipped, no time left"
        printf '%s\t%s\t%s\t%s\n' "$name" skipped 0 "$logf" >> "$STEPS"
        return 124
    fi
    log "$name (at most ${t} s)"
    local s0=$(date +%s)
    timeout --kill-after=5 "$t" "$@" > "$logf" 2>&1
    local rc=$?
    printf '%s\t%s\t%s\t%s\n' "$name" "$rc" "$(( $(date +%s) - s0 ))" "$logf" >> "$STEPS"
    [ $rc -ne 0 ] && log "$name: exit code $rc (log: $logf)"
    return $rc
}

# 1. install
if [ "$INSTALL" = 1 ]; then
    PIPOPTS="--disable-pip-version-check --retries 1 --timeout 10"
    if [ -n "${WHEELHOUSE:-}" ]; then PIPOPTS="$PIPOPTS --no-index --find-links $WHEELHOUSE"; fi
    run install 60 "$OUT/install.log" $PYTHON -m pip install $PIPOPTS -e ".[test]" \
        || run install-no-deps 45 "$OUT/install-no-deps.log" \
            $PYTHON -m pip install $PIPOPTS --no-deps --no-build-isolation -e . \
        || log "install failed; using the source tree"
    if [ "$STATIC" = 1 ]; then  # ptxas for the static report (the gpu-check extra)
        run install-gpu-check 60 "$OUT/install-gpu-check.log" $PYTHON -m pip install $PIPOPTS nvidia-cuda-nvcc \
            || log "ptxas could not be installed; the static report needs it (SWARM_PTXAS names one)"
    fi
fi
if ! $PYTHON -c "import swarm.kernels, swarm.scenarios" > /dev/null 2>&1; then
    # the source tree: swarm.kernels and swarm.scenarios are the top-level folders
    [ -e swarm/kernels ] || ln -s ../kernels swarm/kernels
    [ -e swarm/scenarios ] || ln -s ../scenarios swarm/scenarios
    export PYTHONPATH="$PWD${PYTHONPATH:+:$PYTHONPATH}"
fi
run import 60 "$OUT/import.log" $PYTHON -c "import swarm, swarm.engine as e, warp; e.init(); print(swarm.__file__, warp.config.version, [d.alias for d in warp.get_devices()])" \
    || log "the project cannot be imported (see $OUT/import.log); the report says so"
command -v nvidia-smi > /dev/null && nvidia-smi > "$OUT/nvidia-smi.txt" 2>&1

# 7. (started now, on the CPU, beside the GPU steps) the static GPU report, uncapped and under
#    each register cap
STATIC_PID=
if [ "$STATIC" = 1 ]; then
    (
        run static 240 "$OUT/static.log" $PYTHON -m swarm bench --device cuda --static --save "$OUT/static.json"
        for c in "${CAP_LIST[@]}"; do
            run "static-cap-$c" 120 "$OUT/static-cap-$c.log" env SWARM_CUDA_MAX_REGISTERS="$c" \
                $PYTHON -m swarm bench --device cuda --static --save "$OUT/static-cap-$c.json"
        done
    ) &
    STATIC_PID=$!
fi

# 2. the CUDA tests
run test_cuda 120 "$OUT/test_cuda.log" $PYTHON -m pytest tests/test_cuda.py -q -rs -p no:cacheprovider \
    --junitxml "$OUT/test_cuda.xml"

# 3. one benchmark call per size
IFS=, read -r -a SIZE_LIST <<< "$SIZES"
for n in "${SIZE_LIST[@]}"; do
    run "bench-$n" 150 "$OUT/bench-$n.log" $PYTHON -m swarm bench --device "$DEVICE" --sizes "$n" --compare 0 \
        --save "$OUT/bench-$n.json"
done

# 4. side by side with the CPU
if [ "$COMPARE" -gt 0 ]; then
    run "compare-$COMPARE" 120 "$OUT/compare.log" $PYTHON -m swarm bench --device "$DEVICE" --sizes "$COMPARE" \
        --compare "$COMPARE" --save "$OUT/compare.json"
fi

# 5. the paper's design box
IFS=, read -r -a BOX_LIST <<< "$BOX_SIZES"
for n in "${BOX_LIST[@]}"; do
    [ -n "$n" ] || continue
    run "box-$n" 120 "$OUT/box-$n.log" $PYTHON -m swarm bench --device "$DEVICE" --designs box --sizes "$n" \
        --compare 0 --save "$OUT/box-$n.json"
done

# 6. the register caps
for c in "${CAP_LIST[@]}"; do
    run "cap-$c" 150 "$OUT/cap-$c.log" env SWARM_CUDA_MAX_REGISTERS="$c" \
        $PYTHON -m swarm bench --device "$DEVICE" --sizes "$CAP_SIZE" --compare 0 --save "$OUT/cap-$c.json"
done

# 7. the static GPU report: wait for it
[ -n "$STATIC_PID" ] && wait "$STATIC_PID"

# 8. the report
$PYTHON - "$OUT" "$DEVICE" "$SIZES" "$COMPARE" "$BOX_SIZES" "$START" "$CAPS" "$CAP_SIZE" <<'EOF'
import json, os, subprocess, sys, time

out, device, sizes, compare, box, start, caps, cap_size = sys.argv[1:]
def load(name):
    p = os.path.join(out, name)
    try:
        with open(p) as f:
            return json.load(f)
    except (OSError, ValueError):
        return None
def tail(p, n=20):
    try:
        with open(p, errors="replace") as f:
            return f.read().splitlines()[-n:]
    except OSError:
        return []
steps = []
with open(os.path.join(out, "steps.tsv")) as f:
    for line in f:
        name, rc, secs, logf = line.rstrip("\n").split("\t")
        steps.append({"step": name, "exit_code": rc if rc == "skipped" else int(rc), "seconds": int(secs),
                      "log": os.path.basename(logf), "log_tail": tail(logf) if rc not in ("0",) else []})
def git(*a):
    try:
        return subprocess.run(["git", *a], capture_output=True, text=True, timeout=10).stdout.strip() or None
    except Exception:
        return None
rep = {"report": "benchmarks/gpu.sh", "device": device, "started_unix": int(start),
       "seconds": round(time.time() - float(start), 1), "commit": git("rev-parse", "HEAD"),
       "dirty": bool(git("status", "--porcelain")), "steps": steps,
       "nvidia_smi": tail(os.path.join(out, "nvidia-smi.txt"), 40), "sizes": [], "box": []}
tests = next((s for s in steps if s["step"] == "test_cuda"), None)
rep["test_cuda"] = {"exit_code": tests and tests["exit_code"], "summary": tail(os.path.join(out, "test_cuda.log"), 8)}
for n in [s for s in sizes.split(",") if s]:
    b = load(f"bench-{n}.json")
    if b:
        rep.setdefault("machine", b["machine"]); rep.setdefault("block", b["block"]); rep.setdefault("config", b["config"])
        rep["sizes"] += b["sizes"]
for n in [s for s in box.split(",") if s]:
    b = load(f"box-{n}.json")
    if b:
        rep["box"] += b["sizes"]
st = load("static.json")
if st:
    rep["static"] = {k: st[k] for k in ("warp", "ptxas", "block_dim", "kernels", "budget")}
c = load("compare.json")
if c and c.get("side_by_side"):
    s = c["side_by_side"]
    dv = s["max_abs_velocity_diff"]
    s["velocities_within_1e-9"] = dv is not None and dv <= 1e-9
    s["statuses_equal"] = s["status_mismatches"] == 0
    rep["side_by_side"] = s
RUN_KERNELS = ("steady_kernel", "simulate_kernel")
def run_rows(report):
    return [r for r in report["kernels"] if r["kernel"] in RUN_KERNELS] if report else []
rep["register_caps"] = []
for c in [s for s in caps.split(",") if s]:
    b = load(f"cap-{c}.json")
    rep["register_caps"].append({"max_registers": int(c), "sizes": b["sizes"] if b else [],
                                 "static": run_rows(load(f"static-cap-{c}.json"))})
if caps:
    rep["register_caps"].insert(0, {"max_registers": None, "sizes": [r for r in rep["sizes"] if r["swimmers"] == int(cap_size)],
                                    "static": run_rows(load("static.json"))})
big = [r for r in rep["sizes"] if r["swimmers"] == max([r["swimmers"] for r in rep["sizes"]] or [0])]
if big:
    rep["largest"] = {"swimmers": big[0]["swimmers"], "seconds": big[0]["seconds"]}
rep["complete"] = all(s["exit_code"] == 0 for s in steps if not s["step"].startswith("install"))
tmp = os.path.join(out, ".gpu-report.json.tmp")
with open(tmp, "w") as f:
    json.dump(rep, f, indent=2)
os.replace(tmp, os.path.join(out, "gpu-report.json"))
print(json.dumps({k: rep.get(k) for k in ("device", "seconds", "complete", "largest")}))
sys.exit(0 if rep["complete"] else 1)
EOF
