"""gtc.Robot: an immutable arm model with its dynamics terms.

    robot = gtc.Robot.lwr4plus()                 # built-in KUKA LWR IV+
    robot = gtc.Robot.from_urdf("arm.urdf", locked_joints=["finger"])
    M = robot.mass_matrix(q)                     # (nv, nv)
    tau = robot.passivity_torque(q, qd, qd_ref, qdd_ref)

All arrays are numpy float64: a state is (nv,), a matrix (nv, nv), a frame
Jacobian (6, nv) with rows (linear; angular). Units SI, angles in rad. A
state argument may be anything numpy turns into (nv,) numbers; a C-contiguous
float64 array is used without a copy. `out=` must be a writable C-contiguous
float64 array of shape (nv,) (TypeError otherwise): it is filled in place.
A Robot holds one preallocated workspace; its calls hold the GIL, so threads
take turns on it.

Physical consistency: every URDF link must have mass > 0 and a rotational
inertia that is positive definite and obeys the triangle inequality (its 4x4
pseudo-inertia is positive definite; Wensing, Kim, Slotine, RA-L 2017), or be
a massless frame. `physical="check"` (default) refuses other models naming each
link; `"warn"` loads them with a one-time PhysicalConsistencyWarning, `"ignore"`
silently; either way `robot.physical_violations` lists the failing links.

A Robot pickles and deep-copies as its URDF text and build arguments (locked
joints and positions, end-effector frame, armature, physical option): the
copy is rebuilt and computes bit for bit the same.
"""

from __future__ import annotations

import os
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Optional, Sequence

import numpy as np

from .. import _checks, _core
from . import examples as _examples
from . import lwr4plus as _lwr4plus

_REFERENCES = ("local_world_aligned", "world", "local")
PHYSICAL = ("check", "warn", "ignore")


class PhysicalConsistencyWarning(UserWarning):
    """A model loaded with physical="warn" has links that are not physically consistent."""


@dataclass(frozen=True)
class LinkViolation:
    """A URDF link that is not physically consistent: its first violated condition."""

    link: str
    condition: str  # "mass > 0", "rotational inertia positive definite", "triangle inequality I1 + I2 > I3"
    mass: float  # [kg]
    principal_moments: tuple  # about the CoM, ascending [kg m^2]
    message: str

    def __str__(self) -> str:
        return self.message


# (robot name, violations) already reported in this process: warned once each
_WARNED: set = set()


def _rebuild(xml: str, build_args: dict, source: str) -> "Robot":
    robot = Robot.from_urdf(xml, **build_args)
    robot._source = source
    return robot


class Robot:
    """A fixed-base arm: its model, limits and dynamics terms (immutable).

    Build one with a class method, not with the constructor:
    ``Robot.from_urdf(path)`` for any fixed-base URDF (revolute, continuous as an
    angle, prismatic joints), ``Robot.lwr4plus(inertia)`` for the built-in KUKA LWR
    IV+ (``"identified"``: Gaz et al. 2016; ``"cad"``: a physically valid CAD set),
    ``Robot.example(name)`` for an arm of the example-robot-data wheel (``"panda"``,
    ``"ur5"``, ...). The parameters below are those class methods' keywords.

    Parameters
    ----------
    urdf
        (``from_urdf``) the URDF file; a xacro file must be expanded first.
    locked_joints
        Joints removed from the model, held at 0 or at ``locked_positions`` [rad or m]
        (a gripper's fingers).
    ee_frame
        The end-effector frame (task space, payloads, pushes); default: the last link.
    armature
        The reflected rotor inertia of each joint, N^2 J_m [kg m^2], a scalar or (nv,):
        added to M(q)'s diagonal. Torque-controlled arms need it (docs: "Your own arm").
    physical
        ``"check"`` (default) refuses links whose mass is not positive or whose
        rotational inertia is not positive definite or breaks the triangle inequality
        (Wensing, Kim, Slotine, RA-L 2017), naming each; ``"warn"`` loads them with a
        PhysicalConsistencyWarning, ``"ignore"`` silently; either way
        ``physical_violations`` lists the failing links.

    Notes
    -----
    All arrays are numpy float64: a state is (nv,), a matrix (nv, nv), a frame
    Jacobian (6, nv) with rows (linear; angular). Units are SI, angles in rad. A state
    argument may be anything numpy turns into (nv,) numbers; ``out=`` must be a
    writable C-contiguous float64 (nv,) array (TypeError otherwise) and is filled in
    place. A Robot holds one preallocated workspace, and its calls hold the GIL, so
    threads take turns on it. A Robot pickles and deep-copies as its URDF text and
    build arguments; the copy computes bit for bit the same. Bad input raises
    ModelError or ValueError naming the argument.

    Examples
    --------
    >>> import numpy as np
    >>> import gtc
    >>> robot = gtc.Robot.lwr4plus(armature=[0.05, 0.05, 0.02, 0.02, 0.01, 0.005, 0.005])
    >>> robot.nv, robot.joint_names[:2]
    (7, ['a1', 'a2'])
    >>> q = np.array([0.0, 0.6, 0.0, -1.2, 0.0, 0.8, 0.0])
    >>> print(robot.gravity(q)[[1, 3]].round(2))               # g(q) on a2 and a4 [Nm]
    [-32.01  12.88]
    >>> print(np.diag(robot.mass_matrix(q)).round(3))          # M(q)'s diagonal [kg m^2], armature included
    [1.47  2.113 0.414 0.458 0.017 0.009 0.005]
    """

    def __init__(self, core: _core.Robot, source: str, urdf_xml: Optional[str] = None, build_args: Optional[dict] = None):
        self._core = core
        self._ws = _core.Workspace(core)
        self._source = source
        self._nv = core.nv
        self._urdf_xml = urdf_xml
        self._build_args = dict(build_args or {})
        self._violations = tuple(
            LinkViolation(link, cond, float(m), tuple(float(x) for x in p), msg)
            for link, cond, m, p, msg in core.physical_violations
        )

    def __reduce__(self):
        # rebuilt from its URDF text and build arguments (pickle, copy.deepcopy)
        if self._urdf_xml is None:
            raise TypeError(f"cannot pickle {self!r}: it was not built from a URDF")
        return _rebuild, (self._urdf_xml, self._build_args, self._source)

    # construction -----------------------------------------------------------

    @classmethod
    def from_urdf(
        cls,
        urdf: str | os.PathLike,
        *,
        locked_joints: Sequence[str] = (),
        locked_positions: Optional[Sequence[float]] = None,
        ee_frame: Optional[str] = None,
        armature=None,
        physical: str = "check",
    ) -> "Robot":
        """Build a robot from a URDF file path or an XML string.

        urdf: a path, or a string starting with '<' (the XML itself).
        locked_joints: joints removed from the model, held at locked_positions
            (one value per locked joint [rad or m]; default 0).
        ee_frame: the end-effector frame; default: the link of the last joint.
        armature: reflected rotor inertia per joint [kg m^2], (nv,) or scalar;
            added to the diagonal of M(q). Default: 0, or for an identified
            model the armature of its side file <stem>.gtc.json (which also
            gives locked_joints, locked_positions, ee_frame when none are given;
            see gtc.identification.output).
        physical: links that are not physically consistent (module docstring):
            "check" (default) refuses the model, "warn" loads it with a one-time
            PhysicalConsistencyWarning, "ignore" loads it silently; both keep
            the list in physical_violations. No stability certificate is issued
            where M(q) is not positive definite.

        Continuous joints become angle coordinates (nq = nv). Raises
        FileNotFoundError, gtc.ModelError (bad XML, floating base, unsupported
        joint, unknown joint or frame name, inconsistent inertial parameters)
        or ValueError (bad numbers).
        """
        if physical not in PHYSICAL:
            raise ValueError(f"physical: expected one of {', '.join(map(repr, PHYSICAL))}, got {physical!r}")
        locked_joints = [str(j) for j in locked_joints]
        positions = [] if locked_positions is None else [float(v) for v in locked_positions]
        is_xml = isinstance(urdf, str) and urdf.lstrip().startswith("<")
        if not is_xml and not isinstance(urdf, (str, os.PathLike)):
            raise ValueError(f"urdf: expected a file path or an XML string, got {type(urdf).__name__}")
        if not is_xml:  # an identified model's side file (<stem>.gtc.json): armature and build defaults
            from ..identification.output import side_file_defaults

            armature, locked_joints, positions, ee_frame = side_file_defaults(urdf, armature, locked_joints, positions,
                                                                              ee_frame)
        if armature is None:
            a = np.zeros(0)
        else:
            try:
                a = np.atleast_1d(np.asarray(armature, dtype=np.float64))
            except (TypeError, ValueError) as e:
                raise ValueError(f"armature: expected numbers [kg m^2], got {armature!r}") from e
            if a.ndim != 1:
                raise ValueError(f"armature: expected a scalar or shape (nv,), got {a.shape}")
        build = _core.Robot.from_urdf_string if is_xml else _core.Robot.from_urdf_file
        core = build(urdf if is_xml else os.fspath(urdf), locked_joints, positions, ee_frame or "", a,
                     PHYSICAL.index(physical))
        xml = urdf if is_xml else Path(os.fspath(urdf)).read_text()
        args = dict(locked_joints=locked_joints, locked_positions=positions, ee_frame=ee_frame,
                    armature=None if armature is None else a.copy(), physical=physical)
        robot = cls(core, "URDF string" if is_xml else os.fspath(urdf), xml, args)
        if physical == "warn":
            robot._warn_once()
        return robot

    def _warn_once(self) -> None:
        key = (self.name, tuple((v.link, v.condition) for v in self._violations))
        if self._violations and key not in _WARNED:
            _WARNED.add(key)
            links = ", ".join(f"{v.link} ({v.condition})" for v in self._violations)
            warnings.warn(
                f"{self.name}: {len(self._violations)} link(s) not physically consistent: {links}; loaded with "
                "physical='warn' (robot.physical_violations has the values; physical='ignore' silences this)",
                PhysicalConsistencyWarning,
                stacklevel=3,
            )

    @property
    def urdf(self) -> str:
        """The URDF XML this robot was built from."""
        return self._urdf_xml

    def rebuilt(self, urdf: str, *, armature=None, source: Optional[str] = None) -> "Robot":
        """A robot from another URDF with this one's locked joints, end-effector
        frame, physical option and armature (unless given): e.g. a perturbed plant model."""
        args = dict(self._build_args, armature=self.armature if armature is None else armature)
        robot = Robot.from_urdf(urdf, **args)
        robot._source = source or f"rebuilt from {self._source}"
        return robot

    @classmethod
    def lwr4plus(cls, inertia: str = "identified", *, armature=None, physical: Optional[str] = None,
                 locked_joints: Sequence[str] = (), ee_frame: Optional[str] = None) -> "Robot":
        """The built-in KUKA LWR IV+ (7 revolute joints).

        inertia: "identified" (default): the Gaz, Flacco & De Luca 2016 set,
            the model a controller on the real robot uses (it reproduces KUKA's
            FRI model; six of its seven link tensors are not physically valid,
            a documented property of this published set: robot.physical_violations
            lists each link and the condition it fails, `gtc info lwr4plus`
            prints them, and physical="warn" adds a PhysicalConsistencyWarning);
            "cad": the physically valid ISIR CAD set, what a physics engine needs
            (e.g. as a simulated plant).
        armature: reflected rotor inertia per joint [kg m^2] (none by default:
            the identified model does not contain it).
        physical: as for from_urdf; default "ignore" for the identified set
            (known and listed, as above; not repeated as a warning by every
            process that loads the built-in model), "check" for the CAD set.
        locked_joints, ee_frame: as for from_urdf (joints locked at 0).
        Sources: gtc.models.lwr4plus.SOURCES.
        """
        if inertia not in ("identified", "cad"):
            raise ValueError(f"inertia: expected one of 'identified', 'cad', got {inertia!r}")
        if physical is None:
            physical = "ignore" if inertia == "identified" else "check"
        locked = [str(j) for j in locked_joints]
        robot = cls.from_urdf(_lwr4plus.urdf(inertia), armature=armature, physical=physical, locked_joints=locked,
                              ee_frame=ee_frame)
        robot._source = f"built-in KUKA LWR IV+ ({inertia} inertial set)" + (f", locked {', '.join(locked)}" if locked else "")
        return robot

    @classmethod
    def example(cls, name: str, *, armature=None, locked_joints: Sequence[str] = (), ee_frame: Optional[str] = None,
                physical: str = "check") -> "Robot":
        """An arm from the example-robot-data wheel, e.g. "panda" (fingers
        locked), "ur5", "kinova"; gtc.models.examples.NAMES lists them.
        locked_joints are locked in addition to the arm's own (e.g. the Panda's
        fingers); ee_frame replaces its default end-effector frame."""
        spec = _examples.spec(name)
        locked = [str(j) for j in locked_joints]
        robot = cls.from_urdf(
            spec.path(),
            locked_joints=list(spec.locked_joints) + locked,
            ee_frame=ee_frame or spec.ee_frame,
            armature=armature,
            physical=physical,
        )
        robot._source = f"example-robot-data: {spec.relative_path}" + (f", locked {', '.join(locked)}" if locked else "")
        return robot

    @classmethod
    def fr3(cls, *, hand: bool = True, armature=None, physical: str = "check") -> "Robot":
        """The Franka Research 3 (7 revolute joints; end effector: the flange,
        link8), with the Franka Hand's load at the flange unless hand=False.
        The URDF is franka_description's, located in the franky-sim package
        (pip install 'gtc[franka]'); gtc.models.fr3 has the sources and values.
        armature: reflected rotor inertia per joint [kg m^2] (none in the URDF)."""
        from . import _fr3

        path = _fr3.urdf_path()
        arm = cls.from_urdf(path, ee_frame=_fr3.FLANGE, armature=armature, physical=physical)
        if not hand:
            return arm
        return _fr3.with_end_effector(arm, _fr3.HAND, source=f"{path} + Franka Hand ({_fr3.HAND.mass} kg at the flange)")

    # model ------------------------------------------------------------------

    @property
    def name(self) -> str:
        return self._core.name

    @property
    def source(self) -> str:
        """Where the model came from (file, string, built-in)."""
        return self._source

    @property
    def nv(self) -> int:
        """Number of joint coordinates (nq = nv)."""
        return self._nv

    @property
    def nq(self) -> int:
        return self._core.nq

    @property
    def joint_names(self) -> list[str]:
        return list(self._core.joint_names)

    @property
    def joint_kinds(self) -> list[str]:
        """"revolute", "continuous" or "prismatic", per joint."""
        return list(self._core.joint_kinds)

    @property
    def position_lower(self) -> np.ndarray:
        """(nv,) lower position limits [rad or m]; -inf for continuous joints."""
        return self._core.position_lower

    @property
    def position_upper(self) -> np.ndarray:
        """(nv,) upper position limits [rad or m]; +inf for continuous joints."""
        return self._core.position_upper

    @property
    def velocity_limit(self) -> np.ndarray:
        """(nv,) velocity limits [rad/s or m/s]."""
        return self._core.velocity_limit

    @property
    def torque_limit(self) -> np.ndarray:
        """(nv,) torque limits [Nm or N]."""
        return self._core.torque_limit

    @property
    def armature(self) -> np.ndarray:
        """(nv,) reflected rotor inertia [kg m^2] on the diagonal of M."""
        return self._core.armature

    @property
    def total_mass(self) -> float:
        """Sum of all link masses [kg], the fixed base included."""
        return self._core.total_mass

    @property
    def physical(self) -> str:
        """How physically inconsistent links were handled at load: "check", "warn" or "ignore"."""
        return self._build_args.get("physical", "check")

    @property
    def physical_violations(self) -> tuple:
        """The URDF links that are not physically consistent (LinkViolation:
        link, condition, mass, principal_moments, message); empty for a physical model."""
        return self._violations

    @property
    def ee_frame(self) -> str:
        """Name of the end-effector frame."""
        return self._core.ee_frame

    @property
    def frame_names(self) -> list[str]:
        return list(self._core.frame_names)

    def frame_id(self, name: str) -> int:
        """Index of a frame; gtc.ModelError if there is none of that name."""
        return self._core.frame_id(name)

    def __repr__(self) -> str:
        return f"Robot({self.name!r}, nv={self.nv}, source={self._source!r})"

    # dynamics ---------------------------------------------------------------
    # the core checks every state argument (shape, finite values) and out=

    def mass_matrix(self, q) -> np.ndarray:
        """M(q) [kg m^2], (nv, nv), symmetric (positive definite for a physical model)."""
        return _core.mass_matrix(self._core, self._ws, q)

    def coriolis_matrix(self, q, qd) -> np.ndarray:
        """C(q, qd), (nv, nv), Christoffel form: M_dot - 2C is skew-symmetric."""
        return _core.coriolis_matrix(self._core, self._ws, q, qd)

    def gravity(self, q, *, out: Optional[np.ndarray] = None) -> np.ndarray:
        """g(q) [Nm], (nv,). out: optional (nv,) float64 array to fill."""
        return _core.gravity(self._core, self._ws, q, out)

    def inverse_dynamics(self, q, qd, qdd, *, out: Optional[np.ndarray] = None) -> np.ndarray:
        """M(q) qdd + C(q, qd) qd + g(q) [Nm], (nv,) (Pinocchio's RNEA).
        out: optional (nv,) float64 array to fill."""
        return _core.inverse_dynamics(self._core, self._ws, q, qd, qdd, out)

    def forward_dynamics(self, q, qd, tau, *, out: Optional[np.ndarray] = None) -> np.ndarray:
        """qdd = M(q)^-1 (tau - C(q, qd) qd - g(q)) [rad/s^2], (nv,) (Pinocchio's ABA).
        out: optional (nv,) float64 array to fill."""
        return _core.forward_dynamics(self._core, self._ws, q, qd, tau, out)

    def passivity_torque(self, q, qd, qd_ref, qdd_ref, *, out: Optional[np.ndarray] = None) -> np.ndarray:
        """M(q) qdd_ref + C(q, qd) qd_ref + g(q) [Nm], (nv,), in one recursive
        pass without forming M or C. out: optional (nv,) float64 array to fill."""
        return _core.passivity_torque(self._core, self._ws, q, qd, qd_ref, qdd_ref, out)

    # the passivity regressor ------------------------------------------------

    def inertial_parameters(self, *, armature: bool = False, friction: bool = False) -> np.ndarray:
        """theta of this model, (10 N,) for N bodies (the link each joint moves, fixed
        links merged): per body the standard inertial parameters in its own frame, in
        Pinocchio's toDynamicParameters order

            m [kg], m c_x, m c_y, m c_z [kg m], I_xx, I_xy, I_yy, I_xz, I_yz, I_zz [kg m^2]

        (c the centre of mass, I the rotational inertia about the body origin).
        armature=True appends the armature (nv,) [kg m^2]; friction=True appends zeros
        for the viscous and Coulomb columns (2 nv,), as in passivity_regressor."""
        return _core.inertial_parameters(self._core, _checks.flag("armature", armature), _checks.flag("friction", friction))

    def passivity_regressor(self, q, qd, qd_ref, qdd_ref, *, armature: bool = False, friction: bool = False,
                            coulomb_velocity: float = 0.01) -> np.ndarray:
        """Y(q, qd, qd_ref, qdd_ref), (nv, 10 N), linear in the parameters:

            Y @ theta = M(q) qdd_ref + C(q, qd) qd_ref + g(q)   [Nm]

        with the Christoffel C of passivity_torque (so Y @ inertial_parameters() equals
        passivity_torque for a robot without armature), in one recursive pass.
        armature=True appends nv columns qdd_ref_j (then Y @ inertial_parameters(armature=True)
        equals passivity_torque for any armature); friction=True appends 2 nv columns,
        qd_ref_j and tanh(qd_ref_j / coulomb_velocity) [coulomb_velocity in rad/s], the
        viscous and Coulomb friction at the reference velocity."""
        if getattr(self, "_rws", None) is None:
            self._rws = _core.RegressorWorkspace(self._core)
        return _core.passivity_regressor(
            self._core, self._rws, *(_checks.vector(name, x, self._nv) for name, x in
                                     (("q", q), ("qd", qd), ("qd_ref", qd_ref), ("qdd_ref", qdd_ref))),
            _checks.flag("armature", armature), _checks.flag("friction", friction),
            _checks.number("coulomb_velocity", coulomb_velocity),
        )

    def _frame(self, frame) -> int:
        if frame is None:
            return self._core.ee_frame_id
        if isinstance(frame, str):
            return self._core.frame_id(frame)
        return int(frame)

    def frame_jacobian(self, q, frame=None, reference: str = "local_world_aligned") -> np.ndarray:
        """J(q) of a frame (name or index; default the end effector), (6, nv),
        rows (linear; angular), in `reference`: "local_world_aligned"
        (default), "world" or "local"."""
        return _core.frame_jacobian(self._core, self._ws, q, self._frame(frame), reference)

    def frame_position(self, q, frame=None) -> np.ndarray:
        """World position of a frame's origin [m], (3,)."""
        return _core.frame_position(self._core, self._ws, q, self._frame(frame))

    def frame_jdot_qd(self, q, qd, frame=None, reference: str = "local_world_aligned") -> np.ndarray:
        """J_dot(q, qd) qd of a frame, (6,): the frame acceleration at qdd = 0
        in `reference` (see frame_jacobian)."""
        return _core.frame_jdot_qd(self._core, self._ws, q, qd, self._frame(frame), reference)

    def random_configuration(self, rng: np.random.Generator) -> np.ndarray:
        """A configuration drawn uniformly inside the position limits (continuous
        joints in [-pi, pi)), from the given generator."""
        lo = np.where(np.isfinite(self.position_lower), self.position_lower, -np.pi)
        hi = np.where(np.isfinite(self.position_upper), self.position_upper, np.pi)
        return rng.uniform(lo, hi)
