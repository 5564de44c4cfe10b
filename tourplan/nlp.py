"""CasADi: the information a vehicle collects, as symbolic expressions with exact derivatives.

This is the only module that imports CasADi. The optimal-control baseline and the planner's
polish both build their nonlinear programs from these yields, so that the two optimise the
same regularised model: the rate's r -> 0 singularity is smoothed by evaluating it at
sqrt(r^2 + eps^2) (eps2 holds eps^2 per target). The polish's sums over leg-target pairs are
evaluated by compiled code with the same formulas (`tourplan.pair_yields`), called back.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
from scipy import sparse

from .geometry import pass_radii
from .mission import Mission, Sensor
from .pair_yields import GRADED_NODES, GRADED_WEIGHTS, pair_yields
from .stop import Stop

__all__ = ["ca", "REGULARISATION", "regularisation", "sinc", "rate", "straight_information",
           "arc_information", "summed_yields", "StopCallback"]

# eps_j / min(k_j, pass radius_j): the smoothing of the rate's r -> 0 singularity. A pass at
# the pass radius then collects 1.5 eps^2/d^2 = 1.5e-4 less than the exact model says.
REGULARISATION = 1e-2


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
        for t, w in zip(GRADED_NODES, GRADED_WEIGHTS, strict=True):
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
    Jacobian (a CasADi Function, evaluated by the compiled `tourplan.pair_yields`).

    Pair p is a straight leg whose ends (x0, y0, x1, y1) are the affine map ends[0][4p:4p+4]
    + ends[1][4p:4p+4] @ z of the variables, and one target (row p of `targets`: x, y, k,
    eps^2); `weights` (targets x pairs) sums the pairs' yields per target, each times its
    vehicle's gain. Legs are sqrt(dx^2 + dy^2 + smoothing^2) long.

    Why not CasADi's own derivatives: on a dense mission every target sees most legs, so the
    Jacobian is dense and AD needs a sweep per target through every pair (one expression of
    200 targets x 200 legs took minutes to build). Here the chain rule is written out: each
    pair's gradient in its 4 ends scaled into the sparse ends map, then summed by `weights`:
    the Jacobian's nonzeros are a constant sparse matrix times the pairs' gradients.

    The Function is a Python callback: CasADi's expressions built from it do not keep it
    alive, so the caller holds it for as long as they are evaluated."""
    return _SummedYields(sensor, ends, targets, weights, smoothing)


class _SummedYields(ca.Callback):
    """summed_yields' Function: the pairs' yields and gradients from one compiled call per
    point (kept for the Jacobian at the same point, which IPOPT asks for next)."""

    def __init__(self, sensor: Sensor, ends: tuple[np.ndarray, sparse.csr_matrix],
                 targets: np.ndarray, weights: sparse.csr_matrix, smoothing: float) -> None:
        ca.Callback.__init__(self)
        self.sensor, self.smoothing = sensor, smoothing
        self.offset, self.ends_map = ends[0], sparse.csr_matrix(ends[1])
        self.table = np.ascontiguousarray(np.asarray(targets, dtype=float).T)
        self.weights = sparse.csr_matrix(weights)
        self.nz, self.n = self.ends_map.shape[1], self.weights.shape[0]
        # d yields_j / dz_c = sum over the pairs p of j and their ends e that move with z_c
        # of weight_jp * M_(4p+e, c) * gradient_pe.
        moving = sparse.coo_matrix(self.ends_map)
        pair_of = moving.row // 4
        summing = sparse.csc_matrix(self.weights)  # one nonzero a column: its target, gain
        target_of = summing.indices[summing.indptr[pair_of]]
        keys, place = np.unique(moving.col * self.n + target_of, return_inverse=True)
        self.assembly = sparse.csr_matrix(
            (summing.data[summing.indptr[pair_of]] * moving.data, (place, moving.row)),
            shape=(len(keys), moving.shape[0]))
        self.pattern = ca.Sparsity.triplet(self.n, self.nz, (keys % self.n).tolist(),
                                           (keys // self.n).tolist())
        self._at: np.ndarray | None = None
        self._pairs: tuple[np.ndarray, np.ndarray] = (np.zeros(0), np.zeros((4, 0)))
        self.construct("yields", {})

    def pairs_at(self, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The pairs' yields and their gradients in their ends (4 x pairs) at z."""
        if self._at is None or not np.array_equal(z, self._at):
            ends = (self.offset + self.ends_map @ z).reshape(-1, 4).T
            self._pairs = pair_yields(self.sensor, ends, self.table, self.smoothing)
            self._at = z.copy()
        return self._pairs

    def get_n_in(self) -> int:
        return 1

    def get_n_out(self) -> int:
        return 1

    def get_sparsity_in(self, i: int) -> ca.Sparsity:
        return ca.Sparsity.dense(self.nz, 1)

    def get_sparsity_out(self, i: int) -> ca.Sparsity:
        return ca.Sparsity.dense(self.n, 1)

    def has_eval_buffer(self) -> bool:
        return True  # arguments and results as buffers: no copies through SWIG

    def eval_buffer(self, arg: list, res: list) -> int:
        values, _ = self.pairs_at(np.frombuffer(arg[0], dtype=float))
        np.frombuffer(res[0], dtype=float)[:] = self.weights @ values
        return 0

    def has_jacobian(self) -> bool:
        return True

    def get_jacobian(self, name: str, inames: list, onames: list, opts: dict) -> ca.Function:
        self._jacobian = _YieldsJacobian(name, self, opts)  # kept alive with its owner
        return self._jacobian


class _YieldsJacobian(ca.Callback):
    """The Jacobian of a _SummedYields (inputs: z and the nominal yields, unused)."""

    def __init__(self, name: str, owner: _SummedYields, opts: dict) -> None:
        ca.Callback.__init__(self)
        self.owner = owner
        self.construct(name, opts)

    def get_n_in(self) -> int:
        return 2

    def get_n_out(self) -> int:
        return 1

    def get_sparsity_in(self, i: int) -> ca.Sparsity:
        return ca.Sparsity.dense(self.owner.nz if i == 0 else self.owner.n, 1)

    def get_sparsity_out(self, i: int) -> ca.Sparsity:
        return self.owner.pattern

    def has_eval_buffer(self) -> bool:
        return True

    def eval_buffer(self, arg: list, res: list) -> int:
        _, gradients = self.owner.pairs_at(np.frombuffer(arg[0], dtype=float))
        np.frombuffer(res[0], dtype=float)[:] = self.owner.assembly @ gradients.ravel(order="F")
        return 0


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
