"""Integration methods as data: a method is its tableau, read by the step of its kind in the
kernels (ESDIRK Butcher tableaux here, read by kernels/esdirk.py; Rosenbrock tableaux in
rosenbrock.py, read by kernels/rosenbrock.py). Step-size control and the root finder are in
settings.py."""

from dataclasses import dataclass

import numpy as np

# The kinds of method the kernels step with; a tableau's kind is its index here (Tableau.kind).
METHOD_KINDS = ("esdirk", "rosenbrock")
# The most stages a kernel step holds (kernels/integrator.py: Stages); Settings refuses more.
MAX_STAGES = 8


@dataclass(frozen=True)
class ButcherTableau:
    """An (E)SDIRK method: lower-triangular `a` (diagonal included), weights `b`,
    embedded weights `b_embedded`, stage times `c` and stage predictors `pred`
    (z_i^0 = x + h sum_j pred_ij k_j). `order` and `embedded_order` set the controller."""

    name: str
    a: np.ndarray
    b: np.ndarray
    b_embedded: np.ndarray
    c: np.ndarray
    order: int
    embedded_order: int
    pred: np.ndarray = None

    kind = "esdirk"

    def __post_init__(self):
        a = np.asarray(self.a, float)
        s = a.shape[0]
        if a.shape != (s, s) or np.any(np.triu(a, 1) != 0):
            raise ValueError(f"{self.name}: a must be square and lower triangular")
        if not np.allclose(a.sum(axis=1), self.c, atol=1e-12):
            raise ValueError(f"{self.name}: rows of a must sum to c")
        if not np.isclose(np.sum(self.b), 1.0) or not np.isclose(np.sum(self.b_embedded), 1.0):
            raise ValueError(f"{self.name}: weights must sum to one")
        diag = np.diag(a)[np.diag(a) != 0]
        if diag.size and not np.allclose(diag, diag[0], rtol=1e-14, atol=0):
            raise ValueError(f"{self.name}: the implicit stages must share one diagonal value (SDIRK); "
                             "the stepper reuses one iteration matrix per step")
        pred = self.pred
        if pred is None:  # trivial predictor: the new stage rate is the previous one
            pred = np.tril(a, -1) + np.diag(np.diag(a)[1:], -1)
        object.__setattr__(self, "a", a)
        object.__setattr__(self, "pred", np.asarray(pred, float))

    @property
    def stages(self) -> int:
        return self.a.shape[0]

    @property
    def gamma(self) -> float:
        """The diagonal shared by the implicit stages (0 for an explicit method)."""
        d = np.diag(self.a)
        return float(d[d != 0][0]) if np.any(d != 0) else 0.0

    @property
    def error_weights(self) -> np.ndarray:
        return np.asarray(self.b, float) - np.asarray(self.b_embedded, float)


def _kvaerno5() -> ButcherTableau:
    # Kvaerno (2004), 5th order ESDIRK, stiffly accurate, embedded 4th order (stage 6).
    g = 0.26
    rows = [
        [],
        [g],
        [0.13, 0.84033320996790809],
        [0.22371961478320505, 0.47675532319799699, -0.06470895363112615],
        [0.16648564323248321, 0.10450018841591720, 0.03631482272098715, -0.13090704451073998],
        [0.13855640231268224, 0.0, -0.04245337201752043, 0.02446657898003141, 0.61943039072480676],
        [0.13659751177640291, 0.0, -0.05496908796538376, -0.04118626728321046,
         0.62993304899016403, 0.06962479448202728],
    ]
    a = np.zeros((7, 7))
    for i, r in enumerate(rows):
        a[i, : len(r)] = r
        a[i, i] = g if i else 0.0
    # stage predictors (OrdinaryDiffEq's extrapolation weights for this method)
    pred = np.zeros((7, 7))
    pred[1, :1] = [1.0]
    pred[2, :2] = [-1.366025403784441, 2.3660254037844357]
    pred[3, :3] = [-0.19650552613122207, 0.8113579546496623, 0.38514757148155954]
    pred[4, :3] = [0.10375304369958693, 0.937994698066431, -0.04174774176601781]
    pred[5, :3] = [-0.17281112873898072, 0.6235784481025847, 0.5492326806363959]
    pred[6, :6] = a[5, :6]
    pred[6, 5] = g
    return ButcherTableau("kvaerno5", a, a[6].copy(), a[5].copy(), a.sum(axis=1), 5, 4, pred)


def _kvaerno3() -> ButcherTableau:
    # Kvaerno (2004), 3rd order ESDIRK, stiffly accurate, embedded 2nd order (stage 3).
    g = 0.43586652150
    a = np.zeros((4, 4))
    a[1, :2] = [g, g]
    a[2, :3] = [(-4 * g * g + 6 * g - 1) / (4 * g), (1 - 2 * g) / (4 * g), g]
    a[3, :4] = [(6 * g - 1) / (12 * g), -1 / ((24 * g - 12) * g), (-6 * g * g + 6 * g - 1) / (6 * g - 3), g]
    return ButcherTableau("kvaerno3", a, a[3].copy(), a[2].copy(), a.sum(axis=1), 3, 2)


KVAERNO5 = _kvaerno5()
KVAERNO3 = _kvaerno3()
from .rosenbrock import RODAS4, RODAS5P  # noqa: E402  (Rosenbrock methods: their own data)

METHODS = {t.name: t for t in (KVAERNO5, KVAERNO3, RODAS4, RODAS5P)}
