"""A population of swimmer designs as a structure of arrays (SPEC section 1)."""

from __future__ import annotations

import numpy as np

from .model import LABORATORY, MODEL_PARAMS, PARAMS

REQUIRED_PARAMS = PARAMS[:4]  # lmax1, lmax2 default to l - lmin
PAPER_BOUNDS = {"l": (5.0, 50.0), "c": (1.0, 20.0), "lmin": 4.0}


class DesignError(ValueError):
    """A swimmer design outside the valid domain; names the swimmer and the parameter."""

    def __init__(self, index: int, param: str, value: float, why: str, label: str | None = None):
        who = label if label is not None else f"swimmer {index}"
        super().__init__(f"{who}: {param} = {value!r} {why}")
        self.index, self.param, self.value = index, param, value


def _numbers(name: str, value) -> np.ndarray:
    """A design parameter as a float64 array of at least one dimension; a value that holds
    something other than numbers is a ValueError naming the parameter."""
    try:
        return np.atleast_1d(np.asarray(value, dtype=float))
    except (TypeError, ValueError) as e:
        raise ValueError(f"population: {name} must be numbers, got {value!r:.80}") from e


class Population:
    """Swimmer designs: rest lengths l1, l2, stiffness parameters c1, c2 (k_i = c_i / l_i^5)
    and maximal spring deviations lmax1, lmax2 (default l_i - lmin).

    Every argument is a scalar or a 1-D array; scalars broadcast. A design is valid when
    every number is finite, l_i > 0, c_i > 0, lmax_i > 0 and l_i - lmax_i > 2 (the beads,
    of radius 1, never overlap). Invalid designs raise DesignError naming the swimmer.
    `labels` (optional, one per swimmer) are used in messages instead of the index.

    The laboratory's parameters of each swimmer (swarm.model.LABORATORY): m1, m2, m3, each
    bead's magnetic factor (its susceptibility over the nominal; default 1, finite and
    positive), and height, the centre height of the beads above a no-slip wall in units of a
    (default infinite: no wall; finite, it must exceed 1, the bead touching the wall).
    """

    def __init__(self, l1, l2, c1, c2, lmax1=None, lmax2=None, lmin: float = 4.0, labels=None, m1=1.0, m2=1.0,
                 m3=1.0, height=np.inf):
        if not isinstance(lmin, (int, float, np.floating, np.integer)) or not np.isfinite(lmin) or lmin <= 2.0:
            raise DesignError(0, "lmin", lmin, "must be a finite number above 2 (bead overlap)", "population")
        raw = {"l1": l1, "l2": l2, "c1": c1, "c2": c2}
        arrays = {k: _numbers(k, v) for k, v in raw.items()}
        arrays["lmax1"] = arrays["l1"] - lmin if lmax1 is None else _numbers("lmax1", lmax1)
        arrays["lmax2"] = arrays["l2"] - lmin if lmax2 is None else _numbers("lmax2", lmax2)
        arrays.update({k: _numbers(k, v) for k, v in zip(LABORATORY, (m1, m2, m3, height))})
        self._lmin = float(lmin)
        self._default_lmax = {"1": lmax1 is None, "2": lmax2 is None}  # lmax_i = l_i - lmin
        try:
            n = np.broadcast_shapes(*(a.shape for a in arrays.values()))
        except ValueError:
            sizes = {k: a.size for k, a in arrays.items()}
            raise ValueError(f"population: parameters have incompatible lengths {sizes}") from None
        if len(n) != 1:
            raise ValueError("population: parameters must be scalars or 1-D arrays")
        for k in MODEL_PARAMS:
            setattr(self, k, np.ascontiguousarray(np.broadcast_to(arrays[k], n), dtype=np.float64))
        self.labels = None if labels is None else list(labels)
        if self.labels is not None and len(self.labels) != n[0]:
            raise ValueError(f"population: {len(self.labels)} labels for {n[0]} swimmers")
        self._validate()

    def _label(self, i: int) -> str | None:
        return None if self.labels is None else str(self.labels[i])

    def _validate(self):
        for k in ("m1", "m2", "m3"):
            bad = np.flatnonzero(~(np.isfinite(getattr(self, k)) & (getattr(self, k) > 0)))
            if bad.size:
                i = int(bad[0])
                raise DesignError(i, k, float(getattr(self, k)[i]), "must be a finite magnetic factor above 0 "
                                  "(1: the nominal bead)", self._label(i))
        bad = np.flatnonzero(~(self.height > 1.0) | np.isnan(self.height))
        if bad.size:
            i = int(bad[0])
            raise DesignError(i, "height", float(self.height[i]), "must exceed 1: the beads' centre height above "
                              "the wall in units of a (inf: no wall)", self._label(i))
        for k in PARAMS:
            bad = np.flatnonzero(~np.isfinite(getattr(self, k)))
            if bad.size:
                i = int(bad[0])
                raise DesignError(i, k, float(getattr(self, k)[i]), "is not finite", self._label(i))
        for k in ("l1", "l2", "c1", "c2"):
            bad = np.flatnonzero(getattr(self, k) <= 0)
            if bad.size:
                i = int(bad[0])
                raise DesignError(i, k, float(getattr(self, k)[i]), "must be positive", self._label(i))
        for s in ("1", "2"):
            l, lmax = getattr(self, "l" + s), getattr(self, "lmax" + s)
            default = self._default_lmax[s]
            bad = np.flatnonzero(lmax <= 0)
            if bad.size and default:  # the user gave l_i and lmin, not lmax_i: speak of those
                i = int(bad[0])
                raise DesignError(i, "l" + s, float(l[i]),
                                  f"is not above lmin = {self._lmin:g}, so the default lmax{s} = l{s} - lmin "
                                  f"leaves no room to stretch: make l{s} larger than {self._lmin:g}, lower lmin "
                                  f"(above 2), or give lmax{s} (0 < lmax{s} < l{s} - 2)", self._label(i))
            if bad.size:
                i = int(bad[0])
                raise DesignError(i, "lmax" + s, float(lmax[i]), f"must be positive (0 < lmax{s} < l{s} - 2 "
                                  f"= {l[i] - 2:g})", self._label(i))
            bad = np.flatnonzero(l - lmax <= 2.0)
            if bad.size:
                i = int(bad[0])
                raise DesignError(i, "lmax" + s, float(lmax[i]),
                                  f"leaves l{s} - lmax{s} = {l[i] - lmax[i]:g} <= 2: the beads would overlap; "
                                  f"give lmax{s} below l{s} - 2 = {l[i] - 2:g}", self._label(i))

    # --- views -----------------------------------------------------------------------

    def __len__(self) -> int:
        return self.l1.size

    @property
    def size(self) -> int:
        return self.l1.size

    @property
    def k1(self) -> np.ndarray:
        return self.c1 / self.l1**5

    @property
    def k2(self) -> np.ndarray:
        return self.c2 / self.l2**5

    def arrays(self) -> dict[str, np.ndarray]:
        """The model's arrays by name: the design (l1, l2, c1, c2, lmax1, lmax2) and the laboratory's
        parameters (m1, m2, m3, height), swarm.model.MODEL_PARAMS."""
        return {k: getattr(self, k) for k in MODEL_PARAMS}

    def __getitem__(self, idx) -> Population:
        idx = np.arange(self.size)[idx]
        labels = None if self.labels is None else [self.labels[i] for i in np.atleast_1d(idx)]
        return Population(**{k: getattr(self, k)[idx] for k in MODEL_PARAMS}, labels=labels)

    def swapped(self) -> Population:
        """The mirror image: (l1, c1, lmax1) exchanged with (l2, c2, lmax2), m1 with m3."""
        return Population(self.l2, self.l1, self.c2, self.c1, self.lmax2, self.lmax1, labels=self.labels, m1=self.m3,
                          m2=self.m2, m3=self.m1, height=self.height)

    def repeat(self, n: int) -> Population:
        """Each swimmer n times in a row (for swimmers x waveforms batches)."""
        labels = None if self.labels is None else [lab for lab in self.labels for _ in range(n)]
        return Population(**{k: np.repeat(getattr(self, k), n) for k in MODEL_PARAMS}, labels=labels)

    @staticmethod
    def concat(parts: list[Population]) -> Population:
        if not parts:
            raise ValueError("population: nothing to concatenate")
        labels = None
        if all(p.labels is not None for p in parts):
            labels = [lab for p in parts for lab in p.labels]
        return Population(**{k: np.concatenate([getattr(p, k) for p in parts]) for k in MODEL_PARAMS}, labels=labels)

    def rest_positions(self) -> np.ndarray:
        """Bead positions (N, 3) at rest: x1 = 0, x12 = l1, x23 = l2 (no field, springs unstretched)."""
        return np.stack([np.zeros(self.size), self.l1, self.l1 + self.l2], axis=1)

    def design(self, i: int) -> dict[str, float]:
        """Swimmer i's design as {l1, l2, c1, c2, lmax1, lmax2} (floats)."""
        return {k: float(getattr(self, k)[i]) for k in PARAMS}

    def __repr__(self) -> str:
        if self.size == 1:
            return "Population(" + ", ".join(f"{k}={getattr(self, k)[0]:g}" for k in PARAMS) + ")"
        return f"Population({self.size} swimmers)"
