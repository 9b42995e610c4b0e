"""`swarm bench` as a library function: which table the options ask for, its defaults (--quick),
the checks of options that depend on each other, and whether the runs that must agree did
(swarm.bench holds the tables themselves)."""

from __future__ import annotations

from dataclasses import dataclass

from ..errors import OptionError


@dataclass
class BenchResult:
    """A benchmark report, its table as text, and whether the runs that must agree did."""

    report: dict
    table: str
    agree: bool = True

    def to_json(self) -> dict:
        return self.report

    def text(self) -> str:
        return self.table

    def write(self, path) -> dict:
        """The JSON report written atomically to `path`."""
        from ..outputs.io import write_json

        write_json(path, self.report)
        return {"report": str(path)}


def bench(*, device: str | None = None, static: bool = False, methods: list | None = None, n: int = 1000,
          subset: int | None = None, sizes: list | None = None, quick: bool = False, compare: int | None = None,
          designs: str = "optimum", reference: str = "engine", lsoda: bool = True, threads: int | None = None,
          repeat: int | None = None, spread: float = 0.02, seed: int = 0, tol: float = 1e-6, hydro_order: int = 6,
          log=None) -> BenchResult:
    """The static GPU report (`static`), the method table (`methods`), the device table
    (`device`) or by default the engine against LSODA; OptionError names a bad option."""
    if not 0 <= spread < 0.5:
        raise OptionError(f"--spread must be in [0, 0.5), got {spread}")
    if methods and device:
        raise OptionError("--method and --device are two different tables; give one (the method table runs on "
                          "the CPU unless SWARM_DEVICE says otherwise)")
    common = dict(spread=spread, seed=seed, tol=tol, hydro_order=hydro_order, log=log)
    if static:
        return _static(device, methods, log)
    if methods:
        from ..bench import format_method_report, run_method_benchmark

        subset = subset or (5 if quick else 20)
        n = n if n != 1000 or not quick else 200
        _check_subset(subset, n)
        report = run_method_benchmark(methods=methods, n=n, subset=subset, repeat=repeat or (1 if quick else 3),
                                      reference=reference, lsoda=lsoda, threads=threads, **common)
        return BenchResult(report, format_method_report(report))
    if device:
        return _device(device, sizes, compare, repeat, designs, threads, common)
    from ..bench import DEFAULT_SIZES, format_report, run_benchmark

    subset = subset or (10 if quick else 50)
    _check_subset(subset, n)
    report = run_benchmark(n=n, subset=subset, sizes=sizes or ([100, 1000] if quick else list(DEFAULT_SIZES)),
                           threads=threads, repeat=repeat or (1 if quick else 3), **common)
    return BenchResult(report, format_report(report), report["agreement"]["ok"])


def _check_subset(subset: int, n: int):
    if subset > n:
        raise OptionError(f"--subset {subset} is larger than --n {n}")


def _static(device, methods, log) -> BenchResult:
    from ..bench.static import format_static_report, static_report

    if device not in (None, "cuda"):
        raise OptionError(f"--static reports the CUDA code of the kernels; give --device cuda, not --device {device}")
    if methods:
        raise OptionError("--static and --method are two different reports; give one")
    report = static_report(log=log)  # DeviceError where there is no ptxas
    return BenchResult(report, format_static_report(report))


def _device(device, sizes, compare, repeat, designs, threads, common) -> BenchResult:
    from ..bench import DEVICE_SIZES, format_device_report, run_device_benchmark
    from ..engine import resolve_device

    kind = "cuda" if resolve_device(device).startswith("cuda") else "cpu"  # DeviceError where it is absent
    sizes = sizes or list(DEVICE_SIZES[kind])
    compare = min(10_000, max(sizes)) if compare is None else compare
    if compare < 0 or compare > max(sizes):
        raise OptionError(f"--compare must be from 0 to the largest size {max(sizes)}, got {compare}")
    report = run_device_benchmark(device=device, sizes=sizes, compare=compare, repeat=repeat or 1, designs=designs,
                                  threads=threads, **common)
    side = report.get("side_by_side")
    return BenchResult(report, format_device_report(report), not (side and side["status_mismatches"]))
