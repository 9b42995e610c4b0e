"""Rosenbrock methods as data, read by the one Rosenbrock step in kernels/rosenbrock.py.

A step solves, stage by stage, one linear system with the step's matrix W = I/(dt gamma) - J
(J the analytic Jacobian at the step's start) instead of Newton iterations:

    W u_i = f(t + c_i dt, x + sum_j a_ij u_j) + sum_j (C_ij / dt) u_j + dt d_i df/dt,
    x_new = x + sum_i b_i u_i,   error estimate sum_i (b_i - b_embedded_i) u_i,

(the transformed form of Hairer & Wanner IV.7, as OrdinaryDiffEq stores its Rodas tableaux).
The Rodas methods are stiffly accurate: their last stages evaluate f at the solution and the
error is the last stage's increment.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class RosenbrockTableau:
    """A Rosenbrock method in transformed form: strictly lower `a` and `C` (s x s), weights
    `b`, embedded weights `b_embedded`, stage times `c`, time-derivative weights `d`
    (gamma_i) and the common diagonal `gamma`."""

    name: str
    a: np.ndarray
    C: np.ndarray
    b: np.ndarray
    b_embedded: np.ndarray
    c: np.ndarray
    d: np.ndarray
    gamma: float
    order: int
    embedded_order: int

    kind = "rosenbrock"

    def __post_init__(self):
        s = len(self.b)
        for name in ("a", "C"):
            m = np.asarray(getattr(self, name), float)
            if m.shape != (s, s) or np.any(np.triu(m) != 0):
                raise ValueError(f"{self.name}: {name} must be {s} x {s} and strictly lower triangular")
            object.__setattr__(self, name, m)
        for name in ("b", "b_embedded", "c", "d"):
            v = np.asarray(getattr(self, name), float)
            if v.shape != (s,):
                raise ValueError(f"{self.name}: {name} must have {s} entries")
            object.__setattr__(self, name, v)
        if not self.gamma > 0:
            raise ValueError(f"{self.name}: gamma must be positive")

    @property
    def stages(self) -> int:
        return len(self.b)

    @property
    def error_weights(self) -> np.ndarray:
        return self.b - self.b_embedded

    @property
    def pred(self) -> np.ndarray:  # no stage predictors: nothing is iterated
        return np.zeros((self.stages, self.stages))


def _rodas(name, gamma, rows_a, rows_C, c, d, order, embedded_order):
    """A stiffly accurate Rodas method from its explicit rows: the last explicit row gives the
    first stage at c = 1; each further stage adds the previous increment (a_ij = 1), the
    solution adds the last one, the embedded solution stops one stage earlier."""
    s = len(rows_C) + 1
    a = np.zeros((s, s))
    C = np.zeros((s, s))
    for i, r in enumerate(rows_a, start=1):
        a[i, : len(r)] = r
    k = len(rows_a)  # stage index of the first stage at c = 1
    for i in range(k + 1, s):
        a[i, :k] = a[k, :k]
        a[i, k:i] = 1.0
    for i, r in enumerate(rows_C, start=1):
        C[i, : len(r)] = r
    b = np.concatenate([a[k, :k], np.ones(s - k)])
    b_embedded = b.copy()
    b_embedded[-1] = 0.0
    c_full = np.concatenate([[0.0], c, np.ones(s - 1 - len(c))])
    d_full = np.concatenate([d, np.zeros(s - len(d))])
    return RosenbrockTableau(name, a, C, b, b_embedded, c_full, d_full, gamma, order, embedded_order)


def _rodas4() -> RosenbrockTableau:
    # Hairer & Wanner (1996), RODAS: order 4, embedded 3, stiffly accurate, L-stable.
    return _rodas(
        "rodas4", 0.25,
        [[1.544],
         [0.9466785280815826, 0.2557011698983284],
         [3.314825187068521, 2.896124015972201, 0.9986419139977817],
         [1.221224509226641, 6.019134481288629, 12.53708332932087, -0.6878860361058950]],
        [[-5.6688],
         [-2.430093356833875, -0.2063599157091915],
         [-0.1073529058151375, -9.594562251023355, -20.47028614809616],
         [7.496443313967647, -10.24680431464352, -33.99990352819905, 11.70890893206160],
         [8.083246795921522, -7.981132988064893, -31.52159432874371, 16.31930543123136, -6.058818238834054]],
        [0.386, 0.21, 0.63],
        [0.25, -0.1043, 0.1035, -0.03620000000000023],
        4, 3)


def _rodas5p() -> RosenbrockTableau:
    # Steinebach (2023), Rodas5P: order 5, embedded 4, stiffly accurate (coefficients as in
    # OrdinaryDiffEq).
    return _rodas(
        "rodas5p", 0.21193756319429014,
        [[3.0],
         [2.849394379747939, 0.45842242204463923],
         [-6.954028509809101, 2.489845061869568, -10.358996098473584],
         [2.8029986275628964, 0.5072464736228206, -0.3988312541770524, -0.04721187230404641],
         [-7.502846399306121, 2.561846144803919, -11.627539656261098, -0.18268767659942256,
          0.030198172008377946]],
        [[-14.155112264123755],
         [-17.97296035885952, -2.859693295451294],
         [147.12150275711716, -1.41221402718213, 71.68940251302358],
         [165.43517024871676, -0.4592823456491126, 42.90938336958603, -5.961986721573306],
         [24.854864614690072, -3.0009227002832186, 47.4931110020768, 5.5814197821558125, -0.6610691825249471],
         [30.91273214028599, -3.1208243349937974, 77.79954646070892, 34.28646028294783, -19.097331116725623,
          -28.087943162872662],
         [37.80277123390563, -3.2571969029072276, 112.26918849496327, 66.9347231244047, -40.06618937091002,
          -54.66780262877968, -9.48861652309627]],
        [0.6358126895828704, 0.4095798393397535, 0.9769306725060716, 0.4288403609558664],
        [0.21193756319429014, -0.42387512638858027, -0.3384627126235924, 1.8046452872882734, 2.325825639765069],
        5, 4)


RODAS4 = _rodas4()
RODAS5P = _rodas5p()
