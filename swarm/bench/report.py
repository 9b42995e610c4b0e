"""Plain-text rendering of a benchmark report (the dict of `swarm.bench.runner.run_benchmark`)."""

from __future__ import annotations

from ..outputs.tables import text_table


def _versions(m: dict) -> str:
    """The versions a report was measured with (swarm and its dependencies)."""
    return ", ".join(f"{k} {v}" for k, v in m.get("versions", {}).items() if k != "python" and v)


def _status(counts: dict) -> str:
    return ", ".join(f"{v} {k}" for k, v in counts.items())


def _ms(seconds: float) -> str:
    return f"{1e3 * seconds:.4g}"


def _table(header: list[str], rows: list[list[str]]) -> list[str]:
    """Columns right-aligned except the first, a rule under the header."""
    return text_table(header, rows, right=True, rule=True)


def format_report(rep: dict) -> str:
    """The readable summary `swarm bench` prints on stdout."""
    c, m = rep["config"], rep["machine"]
    eng, one, ls = rep["engine"], rep["engine_one_core"], rep["lsoda"]
    sp, ag = rep["speedup"], rep["agreement"]
    f = c["field"]
    lines = [
        f"swarm bench: steady-state velocity of {c['n']} heterogeneous swimmers, engine vs scipy LSODA",
        f"designs   triangle optimum l1={c['design_center']['l1']} l2={c['design_center']['l2']} "
        f"c1={c['design_center']['c1']} c2={c['design_center']['c2']}, each x (1 + U(-{c['spread']:g}, "
        f"{c['spread']:g})), seed {c['seed']}",
        f"field     triangle hi={f['hi']} lo={f['lo']} dbdt={f['dbdt']} phi0={f['phi0']} (period {f['period']:.4f})",
        f"accuracy  atol {c['tol']:g} (engine rtol 0, RMS norm; LSODA rtol {c['lsoda_rtol']:.1e}, max norm), "
        f"order {c['order']}, headstart {c['headstart']:g} P, at most {c['max_cycles']} cycles",
        f"machine   {m['cores']} cores, load average {m['loadavg_before']} before, {m.get('loadavg_after')} after; "
        f"python {m['python']}, {_versions(m)}",
        f"timings   best of {c['repeat']}; warm-up (Warp kernel compile/load, first LSODA call) "
        f"{rep['warmup_s']:.2f} s, excluded",
        "",
    ]
    rows = [["engine, all cores", str(eng["swimmers"]), str(eng["threads"]), f"{eng['seconds']:.3f}",
             _ms(eng["per_swimmer_s"]), f"{eng['swimmer_cycles_per_s']:.4g}", f"{eng['mean_cycles'] + c['headstart']:.2f}",
             f"{eng['cores_used']:.2f}", _status(eng["status"])],
            ["engine, one core", str(one["swimmers"]), "1", f"{one['seconds']:.3f}", _ms(one["per_swimmer_s"]),
             f"{one['swimmer_cycles_per_s']:.4g}", f"{one['mean_cycles'] + c['headstart']:.2f}",
             f"{one['cores_used']:.2f}", _status(one["status"])],
            ["LSODA, Python loop", str(ls["swimmers"]), "1", f"{ls['seconds']:.3f}", _ms(ls["per_swimmer_s"]),
             f"{ls['swimmer_cycles_per_s']:.4g}", f"{ls['mean_cycles'] + c['headstart']:.2f}",
             f"{ls['cores_used']:.2f}", _status(ls["status"])]]
    eq = rep.get("equal_accuracy")
    if eq is not None:
        e = eq["lsoda"]
        rows.append([f"LSODA, tol {eq['lsoda_tol']:g}", str(e["swimmers"]), "1", f"{e['seconds']:.3f}",
                     _ms(e["per_swimmer_s"]), f"{e['swimmer_cycles_per_s']:.4g}",
                     f"{e['mean_cycles'] + c['headstart']:.2f}", f"{e['cores_used']:.2f}", _status(e["status"])])
    lines += _table(["run", "swimmers", "threads", "wall s", "ms/swimmer", "swimmer-cycles/s", "cycles/swimmer",
                     "cores used", "status"], rows)
    lines += [
        "",
        f"LSODA per swimmer: {_ms(ls['swimmer_s_min'])} / {_ms(ls['swimmer_s_median'])} / "
        f"{_ms(ls['swimmer_s_max'])} ms (min / median / max), {ls['mean_nfev']:.0f} RHS calls on average; "
        f"engine {eng['mean_steps']:.0f} steps on average",
        f"speedup per swimmer: {sp['per_swimmer']:.1f}x on all cores ({eng['threads']} threads), "
        f"{sp['per_swimmer_one_core']:.1f}x on one core against LSODA on one core",
        f"speedup in swimmer-cycles/s: {sp['swimmer_cycles_per_s']:.1f}x on all cores",
        f"all cores vs one core: {rep['parallel_speedup']:.2f}x with {eng['threads']} threads",
        f"agreement on the {ag['swimmers']} LSODA swimmers: max |v_engine - v_LSODA| = "
        f"{ag['max_abs_velocity_diff']:.2e} (swimmer {ag['worst_swimmer']}; "
        f"{'agree' if ag['ok'] else 'DISAGREE'} within {ag['agreement_tol']:g}), mean {ag['mean_abs_velocity_diff']:.2e}, "
        f"{ag['status_mismatches']} status mismatches, same cycle count on {ag['same_cycles']}",
        f"error against a tight reference (engine at tol x {ag['reference_tol_factor']:g}): engine "
        f"{ag['engine_max_error']:.2e}, LSODA {ag['lsoda_max_error']:.2e} (max over the subset)",
    ]
    if eq is not None:
        lines.append(
            f"at equal accuracy: LSODA at tol {eq['lsoda_tol']:g} (error {eq['lsoda_max_error']:.2e}, engine at tol "
            f"{c['tol']:g} {eq['engine_max_error']:.2e}; LSODA tried "
            + ", ".join(f"{t['tol']:g}: {t['max_error']:.1e}" for t in eq["tried"])
            + ("" if eq["reached"] else "; never as accurate as the engine, compared at the tightest")
            + f"): the engine is {eq['speedup_per_swimmer']:.1f}x faster per swimmer on all cores "
              f"({eng['threads']} threads)")
    lines += [
        "",
        f"scaling with N (engine, {eng['threads']} threads):",
    ]
    eq_ls = rep["equal_accuracy"]["lsoda"]["per_swimmer_s"] if eq is not None else None
    rows = [[str(r["swimmers"]), f"{r['seconds']:.3f}", _ms(r["per_swimmer_s"]), f"{r['swimmer_cycles_per_s']:.4g}",
             f"{ls['per_swimmer_s'] / r['per_swimmer_s']:.1f}x",
             *([f"{eq_ls / r['per_swimmer_s']:.1f}x"] if eq is not None else []),
             f"{r['cores_used']:.2f}", _status(r["status"])]
            for r in rep["scaling"]]
    lines += _table(["N", "wall s", "ms/swimmer", "swimmer-cycles/s", "vs LSODA",
                     *(["vs LSODA, equal accuracy"] if eq is not None else []), "cores used", "status"], rows)
    lines.append("cores used = process CPU time / wall time of the timed run; below the thread count, "
                 "other processes were taking the cores")
    return "\n".join(lines) + "\n"


def _opt(v, fmt: str, none: str = "n/a") -> str:
    return none if v is None else format(v, fmt)


def _bytes(v) -> str:
    if v is None:
        return "n/a"
    for unit, size in (("GiB", 1024**3), ("MiB", 1024**2), ("KiB", 1024)):
        if v >= size:
            return f"{v / size:.3g} {unit}"
    return f"{v:.0f} B"


def _header(rep: dict) -> list[str]:
    c, m = rep["config"], rep["machine"]
    f = c["field"]
    designs = (f"the paper's box (l1, l2 in [5, 50], c1, c2 in [1, 20], lmax = l - 4), seed {c['seed']}"
               if c.get("designs") == "box" else
               f"around the triangle optimum, each of l1, l2, c1, c2 x (1 + U(-{c['spread']:g}, {c['spread']:g})), "
               f"seed {c['seed']}")
    return [f"designs   {designs}",
            f"field     triangle hi={f['hi']} lo={f['lo']} dbdt={f['dbdt']} phi0={f['phi0']} (period {f['period']:.4f} tau)",
            f"accuracy  atol {c['tol']:g}, order {c['order']}, headstart {c['headstart']:g} P, at most "
            f"{c['max_cycles']} cycles, float64",
            f"machine   {m['cores']} CPU cores, load average {m['loadavg_before']} before, {m.get('loadavg_after')} "
            f"after; python {m['python']}, {_versions(m)}"
            + (f"; GPU {m['gpu']} ({_bytes(m['gpu_memory_bytes'])})" if m.get("gpu") else ""),
            f"timings   warm-up (kernel compile/load) {rep['warmup_s']:.2f} s, excluded", ""]


def format_device_report(rep: dict) -> str:
    """The table of `swarm bench --device`."""
    c, b = rep["config"], rep["block"]
    lines = [f"swarm bench --device {c['requested_device']}: steady-state velocity on {c['device']}", *_header(rep)]
    lines.insert(-1, "block     " + (f"{b['block_dim']} threads per block ({b['source']})" if b["block_dim"]
                                     else b["source"]))
    if c.get("max_registers"):
        lines.insert(-1, f"registers at most {c['max_registers']} per thread "
                         f"({c.get('max_registers_source') or 'SWARM_CUDA_MAX_REGISTERS'})")
    rows = [[str(r["swimmers"]), f"{r['seconds']:.3f}", f"{1e6 * r['per_swimmer_s']:.4g}",
             f"{r['swimmer_cycles_per_s']:.4g}", f"{r['mean_cycles'] + c['headstart']:.2f}",
             f"{r['steps_per_cycle']:.1f}", _bytes(r["bytes_per_swimmer"]), _status(r["status"])] for r in rep["sizes"]]
    lines += _table(["N", "wall s", "us/swimmer", "swimmer-cycles/s", "cycles/swimmer", "steps/cycle",
                     "memory/swimmer", "status"], rows)
    lines.append("memory/swimmer = peak device memory Warp allocated in the run / N (n/a on the CPU, where runs "
                 "are sharded); kernel stack memory reserved by the driver is not included")
    s = rep.get("side_by_side")
    if s:
        dv = s["max_abs_velocity_diff"]
        a = s.get("label", s["device"])
        lines += ["", f"side by side on the first {s['swimmers']} swimmers: {a} against {s['other']}",
                  f"  max |v({a}) - v({s['other']})| = {_opt(dv, '.2e')} over the {s['compared']} swimmers both call "
                  f"ok (swimmer {s['worst_swimmer']}); {s['status_mismatches']} status mismatches"
                  + (f" (first: {s['first_status_mismatches']})" if s["status_mismatches"] else "")
                  + f", {s['cycle_mismatches']} cycle-count mismatches",
                  f"  {1e6 * s['per_swimmer_s']:.4g} us per swimmer on {a}, {1e6 * s['other_per_swimmer_s']:.4g} "
                  f"us on {s['other']}: ratio {s['ratio']:.3g} ({s['other']} time / {a} time)"]
    return "\n".join(lines) + "\n"


def format_method_report(rep: dict) -> str:
    """The table of `swarm bench --method`."""
    c = rep["config"]
    ref = (f"engine {c['default_method']} at tol {c['reference_tol']:g}" if c["reference"] == "engine"
           else f"scipy Radau at tol {c['reference_tol']:g}")
    lines = [f"swarm bench --method: steady-state velocity of {c['n']} swimmers per engine method "
             f"({c['device']}); LSODA and other host baselines on the first {c['subset']}", *_header(rep)]
    lines.insert(-1, f"reference {ref} on the first {c['subset']} swimmers ({_status(rep['reference_status'])}); "
                     f"best of {c['repeat']}")
    rows = [[r["method"], str(r["swimmers"]), _ms(r["per_swimmer_s"]), _opt(r["vs_lsoda"], ".1f") + "x",
             f"{r['mean_cycles'] + c['headstart']:.2f}", _opt(r["steps_per_cycle"], ".1f"),
             _opt(r["rhs_evals_per_cycle"], ".0f"), _opt(r["jac_evals_per_cycle"], ".1f"),
             _opt(r["max_error"], ".2e"), _status(r["status"])] for r in rep["rows"]]
    lines += _table(["method", "swimmers", "ms/swimmer", "vs LSODA", "cycles/swimmer", "steps/cycle", "RHS/cycle",
                     "Jacobians/cycle", "max error", "status"], rows)
    lines.append("n/a: not reported by that run; max error = largest |v - v_reference| on the reference swimmers")
    lines += [f"note: {n}" for n in rep.get("notes", [])]
    return "\n".join(lines) + "\n"
