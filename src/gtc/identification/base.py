"""Base parameters, ordinary least squares with standard errors, and the excitation check.

The base parameters are the identifiable combinations of theta: a QR decomposition with
column pivoting of the stacked regressor of random samples (q uniform in the limits, qd and
qdd standard normal) splits the columns into r independent ones (the first r pivots) and
dependent ones, Y_d = Y_i B with B = R11^-1 R12, so that

    Y theta = Y_i theta_base,   theta_base = theta_i + B theta_d   (r,)

for every sample of the robot (the relation is a property of the model, not of the data).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..control.adaptive import parameter_names
from ..models.robot import Robot
from .regressor import stacked_regressor


class ExcitationError(ValueError):
    """The data do not excite some base parameters; `.unexcited` names them."""

    def __init__(self, message: str, unexcited: list):
        super().__init__(message)
        self.unexcited = unexcited


@dataclass(frozen=True)
class BaseParameters:
    """The identifiable combinations of theta (module docstring)."""

    independent: np.ndarray  # (r,) indices into theta of the independent columns
    dependent: np.ndarray  # (p - r,) indices of the others
    B: np.ndarray  # (r, p - r): theta_base = theta[independent] + B @ theta[dependent]
    names: tuple  # (p,) the labels of theta
    armature: bool
    friction: bool
    coulomb_velocity: float

    @property
    def rank(self) -> int:
        return int(self.independent.size)

    def project(self, theta) -> np.ndarray:
        """theta (p,) -> theta_base (r,)."""
        theta = np.asarray(theta, dtype=np.float64)
        return theta[self.independent] + self.B @ theta[self.dependent]

    def regressor(self, Y) -> np.ndarray:
        """The base columns of a stacked regressor (T nv, p) -> (T nv, r)."""
        return np.asarray(Y)[:, self.independent]

    def full(self, theta_base, prior) -> np.ndarray:
        """A full theta (p,) with these base parameters: the dependent parameters at the
        prior's values, the independent ones solved for."""
        prior = np.asarray(prior, dtype=np.float64)
        out = prior.copy()
        out[self.independent] = np.asarray(theta_base, dtype=np.float64) - self.B @ prior[self.dependent]
        return out

    def labels(self, max_terms: int = 4) -> list:
        """A readable name per base parameter: its independent parameter plus the
        dependent ones it absorbs (largest coefficients first)."""
        out = []
        for k, i in enumerate(self.independent):
            terms = [(c, self.names[self.dependent[j]]) for j, c in enumerate(self.B[k]) if abs(c) > 1e-9]
            terms.sort(key=lambda x: -abs(x[0]))
            label = self.names[i] + "".join(f" {'+' if c > 0 else '-'} {abs(c):.3g} {n}" for c, n in terms[:max_terms])
            out.append(label + (f" (+{len(terms) - max_terms} more)" if len(terms) > max_terms else ""))
        return out


def base_parameters(robot: Robot, *, armature: bool = True, friction: bool = True, coulomb_velocity: float = 0.01,
                    samples: int = 200, seed: int = 0, rtol: float = 1e-9) -> BaseParameters:
    """The base parameters of a robot (module docstring): from `samples` random samples,
    columns whose pivoted R diagonal is below rtol |R_00| are dependent."""
    from scipy.linalg import qr, solve_triangular

    rng = np.random.default_rng(seed)
    n = robot.nv
    q = np.array([robot.random_configuration(rng) for _ in range(samples)])
    qd, qdd = rng.standard_normal((2, samples, n))
    Y = stacked_regressor(robot, q, qd, qdd, armature=armature, friction=friction, coulomb_velocity=coulomb_velocity)
    _, R, piv = qr(Y, mode="economic", pivoting=True)
    d = np.abs(np.diag(R))
    r = int(np.sum(d > rtol * d[0]))
    B = solve_triangular(R[:r, :r], R[:r, r:])
    B[np.abs(B) < 1e-10] = 0.0  # exact structural zeros, not rounding
    names = parameter_names(robot, friction=friction)
    if not armature:
        names = [x for x in names if not x.startswith("armature[")]
    return BaseParameters(piv[:r].copy(), piv[r:].copy(), B, tuple(names), bool(armature),
                          bool(friction), float(coulomb_velocity))


@dataclass(frozen=True)
class LeastSquares:
    """The ordinary least-squares estimate of the base parameters."""

    theta_base: np.ndarray  # (r,)
    std_error: np.ndarray  # (r,) sqrt(diag(sigma^2 (Y^T Y)^-1))
    sigma: float  # the residual's standard deviation [Nm]
    residual_rms_per_joint: np.ndarray  # (nv,) [Nm]
    condition: float  # cond(Y_base) of the data
    labels: list  # (r,)
    unexcited: list  # base parameters the data do not see (empty when all are excited)

    def table(self) -> str:
        rows = [f"{'base parameter':<60} {'estimate':>13} {'std error':>11}"]
        for name, v, s in zip(self.labels, self.theta_base, self.std_error):
            rows.append(f"{name[:60]:<60} {v:13.6g} {s:11.3g}")
        return "\n".join(rows)


def unexcited_directions(Yb, labels, rcond: float = 1e-7) -> list:
    """The base parameters the data Yb (m, r) (or its R factor) do not excite: for each right singular
    vector with a singular value below rcond * the largest, the labels of its main
    components (|v_k| >= 0.3 max |v|), joined by ' / '."""
    s, V = np.linalg.svd(Yb, full_matrices=False)[1:]
    out = []
    for k in np.flatnonzero(s < rcond * s[0]):
        v = np.abs(V[k])
        out.append(" / ".join(labels[i] for i in np.flatnonzero(v >= 0.3 * v.max())))
    return out


def least_squares(Y, tau, base: BaseParameters, *, rcond: float = 1e-7, allow_unexcited: bool = False) -> LeastSquares:
    """OLS of tau (T nv,) [Nm] on the base columns of Y (T nv, p), with standard errors
    sigma^2 (Y_b^T Y_b)^-1 from the residual (sigma^2 = |r|^2 / (m - r)).

    Data that do not excite every base parameter (a singular value of Y_b below rcond
    times the largest) raise ExcitationError naming the parameters they cannot see;
    allow_unexcited=True returns the minimum-norm estimate with them listed in
    `unexcited` (and infinite standard errors)."""
    Y = np.asarray(Y, dtype=np.float64)
    tau = np.asarray(tau, dtype=np.float64).reshape(-1)
    if tau.shape[0] != Y.shape[0]:
        raise ValueError(f"tau: expected {Y.shape[0]} values (one per regressor row), got {tau.shape[0]}")
    Yb = base.regressor(Y)
    m, r = Yb.shape
    labels = base.labels()
    if m <= r:
        raise ValueError(f"tau: expected more rows than the {r} base parameters, got {m} (a longer run is needed)")
    # one QR of Y_b: its R has Y_b's singular values, the solve and (Y_b^T Y_b)^-1 = R^-1 R^-T
    Q, R = np.linalg.qr(Yb, mode="reduced")
    unexcited = unexcited_directions(R, labels, rcond)
    if unexcited and not allow_unexcited:
        shown = "; ".join(unexcited[:6]) + (f"; ... ({len(unexcited) - 6} more in ExcitationError.unexcited)"
                                             if len(unexcited) > 6 else "")
        raise ExcitationError(
            f"the data do not excite {len(unexcited)} of the {r} base parameter direction(s): {shown} "
            "(excite more joints, or pass allow_unexcited=True)", unexcited)
    sv = np.linalg.svd(R, compute_uv=False)
    if unexcited:
        theta = np.linalg.lstsq(R, Q.T @ tau, rcond=rcond)[0]  # the minimum-norm estimate
    else:
        from scipy.linalg import solve_triangular

        theta = solve_triangular(R, Q.T @ tau)
    res = tau - Yb @ theta
    sigma2 = float(res @ res) / (m - r)
    if unexcited:
        se = np.full(r, np.inf)
    else:
        Rinv = solve_triangular(R, np.eye(r))
        se = np.sqrt(np.sum(Rinv ** 2, axis=1) * sigma2)
    n = sum(1 for x in base.names if x.endswith(".m"))  # one body per joint
    rms_j = np.sqrt(np.mean(res.reshape(-1, n) ** 2, axis=0))
    return LeastSquares(theta, se, float(np.sqrt(sigma2)), rms_j, float(sv[0] / sv[-1]) if sv[-1] > 0 else np.inf,
                        labels, unexcited)

