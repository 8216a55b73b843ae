"""The physically consistent estimate: a convex program (cvxpy, solved with Clarabel).

    minimize    |W (Y theta - tau)|^2 / m  +  lambda sum_b D(P_b, P_prior_b)
    subject to  P_b >= eps 1 (per body), armature >= 0, viscous >= 0, Coulomb >= 0

over the full theta (10 per body, then armature, viscous, Coulomb), with P_b the 4x4
pseudo-inertia of body b (gtc.control.adaptive.pseudo_inertia; the decision variables are
the P_b themselves, theta affine in them) and D the log-det (Bregman) divergence

    D(P, Q) = log det(Q P^-1) + tr(Q^-1 P) - 4    (Lee, Wensing and Park, T-RO 2020)

which is >= 0, 0 only at P = Q, and convex in P. The data term enters as its normal equations
(|W Y theta - W tau|^2 / m = |R theta - z|^2 + const with R^T R = (W Y)^T W Y / m), so the
program's size does not grow with the number of samples. W = diag(1 / sigma_j) per joint, sigma_j the residual
RMS of the ordinary least squares (weighted least squares; the joints' torques differ in
scale by 10x). The prior enters only through D: it decides what the data cannot (the
unidentifiable directions and the barely excited ones) and keeps each body physical.
lambda is chosen on held-out data (choose_lambda).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..control.adaptive import min_eigenvalues, nearest_physical, pseudo_inertia


class IdentificationError(RuntimeError):
    """The convex program did not solve."""


def _theta_of_P(cp, P):
    """The ten parameters of a pseudo-inertia P (4x4 cvxpy expression), as a list."""
    S = P[:3, :3]
    tr = S[0, 0] + S[1, 1] + S[2, 2]
    return [P[3, 3], P[0, 3], P[1, 3], P[2, 3], tr - S[0, 0], -S[0, 1], tr - S[1, 1], -S[0, 2], -S[1, 2], tr - S[2, 2]]


def physical_prior(theta_prior, N: int, eps: float) -> np.ndarray:
    """The prior's body parameters made physical where they are not (projection with
    eigenvalues >= max(eps, 1e-6)), the rest of theta unchanged."""
    theta = np.array(theta_prior, dtype=np.float64)
    body = theta[: 10 * N]
    if np.any(min_eigenvalues(body) <= eps):
        theta[: 10 * N] = nearest_physical(body, max(10 * eps, 1e-6))
    return theta


@dataclass(frozen=True)
class Gram:
    """The data term as normal equations: G = (W Y)^T W Y, b = (W Y)^T W tau, m rows."""

    G: np.ndarray  # (p, p)
    b: np.ndarray  # (p,)
    m: int

    def __add__(self, other: "Gram") -> "Gram":
        return Gram(self.G + other.G, self.b + other.b, self.m + other.m)

    def factor(self):
        """(R, z) with |R theta - z|^2 = (theta^T G theta - 2 b^T theta) / m + const."""
        s, V = np.linalg.eigh(self.G / self.m)
        keep = s > 1e-13 * max(s[-1], 1e-300)
        r = np.sqrt(np.where(keep, s, 0.0))
        R = r[:, None] * V.T
        z = np.where(keep, (V.T @ (self.b / self.m)) / np.where(keep, r, 1.0), 0.0)
        return R, z


def gram(Y, tau, weights) -> Gram:
    """The data term of rows Y (k nv, p), tau (k nv,) with per-joint weights (nv,)."""
    w = np.tile(weights, Y.shape[0] // weights.size)
    WY = Y * w[:, None]
    return Gram(WY.T @ WY, WY.T @ (w * tau), Y.shape[0])


class Program:
    """The convex program for one robot and prior, built once (cvxpy parameters R, z,
    lambda: disciplined parametrized, so each solve skips the canonicalization)."""

    def __init__(self, theta_prior, *, N: int, nv: int, armature: bool, friction: bool, eps: float = 1e-6):
        try:
            import cvxpy as cp
        except ImportError:
            raise ImportError("the consistent estimate needs cvxpy and clarabel: pip install 'gtc[identify]'") from None
        if "CLARABEL" not in cp.installed_solvers():
            raise ImportError("the consistent estimate needs the Clarabel solver: pip install 'gtc[identify]'")
        self._cp = cp
        self.N = N
        P0 = pseudo_inertia(theta_prior[: 10 * N])
        self.P = [cp.Variable((4, 4), symmetric=True) for _ in range(N)]
        n_extra = (nv if armature else 0) + (2 * nv if friction else 0)
        self.e = cp.Variable(n_extra) if n_extra else None
        parts = [cp.hstack(_theta_of_P(cp, Pb)) for Pb in self.P] + ([self.e] if self.e is not None else [])
        self.theta = cp.hstack(parts)
        p = 10 * N + n_extra
        self.R = cp.Parameter((p, p))
        self.z = cp.Parameter(p)
        self.lam = cp.Parameter(nonneg=True)
        fit = cp.sum_squares(self.R @ self.theta - self.z)
        div = sum(cp.trace(np.linalg.inv(P0[b]) @ self.P[b]) - cp.log_det(self.P[b]) for b in range(N))
        cons = [Pb >> eps * np.eye(4) for Pb in self.P]
        if self.e is not None:
            cons.append(self.e >= 0)
        self.problem = cp.Problem(cp.Minimize(fit + self.lam * div), cons)

    def solve(self, data: Gram, lam: float) -> np.ndarray:
        """The consistent estimate theta (p,) for the data and one lambda."""
        cp = self._cp
        self.R.value, self.z.value = data.factor()
        self.lam.value = float(lam)
        try:
            self.problem.solve(solver=cp.CLARABEL)
        except cp.error.SolverError as err:
            raise IdentificationError(f"the consistent estimate did not solve (lambda = {lam:g}): {err}") from None
        if self.problem.status not in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE) or self.theta.value is None:
            raise IdentificationError(f"the consistent estimate did not solve (lambda = {lam:g}): "
                                      f"status {self.problem.status}")
        out = np.asarray(self.theta.value, dtype=np.float64)
        # the solver's tolerance can leave an extra a hair below 0
        out[10 * self.N:] = np.maximum(out[10 * self.N:], 0.0)
        return out


LAMBDAS = tuple(10.0 ** k for k in range(-7, 3))  # the grid choose_lambda tries


def choose_lambda(program: Program, Y, tau, weights, nv: int, *, lambdas=LAMBDAS, folds: int = 4):
    """lambda from the grid with the best held-out torque RMS: the samples in `folds`
    contiguous blocks, each held out in turn (fit on the others, predict it); returns
    (lambda, {lambda: held-out RMS [Nm]} (inf where the solver failed), the data's Gram)."""
    T = Y.shape[0] // nv
    block = np.repeat(np.arange(T) * folds // T, nv)
    parts = [gram(Y[block == f], tau[block == f], weights) for f in range(folds)]
    total = sum(parts[1:], parts[0])
    scores, failed = {}, []
    for lam in lambdas:
        se = 0.0
        try:
            for f in range(folds):
                train = Gram(total.G - parts[f].G, total.b - parts[f].b, total.m - parts[f].m)
                th = program.solve(train, lam)
                r = Y[block == f] @ th - tau[block == f]
                se += float(r @ r)
        except IdentificationError as e:  # this lambda is out of the race (its score: inf), the others stand
            failed.append(str(e))
            se = np.inf
        scores[float(lam)] = float(np.sqrt(se / Y.shape[0]))
    if len(failed) == len(scores):
        raise IdentificationError("the consistent estimate did not solve for any lambda of the grid: " + failed[-1])
    best = min(scores, key=scores.get)
    return best, scores, total
