"""CasADi: the information a vehicle collects, as symbolic expressions with exact derivatives.

This is the only module that imports CasADi. The optimal-control baseline and the planner's
polish both build their nonlinear programs from these yields, so that the two optimise the
same regularised model: the rate's r -> 0 singularity is smoothed by evaluating it at
sqrt(r^2 + eps^2) (eps2 holds eps^2 per target).
"""

from __future__ import annotations

import casadi as ca
import numpy as np
from scipy import sparse

from .geometry import pass_radii
from .mission import Mission, Sensor
from .stop import Stop

__all__ = ["ca", "REGULARISATION", "regularisation", "sinc", "rate", "straight_information",
           "arc_information", "summed_yields", "StopCallback"]

# eps_j / min(k_j, pass radius_j): the smoothing of the rate's r -> 0 singularity. A pass at
# the pass radius then collects 1.5 eps^2/d^2 = 1.5e-4 less than the exact model says.
REGULARISATION = 1e-2

# Gauss-Legendre points per side of the closest point for the shannon rate along a straight
# leg (graded towards it; 8 a side are within 1e-3 of the exact integral).
GRADED_POINTS = 8
_GRADED_X, _GRADED_W = np.polynomial.legendre.leggauss(GRADED_POINTS)
_GRADED_POINTS, _GRADED_WEIGHTS = 0.5 * (_GRADED_X + 1.0), 0.5 * _GRADED_W


def regularisation(mission: Mission) -> np.ndarray:
    """eps_j in metres: REGULARISATION x min(k_j, pass radius_j) for the fleet's largest gain
    (k_j where no pass suffices)."""
    passes = pass_radii(mission, max(v.gain for v in mission.vehicles))
    k = mission.visibility
    return REGULARISATION * np.where(passes > 0, np.minimum(k, passes), k)


def sinc(x: ca.SX) -> ca.SX:
    """sin(x)/x, smooth through 0 (both branches are finite everywhere)."""
    small = ca.fabs(x) < 1e-4
    safe = ca.if_else(small, 1.0, x)
    return ca.if_else(small, 1.0 - x * x / 6.0, ca.sin(safe) / safe)


def rate(sensor: Sensor, px: ca.SX, py: ca.SX, targets: np.ndarray, k: np.ndarray,
         eps2: ca.SX) -> ca.SX:
    """The regularised rate (per unit bandwidth) at a point, about every target."""
    r2 = (px - ca.DM(targets[:, 0])) ** 2 + (py - ca.DM(targets[:, 1])) ** 2 + eps2
    value = ca.DM(k**4) / (r2 * r2)
    return ca.log1p(value) if sensor is Sensor.SHANNON else value


def straight_information(sensor: Sensor, x0: ca.SX, y0: ca.SX, dx: ca.SX, dy: ca.SX,
                         leg: ca.SX, targets: np.ndarray | ca.SX, k: np.ndarray | ca.SX,
                         eps2: ca.SX) -> ca.SX:
    """Integral of the regularised rate (per unit bandwidth, in metres flown) along the leg
    from (x0, y0) by (dx, dy), |(dx, dy)| = leg > 0, about every target.

    In s, the distance along the leg from the point closest to the target, the rate is a
    function of D^2 + s^2 (D^2 = d^2 + eps^2). low-snr: the closed form of k^4 / (D^2 +
    s^2)^2. shannon: Gauss-Legendre in phi, s = c tan(phi) with c^2 = D^2 + k^2, on each
    side of s = 0 with the points graded towards it (phi = t^2 on [0, phi_end]): the
    rate's support, of width ~ max(D, k), then gets the points whatever the leg's length
    (legs much longer than a poorly visible target's pass radius), and the logarithmic
    peak at s = 0 is resolved; 8 points a side are within 1e-3 of the exact integral.
    Targets and k are constants (arrays) or symbols (one target: `summed_yields`).
    """
    ux, uy = dx / leg, dy / leg
    rx, ry = x0 - _constant(targets[:, 0]), y0 - _constant(targets[:, 1])
    s0 = rx * ux + ry * uy
    s1 = s0 + leg
    dd = (rx * uy - ry * ux) ** 2 + eps2
    if sensor is Sensor.LOW_SNR:
        d = ca.sqrt(dd)

        def antiderivative(s: ca.SX) -> ca.SX:
            return s / (2 * dd * (dd + s * s)) + ca.atan(s / d) / (2 * dd * d)

        return _constant(k**4) * (antiderivative(s1) - antiderivative(s0))
    c = ca.sqrt(dd + _constant(k**2))
    phi0, phi1 = ca.atan(s0 / c), ca.atan(s1 / c)
    closest = ca.fmin(ca.fmax(0.0, phi0), phi1)
    total = 0
    for end, sign in ((phi1, 1.0), (phi0, -1.0)):
        span = end - closest
        for t, w in zip(_GRADED_POINTS, _GRADED_WEIGHTS, strict=True):
            tangent = ca.tan(closest + span * t * t)
            r2 = dd + c * c * tangent * tangent
            total = total + sign * w * 2 * t * span * c * (1 + tangent * tangent) * ca.log1p(
                _constant(k**4) / (r2 * r2))
    return total


def _constant(value: np.ndarray | ca.SX) -> ca.DM | ca.SX:
    """Arrays as CasADi constants; symbols as they are."""
    return ca.DM(value) if isinstance(value, np.ndarray) else value


def summed_yields(sensor: Sensor, ends: tuple[np.ndarray, sparse.csr_matrix],
                  targets: np.ndarray, weights: sparse.csr_matrix,
                  smoothing: float) -> ca.Function:
    """z -> the information about each target summed over leg-target pairs, with its
    Jacobian assembled from the pairs' gradients (a CasADi Function).

    Pair p is a straight leg whose ends (x0, y0, x1, y1) are the affine map ends[0][4p:4p+4]
    + ends[1][4p:4p+4] @ z of the variables, and one target (row p of `targets`: x, y, k,
    eps^2); `weights` (targets x pairs) sums the pairs' yields per target, each times its
    vehicle's gain. Legs are sqrt(dx^2 + dy^2 + smoothing^2) long.

    Why not CasADi's own derivatives: on a dense mission every target sees most legs, so the
    Jacobian is dense and AD needs a sweep per target through every pair (one expression of
    200 targets x 200 legs took minutes to build). Here the chain rule is written out: each
    pair's gradient in its 4 ends (one small function mapped over the pairs) scaled into the
    sparse ends map, then summed by `weights`."""
    pairs = len(targets)
    e, t = ca.SX.sym("e", 4), ca.SX.sym("t", 4)
    dx, dy = e[2] - e[0], e[3] - e[1]
    leg = ca.sqrt(dx * dx + dy * dy + smoothing**2)
    value = straight_information(sensor, e[0], e[1], dx, dy, leg, t[:2].T, t[2], t[3])
    pair = ca.Function("pair_yield", [e, t], [value]).map(pairs)
    gradient = ca.Function("pair_gradient", [e, t], [ca.gradient(value, e)]).map(pairs)
    offset, matrix = ends
    nz = matrix.shape[1]
    ends_map = _sparse_dm(matrix)

    def ends_at(variables: ca.MX) -> ca.MX:
        """The pairs' leg ends (4 x pairs) at these variables."""
        return ca.reshape(ca.DM(offset) + ca.mtimes(ends_map, variables), 4, pairs)

    z = ca.MX.sym("z", nz)
    table = ca.DM(targets.T)
    summed = ca.mtimes(_sparse_dm(weights), pair(ends_at(z), table).T)
    # d yields_j / dz_c = sum over the pairs p of j and their ends e that move with z_c of
    # weight_jp * M_(4p+e, c) * gradient_pe: the Jacobian's nonzeros are a constant sparse
    # matrix times the pairs' gradients.
    moving = sparse.coo_matrix(matrix)
    pair_of = moving.row // 4
    summing = sparse.csc_matrix(weights)  # one nonzero a column: the pair's target, gain
    target_of = summing.indices[summing.indptr[pair_of]]
    n = weights.shape[0]
    keys, place = np.unique(moving.col * n + target_of, return_inverse=True)
    assembly = sparse.csr_matrix((summing.data[summing.indptr[pair_of]] * moving.data,
                                  (place, moving.row)), shape=(len(keys), 4 * pairs))
    pattern = ca.Sparsity.triplet(n, nz, (keys % n).tolist(), (keys // n).tolist())
    jz, jout = ca.MX.sym("z", nz), ca.MX.sym("out", summed.shape[0])
    slopes = ca.vec(gradient(ends_at(jz), table))
    jacobian = ca.MX(pattern, ca.mtimes(_sparse_dm(assembly), slopes))
    custom = ca.Function("jac_yields", [jz, jout], [jacobian])
    return ca.Function("yields", [z], [summed], {"custom_jacobian": custom, "jac_penalty": 0})


def _sparse_dm(matrix: sparse.spmatrix) -> ca.DM:
    """A scipy sparse matrix as a CasADi sparse DM (same pattern)."""
    csc = sparse.csc_matrix(matrix)
    csc.sort_indices()
    pattern = ca.Sparsity(csc.shape[0], csc.shape[1], csc.indptr.tolist(), csc.indices.tolist())
    return ca.DM(pattern, csc.data.tolist())


def arc_information(sensor: Sensor, x0: ca.SX, y0: ca.SX, heading: ca.SX, turn: ca.SX,
                    leg: ca.SX, targets: np.ndarray, k: np.ndarray, eps2: ca.SX,
                    tau: np.ndarray, weights: np.ndarray) -> ca.SX:
    """Integral of the regularised rate along an arc of length `leg` turning by `turn` from
    `heading`, by Gauss-Legendre quadrature (nodes tau, weights on [0, 1])."""
    total = 0
    for t, w in zip(tau, weights, strict=True):
        chord = leg * t * sinc(turn * t / 2)
        px = x0 + chord * ca.cos(heading + turn * t / 2)
        py = y0 + chord * ca.sin(heading + turn * t / 2)
        total = total + w * rate(sensor, px, py, targets, k, eps2)
    return leg * total


class StopCallback(ca.Callback):
    """IPOPT's iteration callback (the `iteration_callback` option of an nlpsol of `nlp`):
    asks IPOPT to stop (User_Requested_Stop) once the `stop` it holds is out of time (its
    clock spent or its deadline passed), so that a time limit holds inside a solve, not only
    between solves. Holding no stop, it never asks."""

    def __init__(self, nlp: dict) -> None:
        ca.Callback.__init__(self)
        nx, ng, n_p = (nlp[name].numel() for name in ("x", "g", "p"))
        self.sizes = {"f": 1, "x": nx, "lam_x": nx, "g": ng, "lam_g": ng, "p": n_p,
                      "lam_p": n_p}
        self.stop: Stop | None = None
        self.construct("stop", {})

    def get_n_in(self) -> int:
        return ca.nlpsol_n_out()

    def get_n_out(self) -> int:
        return 1

    def get_name_in(self, i: int) -> str:
        return ca.nlpsol_out(i)

    def get_name_out(self, i: int) -> str:
        return "stop"

    def get_sparsity_in(self, i: int) -> ca.Sparsity:
        return ca.Sparsity.dense(self.sizes[ca.nlpsol_out(i)], 1)

    def eval(self, arg: list) -> list[int]:
        return [int(self.stop is not None and self.stop.out_of_time())]
