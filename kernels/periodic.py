"""Acceleration of the steady state: extrapolation of the period map to its fixed point.

The steady state is the fixed point x* = Phi(x*) of the period map Phi: (x12, x23) at t ->
at t + P. Plain cycles converge like x_n - x* ~ M^n (x_0 - x*), M the monodromy matrix, so
a slowly contracting orbit (spectral radius of M near 1) needs hundreds of cycles. From
five iterates the four differences r_k = x_{k+1} - x_k give M by least squares
(r_{k+1} = M r_k; a direction the differences do not span gets no update), and

    x* = x_4 + (I - M)^-1 M r_3

(vector Aitken / reduced-rank extrapolation). A jump is taken only when the linear model
fits the differences and two successive windows give the same contraction rate (the
iterates are in the linear regime of the orbit they approach, so the jump stays on that
orbit: no hysteresis branch is skipped), the fitted monodromy M is contracting (all
eigenvalues inside the unit circle: a stable orbit) and x* lies in the FENE domain. The
kernel accepts the result only after a plain cycle from x* changes the shape by less than
the cycle tolerance; otherwise the change of that cycle gives the next jump with the same M
(a chord step, while the changes shrink; at most CHORD_JUMPS), and failing that the iterates
from x* start a new history.

At a loose tolerance the period map of a swimmer with fast collapses can be noisier than the
cycle tolerance: its changes stay small but follow no linear model (the integration error
of a cycle, not a slow orbit). Such a swimmer is integrated on at a tolerance ten times
tighter (at most NOISE_REFINEMENTS times), which lowers the noise below the cycle tolerance.
"""

import warp as wp

wp.set_module_options({"enable_backward": False})

f64 = wp.float64
HISTORY = 5
History = wp.types.matrix(shape=(HISTORY, 2), dtype=wp.float64)
FIT_TOL = wp.constant(wp.float64(1.0e-4))  # largest squared relative residual of the linear fit
RHO_MAX = wp.constant(wp.float64(0.9999))  # largest spectral radius of M for a jump
RHO_DRIFT = wp.constant(wp.float64(0.02))  # largest change of the spectral radius between windows
NOISE_LEVEL = wp.constant(wp.float64(1.0e3))  # changes below this many cycle tolerances without a linear model: noise
NOISE_REFINEMENTS = wp.constant(2)
CHORD_JUMPS = wp.constant(3)  # jumps with a fitted M after one verification cycle each


@wp.struct
class Orbit:
    xs: History  # shapes at the cycle ends since the last jump (oldest first)
    n: wp.int32  # how many rows of xs are filled
    jumps: wp.int32
    rho_prev: wp.float64  # spectral radius fitted on the previous window (-1: none)
    M: wp.mat22d  # the monodromy fitted for the last window jump, and its spectral radius
    rho_M: wp.float64
    chord: wp.int32  # chord jumps left with M (0: none)
    r_prev: wp.float64  # size of the change that led to the last jump


@wp.func
def orbit_push(o: Orbit, x: wp.vec3d) -> Orbit:
    """Record the shape at a cycle end, dropping the oldest when the history is full."""
    xs = o.xs
    n = o.n
    if n == HISTORY:
        for k in range(HISTORY - 1):
            xs[k, 0] = xs[k + 1, 0]
            xs[k, 1] = xs[k + 1, 1]
        n = HISTORY - 1
    xs[n, 0] = x[0]
    xs[n, 1] = x[1]
    o.xs = xs
    o.n = n + 1
    return o


@wp.func
def orbit_restart(o: Orbit, x: wp.vec3d) -> Orbit:
    o.n = 0
    o.rho_prev = f64(-1.0)
    return orbit_push(o, x)


@wp.func
def jumped(o: Orbit, x: wp.vec3d, rho: f64, M: wp.mat22d, chord: int, r_prev: f64) -> Orbit:
    """The history after a jump to x: x is its first point; the orbit and its contraction
    are the same, so the next window may jump at once, and the next cycle may make a chord
    step with M."""
    o = orbit_restart(o, x)
    o.rho_prev = rho
    o.rho_M = rho
    o.M = M
    o.chord = chord
    o.r_prev = r_prev
    o.jumps = o.jumps + 1
    return o


@wp.func
def difference(xs: History, k: int) -> wp.vec2d:
    return wp.vec2d(xs[k + 1, 0] - xs[k, 0], xs[k + 1, 1] - xs[k, 1])


@wp.func
def spectral_radius(M: wp.mat22d) -> f64:
    half_tr = f64(0.5) * (M[0, 0] + M[1, 1])
    det = M[0, 0] * M[1, 1] - M[0, 1] * M[1, 0]
    disc = half_tr * half_tr - det
    if disc >= f64(0.0):
        s = wp.sqrt(disc)
        return wp.max(wp.abs(half_tr + s), wp.abs(half_tr - s))
    return wp.sqrt(det)


@wp.func
def extrapolate(o: Orbit):
    """(linear, x*, spectral radius of the fitted M) from a full history: linear when the
    model fits the differences and contracts."""
    xs = o.xs
    S = wp.mat22d()
    T = wp.mat22d()
    for k in range(HISTORY - 2):
        r = difference(xs, k)
        S = S + wp.outer(r, r)
        T = T + wp.outer(difference(xs, k + 1), r)
    S = S + (f64(1.0e-8) * (S[0, 0] + S[1, 1])) * wp.identity(2, dtype=wp.float64)
    M = T * wp.inverse(S)
    fit = f64(0.0)
    ref = f64(0.0)
    for k in range(HISTORY - 2):
        rn = difference(xs, k + 1)
        res = rn - M * difference(xs, k)
        fit = fit + wp.dot(res, res)
        ref = ref + wp.dot(rn, rn)
    rho = spectral_radius(M)
    xstar = fixed_point(M, wp.vec2d(xs[HISTORY - 1, 0], xs[HISTORY - 1, 1]), difference(xs, HISTORY - 2))
    linear = fit <= FIT_TOL * ref and rho < RHO_MAX and wp.isfinite(xstar[0]) and wp.isfinite(xstar[1])
    return linear, xstar, rho, M


@wp.func
def fixed_point(M: wp.mat22d, x: wp.vec2d, r: wp.vec2d) -> wp.vec2d:
    """x* of the linear model x_{k+1} - x* = M (x_k - x*) from x = x_{k+1}, r = x_{k+1} - x_k."""
    return x + wp.inverse(wp.identity(2, dtype=wp.float64) - M) * (M * r)


@wp.func
def chord_step(o: Orbit):
    """(ok, x*) after one verification cycle that missed: the change of that cycle with the
    last fitted M (a chord step: Newton on the period map with a frozen monodromy), ok while
    jumps are left and the changes shrink at least twofold from jump to jump."""
    r = difference(o.xs, 0)
    size = wp.max(wp.abs(r[0]), wp.abs(r[1]))
    x = wp.vec2d(o.xs[1, 0], o.xs[1, 1])
    xstar = fixed_point(o.M, x, r)
    ok = o.chord > 0 and size < f64(0.5) * o.r_prev and wp.isfinite(xstar[0]) and wp.isfinite(xstar[1])
    return ok, xstar, size


@wp.func
def stationary(o: Orbit, rho: f64) -> bool:
    """The previous window gave the same contraction rate: the iterates are in the linear
    regime of one orbit (an approach to a saddle or a ghost, where the rate drifts, is not)."""
    return o.rho_prev >= f64(0.0) and wp.abs(rho - o.rho_prev) <= RHO_DRIFT


@wp.func
def window_change(o: Orbit) -> f64:
    """Largest change of x12 or x23 over one cycle within the history."""
    m = f64(0.0)
    for k in range(HISTORY - 1):
        r = difference(o.xs, k)
        m = wp.max(m, wp.max(wp.abs(r[0]), wp.abs(r[1])))
    return m
