"""The adaptive GTC: the GTC law (12) with parameter adaptation (the paper's
Sec. 5 and its refs. [5, 6]).

    ctrl = gtc.AdaptiveGTC(robot, K=100 * H, Omega=30.0, H=H, Gamma=1e-3)            # gradient law
    ctrl = gtc.AdaptiveGTC(robot, K=..., Omega=..., H=..., law="natural", gamma=100.0,
                           bodies=["lwr_link_7"], theta0=nearest_physical(robot.inertial_parameters()))
    ctrl = gtc.AdaptiveSlotineLi(robot, Omega=30.0, H=H, Gamma=1e-3)                  # K = 0
    tau = ctrl.torque(q, qd, q_des, qd_des, qdd_des)     # then one adaptation step over dt
    ctrl.parameters, ctrl.parameter_names                # theta_hat, (p,)

The law: tau = Y(q, qd, qd_ref, qdd_ref) theta_hat - K q_err - H s, with Y the
passivity regressor (Y theta = M qdd_ref + C(q, qd) qd_ref + g, Robot.passivity_regressor)
and theta = (10 parameters per body, armature (nv), [viscous (nv), Coulomb (nv)]).
On the plant (1) with true theta, dV_GTC/dt = s^T Y theta_tilde - s^T H s - q_err^T K Omega q_err,
and the two laws cancel the first term with a parameter term in V:

    law="gradient"  d/dt theta_hat = -Gamma Y^T s     (Slotine-Li; with K the adaptive GTC)
                    V = V_GTC + 1/2 theta_tilde^T Gamma^-1 theta_tilde
    law="natural"   d/dt P_hat = -(1/gamma) P_hat G P_hat per body (Lee, Kwon and Park 2018),
                    P = [[tr(I)/2 1 - I, m c], [m c^T, m]] the pseudo-inertia, <G, dP> = (Y^T s)^T dpi
                    V = V_GTC + sum_b gamma_b D(P_b || P_hat_b),
                    D(P || Q) = log det(Q P^-1) + tr(Q^-1 P) - 4

both with dV/dt = -s^T H s - q_err^T K Omega q_err. The gradient law steps by
explicit Euler; the natural law by the exponential map, which keeps every
pseudo-inertia positive definite (physically consistent) for any gain and step.
A natural-law step whose result rounding would put on the cone's boundary (a
gain 1/gamma far too large for dt) is not taken: frozen_steps counts them,
simulate warns (AdaptationWarning) and Result.metrics["adapting"] is False when
the estimate never moved.

Options: bodies (names of links, or indices; None: every body; [] none) and,
for the gradient law, parameters ("mass", "first_moment", "inertia") choose what
adapts; armature=True adapts the armature too; friction=(viscous, coulomb) (or a
gtc.Friction) adds friction columns at the reference velocity with this initial
estimate (they adapt); a choice that adapts nothing is refused (that controller
is gtc.GTC). lower/upper bound the gradient law's estimates (a box projection:
diagonal Gamma only); dead_zone [rad/s] stops the Y^T s term while ||s|| <=
dead_zone; sigma [1/s] leaks the estimate back toward theta0, stepped by its
exact flow theta_hat - theta0 -> exp(-sigma dt) (theta_hat - theta0), which
cannot overshoot for any sigma dt (explicit Euler would multiply it by
1 - sigma dt). Every refusal is a ValueError that names the parameter.
Controllers pickle and deep-copy (with their current estimate).
"""

from __future__ import annotations

from typing import Optional, Sequence

import numpy as np

from .. import _checks, _core
from ..models.robot import Robot
from .joint import InertiaScaled, _damping, _diagonal, _JointGains

LAWS = ("gradient", "natural")
BODY_PARAMETERS = ("m", "mc_x", "mc_y", "mc_z", "I_xx", "I_xy", "I_yy", "I_xz", "I_yz", "I_zz")
# the groups `parameters` may name, as offsets into a body's ten
PARAMETER_GROUPS = {"mass": (0,), "first_moment": (1, 2, 3), "inertia": (4, 5, 6, 7, 8, 9)}


def body_names(robot: Robot) -> list[str]:
    """The name of each body (the link its joint moves), (N,)."""
    return [links[0] for links in _core.body_links(robot._core)]


def parameter_names(robot: Robot, friction: bool = False) -> list[str]:
    """Labels of theta: 'link.m', 'link.mc_x', ..., 'armature[joint]', then
    'viscous[joint]' and 'coulomb[joint]' with friction."""
    names = [f"{b}.{p}" for b in body_names(robot) for p in BODY_PARAMETERS]
    names += [f"armature[{j}]" for j in robot.joint_names]
    if friction:
        names += [f"viscous[{j}]" for j in robot.joint_names] + [f"coulomb[{j}]" for j in robot.joint_names]
    return names


def pseudo_inertia(pi) -> np.ndarray:
    """The 4x4 pseudo-inertia of each body: pi (..., 10 N) -> (..., N, 4, 4),
    P = [[Sigma, h], [h^T, m]], Sigma = tr(I)/2 1 - I, h = m c."""
    pi = np.asarray(pi, dtype=np.float64)
    if pi.shape[-1] % 10:
        raise ValueError(f"pi: expected 10 parameters per body in the last axis, got {pi.shape}")
    p = pi.reshape(pi.shape[:-1] + (-1, 10))
    m, h = p[..., 0], p[..., 1:4]
    xx, xy, yy, xz, yz, zz = (p[..., k] for k in range(4, 10))
    I = np.stack([np.stack([xx, xy, xz], -1), np.stack([xy, yy, yz], -1), np.stack([xz, yz, zz], -1)], -2)
    P = np.zeros(p.shape[:-1] + (4, 4))
    P[..., :3, :3] = 0.5 * np.trace(I, axis1=-2, axis2=-1)[..., None, None] * np.eye(3) - I
    P[..., :3, 3] = h
    P[..., 3, :3] = h
    P[..., 3, 3] = m
    return P


def min_eigenvalues(pi) -> np.ndarray:
    """The smallest eigenvalue of each body's pseudo-inertia, (..., 10 N) -> (..., N):
    > 0 exactly when the body is physically consistent."""
    return np.linalg.eigvalsh(pseudo_inertia(pi))[..., 0]


MAX_RADIUS_OF_GYRATION = _core.MAX_RADIUS_OF_GYRATION  # [m], nearest_physical's default max_radius


def nearest_physical(pi, min_eigenvalue: float = 1e-5, *, bodies: Optional[Sequence[int]] = None,
                     max_radius: float = MAX_RADIUS_OF_GYRATION) -> np.ndarray:
    """The nearest physically consistent parameters (10 N,) with the same masses and
    centres of mass: each body's second moment about its centre of mass gets its
    eigenvalues raised to at least min_eigenvalue [kg m^2] (a projection); bodies
    already above it are unchanged. E.g. the natural law's start from the
    identified LWR model, whose link tensors are not all physical.

    bodies: the indices of the bodies to project (e.g. those that adapt); the
    others keep their parameters; None: every body.
    The floor is a small correction: it spreads a body's mass at least
    r = sqrt(min_eigenvalue / m) [m] (RMS) from its centre of mass along every
    axis, and a body it would change with r > max_radius [m] (default 1 m, more
    than any arm link's) is refused (ValueError naming min_eigenvalue)."""
    pi = _checks.vector("pi", pi, np.size(pi))
    floor = _checks.number("min_eigenvalue", min_eigenvalue)
    radius = _checks.number("max_radius", max_radius)
    if bodies is None:
        return _core.nearest_physical(pi, floor, radius)
    if pi.size % 10 or not pi.size:
        raise ValueError(f"pi: expected 10 parameters per body, got {pi.size}")
    chosen = _body_indices(bodies, pi.size // 10)
    out = pi.copy()
    for b in chosen:
        try:
            out[10 * b:10 * b + 10] = _core.nearest_physical(pi[10 * b:10 * b + 10], floor, radius)
        except ValueError as e:  # the core numbers the one body it saw as body 0
            raise ValueError(str(e).replace("body 0", f"body {b}").replace("pi[0]", f"pi[{10 * b}]")) from None
    return out


def _body_indices(bodies, N: int, names=None) -> list:
    """Sorted unique body indices from a name, an index or a sequence of them;
    names: the links of each body (a name matches any link of its body), None:
    indices only. ValueError naming bodies otherwise."""
    if isinstance(bodies, (str, int, np.integer)) and not isinstance(bodies, (bool, np.bool_)):
        bodies = [bodies]
    what = "link names or body indices" if names is not None else "body indices"
    if isinstance(bodies, (bytes, dict, set)) or not hasattr(bodies, "__iter__"):
        raise ValueError(f"bodies: expected a list of {what}, got {_checks.show(bodies)}")
    chosen = []
    for k, b in enumerate(bodies):
        if isinstance(b, (int, np.integer)) and not isinstance(b, (bool, np.bool_)):
            if not 0 <= b < N:
                raise ValueError(f"bodies: expected body indices in [0, {N}), got {b}")
            chosen.append(int(b))
        elif isinstance(b, str) and names is not None:
            hit = [i for i, links in enumerate(names) if b in links]
            if not hit:
                known = ", ".join(repr(links[0]) for links in names)
                raise ValueError(f"bodies: no body named {b!r}; expected one of {known} (or a link merged into one)")
            chosen.append(hit[0])
        else:
            raise ValueError(f"bodies[{k}]: expected one of {what}, got {_checks.show(b)}")
    return sorted(set(chosen))


def _friction_values(friction, n: int):
    """(viscous (nv,), Coulomb (nv,), velocity scale [rad/s]) of a gtc.Friction or a pair."""
    if hasattr(friction, "viscous"):
        v, c, scale = friction.viscous, friction.coulomb, getattr(friction, "velocity_scale", 0.01)
    else:
        try:
            v, c = friction
        except (TypeError, ValueError):
            raise ValueError(f"friction: expected a gtc.Friction or (viscous, coulomb), got {friction!r}") from None
        scale = 0.01
    return (_checks.finite("friction.viscous", _diagonal("friction.viscous", v, n)),
            _checks.finite("friction.coulomb", _diagonal("friction.coulomb", c, n)), float(scale))


class AdaptiveGTC(_JointGains):
    """The GTC with parameter adaptation (see module docstring).

    robot: the model; its parameters are the default initial estimate.
    K [Nm/rad], Omega [1/s], H [Nms/rad]: the GTC gains as in gtc.GTC (H diagonal or full).
    law: "gradient" (Gamma: scalar, (p_a,) diagonal or (p_a, p_a) s.p.d. over the
        p_a adapted parameters) or "natural" (gamma > 0: scalar, or one per adapted
        body then per adapted scalar column).
    dt: the control period [s]; each torque() call is one adaptation step over dt.
    theta0: the initial estimate, (10 N,) (armature and friction then as given) or (p,).
    """

    _K_fixed: Optional[float] = None

    def __init__(self, robot: Robot, *, K, Omega, H, law: str = "gradient", Gamma=None, gamma=None,
                 dt: float = 1e-3, bodies: Optional[Sequence] = None, parameters: Optional[Sequence[str]] = None,
                 armature: bool = False, friction=None, theta0=None, lower=None, upper=None,
                 dead_zone: float = 0.0, sigma: float = 0.0, allow_uncertified: bool = False):
        if not isinstance(robot, Robot):
            raise ValueError(f"robot: expected a gtc.Robot, got {type(robot).__name__}")
        self._kwargs = dict(K=K, Omega=Omega, H=H, law=law, Gamma=Gamma, gamma=gamma, dt=dt, bodies=bodies,
                            parameters=parameters, armature=armature, friction=friction, theta0=theta0, lower=lower,
                            upper=upper, dead_zone=dead_zone, sigma=sigma, allow_uncertified=allow_uncertified)
        if not isinstance(law, str) or law not in LAWS:
            raise ValueError(f"law: expected one of {', '.join(map(repr, LAWS))}, got {_checks.show(law)}")
        for name, flag in (("armature", armature), ("allow_uncertified", allow_uncertified)):
            if not isinstance(flag, (bool, np.bool_)):
                raise ValueError(f"{name}: expected True or False, got {_checks.show(flag)}")
        dt, dead_zone, sigma = (_checks.number(k, v) for k, v in (("dt", dt), ("dead_zone", dead_zone), ("sigma", sigma)))
        n = robot.nv
        self._robot, self._law = robot, law
        self._K = _diagonal("K", K, n)
        self._Omega = _diagonal("Omega", Omega, n)
        if isinstance(H, InertiaScaled):
            raise ValueError("H: expected a scalar, (nv,) or (nv, nv), got InertiaScaled (H = alpha M(q) needs "
                             "the true M(q), which the adaptive law estimates)")
        self._H = H
        form, hd, hf, _, _, _ = _damping("H", H, n)

        # the columns: bodies, armature, [friction]
        N = len(_core.body_links(robot._core))
        self._friction = friction is not None
        if self._friction:
            fv, fc, coulomb_velocity = _friction_values(friction, n)
        else:
            coulomb_velocity = 0.01
        p = 10 * N + n + (2 * n if self._friction else 0)
        self._names = parameter_names(robot, self._friction)
        self._dt = float(dt)

        # the initial estimate
        base = robot.inertial_parameters(armature=True)
        if self._friction:
            base = np.concatenate([base, fv, fc])
        if theta0 is None:
            theta = base
        else:
            theta = _checks.real_array("theta0", theta0, f"({10 * N},) or ({p},) numbers")
            if theta.shape == (10 * N,):
                theta = np.concatenate([theta, base[10 * N:]])
            elif theta.shape != (p,):
                raise ValueError(f"theta0: expected shape ({10 * N},) (the bodies) or ({p},) (bodies, armature"
                                 f"{', friction' if self._friction else ''}), got {theta.shape}")

        # what adapts
        adapted = self._adapted(robot, N, bodies, parameters, armature, self._friction)
        self._adapted_idx = adapted
        pa = len(adapted)
        if pa == 0:
            # an adaptive law with nothing to adapt is the GTC with extra work: refused
            cause = "bodies" if bodies is not None and not len(self._chosen) else "parameters"
            raise ValueError(f"{cause}: {_checks.show(bodies if cause == 'bodies' else parameters)} adapts no body "
                             "parameter, and with armature=False and no friction nothing would adapt; name the "
                             "bodies to adapt (bodies=None: every body), set armature=True or give friction, "
                             "or use gtc.GTC for fixed parameters")
        Gamma_m, gamma_v = np.zeros((0, 0)), np.zeros(0)
        if law == "gradient":
            if gamma is not None:
                raise ValueError("gamma: the gradient law takes Gamma (d/dt theta_hat = -Gamma Y^T s), not gamma")
            if Gamma is None:
                raise ValueError("Gamma: required for the gradient law (a scalar, (p_a,) or (p_a, p_a))")
            Gamma_m = self._gamma_matrix(Gamma, pa)
        else:
            if Gamma is not None:
                raise ValueError("Gamma: the natural law takes gamma (d/dt P_hat = -(1/gamma) P_hat G P_hat), not Gamma")
            if gamma is None:
                raise ValueError("gamma: required for the natural law (a scalar or one per adapted block)")
            gamma_v = np.atleast_1d(_checks.real_array("gamma", gamma, "a scalar or one gain per adapted block"))
            if gamma_v.ndim != 1:
                raise ValueError(f"gamma: expected a scalar or a 1-D array, got shape {gamma_v.shape}")
            if parameters is not None:
                raise ValueError("parameters: the natural law adapts whole bodies (its estimate is a pseudo-inertia)")
        lo = np.zeros(0) if lower is None else self._bound("lower", lower, pa)
        hi = np.zeros(0) if upper is None else self._bound("upper", upper, pa)
        self._Gamma, self._gamma = Gamma_m, gamma_v
        try:
            self._core = _core.AdaptiveController(
                robot._core, self._K, self._Omega, form, hd, hf, LAWS.index(law), self._dt, self._friction,
                float(coulomb_velocity), adapted, Gamma_m, gamma_v, lo, hi, float(dead_zone), float(sigma), theta,
                bool(allow_uncertified),
            )
        except ValueError as e:
            raise ValueError(self._explain(str(e), robot)) from None

    # construction helpers --------------------------------------------------------

    def _adapted(self, robot, N, bodies, parameters, armature, friction) -> list:
        """Indices into theta: the chosen bodies' parameters, [armature], [friction]."""
        chosen = list(range(N)) if bodies is None else _body_indices(bodies, N, _core.body_links(robot._core))
        self._chosen = chosen
        if parameters is None:
            offsets = list(range(10))
        else:
            if isinstance(parameters, str):
                parameters = [parameters]
            if not hasattr(parameters, "__iter__"):
                raise ValueError(f"parameters: expected names among {', '.join(map(repr, PARAMETER_GROUPS))}, "
                                 f"got {_checks.show(parameters)}")
            offsets = []
            for g in parameters:
                if not isinstance(g, str) or g not in PARAMETER_GROUPS:
                    raise ValueError(f"parameters: expected names among {', '.join(map(repr, PARAMETER_GROUPS))}, got {g!r}")
                offsets += PARAMETER_GROUPS[g]
            offsets = sorted(set(offsets))
        adapted = [10 * b + k for b in chosen for k in offsets]
        n = robot.nv
        if armature:
            adapted += list(range(10 * N, 10 * N + n))
        if friction:
            adapted += list(range(10 * N + n, 10 * N + 3 * n))
        return adapted

    def _explain(self, message: str, robot: Robot) -> str:
        """The core's message with the body's name, and the way out of a non-physical start;
        a scalar column of theta0 with its label and where its value came from."""
        prefix = "theta0: body "
        if message.startswith(prefix):
            b = int(message[len(prefix):].split(" ", 1)[0])
            message = message.replace(f"body {b} ", f"body {b} ({body_names(robot)[b]!r}) ", 1)
            message += "; gtc.control.adaptive.nearest_physical(theta) is the nearest consistent estimate"
        elif message.startswith("theta0[") and "]" in message:
            head = message[len("theta0["):message.index("]")]
            if head.isdigit() and int(head) < len(self._names):
                i, N = int(head), len(body_names(robot))
                given = self._kwargs.get("theta0") is not None and np.size(self._kwargs["theta0"]) == len(self._names)
                source = ("theta0" if given or i < 10 * N else "the robot's armature" if i < 10 * N + robot.nv
                          else "friction, the initial estimate")
                message += f" (theta0[{i}] is {self._names[i]}, from {source})"
        return message

    @staticmethod
    def _gamma_matrix(Gamma, pa: int) -> np.ndarray:
        G = _checks.real_array("Gamma", Gamma, "a scalar, (p_a,) or (p_a, p_a) of numbers")
        if G.ndim > 2:
            raise ValueError(f"Gamma: expected a scalar, shape ({pa},) or ({pa}, {pa}) (p_a = {pa} adapted parameters), "
                             f"got {G.ndim} dimensions, shape {G.shape}")
        if G.ndim == 0:
            return np.eye(pa) * float(G)
        if G.ndim == 1:
            if G.shape != (pa,):
                raise ValueError(f"Gamma: expected a scalar, shape ({pa},) or ({pa}, {pa}) (p_a = {pa} adapted parameters), got {G.shape}")
            return np.diag(G)
        return np.ascontiguousarray(G)

    @staticmethod
    def _bound(name, b, pa) -> np.ndarray:
        a = _checks.real_array(name, b, f"a scalar or ({pa},) numbers")
        if a.ndim == 0:
            return np.full(pa, float(a))
        if a.shape != (pa,):
            raise ValueError(f"{name}: expected a scalar or shape ({pa},) (one per adapted parameter), got {a.shape}")
        return a

    def __reduce__(self):
        # the robot, the arguments as given and the current estimate (pickle, copy.deepcopy)
        return _rebuild_adaptive, (type(self), self._robot, self._kwargs, self.parameters)

    def replaced(self, **changes) -> "AdaptiveGTC":
        """A new controller (same class, fresh estimate) with some constructor
        arguments changed, e.g. ctrl.replaced(sigma=0.1)."""
        unknown = sorted(set(changes) - set(self._kwargs))
        if unknown:
            raise ValueError(f"{unknown[0]}: not an argument of {type(self).__name__}; expected one of {', '.join(self._kwargs)}")
        new = object.__new__(type(self))
        AdaptiveGTC.__init__(new, self._robot, **{**self._kwargs, **changes})
        return new

    @property
    def arguments(self) -> dict:
        """The constructor's arguments as given (robot aside)."""
        return dict(self._kwargs)

    # the law -----------------------------------------------------------------------

    def _states(self, q, qd, q_des, qd_des, qdd_des):
        n, v = self._robot.nv, _checks.vector
        return (v("q", q, n), v("qd", qd, n), v("q_des", q_des, n), v("qd_des", qd_des, n), v("qdd_des", qdd_des, n))

    def torque(self, q, qd, q_des, qd_des, qdd_des, *, out=None) -> np.ndarray:
        """The torque [Nm], (nv,), with the current estimate; then the estimate takes
        one step of the law over dt (so call it once per control tick).
        RuntimeError when the estimate has diverged (names the parameter)."""
        states = self._states(q, qd, q_des, qd_des, qdd_des)
        try:
            return self._core.torque(*states, out)
        except _core.NonFiniteResultError as e:
            raise _core.NonFiniteResultError(self._overflow(e)) from None
        except RuntimeError as e:
            raise RuntimeError(self._diverged("torque", e)) from None

    def parameter_rate(self, q, qd, q_des, qd_des, qdd_des) -> np.ndarray:
        """d/dt theta_hat of the continuous-time law at the current estimate, (p,);
        the estimate does not change."""
        states = self._states(q, qd, q_des, qd_des, qdd_des)
        try:
            return self._core.parameter_rate(*states)
        except _core.NonFiniteResultError as e:
            raise _core.NonFiniteResultError(self._overflow(e)) from None
        except RuntimeError as e:
            raise RuntimeError(self._diverged("parameter_rate", e)) from None

    def _overflow(self, error: Exception) -> str:
        """The core's overflow message with the estimate's largest entry (from theta0 or the adaptation)."""
        theta = self.parameters
        i = int(np.argmax(np.abs(theta)))
        return (f"{error}: the estimate's largest entry is theta_hat[{i}] ({self._names[i]}) = {theta[i]:g} "
                f"(theta0 = {self.initial_parameters[i]:g}): check the magnitudes of theta0, the gains and the state")

    def _diverged(self, call: str, error: Exception) -> str:
        """The core's error (its states are finite, so the estimate is not) with the
        first parameter that is not finite."""
        theta = self.parameters
        bad = np.flatnonzero(~np.isfinite(theta))
        if not bad.size:
            return str(error)
        i = int(bad[0])
        more = f" ({bad.size} parameters not finite)" if bad.size > 1 else ""
        return (f"{call}: the adaptive estimate diverged: theta_hat[{i}] ({self._names[i]}) = {theta[i]}{more}; "
                "reset() it (a smaller adaptation gain, bounds or sigma keep it finite)")

    @property
    def internals(self) -> dict:
        """q_err, qd_err, s, qd_ref, qdd_ref of the last call, each (nv,)."""
        return dict(self._core.internals)

    # the estimate ----------------------------------------------------------------

    @property
    def parameters(self) -> np.ndarray:
        """theta_hat, (p,): 10 per body, armature (nv,), [viscous (nv,), Coulomb (nv,)]."""
        return self._core.parameters

    @property
    def initial_parameters(self) -> np.ndarray:
        return self._core.initial_parameters

    @property
    def parameter_names(self) -> list[str]:
        """Labels of theta, (p,): 'link.m', ..., 'armature[joint]', ..."""
        return list(self._names)

    @property
    def adapted(self) -> list[int]:
        """Indices into theta of the parameters that adapt."""
        return list(self._core.adapted)

    def reset(self, theta=None) -> None:
        """Back to the initial estimate; or set the estimate to theta, (p,) (the
        initial estimate stays what it was)."""
        if theta is None:
            self._core.reset()
        else:
            self._core.set_parameters(_checks.vector("theta", theta, len(self._names)))

    @property
    def frozen_steps(self) -> int:
        """Natural law: block steps not taken because rounding would have put an
        estimate on the cone's boundary (an eigenvalue below 1e-12 tr(P): a gain
        1/gamma far too large for dt), since construction or reset(); 0 for sane gains."""
        return int(self._core.frozen_steps)

    @property
    def adaptation_steps(self) -> int:
        """Steps tried since construction or reset(): per torque() call one per adapted
        block (natural law: each body, each scalar column) or one (gradient law).
        frozen_steps == adaptation_steps > 0: nothing adapted."""
        return int(self._core.adaptation_steps)

    def pseudo_inertias(self) -> np.ndarray:
        """The current estimate's pseudo-inertia per body, (N, 4, 4)."""
        return pseudo_inertia(self.parameters[: 10 * len(body_names(self._robot))])

    # gains (robot, K, Omega, H from _JointGains) ---------------------------------------

    @property
    def law(self) -> str:
        return self._law

    @property
    def dt(self) -> float:
        """The control period the law steps by [s]."""
        return self._dt

    @property
    def Gamma(self) -> np.ndarray:
        """The gradient law's (p_a, p_a) gain (empty for the natural law)."""
        return self._Gamma.copy()

    @property
    def gamma(self) -> np.ndarray:
        """The natural law's gains (empty for the gradient law)."""
        return self._gamma.copy()

    @property
    def friction(self) -> bool:
        return self._friction

    @property
    def certificate(self) -> str:
        """The GTC gains' stability certificate (as gtc.GTC); the parameter term keeps it."""
        return self._core.certificate

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self._robot.name!r}, law={self._law!r}, adapted={len(self._adapted_idx)})"


def _rebuild_adaptive(cls, robot, kwargs, theta):
    """An adaptive controller from its arguments, with the estimate it had."""
    obj = object.__new__(cls)
    AdaptiveGTC.__init__(obj, robot, **kwargs)
    obj.reset(theta)
    return obj


class AdaptiveSlotineLi(AdaptiveGTC):
    """Slotine and Li's adaptive controller: the adaptive GTC with K = 0."""

    def __init__(self, robot: Robot, *, Omega, H, **kwargs):
        if "K" in kwargs:
            raise ValueError("K: Slotine-Li has K = 0; use gtc.AdaptiveGTC for a stiffness")
        super().__init__(robot, K=0.0, Omega=Omega, H=H, **kwargs)
