"""Plain-text rendering of a benchmark report (the dict of `swarm.bench.runner.run_benchmark`)."""

from __future__ import annotations

from ..outputs.tables import text_table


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
        f"python {m['python']}, warp {m['warp']} (cpu), scipy {m['scipy']}, numpy {m['numpy']}",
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
    lines += _table(["run", "swimmers", "threads", "wall s", "ms/swimmer", "swimmer-cycles/s", "cycles/swimmer",
                     "cores used", "status"], rows)
    verdict = "meets" if sp["meets_target"] else "MISSES"
    lines += [
        "",
        f"LSODA per swimmer: {_ms(ls['swimmer_s_min'])} / {_ms(ls['swimmer_s_median'])} / "
        f"{_ms(ls['swimmer_s_max'])} ms (min / median / max), {ls['mean_nfev']:.0f} RHS calls on average; "
        f"engine {eng['mean_steps']:.0f} steps on average",
        f"speedup per swimmer: {sp['per_swimmer']:.1f}x on all cores ({eng['threads']} threads; {verdict} the "
        f"{sp['target']:g}x target), {sp['per_swimmer_one_core']:.1f}x on one core against LSODA on one core",
        f"speedup in swimmer-cycles/s: {sp['swimmer_cycles_per_s']:.1f}x on all cores",
        f"all cores vs one core: {rep['parallel_speedup']:.2f}x with {eng['threads']} threads",
        f"agreement on the {ag['swimmers']} LSODA swimmers: max |v_engine - v_LSODA| = "
        f"{ag['max_abs_velocity_diff']:.2e} (swimmer {ag['worst_swimmer']}; target < {ag['target']:g}: "
        f"{'ok' if ag['ok'] else 'FAILED'}), mean {ag['mean_abs_velocity_diff']:.2e}, "
        f"{ag['status_mismatches']} status mismatches, same cycle count on {ag['same_cycles']}",
        f"error against a tight reference (engine at tol x {ag['reference_tol_factor']:g}): engine "
        f"{ag['engine_max_error']:.2e}, LSODA {ag['lsoda_max_error']:.2e} (max over the subset)",
        "",
        f"scaling with N (engine, {eng['threads']} threads):",
    ]
    rows = [[str(r["swimmers"]), f"{r['seconds']:.3f}", _ms(r["per_swimmer_s"]), f"{r['swimmer_cycles_per_s']:.4g}",
             f"{ls['per_swimmer_s'] / r['per_swimmer_s']:.1f}x", f"{r['cores_used']:.2f}", _status(r["status"])]
            for r in rep["scaling"]]
    lines += _table(["N", "wall s", "ms/swimmer", "swimmer-cycles/s", "vs LSODA", "cores used", "status"], rows)
    lines.append("cores used = process CPU time / wall time of the timed run; below the thread count, "
                 "other processes were taking the cores")
    return "\n".join(lines) + "\n"
