"""Thermal noise: the overdamped Langevin equation of the beads along the axis, in Ito form,

    dx = mu0 [M F + kT div M] dt + sqrt(2 kT mu0) B dW,   B B^T = M,

mu0 = MOBILITY_SCALE (the single bead's mobility in the time unit), kT in the energy unit, M the
dimensionless mobility of the swimmer's Model (kernels/model.py; the wall's when it has one). The
projection of the mobility on the axis is not divergence-free, so the thermal drift kT div M is
needed for the Boltzmann distribution (Ermak and McCammon 1978).

The scheme is the drift-implicit trapezoidal Euler-Maruyama method in the shape (x12, x23, x2) = U x:
the deterministic rates averaged over the step's start and end (THETA = 1/2; the end by Newton on
(x12, x23) with the model's Jacobian, as the engine's implicit methods), the thermal drift and the
noise at its start (Ito). Weak order 1 in dt, the deterministic part of second order (without
noise the step converges as dt^2, where implicit Euler's error near the collapses' saddle-node
bifurcations shrank erratically, docs/pages/explanation/laboratory.md). One evaluation of the
model per Newton iterate: a step starts from the previous step's last evaluation (its last Newton
iterate's), the rates moved along the last correction (exact to the correction's square), the
Jacobian, mobility and divergence taken there (off by the last correction, at most about 1e-7 of
the state). A step that leaves the FENE domain or whose Newton iteration fails is taken again as
2, 4, ... substeps whose Wiener increments are those of the same Brownian path, refined by its
Brownian bridge (Levy's construction), so the path never depends on how finely it was resolved;
so is a step whose deterministic motion would exceed run.motion of the shape (when above 0: steps
refined where the swimmer moves fast, at its collapses; Gaines and Lyons 1997 for step control on
the Brownian tree), taken at once at the depth its start's motion asks for.

Random numbers are counter-based: each pair of normals is a hash of (seed, the swimmer's stream,
step, pair of beads, bridge node) (SplitMix64's finaliser) turned into two float64 normals by
Marsaglia's polar method (exact, without a trigonometric function; beads 0 and 1 share a pair, bead
2 has its own), so a swimmer's path never depends on threads, chunks or cluster workers. The stream
is the swimmer's index in the run unless the host gives others (the same stream for the copies of
one member under several candidate fields: common random numbers).
"""

import warp as wp

from .field import FieldTable, find_piece, find_piece_near, piece_value
from .integrator import LEFT_DOMAIN, NEWTON_FAILURE, NONFINITE, NOT_POSITIVE, OK, Controls
from .runs import CUDA_REGISTERS
from .model import MOBILITY_SCALE, Model, bead_positions, in_domain, rate_jacobian_mobility, start_state
from .structs import Designs, LangevinOut, LangevinRun, load_model

# one thread per swimmer, within the run kernels' register cap (kernels/runs.py; SWARM_CUDA_MAX_REGISTERS overrides it)
wp.set_module_options({"enable_backward": False, "default_grid_stride": False, "cuda_max_registers": CUDA_REGISTERS})

f64 = wp.float64
u64 = wp.uint64

THETA = wp.constant(f64(0.5))  # the implicit share of the deterministic rates (1/2: the trapezoidal rule)
MAX_DEPTH = wp.constant(12)  # a step refined at most into 2^12 substeps
MIN_NEWTON = wp.constant(20)  # full Newton iterations a step may take at least (damped ones near the FENE edge)
TOO_FAST = wp.constant(-1)  # a substep not taken: it would move the shape more than run.motion (never a status)


@wp.func
def mix(z: u64) -> u64:
    """SplitMix64's finaliser: a bijection of 64-bit words that scatters every input bit."""
    z = (z ^ (z >> u64(30))) * u64(0xBF58476D1CE4E5B9)
    z = (z ^ (z >> u64(27))) * u64(0x94D049BB133111EB)
    return z ^ (z >> u64(31))


@wp.func
def uniform(key: u64, counter: u64) -> f64:
    """A float64 in (0, 1) from the 53 high bits of the hash of (key, counter)."""
    z = mix(key + counter * u64(0x9E3779B97F4A7C15))
    return (f64(z >> u64(11)) + f64(0.5)) * f64(1.1102230246251565e-16)


@wp.func
def normal_pair(key: u64, counter: u64) -> wp.vec2d:
    """Two independent standard normal numbers by Marsaglia's polar method: a point (u, v) uniform
    on the square (-1, 1)^2 from the counters 2 counter and 2 counter + 1, drawn again with the key
    of the next attempt (a hash of the key and the attempt) until it lies inside the unit disc
    (probability pi / 4 each time), then (u, v) sqrt(-2 ln s / s), s = u^2 + v^2. Every attempt of
    every counter reads its own numbers."""
    k = key
    attempt = u64(0)
    while True:
        u = f64(2.0) * uniform(k, counter * u64(2)) - f64(1.0)
        v = f64(2.0) * uniform(k, counter * u64(2) + u64(1)) - f64(1.0)
        s = u * u + v * v
        if s < f64(1.0) and s > f64(0.0):
            return wp.vec2d(u, v) * wp.sqrt(f64(-2.0) * wp.log(s) / s)
        attempt = attempt + u64(1)
        k = mix(key ^ (attempt * u64(0xD6E8FEB86659FD93)))
    return wp.vec2d()


@wp.func
def swimmer_key(seed: u64, swimmer: u64) -> u64:
    return mix(mix(seed) ^ (swimmer * u64(0xD1B54A32D192ED03)))


@wp.func
def pair_counter(step: int, pair: int, level: int, node: int) -> u64:
    """The counter of one pair of normals: beads 0 and 1 share pair 0, bead 2 has pair 1."""
    return ((u64(step) * u64(2) + u64(pair)) * u64(MAX_DEPTH + 1) + u64(level)) * u64(1 << 13) + u64(node)


@wp.func
def node_normal(key: u64, step: int, bead: int, level: int, node: int) -> f64:
    """The normal of one node of one bead's Brownian path in one step: level 0 is the step's
    whole increment, level l >= 1 node k the bridge displacement at the midpoint of the k-th
    interval of 2^(l-1) (beads 0 and 1 the two numbers of one pair, bead 2 the first of its own)."""
    return normal_pair(key, pair_counter(step, bead / 2, level, node))[bead % 2]


@wp.func
def increments(key: u64, step: int) -> wp.vec3d:
    """The three beads' whole-step normals (node_normal at level 0) from two pairs."""
    p = normal_pair(key, pair_counter(step, 0, 0, 0))
    q = normal_pair(key, pair_counter(step, 1, 0, 0))
    return wp.vec3d(p[0], p[1], q[0])


@wp.func
def wiener3(key: u64, step: int, depth: int, k: int) -> wp.vec3d:
    """The three beads' W at the point k / 2^depth of the step (W(0) = 0, W(1) = the step's
    increments, unit variance per unit of the step), by descending the bridge from the whole step:
    at each level the midpoint of the interval holding k, from the node's pair of normals (beads 0
    and 1 its two numbers, bead 2 the first of its own pair)."""
    n = int(1) << depth
    if k == 0:
        return wp.vec3d()
    right = increments(key, step)
    if k == n:
        return right
    left = wp.vec3d()
    lo = int(0)
    span = n
    level = int(1)
    node = int(0)
    while span > 1:
        half = span / 2
        sd = wp.sqrt(f64(span) / (f64(4.0) * f64(n)))  # the bridge's spread at the interval's midpoint
        p = normal_pair(key, pair_counter(step, 0, level, node))
        q = normal_pair(key, pair_counter(step, 1, level, node))
        mid = wp.vec3d(f64(0.5) * (left[0] + right[0]) + sd * p[0], f64(0.5) * (left[1] + right[1]) + sd * p[1],
                       f64(0.5) * (left[2] + right[2]) + sd * q[0])
        if k == lo + half:
            return mid
        if k < lo + half:
            right = mid
            node = node * 2
        else:
            left = mid
            lo = lo + half
            node = node * 2 + 1
        span = half
        level = level + 1
    return left


@wp.func
def cholesky(M: wp.mat33d) -> wp.mat33d:
    """The lower triangular B with B B^T = M; a NaN on the diagonal where M is not positive definite."""
    L = wp.mat33d()
    L[0, 0] = wp.sqrt(M[0, 0])
    L[1, 0] = M[1, 0] / L[0, 0]
    L[2, 0] = M[2, 0] / L[0, 0]
    L[1, 1] = wp.sqrt(M[1, 1] - L[1, 0] * L[1, 0])
    L[2, 1] = (M[2, 1] - L[2, 0] * L[1, 0]) / L[1, 1]
    L[2, 2] = wp.sqrt(M[2, 2] - L[2, 0] * L[2, 0] - L[2, 1] * L[2, 1])
    return L


@wp.func
def to_shape(v: wp.vec3d) -> wp.vec3d:
    """Bead displacements -> (dx12, dx23, dx2)."""
    return wp.vec3d(v[1] - v[0], v[2] - v[1], v[1])


@wp.struct
class Start:
    """What a step needs at its start y, from one evaluation of the model: the rates r at the field
    h2 (= h^2), their derivative g in h^2 (the rates are affine in h^2), their Jacobian J (Newton's
    first iterate), the mobility M (the noise) and its divergence (the thermal drift); the field's
    piece at the start's time (where the next step's field is looked for first)."""

    r: wp.vec3d
    g: wp.vec3d
    J: wp.mat33d
    M: wp.mat33d
    div: wp.vec3d
    h2: f64
    piece: int


@wp.func
def start(r: wp.vec3d, g: wp.vec3d, J: wp.mat33d, M: wp.mat33d, div: wp.vec3d, h2: f64, piece: int) -> Start:
    e = Start()
    e.r = r
    e.g = g
    e.J = J
    e.M = M
    e.div = div
    e.h2 = h2
    e.piece = piece
    return e


@wp.func
def evaluate(y: wp.vec3d, h2: f64, piece: int, d: Model, order: int) -> Start:
    r, J, g, M, div = rate_jacobian_mobility(y[0], y[1], h2, d, order)
    return start(r, g, J, M, div, h2, piece)


@wp.func
def motion(y: wp.vec3d, e: Start, dt: f64) -> f64:
    """The deterministic motion of the shape over a step of dt from y, relative to it (Newton's scale)."""
    return dt * wp.max(wp.abs(e.r[0]), wp.abs(e.r[1])) / (f64(1.0) + wp.max(wp.abs(y[0]), wp.abs(y[1])))


@wp.func
def substep(y: wp.vec3d, e: Start, t1: f64, dt: f64, dW: wp.vec3d, f: FieldTable, fi: int, d: Model,
            run: LangevinRun, ctl: Controls, refine: bool):
    """One drift-implicit trapezoidal Euler-Maruyama step of size dt ending at t1 from y (its Start e),
    with the Wiener increments dW (bead axis): (new state, its Start, status). The new state's Start
    is the last Newton iterate's evaluation moved along the last correction (its rates exact to the
    correction's square; its mobility, divergence and Jacobian off by the correction, at most about
    1e-7 of the state). refine: a finer substep is still possible, so one whose deterministic motion
    exceeds run.motion (when above 0) is not taken (TOO_FAST)."""
    if refine and run.motion > f64(0.0) and motion(y, e, dt) > run.motion:
        return y, e, TOO_FAST
    B = cholesky(e.M)
    if not (wp.isfinite(B[0, 0]) and wp.isfinite(B[1, 1]) and wp.isfinite(B[2, 2])):
        return y, e, NOT_POSITIVE
    thermal = (dt * MOBILITY_SCALE * run.kT * run.drift) * e.div
    c = to_shape(thermal + wp.sqrt(f64(2.0) * run.kT * MOBILITY_SCALE) * (B * dW))
    p = find_piece_near(f, fi, t1, e.piece)
    h = piece_value(f, p, t1)
    h2 = h * h
    c = c + (dt * (f64(1.0) - THETA)) * e.r  # the start's rates (at its own field)
    a = dt * THETA
    # Newton's first iterate from the start: its rates at the end's field, its Jacobian at the start's own (the
    # first correction is then off by about dt |h2 - e.h2| |dJ/dh2|, which the next iterates remove)
    r = e.r + (h2 - e.h2) * e.g
    J = e.J
    g = e.g
    M = e.M
    div = e.div
    z = y  # inside the FENE domain; the step's solution is too (the springs' tension diverges at its edge)
    prev = f64(0.0)
    for it in range(wp.max(ctl.max_newton, MIN_NEWTON)):
        if it > 0:
            r, J, g, M, div = rate_jacobian_mobility(z[0], z[1], h2, d, ctl.order)
        G = wp.vec2d(z[0] - y[0] - a * r[0] - c[0], z[1] - y[1] - a * r[1] - c[1])
        A = wp.mat22d(f64(1.0) - a * J[0, 0], -a * J[0, 1], -a * J[1, 0], f64(1.0) - a * J[1, 1])
        dz = wp.inverse(A) * G
        lam = f64(1.0)  # damped where a full Newton step would leave the domain
        while not in_domain(z[0] - lam * dz[0], z[1] - lam * dz[1], d) and lam > f64(1e-3):
            lam = lam * f64(0.5)
        if not in_domain(z[0] - lam * dz[0], z[1] - lam * dz[1], d):
            return y, e, LEFT_DOMAIN
        z = wp.vec3d(z[0] - lam * dz[0], z[1] - lam * dz[1], z[2])
        norm = wp.max(wp.abs(dz[0]), wp.abs(dz[1])) / (f64(1.0) + wp.max(wp.abs(z[0]), wp.abs(z[1])))
        if not wp.isfinite(norm):
            return y, e, NEWTON_FAILURE
        eta = norm  # the remaining correction: the last one, or estimated from the contraction
        if it > 0 and norm < f64(0.5) * prev:
            eta = norm / (prev - norm) * norm  # theta / (1 - theta) * norm, theta = norm / prev
        if lam == f64(1.0) and eta <= run.tol:
            # the rates at the solution: the last rates moved along the last correction (exact to its square)
            rz = r - wp.vec3d(J[0, 0] * dz[0] + J[0, 1] * dz[1], J[1, 0] * dz[0] + J[1, 1] * dz[1],
                              J[2, 0] * dz[0] + J[2, 1] * dz[1])
            return wp.vec3d(z[0], z[1], y[2] + a * rz[2] + c[2]), start(rz, g, J, M, div, h2, p.j), OK
        prev = norm
    return y, e, NEWTON_FAILURE


@wp.func
def step(y: wp.vec3d, e: Start, t: f64, n: int, key: u64, f: FieldTable, fi: int, d: Model, run: LangevinRun,
         ctl: Controls):
    """Step n from t to t + run.dt from y (its Start e): in one piece, or refined into 2^depth substeps of the
    same Brownian path until every substep succeeds. (new state, its Start, status, substeps taken)."""
    depth = int(0)
    if run.motion > f64(0.0):  # as many halvings as the start's motion asks for
        u = motion(y, e, run.dt)
        while depth < MAX_DEPTH and u > run.motion:
            u = u * f64(0.5)
            depth = depth + 1
    taken = int(0)
    code = OK
    while depth <= MAX_DEPTH:
        m = int(1) << depth
        h = run.dt / f64(m)
        sd = wp.sqrt(run.dt)
        x = y
        ex = e
        code = OK
        k = int(0)
        w0 = wp.vec3d()  # W at the substep's start
        while k < m and code == OK:
            dW = wp.vec3d()
            if depth == 0:  # the whole step: its increments
                dW = sd * increments(key, n)
            else:
                w1 = wiener3(key, n, depth, k + 1)
                dW = sd * (w1 - w0)
                w0 = w1
            x, ex, code = substep(x, ex, t + h * f64(k + 1), h, dW, f, fi, d, run, ctl, depth < MAX_DEPTH)
            taken = taken + 1
            k = k + 1
        if code == OK:
            return x, ex, OK, taken
        depth = depth + 1
    return y, e, code, taken


@wp.kernel
def langevin_kernel(designs: Designs, field: FieldTable, ctl: Controls, run: LangevinRun, out: LangevinOut):
    i = wp.tid()
    d = load_model(designs, i)
    fi = run.field_index[i]
    p = find_piece(field, fi, run.t0)
    h = piece_value(field, p, run.t0)
    y = start_state(run.x0, i, run.collapsed, h, d)
    key = swimmer_key(run.seed, u64(run.stream[i]))
    status = OK
    if not in_domain(y[0], y[1], d):
        status = LEFT_DOMAIN
    e = Start()
    if status == OK:
        e = evaluate(y, h * h, p.j, d, ctl.order)
    taken = int(0)
    sample = int(0)
    n = int(0)
    while sample < out.x.shape[0]:
        while sample < out.x.shape[0] and n == run.sample_steps[sample]:
            xb = bead_positions(y)
            for c in range(3):
                out.x[sample, i, c] = xb[c]
            sample = sample + 1
        if sample >= out.x.shape[0] or status != OK:
            break
        y, e, status, sub = step(y, e, run.t0 + run.dt * f64(n), n, key, field, fi, d, run, ctl)
        taken = taken + sub
        n = n + 1
    while sample < out.x.shape[0]:  # after a failed step: no positions
        for c in range(3):
            out.x[sample, i, c] = f64(wp.nan)
        sample = sample + 1
    xb = bead_positions(y)
    if status == OK and not (wp.isfinite(xb[0]) and wp.isfinite(xb[1]) and wp.isfinite(xb[2])):
        status = NONFINITE
    for c in range(3):
        out.final_x[i, c] = xb[c]
    out.status[i] = status
    out.steps[i] = taken
