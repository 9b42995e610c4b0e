"""Results as tables for a notebook: `columns()` (a dict of equal-length 1-D numpy arrays,
the labelled-array form, needing nothing beyond numpy) and `to_dataframe()` (the same
columns as a pandas DataFrame; pandas is the optional extra `swarm-swimmers[notebook]`).

Column names: the design parameters under their model names (swarm.model.PARAMS), `label`
where the population has labels, `status` (the swarm.Status code) beside `status_name`, and
every physical quantity in its dimensionless unit beside its physical one, the unit in the
name's suffix: `_s` (seconds), `_hz`, `_um`, `_um_s`, `_um2_s`.
"""

from __future__ import annotations

import numpy as np

from .model import PARAMS
from .status import status_names

PANDAS_MISSING = ("to_dataframe() needs pandas, which is not installed: pip install 'swarm-swimmers[notebook]' "
                  "(or pip install pandas); columns() gives the same columns as numpy arrays without it")


def dataframe(columns: dict):
    """A pandas DataFrame of `columns`; ImportError saying how to install pandas if it is missing."""
    try:
        import pandas as pd
    except ImportError:
        raise ImportError(PANDAS_MISSING) from None
    return pd.DataFrame(columns)


def swimmer_columns(n: int, population, swimmer=None) -> dict:
    """swimmer (index), label (where the population has labels) and the design parameters of
    the population's swimmers `swimmer` (default all n; indices may repeat, for long formats)."""
    idx = np.arange(n) if swimmer is None else np.asarray(swimmer)
    out = {"swimmer": idx}
    if population is None:
        return out
    if population.size != n:
        raise ValueError(f"population: holds {population.size} swimmers, the result {n}")
    if population.labels is not None:
        out["label"] = np.asarray([str(lab) for lab in population.labels], dtype=object)[idx]
    out.update({k: getattr(population, k)[idx] for k in PARAMS})
    return out


def status_columns(codes) -> dict:
    codes = np.asarray(codes)
    return {"status": codes, "status_name": status_names(codes)}


def period_columns(period, units) -> dict:
    return {"period": period, "period_s": units.time_s(period), "frequency_hz": units.frequency_hz(period)}


def bead_columns(name: str, x, units=None) -> dict:
    """The last axis of bead positions (..., 3) as columns name1, name2, name3 (and in um)."""
    out = {f"{name}{b + 1}": x[..., b] for b in range(3)}
    if units is not None:
        out.update({f"{name}{b + 1}_um": units.length_um(x[..., b]) for b in range(3)})
    return out
