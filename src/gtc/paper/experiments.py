"""The paper's Section 4 in simulation, as library functions.

    setup = paper_setup()                 # every parameter, documented
    e1 = experiment1(setup)               # tracking for K = k H over k, several noise seeds
    e2 = experiment2(setup)               # virtual external torques
    e3 = experiment3(setup)               # physical interaction with an observer
    th = theory(setup)                    # eq. (30) and the gamma boundary
    table = verdicts(e1, e2, e3, th)      # each claim, its number, holds or not (gtc.paper.verdicts)

Computation only: the decision rules are in gtc.paper.verdicts, figures and
the report in gtc.paper.report.

The simulated LWR IV+: the controller uses the identified model (Gaz et al.
2016, what a controller on the real robot has); the plant in Exps. 1-2 is the
physically valid CAD set with reflected rotor inertia (armature: a documented
assumption, no traceable public values exist), viscous and Coulomb friction,
torque limits and a measured position with noise, velocity from a filtered
difference. In Exp. 3 the plant is the controller's own model plus armature,
friction and noise (at zero stiffness any gravity-model error is an
unresisted torque); the stiffness check is repeated on the mismatched CAD
plant, and the zero-stiffness sag there is reported as a finding.

Every realistic run is repeated with `setup.seeds` noise seeds: the rules
judge differences against that run-to-run spread. Exp. 1 runs for several
periods of its trajectory, so that a drift can be told from a bounded error.
"""

from __future__ import annotations

import dataclasses
import math
import warnings
from dataclasses import dataclass
from typing import Callable, Optional

import numpy as np

from . import rules as _rules
from . import verdicts as rules
from .verdicts import _interval
from ..analysis import tuning
from ..control.joint import GTC, InertiaScaled
from ..control.trajectory import Hold, SumOfCosines
from ..models.robot import Robot
from ..simulation.disturbances import FramePush, Step
from ..simulation.plant import ElasticJoints, Friction, Measurement, PlantSpec
from ..simulation.scenario import Result, Scenario, simulate

# reflected rotor inertia [kg m^2]: an assumption (see module docstring and DESIGN)
ARMATURE = (0.05, 0.05, 0.02, 0.02, 0.01, 0.005, 0.005)
# friction: viscous of the FloBaRoID identification (order of magnitude only),
# Coulomb of the ISIR URDF (hand-tuned, not measured); reference note, sec. 3
VISCOUS = (0.674, 0.747, 0.308, 0.842, 0.838, 0.233, 0.193)
COULOMB = (1.0, 1.0, 1.0, 1.0, 0.4, 0.1, 0.1)

# what a seed draws besides its measurement noise (issue 25: a verdict must hold for what is not
# known, not only for another noise sequence): a factor per joint on each nominal plant parameter,
# uniform over its range. The ranges are assumptions, documented here and in the report:
DRAW_RANGES = {
    "armature": (0.5, 2.0),  # the rigid plant's invented reflected rotor inertia (no public value)
    "viscous": (0.5, 2.0),  # order of magnitude only (FloBaRoID), as lwr4plus_elastic's motor_viscous
    "coulomb": (0.0, 2.0),  # hand-tuned, not measured (ISIR), as lwr4plus_elastic's motor_coulomb
}
# the size of the plant's gravity/inertia error: plant = model + c (CAD - model), one c per seed;
# c > 1 leaves physical inertia (a body's mass or inertia turns negative), so the CAD set is the far end
CAD_MISMATCH_RANGE = (0.5, 1.0)
# the elastic plant's joint stiffness and inertia shaping: the ranges of gtc.models.lwr4plus_elastic
ELASTIC_DRAWN = ("stiffness", "shaped_inertia")


def mixed_robot(model: Robot, plant: Robot, scale: float, armature) -> Robot:
    """A plant between the controller's model (scale 0) and another inertial set (scale 1):
    every body's 10 inertial parameters model + scale (plant - model), so gravity, M and C
    move linearly from one to the other. armature: the plant's (nv,) [kg m^2]."""
    from ..identification.output import identified_urdf

    ta, tb = model.inertial_parameters(), plant.inertial_parameters()
    robot = Robot.from_urdf(identified_urdf(model, ta + scale * (tb - ta)), armature=armature, physical="ignore")
    robot._source = f"{model.source} + {scale:.3g} x ({plant.source} - it)"
    return robot


@dataclass(frozen=True)
class Setup:
    controller_robot: Robot
    plant_robot: Robot  # Exps. 1-2, the mismatched plant of Exp. 3's stiffness check
    interaction_plant_robot: Robot  # Exp. 3
    friction: Friction
    measurement: Measurement
    torque_limits: bool
    dt: float
    seeds: tuple  # noise seeds: each realistic run is repeated with every one
    Omega: float  # [1/s], Exps. 1-3
    H_tracking: np.ndarray  # Exp. 1-2 [Nms/rad]
    H_interaction: np.ndarray  # Exp. 3 [Nms/rad]
    k_values: tuple  # Exp. 1: K = k H [1/s]
    trajectory: SumOfCosines  # Exp. 1 (its duration is Exp. 1's)
    period: float  # the trajectory's period [s]
    exp2_duration: float  # [s], covers the torque window and the same phase one period later
    exp2_torque: np.ndarray  # (nv,) [Nm], applied for exp2_window
    exp2_window: tuple
    exp2_k_gtc: float
    exp3_q: np.ndarray
    exp3_k_values: tuple
    exp3_push: FramePush
    exp3_duration: float
    observer_gain: float
    theory_alpha: float
    task_duration: float
    quick: bool = False
    # the elastic plant (gtc.paper.elastic.elastic_setup): elastic joints behind the joint torque
    # loop on the link-side plant robots; None: the rigid plant
    elastic: Optional[ElasticJoints] = None
    # each seed draws the plant's parameters from their ranges (for_seed); False: every seed runs
    # the nominal plant and differs only in its noise
    plant_draws: bool = True
    drawn: Optional[dict] = None  # for_seed's draw (factors and values), None on the nominal setup

    def for_seed(self, seed: int, *, gravity_scale: Optional[float] = None) -> "Setup":
        """This setup with seed's plant: armature (rigid), friction, the CAD mismatch's size
        and (elastic) K_J and B_theta drawn from DRAW_RANGES, CAD_MISMATCH_RANGE and
        gtc.models.lwr4plus_elastic's ranges, the torque loop's damping redesigned for them.
        gravity_scale: the Exps. 1-2 plant at that fraction of the CAD mismatch instead of the
        drawn one (the gravity-error sweep). The draw depends on the seed alone (a generator of
        its own, apart from the noise's)."""
        if not self.plant_draws and gravity_scale is None:
            return self
        if self.drawn is not None:
            raise ValueError(f"for_seed: expected the nominal setup, got one already drawn for seed {self.drawn['seed']}")
        from ..models import lwr4plus_elastic as lp

        n = self.controller_robot.nv
        rng = np.random.default_rng([int(seed), 25])
        f = {name: rng.uniform(lo, hi, n) for name, (lo, hi) in DRAW_RANGES.items()}
        scale = float(rng.uniform(*CAD_MISMATCH_RANGE))
        el = {}
        if self.elastic is not None:
            for name in ELASTIC_DRAWN:
                par = lp._BY_NAME[name]
                el[name] = rng.uniform(np.asarray(par.low, float), np.asarray(par.high, float))
        if not self.plant_draws:  # the sweep on the nominal plant
            f = {name: np.ones(n) for name in DRAW_RANGES}
            el = {}
        if gravity_scale is not None:
            scale = float(gravity_scale)
        nominal = Robot.lwr4plus("cad")
        arm_exp12, arm_exp3 = self.plant_robot.armature * f["armature"], self.interaction_plant_robot.armature * f["armature"]
        plant_robot = mixed_robot(self.controller_robot, nominal, scale, arm_exp12)
        interaction = self.interaction_plant_robot.rebuilt(self.interaction_plant_robot.urdf, armature=arm_exp3,
                                                           source=f"{self.interaction_plant_robot.source}, armature drawn")
        fr = self.friction
        friction = Friction(np.broadcast_to(np.asarray(fr.viscous, float), (n,)) * f["viscous"],
                            np.broadcast_to(np.asarray(fr.coulomb, float), (n,)) * f["coulomb"], fr.velocity_scale)
        elastic = self.elastic
        if elastic is not None:
            p = elastic.arrays(n)
            mf = elastic.motor_friction
            motor = None if mf is None else Friction(
                np.broadcast_to(np.asarray(mf.viscous, float), (n,)) * f["viscous"],
                np.broadcast_to(np.asarray(mf.coulomb, float), (n,)) * f["coulomb"], mf.velocity_scale)
            K_J = el.get("stiffness", p["stiffness"])
            Bt = el.get("shaped_inertia", p["motor_inertia"] if p["shaped_inertia"].size == 0 else p["shaped_inertia"])
            # the torque loop's damping by its design rule (lwr4plus_elastic): damping ratio
            # TORQUE_LOOP_DAMPING_RATIO of B_theta theta'' + tau_J + (D + D_J) K_J^-1 tau_J' = u
            D = 2 * lp.TORQUE_LOOP_DAMPING_RATIO * np.sqrt(K_J * Bt) - p["damping"]
            elastic = dataclasses.replace(elastic, stiffness=K_J, shaped_inertia=Bt, torque_damping=D, motor_friction=motor)
        drawn = {"seed": int(seed), "cad_mismatch": scale, **{k: v.tolist() for k, v in f.items()},
                 **{k: v.tolist() for k, v in el.items()}}
        return dataclasses.replace(self, plant_robot=plant_robot, interaction_plant_robot=interaction, friction=friction,
                                   elastic=elastic, drawn=drawn)

    @property
    def label(self) -> str:
        return "rigid" if self.elastic is None else "elastic"

    @property
    def shaped_ratio(self) -> np.ndarray:
        """(nv,) B_theta / B of the torque loop (elastic plant only)."""
        p = self.elastic.arrays(self.controller_robot.nv)
        return (p["motor_inertia"] if p["shaped_inertia"].size == 0 else p["shaped_inertia"]) / p["motor_inertia"]

    def seen_friction(self) -> Friction:
        """The friction the link sees [Nms/rad, Nm]. Rigid: the plant's. Elastic: the link
        side's plus the motor side's scaled by B_theta / B. The torque loop (elastic.py's
        derivation): B theta'' + tau_J = tau_m - tau_f with tau_m = (B / B_theta) (u - D K_J^-1
        tau_J') + (1 - B / B_theta) tau_J gives B_theta theta'' + tau_J + D K_J^-1 tau_J' =
        u - (B_theta / B) tau_f: the loop divides the motor friction by B / B_theta."""
        if self.elastic is None:
            return self.friction
        n = self.controller_robot.nv
        r, mf, f = self.shaped_ratio, self.elastic.motor_friction, self.friction
        mv = np.zeros(n) if mf is None else np.broadcast_to(np.asarray(mf.viscous, float), (n,))
        mc = np.zeros(n) if mf is None else np.broadcast_to(np.asarray(mf.coulomb, float), (n,))
        lv, lc = (np.broadcast_to(np.asarray(x, float), (n,)) for x in (f.viscous, f.coulomb))
        return Friction(lv + r * mv, lc + r * mc, f.velocity_scale)

    def reduced_robot(self, robot: Robot) -> Robot:
        """The rigid arm the link sees at low frequency: robot itself (rigid plant), or on the
        elastic plant robot with armature B_theta (stiff spring, theta = q: tau_J = u - B_theta qdd,
        the singular-perturbation limit; gtc.paper.elastic)."""
        if self.elastic is None:
            return robot
        p = self.elastic.arrays(robot.nv)
        Bt = p["motor_inertia"] if p["shaped_inertia"].size == 0 else p["shaped_inertia"]
        return robot.rebuilt(robot.urdf, armature=robot.armature + Bt, source=f"{robot.source} + armature B_theta")

    @property
    def exp1_duration(self) -> float:
        return self.trajectory.duration

    def plant(self, robot: Optional[Robot] = None, measurement: Optional[Measurement] = None) -> PlantSpec:
        if self.elastic is not None:
            return PlantSpec(robot=robot or self.plant_robot, friction=self.friction, model="elastic", elastic=self.elastic,
                             measurement=measurement or self.measurement, torque_limits=self.torque_limits)
        return PlantSpec(robot=robot or self.plant_robot, friction=self.friction,
                         measurement=measurement or self.measurement, torque_limits=self.torque_limits)

    def parameters(self) -> dict:
        """Every parameter, for the report."""
        return {
            "controller model": self.controller_robot.source,
            "controller model: links not physically consistent (as identified)": [
                f"{v.link}: {v.condition}" for v in self.controller_robot.physical_violations] or "none",
            "plant model (Exps. 1-2)": self.plant_robot.source,
            "plant model (Exp. 3)": self.interaction_plant_robot.source,
            "armature (plant) [kg m^2]": list(ARMATURE) if self.elastic is None else
            "none: elastic joints behind the joint torque loop (gtc.models.lwr4plus_elastic)",
            "viscous friction [Nms/rad]": list(VISCOUS),
            "Coulomb friction [Nm] (tanh, 0.01 rad/s)": list(COULOMB),
            "torque limits [Nm]": self.plant_robot.torque_limit.tolist() if self.torque_limits else "none",
            "measurement": f"q + N(0, {self.measurement.q_noise_std:g} rad), velocity {self.measurement.velocity} "
            f"({self.measurement.velocity_cutoff:g} Hz), delay {self.measurement.delay_ticks} ticks",
            "control rate": f"{1 / self.dt:g} Hz, zero-order hold; plant RK4 at the same period",
            "seeds (each realistic run repeated)": list(self.seeds),
            "what each seed draws": ("nothing but its noise (plant_draws=False)" if not self.plant_draws else
                                     "its noise, and factors per joint, uniform over: " + ", ".join(
                                         f"{k} x{lo:g}-{hi:g}" for k, (lo, hi) in DRAW_RANGES.items())
                                     + f"; the CAD mismatch's size x{CAD_MISMATCH_RANGE[0]:g}-{CAD_MISMATCH_RANGE[1]:g}"
                                     + ("" if self.elastic is None else "; K_J and B_theta over the ranges of "
                                        "gtc.models.lwr4plus_elastic, the torque loop's damping redesigned")),
            **({f"seed {sd}: drawn": self.for_seed(sd).drawn for sd in self.seeds} if self.plant_draws else {}),
            "Omega [1/s]": self.Omega,
            "H, Exps. 1-2 [Nms/rad]": self.H_tracking.tolist(),
            "H, Exp. 3 [Nms/rad]": self.H_interaction.tolist(),
            "Exp. 1: K = k H for k [1/s]": list(self.k_values),
            "trajectory": f"q0 + sum a_i (1 - cos(2 pi t / P_i)), q0 = {self.trajectory.q0.tolist()}, "
            f"a = {self.trajectory.amplitudes.tolist()} rad, P = {self.trajectory.periods.tolist()} s",
            "Exp. 1 duration [s]": self.exp1_duration,
            "Exp. 2 duration [s]": self.exp2_duration,
            "Exp. 2: external torque [Nm]": self.exp2_torque.tolist(),
            "Exp. 2: window [s]": list(self.exp2_window),
            "Exp. 2: GTC K = k H, k [1/s]": self.exp2_k_gtc,
            "Exp. 3: pose [rad]": self.exp3_q.tolist(),
            "Exp. 3: K = k H, k [1/s]": list(self.exp3_k_values),
            "Exp. 3: push": f"{self.exp3_push.shape} force {list(self.exp3_push.force)} N at {self.exp3_push.frame}, "
            f"{self.exp3_push.t_start:g}-{self.exp3_push.t_end:g} s (rise {self.exp3_push.rise:g} s)",
            "observer gain K_O [1/s]": self.observer_gain,
            "theory: alpha [1/s]": self.theory_alpha,
        } | ({} if self.elastic is None else {
            "plant": "elastic joints (Spong) behind the joint torque loop (Albu-Schaeffer et al. 2007), link friction "
                     "none: the joint friction above acts on the motor side",
            **{f"elastic.{k}": (v.tolist() if v.size else "B (no shaping)") for k, v in self.elastic.arrays(self.controller_robot.nv).items()},
            "elastic.torque_rate [Hz]": self.elastic.torque_rate,
            "elastic.torque_noise_std [Nm]": self.elastic.torque_noise_std,
            "elastic.position_sensor": self.elastic.position_sensor,
        })


def paper_setup(*, quick: bool = False) -> Setup:
    """The paper's Sec. 4 parameters (DESIGN.md, 'The paper's experiments').
    quick=True (for tests) runs fewer seeds (two; the per-seed drift test keeps
    Exp. 1's six periods: its false-alarm rate (1 / 5!)^2), fewer configurations
    and sweep points, changing no gain, trajectory or push: every rule still applies."""
    ctrl = Robot.lwr4plus("identified")
    periods = [5.0, 2.5]
    traj = SumOfCosines(
        [0.0, 0.5, 0.0, -1.2, 0.0, 0.6, 0.0],
        [[0.5, 0.4, 0.5, 0.4, 0.6, 0.5, 0.8], [0.1, -0.1, 0.1, -0.1, 0.1, -0.1, 0.1]],
        periods, 30.0,
    )
    return Setup(
        controller_robot=ctrl,
        plant_robot=Robot.lwr4plus("cad", armature=ARMATURE),
        interaction_plant_robot=Robot.lwr4plus("identified", armature=ARMATURE),
        friction=Friction(VISCOUS, COULOMB, 0.01),
        measurement=Measurement(q_noise_std=2e-5, velocity="filtered_difference", velocity_cutoff=200.0, delay_ticks=0),
        torque_limits=True,
        dt=1e-3,
        seeds=(1, 2) if quick else (1, 2, 3),
        Omega=30.0,
        H_tracking=np.array([50, 50, 50, 20, 10, 5, 5.0]),
        H_interaction=np.array([15, 15, 15, 6, 3, 1.5, 1.5]),
        k_values=(-30.0, -25.0, -15.0, 0.0, 10.0, 30.0, 100.0),
        trajectory=traj,
        period=max(periods),
        exp2_duration=10.0,
        exp2_torque=np.array([20.0, 20.0, -20.0, 0, 0, 0, 0]),
        exp2_window=(1.0, 3.0),
        exp2_k_gtc=100.0,
        exp3_q=np.array([-np.pi / 2, np.pi / 2, 0, 0, 0, 0, 0]),
        exp3_k_values=(-30.0, 0.0, 100.0),
        # a person pushes the flange sideways and down (the arm points along +y), then lets go
        exp3_push=FramePush("lwr_link_7", force=(15.0, 0.0, -10.0), t_start=1.0, t_end=4.0, shape="ramp", rise=0.3),
        exp3_duration=7.0,
        observer_gain=25.0,
        theory_alpha=5.0,
        task_duration=6.0,
        quick=quick,
    )


# the gravity-error sweep at zero stiffness (Exp. 1): fractions of the CAD set's mismatch
GRAVITY_SCALES = (0.0, 0.01, 0.03, 0.1, 0.3, 1.0)
GRAVITY_SCALES_QUICK = (0.0, 0.1, 1.0)


def _gtc(robot, k, Omega, H):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the boundary K = -H Omega is run on purpose
        return GTC(robot, K=k * H, Omega=Omega, H=H, allow_uncertified=k <= -Omega)


def _progress(progress, text):
    if progress is not None:
        progress(text)


def _rms(x) -> float:
    return float(np.sqrt(np.mean(np.square(x)))) if np.size(x) else math.nan


def per_period_rms(t: np.ndarray, x: np.ndarray, period: float, skip_first: bool = True) -> np.ndarray:
    """RMS of x over each whole trajectory period [0, P), [P, 2P), ...; the first
    (the transient from rest) left out when skip_first."""
    n = int(round(t[-1] / period + 0.5)) if t.size else 0
    out = [_rms(x[(t >= p * period) & (t < (p + 1) * period)]) for p in range(n)
           if t[-1] >= (p + 1) * period - 1.5 * (t[1] - t[0])]
    return np.array(out[1:] if skip_first else out)


# experiment 1 -----------------------------------------------------------------


@dataclass(frozen=True)
class Exp1:
    k_values: tuple
    seeds: tuple
    results: tuple  # Result per k for the first seed
    certificates: tuple
    finished: np.ndarray  # (len(k), seeds)
    rms_q: np.ndarray  # (len(k), seeds) RMS ||q_err|| over the run [rad]
    rms_qd: np.ndarray  # (len(k), seeds) RMS ||qd_err|| (true velocity) [rad/s]
    rms_qd_measured: np.ndarray  # (len(k), seeds) with the controller's measured velocity
    rms_qd_noise_free: np.ndarray  # (len(k), seeds) each run's noise-free twin (same plant draw)
    rms_qd_noise_part: np.ndarray  # (len(k), seeds) RMS ||qd_err(noisy) - qd_err(noise-free)||
    per_period_q: np.ndarray  # (len(k), seeds, periods - 1) per-period RMS ||q_err||, first period left out
    per_period_qd: np.ndarray
    exact_finished: np.ndarray  # (seeds,) k = -Omega on a plant equal to the controller's model
    exact_per_period_q: np.ndarray  # (seeds, periods - 1) its per-period RMS ||q_err||
    exact_per_period_qd: np.ndarray
    gravity_scales: tuple  # the sweep at k = -Omega: plant gravity = model + c (CAD - model)
    gravity_per_period_q: np.ndarray  # (len(scales), seeds, periods - 1)
    gravity_finished: np.ndarray  # (len(scales), seeds)
    delay_check: dict  # the same tracking with a measurement delay of one tick
    Omega: float
    period: float
    plant: str = "rigid"

    @property
    def gravity_drifts(self) -> np.ndarray:
        """(len(scales),) whether the position error drifts at each gravity-error scale (rules.drifts)."""
        return np.array([not _rules.bounded(f, p) for f, p in zip(self.gravity_finished, self.gravity_per_period_q)])


def experiment1(setup: Setup, progress: Optional[Callable] = None) -> Exp1:
    robot, H, P = setup.controller_robot, setup.H_tracking, setup.period
    seeds, traj = setup.seeds, setup.trajectory
    quiet = dataclasses.replace(setup.measurement, q_noise_std=0.0)
    drawn = {seed: setup.for_seed(seed) for seed in seeds}

    def run(k, seed, plant, name):
        sc = Scenario(robot=robot, controller=_gtc(robot, k, setup.Omega, H), trajectory=traj, duration=traj.duration,
                      plant=plant, dt=setup.dt, seed=seed, max_error=3.0, name=name)
        return simulate(sc, raise_on_failure=False)

    def periods(r):
        return (per_period_rms(r.t, np.linalg.norm(r.q_err, axis=1), P), per_period_rms(r.t, np.linalg.norm(r.qd_err, axis=1), P))

    shape = (len(setup.k_values), len(seeds))
    finished = np.zeros(shape, bool)
    rms_q, rms_qd, rms_qdm, noise_part, free = (np.zeros(shape) for _ in range(5))
    pq, pqd, first, certs = [], [], [], []
    for i, k in enumerate(setup.k_values):
        _progress(progress, f"exp1: K = {k:g} H  [{i + 1}/{len(setup.k_values)}], {len(seeds)} seeds, each with its noise-free twin")
        qpp, qdpp = [], []
        for j, seed in enumerate(seeds):
            s = drawn[seed]
            r0 = run(k, seed, s.plant(measurement=quiet), f"exp1 K = {k:g} H noise-free")
            free[i, j] = r0.metrics["rms_qd_err"]
            r = run(k, seed, s.plant(), f"exp1 K = {k:g} H")
            finished[i, j] = r.success
            rms_q[i, j], rms_qd[i, j] = r.metrics["rms_q_err"], r.metrics["rms_qd_err"]
            rms_qdm[i, j] = _rms(np.linalg.norm(r.qd_meas - r.qd_des, axis=1))
            m = min(r.t.size, r0.t.size)
            noise_part[i, j] = _rms(np.linalg.norm(r.qd_err[:m] - r0.qd_err[:m], axis=1))
            a, b = periods(r)
            qpp.append(a)
            qdpp.append(b)
            if j == 0:
                first.append(r)
        pq.append(_stack(qpp))
        pqd.append(_stack(qdpp))
        certs.append(_gtc(robot, k, setup.Omega, H).certificate)
    # zero stiffness on a plant equal to the controller's model (friction, armature and noise kept)
    _progress(progress, "exp1: zero stiffness on the controller's own model")
    exact = [run(-setup.Omega, s, drawn[s].plant(robot=drawn[s].interaction_plant_robot), "exp1 exact model") for s in seeds]
    exact_pp = [periods(r) for r in exact]
    # where the drift begins: the plant's gravity error from none to the CAD set's (the seeds' other draws kept)
    scales = GRAVITY_SCALES_QUICK if setup.quick else GRAVITY_SCALES
    sweep_q, sweep_finished = [], []
    for c in scales:
        _progress(progress, f"exp1: zero stiffness, gravity error x{c:g} of the CAD set's")
        rs = [run(-setup.Omega, s, setup.for_seed(s, gravity_scale=c).plant(), f"exp1 gravity x{c:g}") for s in seeds]
        sweep_q.append(_stack([periods(r)[0] for r in rs]))
        sweep_finished.append([r.success for r in rs])
    n_per = min(x.shape[1] for x in sweep_q)
    # sensitivity: one tick of measurement delay, K = 0
    _progress(progress, "exp1: delay sensitivity")
    delayed = dataclasses.replace(setup.measurement, delay_ticks=1)
    s0 = drawn[seeds[0]]
    if setup.measurement.delay_ticks == 1 and 0.0 in setup.k_values:  # the elastic setup: Exp. 1 itself is delayed
        d = first[list(setup.k_values).index(0.0)]
    else:
        d = run(0.0, seeds[0], s0.plant(measurement=delayed), "exp1 delay")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        if setup.elastic is None:
            check = tuning.sampled_data_margin(s0.plant_robot, H, setup.Omega, setup.dt, K=0 * H, delay_ticks=1, samples=30,
                                               warn=False)
        else:
            check = tuning.sampled_data_margin(robot, H, setup.Omega, setup.dt, K=0 * H, delay_ticks=1, samples=30, warn=False,
                                               plant="elastic", elastic=s0.elastic, plant_robot=s0.plant_robot,
                                               velocity=setup.measurement.velocity,
                                               velocity_cutoff=setup.measurement.velocity_cutoff)
    delay_check = {"rms_qd": d.metrics["rms_qd_err"], "saturated_ticks": d.saturated_ticks, "success": d.success,
                   "radius": check.radius.tolist(), "delay_ticks": 1}
    return Exp1(tuple(setup.k_values), tuple(seeds), tuple(first), tuple(certs), finished, rms_q, rms_qd, rms_qdm, free,
                noise_part, np.array(pq), np.array(pqd), np.array([r.success for r in exact]),
                _stack([a for a, _ in exact_pp]), _stack([b for _, b in exact_pp]), tuple(scales),
                np.array([x[:, :n_per] for x in sweep_q]), np.array(sweep_finished, bool), delay_check, setup.Omega, P,
                setup.label)


def _stack(rows) -> np.ndarray:
    """Rows of per-period values; a run that stopped early is cut to the shortest."""
    n = min(len(r) for r in rows)
    return np.array([r[:n] for r in rows])


# experiment 2 -----------------------------------------------------------------


@dataclass(frozen=True)
class Exp2:
    labels: tuple  # ("SLC", "GTC")
    k_values: tuple
    undisturbed: tuple  # Result per parameterization, first seed
    disturbed: tuple
    predicted: np.ndarray  # (2, nv): K_eff^-1 tau_ext [rad]
    measured: np.ndarray  # (2, seeds): mean measured joint-2 error (q_meas - q_des) over the read window, disturbed run [rad]
    offset: np.ndarray  # (2, seeds): the same of the undisturbed twin run (the trajectory's own error there) [rad]
    ordinary: np.ndarray  # (2, seeds): RMS joint-2 error at the same phase one period later (no torques) [rad]
    superposition: np.ndarray  # (2, seeds): (disturbed - undisturbed) joint-2 error / prediction
    coriolis_share: np.ndarray  # (2,): max over the window of |(C Omega q_pred)_2| / (K_eff q_pred)_2
    window: tuple

    @property
    def ratio_joint2(self) -> np.ndarray:
        """(2,) measured / predicted (the paper's way), first seed."""
        return self.measured[:, 0] / self.predicted[:, 1]


def experiment2(setup: Setup, progress: Optional[Callable] = None) -> Exp2:
    robot, H, P = setup.controller_robot, setup.H_tracking, setup.period
    t0, t1 = setup.exp2_window
    dist = [Step(j, float(v), t0, t1) for j, v in enumerate(setup.exp2_torque) if v != 0]
    traj = SumOfCosines(setup.trajectory.q0, setup.trajectory.amplitudes, setup.trajectory.periods, setup.exp2_duration)
    ks = (0.0, setup.exp2_k_gtc)
    S = len(setup.seeds)
    und, dis = [], []
    pred = np.zeros((2, robot.nv))
    measured, offset, ordinary, sup = (np.zeros((2, S)) for _ in range(4))
    share = np.zeros(2)
    for i, k in enumerate(ks):
        _progress(progress, f"exp2: K = {k:g} H  [{i + 1}/2], {S} seeds")
        pred[i] = tuning.static_deflection(k * H, H, setup.Omega, setup.exp2_torque)
        for j, seed in enumerate(setup.seeds):
            plant = setup.for_seed(seed).plant()
            runs = []
            for d in ((), dist):
                sc = Scenario(robot=robot, controller=_gtc(robot, k, setup.Omega, H), trajectory=traj,
                              duration=setup.exp2_duration, plant=plant, disturbances=d, dt=setup.dt, seed=seed,
                              name=f"exp2 K = {k:g} H" + (" with torques" if d else ""))
                runs.append(simulate(sc, raise_on_failure=False))
            u, r = runs
            window = _rules.read_window(r.t, t0, t1)
            later = _rules.read_window(r.t, t0 + P, t1 + P)  # same phase, no torques
            # what the paper measured: the controller's own position signal against the desired one
            measured[i, j] = (r.q_meas - r.q_des)[window, 1].mean()
            offset[i, j] = (u.q_meas - u.q_des)[window, 1].mean()
            ordinary[i, j] = _rms(r.q_err[later, 1])
            sup[i, j] = (r.q_err - u.q_err)[window, 1].mean() / pred[i, 1]
            if j == 0:
                und.append(u)
                dis.append(r)
        share[i] = _coriolis_share(robot, k * H + H * setup.Omega, setup.Omega, pred[i], dis[i], (t0, t1))
    return Exp2(("SLC (K = 0)", f"GTC (K = {setup.exp2_k_gtc:g} H)"), ks, tuple(und), tuple(dis), pred, measured,
                offset, ordinary, sup, share, (t0, t1))


def _coriolis_share(robot, K_eff, Omega, q_pred, r: Result, window) -> float:
    """The Coriolis part -C(q, qd) Omega of Table 1's effective P-gain acting on the predicted
    deflection, relative to K_eff's action, on joint 2, over every tenth tick of the window
    (rules.coriolis_share)."""
    idx = np.flatnonzero((r.t >= window[0]) & (r.t < window[1]))[::10]
    action = [(robot.coriolis_matrix(r.q_des[i], r.qd_des[i]) @ (Omega * q_pred))[1] for i in idx]
    return _rules.coriolis_share(action, np.full(len(action), K_eff[1] * q_pred[1]))


# experiment 3 -----------------------------------------------------------------


@dataclass(frozen=True)
class Exp3:
    k_values: tuple
    results: tuple  # first seed per k
    K_eff: tuple  # (nv,) per k
    finished: np.ndarray  # (len(k), seeds)
    drift_after_release: np.ndarray  # (len(k), seeds) bool
    peak: np.ndarray  # (len(k), seeds) max ||q_err|| during the push [rad]
    remaining: np.ndarray  # (len(k), seeds) mean ||q_err|| over the last 0.5 s [rad]
    settle_time: np.ndarray  # (len(k), seeds) after release: time to within 10 % of the peak deviation [s] (inf: never)
    stiffness_k: tuple  # the k with K_eff > 0
    deflection: np.ndarray  # (len(stiffness_k), seeds, nv) at the end of the push [rad]
    predicted: np.ndarray  # (len(stiffness_k), seeds, nv) K_eff^-1 tau_ext at the end of the push
    band: np.ndarray  # (len(stiffness_k), seeds, nv) friction + noise + the unsettled transient (rules.stiffness_band)
    mismatched_deflection: np.ndarray  # the same on the CAD plant, measured from the pose before the push
    mismatched_predicted: np.ndarray  # the exact static equilibrium with the plant's gravity (pushed - at rest)
    mismatched_band: np.ndarray  # friction + noise + the unsettled transient, nothing else
    observer_error: np.ndarray  # (len(k), seeds, nv) |tau_hat - tau_ext| at the end of the push [Nm]
    observer_unmodelled_error: np.ndarray  # |tau_hat - F(tau_ext - tau_f - B qdd)|, F the observer's first-order filter
    observer_allowed: np.ndarray  # the largest 0.2 s mean of that difference before the push (noise)
    observer_friction: np.ndarray  # |tau_f| of the arm at the end of the push [Nm]
    sag_with_cad_plant: float  # ||q_err|| at the end with the CAD plant at zero stiffness, first seed [rad]
    gravity_mismatch: float  # ||g_cad - g_identified|| / ||g_identified|| at the pose (the nominal CAD set)
    observer_gain: float
    Omega: float
    # zero stiffness (k = -Omega), read over the last ZERO_STIFFNESS_SPAN s in ZERO_STIFFNESS_WINDOW s windows
    # (the first left out): on the model plant (the pushed run) and on the CAD plant (a hold, no push)
    exact_finished: Optional[np.ndarray] = None  # (seeds,)
    exact_windows_q: Optional[np.ndarray] = None  # (seeds, windows) RMS ||q_err|| [rad]
    exact_windows_qd: Optional[np.ndarray] = None
    cad_finished: Optional[np.ndarray] = None
    cad_windows_q: Optional[np.ndarray] = None
    cad_windows_qd: Optional[np.ndarray] = None
    sag: Optional[np.ndarray] = None  # (seeds,) ||q_err|| at the end on the CAD plant [rad]
    # elastic plant only (None on the rigid one): the motor-side static deflection on the model plant
    motor_deflection: Optional[np.ndarray] = None  # (len(stiffness_k), seeds, nv) theta change from before to the end of the push [rad]
    motor_predicted: Optional[np.ndarray] = None  # (K_eff^-1 - K_J^-1) tau_ext + K_J^-1 (g(q_end) - g(q_before)) (gtc.paper.elastic)
    motor_band: Optional[np.ndarray] = None
    series_predicted: Optional[np.ndarray] = None  # the hypothesis of a collocated motor-position loop, (K_eff^-1 + K_J^-1) tau_ext
    tau_end: Optional[np.ndarray] = None  # (len(stiffness_k), seeds, nv) tau_ext at the end of the push, model plant [Nm]
    mismatched_tau_end: Optional[np.ndarray] = None  # the same on the CAD plant

    @property
    def deflection_error(self) -> np.ndarray:
        """(len(k),) relative deflection error (first seed; nan where K_eff = 0), for the table."""
        out = np.full(len(self.k_values), math.nan)
        for i, k in enumerate(self.stiffness_k):
            d, p = self.deflection[i, 0], self.predicted[i, 0]
            out[self.k_values.index(k)] = np.linalg.norm(d - p) / np.linalg.norm(p)
        return out


def _friction_torque(friction: Friction, qd) -> np.ndarray:
    """tau_f of the plant's friction model at velocity qd [Nm], (..., nv) (signed)."""
    v, c = np.asarray(friction.viscous, float), np.asarray(friction.coulomb, float)
    return v * qd + c * np.tanh(qd / friction.velocity_scale)


def _friction_seen(setup: Setup, r: Result) -> np.ndarray:
    """The friction torque the link sees [Nm], (T, nv): the plant's (rigid), or on the elastic
    plant the link side's plus B_theta / B times the motor side's (Setup.seen_friction)."""
    f = _friction_torque(setup.friction, r.qd)
    if setup.elastic is not None and setup.elastic.motor_friction is not None:
        f = f + setup.shaped_ratio * _friction_torque(setup.elastic.motor_friction, r.theta_d)
    return f


def static_equilibrium(model: Robot, plant: Robot, K_eff, q_des, frame: str, force) -> np.ndarray:
    """q_err at rest under a force [N] at a frame's origin: the fixed point of
    K_eff q_err = g_model(q) - g_plant(q) + J(q)^T F, q = q_des + q_err (the static
    balance of (12) on a plant whose gravity may differ from the controller's model)."""
    e = np.zeros(model.nv)
    F = np.asarray(force, float)
    for _ in range(100):
        q = q_des + e
        tau = model.gravity(q) - plant.gravity(q) + model.frame_jacobian(q, frame)[:3].T @ F
        new = tau / K_eff
        if np.max(np.abs(new - e)) < 1e-13:
            return new
        e = new
    raise RuntimeError("static_equilibrium: the fixed-point iteration did not converge")


def settling_residue(plant: Robot, K_eff, H, Omega, friction: Friction, q, elapsed: float) -> float:
    """exp(-lambda elapsed) for the slowest mode of the closed loop linearized at rest,
    M q_err'' + (M Omega + H + D) q_err' + K_eff q_err = 0, with the friction's largest
    slope D = viscous + coulomb / velocity_scale (the tanh at zero velocity) as damping:
    the fraction of a step in the deflection that can remain after `elapsed` [s]."""
    n = plant.nv
    M = plant.mass_matrix(q)
    D = np.diag(np.asarray(friction.viscous, float) + np.asarray(friction.coulomb, float) / friction.velocity_scale)
    Minv = np.linalg.inv(M)
    A = np.block([[np.zeros((n, n)), np.eye(n)],
                  [-Minv @ np.diag(K_eff), -Minv @ (M @ np.diag(np.full(n, Omega)) + np.diag(H) + D)]])
    lam = float(np.min(-np.linalg.eigvals(A).real))
    return _rules.residue(lam, elapsed)


ZERO_STIFFNESS_SPAN = 3.0  # [s] Exp. 3's zero-stiffness reading: the last 3 s (after the release) ...
ZERO_STIFFNESS_WINDOW = 0.5  # [s] ... in half-second windows, the first left out (the release's transient)


def windows_rms(t, x, span: float, width: float) -> np.ndarray:
    """RMS of x over consecutive windows of `width` [s] covering the last `span` [s] of t, the
    first window left out."""
    n = int(round(span / width))
    start = t[-1] + (t[1] - t[0]) - span
    return np.array([_rms(x[(t >= start + i * width) & (t < start + (i + 1) * width)]) for i in range(1, n)])


def experiment3(setup: Setup, progress: Optional[Callable] = None) -> Exp3:
    robot, H, Om = setup.controller_robot, setup.H_interaction, setup.Omega
    push, S = setup.exp3_push, len(setup.seeds)
    nk, n = len(setup.exp3_k_values), robot.nv
    stiff_k = tuple(k for k in setup.exp3_k_values if k > -Om)
    res, Keffs = [], []
    finished, drift = np.zeros((nk, S), bool), np.zeros((nk, S), bool)
    peak, remaining, settle = (np.zeros((nk, S)) for _ in range(3))
    obs_err, obs_unmodelled, obs_allowed, obs_friction = (np.zeros((nk, S, n)) for _ in range(4))
    defl = {name: tuple(np.zeros((len(stiff_k), S, n)) for _ in range(4)) for name in ("model", "cad")}
    motor = tuple(np.zeros((len(stiff_k), S, n)) for _ in range(4))  # elastic: deflection, predicted, band, series
    exact_w = ([], [], [])  # finished, windows q, windows qd at k = -Omega on the model plant
    # the deflection is read over the last 0.2 s of the push, this long after the force is full
    elapsed = push.t_end - 0.2 - (push.t_start + push.rise)
    drawn = {seed: setup.for_seed(seed) for seed in setup.seeds}

    def run(k, s: Setup, seed, plant_robot, name, disturbances=(push,), max_error=1.0, q0=None):
        sc = Scenario(robot=robot, controller=_gtc(robot, k, Om, H), trajectory=Hold(setup.exp3_q), q0=q0,
                      duration=setup.exp3_duration, plant=s.plant(robot=plant_robot), disturbances=list(disturbances),
                      dt=setup.dt, seed=seed, observer_gain=setup.observer_gain, name=name, max_error=max_error)
        return simulate(sc, raise_on_failure=False)

    def zero_windows(r):
        return (windows_rms(r.t, np.linalg.norm(r.q_err, axis=1), ZERO_STIFFNESS_SPAN, ZERO_STIFFNESS_WINDOW),
                windows_rms(r.t, np.linalg.norm(r.qd_err, axis=1), ZERO_STIFFNESS_SPAN, ZERO_STIFFNESS_WINDOW))

    for i, k in enumerate(setup.exp3_k_values):
        _progress(progress, f"exp3: K = {k:g} H  [{i + 1}/{nk}], {S} seeds")
        Keff = np.diag(tuning.contact_stiffness(k * H, H, Om))
        Keffs.append(Keff)
        for j, seed in enumerate(setup.seeds):
            s = drawn[seed]
            for plant_name, plant_robot in (("model", s.interaction_plant_robot), ("cad", s.plant_robot)):
                if plant_name == "cad" and k not in stiff_k:
                    continue
                if k in stiff_k:
                    si = stiff_k.index(k)
                    # the exact static equilibria of the controller on this plant (its own gravity),
                    # before and during the push, and the slowest mode's residue
                    at_rest = static_equilibrium(robot, plant_robot, Keff, setup.exp3_q, push.frame, np.zeros(3))
                    pushed = static_equilibrium(robot, plant_robot, Keff, setup.exp3_q, push.frame, push.force)
                    residue = settling_residue(s.reduced_robot(plant_robot), Keff, H, Om, s.seen_friction(), setup.exp3_q,
                                               elapsed)
                # the run starts at rest: at the static equilibrium of the controller on this plant
                q0 = setup.exp3_q + (at_rest if k in stiff_k else 0.0)
                r = run(k, s, seed, plant_robot, f"exp3 K = {k:g} H" + (" CAD plant" if plant_name == "cad" else ""), q0=q0)
                m = _push_measures(r, push, s, plant_robot.armature - robot.armature)
                if plant_name == "model":
                    if j == 0:
                        res.append(r)
                    finished[i, j] = r.success
                    peak[i, j], remaining[i, j], settle[i, j], drift[i, j] = m["peak"], m["remaining"], m["settle"], m["drift"]
                    obs_err[i, j] = np.abs(m["tau_hat"] - m["tau_ext"])
                    obs_unmodelled[i, j] = np.abs(m["tau_hat"] - m["observer_expected"])
                    obs_allowed[i, j] = m["observer_floor"]
                    obs_friction[i, j] = np.abs(m["friction"])
                    if k <= -Om:
                        wq, wqd = zero_windows(r)
                        exact_w[0].append(r.success)
                        exact_w[1].append(wq)
                        exact_w[2].append(wqd)
                if k not in stiff_k:
                    continue
                d, p, b, tau = defl[plant_name]
                tau[si, j] = m["tau_ext"]
                if plant_name == "model":
                    # plant = model: the static equilibrium is K_eff^-1 tau_ext by construction
                    p[si, j] = m["tau_ext"] / Keff
                    d[si, j] = m["q_err_end"]
                else:
                    # the exact static equilibrium with the plant's own gravity, from the pose before the push
                    p[si, j] = pushed - at_rest
                    d[si, j] = m["q_err_end"] - m["q_err_before"]
                b[si, j] = _rules.stiffness_band(np.abs(m["friction"]) / Keff, m["q_err_std"], pushed - at_rest, residue)
                if setup.elastic is not None and plant_name == "model":
                    md, mp, mb, sp = motor
                    K_J = s.elastic.arrays(n)["stiffness"]
                    md[si, j] = m["theta_end"] - m["theta_before"]
                    dg = plant_robot.gravity(setup.exp3_q + m["q_err_end"]) - plant_robot.gravity(setup.exp3_q + m["q_err_before"])
                    mp[si, j] = m["tau_ext"] / Keff - m["tau_ext"] / K_J + dg / K_J
                    sp[si, j] = m["tau_ext"] / Keff + m["tau_ext"] / K_J
                    # the link's band, plus what the friction and the noise do to the spring
                    mb[si, j] = b[si, j] + np.abs(m["friction"]) / K_J + _rules.NOISE_SIGMAS * m["theta_std"]
    # zero stiffness on the CAD plant: a hold without a push, the gravity-model error unresisted
    _progress(progress, "exp3: zero stiffness on the CAD plant")
    cad = [run(-Om, drawn[seed], seed, drawn[seed].plant_robot, "exp3 sag", disturbances=(), max_error=3.0)
           for seed in setup.seeds]
    cad_w = [zero_windows(r) for r in cad]
    g_id, g_cad = robot.gravity(setup.exp3_q), setup.plant_robot.gravity(setup.exp3_q)
    sag = np.array([np.linalg.norm(r.q_err[-1]) for r in cad])
    return Exp3(tuple(setup.exp3_k_values), tuple(res), tuple(Keffs), finished, drift, peak, remaining, settle,
                stiff_k, *defl["model"][:3], *defl["cad"][:3], obs_err, obs_unmodelled, obs_allowed, obs_friction,
                float(sag[0]), float(np.linalg.norm(g_cad - g_id) / np.linalg.norm(g_id)), setup.observer_gain, Om,
                np.array(exact_w[0], bool), _stack(exact_w[1]), _stack(exact_w[2]),
                np.array([r.success for r in cad], bool), _stack([w[0] for w in cad_w]), _stack([w[1] for w in cad_w]), sag,
                *(motor if setup.elastic is not None else (None,) * 4),
                tau_end=defl["model"][3], mismatched_tau_end=defl["cad"][3])


def _push_measures(r: Result, push: FramePush, setup: Setup, armature_gap) -> dict:
    """What the Exp. 3 rules need from one pushed hold (see gtc.paper.verdicts).
    armature_gap: (nv,) the plant's armature minus the controller model's [kg m^2]."""
    t, e = r.t, np.linalg.norm(r.q_err, axis=1)
    before = (t >= push.t_start - 0.5) & (t < push.t_start)
    end = (t >= push.t_end - 0.2) & (t < push.t_end)
    during = (t >= push.t_start) & (t < push.t_end)
    last, previous = t >= t[-1] - 0.5, (t >= t[-1] - 1.0) & (t < t[-1] - 0.5)
    base, sigma = e[before].mean(), e[before].std()
    p = e[during].max()
    # what the observer should report (theory of the momentum observer): a first-order filter
    # of gain K_O of every torque its model lacks, tau_ext - tau_f - B qdd (the plant's friction
    # and armature), computed here from the plant's true state
    qdd = np.gradient(r.qd, setup.dt, axis=0)
    friction = _friction_seen(setup, r)
    unmodelled = r.tau_ext - friction - armature_gap * qdd
    if r.tau_J is not None:
        # the elastic plant: the link is driven by the spring torque tau_J, not by the command
        unmodelled = r.tau_ext - _friction_torque(setup.friction, r.qd) + (r.tau_J - r.tau_cmd)
    filtered = np.zeros_like(unmodelled)
    a = setup.observer_gain * setup.dt
    for i in range(1, len(t)):
        filtered[i] = filtered[i - 1] + a * (unmodelled[i - 1] - filtered[i - 1])
    gap = r.tau_ext_hat - filtered
    # the largest 0.2 s average of that gap before any push: the observer's noise
    w = int(round(0.2 / setup.dt))
    pre = gap[(t >= 0.2) & (t < push.t_start)]
    means = np.array([pre[i:i + w].mean(axis=0) for i in range(0, max(len(pre) - w, 0) + 1, max(w // 4, 1))])
    return {
        "peak": p, "remaining": e[last].mean(), "settle": _rules.settle_time(t, e, push.t_end, base, p),
        "drift": _rules.grows_after_release(e[last].mean(), e[previous].mean(), sigma),
        "q_err_end": r.q_err[end].mean(axis=0), "q_err_before": r.q_err[before].mean(axis=0),
        "q_err_std": r.q_err[before].std(axis=0),
        "theta_end": None if r.theta is None else r.theta[end].mean(axis=0),
        "theta_before": None if r.theta is None else r.theta[before].mean(axis=0),
        "theta_std": None if r.theta is None else r.theta[before].std(axis=0),
        "tau_ext": r.tau_ext[end].mean(axis=0), "tau_hat": r.tau_ext_hat[end].mean(axis=0),
        "friction": friction[end].mean(axis=0), "observer_expected": filtered[end].mean(axis=0),
        # the noise of a 0.2 s mean: the pre-push maximum, or 3 standard deviations of the mean
        # of a first-order filtered noise (correlation time 1 / K_O) over the window itself
        "observer_floor": np.maximum(np.abs(means).max(axis=0),
                                     _rules.NOISE_SIGMAS * gap[end].std(axis=0) * math.sqrt(2 / (setup.observer_gain * 0.2))),
    }


# theory ----------------------------------------------------------------------


@dataclass(frozen=True)
class Theory:
    alpha: float
    decay: Result  # H = alpha M, Omega = alpha on an ideal plant, at decay_dts[0]
    decay_dts: tuple  # (dt, dt / 2)
    decay_rates: tuple  # fitted rate of V(t) at each dt [1/s]
    decay_max_rel_dev: tuple  # max |V / (V0 exp(-2 alpha t)) - 1| while V > 1e-6 V0, at each dt
    gammas: tuple
    gamma_runs: tuple  # constant external torque at the pose, per gamma
    gamma_deflection: np.ndarray  # (len(gammas), nv) q_err at the end [rad]
    gamma_predicted: np.ndarray  # (len(gammas), nv) K_eff^-1 tau (nan at gamma = -1)
    gamma_tolerance: np.ndarray  # (len(gammas), nv) the slow pole's residue at the end
    gamma_growth: np.ndarray  # ||q_err|| at the end over at the middle
    gamma_linear_growth: float  # the same for a linear drift from the torque's onset
    plant: str = "rigid"

    @property
    def decay_rate_fit(self) -> float:
        return self.decay_rates[0]


def _slowest_rate(robot: Robot, K, Omega, H, q) -> float:
    """The slowest decay rate [1/s] of (13)-(14) linearized at rest at q:
    q_err' = s - Omega q_err, M s' = -H s - K q_err."""
    n = robot.nv
    Minv = np.linalg.inv(robot.mass_matrix(q))
    A = np.block([[-np.diag(Omega), np.eye(n)], [-Minv @ np.diag(K), -Minv @ np.diag(H)]])
    return float(np.min(-np.linalg.eigvals(A).real))


def theory(setup: Setup, progress: Optional[Callable] = None) -> Theory:
    # an ideal plant: the controller's model with armature on both sides, no realism
    robot = Robot.lwr4plus("identified", armature=ARMATURE)
    link = Robot.lwr4plus("identified")
    # the elastic plant, ideal (no noise, no friction): its link is the identified set, the rigid arm it
    # reduces to has armature B_theta (Setup.reduced_robot); eq. (30) is stated for a model equal to
    # the plant, so the decay's controller uses that reduced model
    reduced = setup.reduced_robot(link)

    def ideal(dt, torque_rate=None):
        if setup.elastic is None:
            return PlantSpec()
        # the decay: the torque loop at the control rate (dt below its 1/3 ms period: near continuous
        # time, as the check means); the gamma runs: at its own rate
        ej = dataclasses.replace(setup.elastic, torque_noise_std=0.0, motor_friction=None,
                                 torque_rate=float(torque_rate or round(1 / dt)))
        return PlantSpec(robot=link, model="elastic", elastic=ej)

    alpha = setup.theory_alpha
    q_hold = np.array([0.0, 0.6, 0.0, -1.2, 0.0, 0.8, 0.0])
    _progress(progress, "theory: V = V(0) exp(-2 alpha t), at two control periods")
    dts = (1e-4, 5e-5)  # close to continuous time, so eq. (30) is tested and not the hold
    model = robot if setup.elastic is None else reduced
    ctrl = GTC(model, K=20 * np.array(ARMATURE), Omega=alpha, H=InertiaScaled(alpha))
    rates, devs, decay = [], [], None
    for dt in dts:
        r = simulate(Scenario(robot=model, controller=ctrl, trajectory=Hold(q_hold), duration=1.5, dt=dt, plant=ideal(dt),
                              q0=q_hold + 0.05, name=f"theory decay dt = {dt:g}"))
        ok = r.V > 1e-6 * r.V[0]
        rates.append(float(-np.polyfit(r.t[ok], np.log(r.V[ok]), 1)[0]))
        devs.append(float(np.max(np.abs(r.V[ok] / (r.V[0] * np.exp(-2 * alpha * r.t[ok])) - 1))))
        decay = decay or r
    # a constant torque on joints 2 and 4 from t_on; gamma > -1 settles at K_eff^-1 tau,
    # gamma = -1 (no restoring stiffness) drifts
    gammas = (-0.5, -0.9, -1.0)
    H, Om = setup.H_interaction, setup.Omega
    tau = np.array([0.0, 0.5, 0.0, 0.3, 0.0, 0.0, 0.0])
    t_on, T = 0.1, 12.0
    runs, defl, pred, tol, growth = [], [], [], [], []
    for g in gammas:
        _progress(progress, f"theory: gamma = {g:g}")
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            c = GTC(robot if setup.elastic is None else link, K=g * H * Om, Omega=Om, H=H, allow_uncertified=g <= -1)
        sc = Scenario(robot=c.robot, controller=c, trajectory=Hold(q_hold), duration=T,
                      dt=setup.dt, plant=ideal(setup.dt, None if setup.elastic is None else setup.elastic.torque_rate),
                      disturbances=[Step(j, tau[j], t_on) for j in (1, 3)], max_error=3.0, name=f"theory gamma = {g:g}")
        rr = simulate(sc, raise_on_failure=False)
        runs.append(rr)
        e = np.linalg.norm(rr.q_err, axis=1)
        defl.append(rr.q_err[-1])
        growth.append(e[-1] / e[e.size // 2])
        if g > -1:
            p = tuning.static_deflection(g * H * Om, H, Om, tau)
            lam = _slowest_rate(robot if setup.elastic is None else reduced, g * H * Om, np.full(robot.nv, Om), H, q_hold)
            # the slow pole's residue at the end, and the simulation's relative precision
            tol.append(np.full(robot.nv, np.linalg.norm(p) * (math.exp(-lam * (rr.t[-1] - t_on)) + 1e-9)))
        else:
            p = np.full(robot.nv, math.nan)
            tol.append(np.full(robot.nv, math.nan))
        pred.append(p)
    t_end = T - setup.dt
    linear = (t_end - t_on) / ((T / 2) - t_on)
    return Theory(alpha, decay, dts, tuple(rates), tuple(devs), gammas, tuple(runs), np.array(defl), np.array(pred),
                  np.array(tol), np.array(growth), float(linear), setup.label)


# task space (Sec. 3.3) ---------------------------------------------------------


@dataclass(frozen=True)
class TaskSpace:
    stiffness: tuple  # K_x scale of the position rows [N/m]
    results: tuple  # first seed per stiffness
    rms_position: np.ndarray  # (len(stiffness), seeds) [m]
    final_position: np.ndarray  # (len(stiffness), seeds) norm of the final flange error [m]
    finished: np.ndarray  # (len(stiffness), seeds)
    final_error: np.ndarray  # (len(stiffness), seeds, 3) flange position error at the end (mean over 0.2 s) [m]
    predicted: np.ndarray  # (len(stiffness), seeds, 3) static deflection under the plant's model mismatch
    band: np.ndarray  # (len(stiffness), seeds, 3) what Coulomb friction can add
    q0: np.ndarray


def _task_jacobian(ctrl, q) -> np.ndarray:
    """J(q) of the task coordinates, (m, nv): xd = J qd column by column."""
    n = q.size
    return np.column_stack([ctrl.task_state(q, np.eye(n)[j])[1] for j in range(n)])


def task_space(setup: Setup, progress: Optional[Callable] = None) -> TaskSpace:
    """The LWR's flange on a circle (pose + elbow joint e1, m = n = 7), on the
    Exps. 1-2 plant, with a soft and a stiff task-space K_x."""
    from ..control.task import CartesianCircle, TaskGTC

    robot = setup.controller_robot
    q0 = np.array([0.1, 0.6, 0.1, -1.2, 0.2, 0.8, 0.1])
    probe = TaskGTC(robot, frame="lwr_link_7", orientation=True, joints=["e1"], K=1.0, Omega=1.0, H=1.0)
    x0, _ = probe.task_state(q0, np.zeros(7))
    duration = setup.task_duration
    # a 10 cm circle in the y-z plane that starts (angle 0: +z of the center) at the flange
    circle = CartesianCircle(center=x0[:3] - [0, 0, 0.1], radius=0.1, normal=[1, 0, 0], duration=duration - 1.0,
                             start_angle=0.0, euler=x0[3:6], joints=list(x0[6:]))
    stiff, S = (500.0, 5000.0), len(setup.seeds)
    results, finished = [], np.zeros((2, S), bool)
    rms, final = np.zeros((2, S)), np.zeros((2, S))
    fe, pred, band = np.zeros((2, S, 3)), np.zeros((2, S, 3)), np.zeros((2, S, 3))
    for i, k in enumerate(stiff):
        _progress(progress, f"task space: K_x = {k:g} N/m  [{i + 1}/2], {S} seeds")
        ctrl = TaskGTC(robot, frame="lwr_link_7", orientation=True, joints=["e1"], K=[k] * 3 + [k / 10] * 3 + [k / 10],
                       Omega=20.0, H=[30, 30, 30, 10, 5, 2, 2])
        for j, seed in enumerate(setup.seeds):
            sd = setup.for_seed(seed)
            sc = Scenario(robot=robot, controller=ctrl, trajectory=circle, duration=duration, plant=sd.plant(),
                          dt=setup.dt, seed=seed, q0=q0, name=f"task K_x = {k:g}")
            r = simulate(sc, raise_on_failure=False)
            if j == 0:
                results.append(r)
            finished[i, j] = r.success
            rms[i, j], final[i, j] = r.metrics["rms_position_err"], r.metrics["final_position_err"]
            end = r.t >= r.t[-1] - 0.2
            fe[i, j] = r.x_err[end, :3].mean(axis=0)
            # the static equilibrium of (34) at rest: (J^T K_x + H_x J^-1 Omega_x) x_err = g_model - g_plant + tau_f
            q = r.q[-1]
            J = _task_jacobian(ctrl, q)
            A = J.T @ np.diag(ctrl.K) + np.diag(ctrl.H) @ np.linalg.solve(J, np.diag(ctrl.Omega))
            Ainv = np.linalg.inv(A)
            pred[i, j] = (Ainv @ (robot.gravity(q) - sd.plant_robot.gravity(q)))[:3]
            band[i, j] = (np.abs(Ainv) @ np.broadcast_to(np.asarray(sd.friction.coulomb, float), (robot.nv,)))[:3]
    return TaskSpace(stiff, tuple(results), rms, final, finished, fe, pred, band, q0)


# verdicts ----------------------------------------------------------------------


def verdicts(e1: Optional[Exp1] = None, e2: Optional[Exp2] = None, e3: Optional[Exp3] = None, th: Optional[Theory] = None,
             ts: Optional[TaskSpace] = None, stability=None) -> list[rules.Verdict]:
    """Every rule of gtc.paper.verdicts applied to the measurements (stability: a
    gtc.paper.elastic.Stability of the setup's plant)."""
    out = []
    if e1 is not None:
        k = np.asarray(e1.k_values, float)
        pos = k >= 0
        out.append(rules.exp1_position_falls(k, e1.rms_q))
        out += rules.exp1_velocity_unchanged(k[pos], e1.rms_q[pos], e1.rms_qd_measured[pos], e1.rms_qd[pos],
                                             e1.rms_qd_noise_free[pos], e1.rms_qd_noise_part[pos])
        out += rules.exp1_negative_k(k, e1.rms_q, e1.rms_qd, e1.Omega)
        out += rules.exp1_stability(k, e1.finished, e1.per_period_q, e1.per_period_qd, e1.Omega, e1.period)
        z = int(np.flatnonzero(k <= -e1.Omega)[0])
        out += rules.zero_stiffness("Exp. 1", e1.exact_finished, e1.exact_per_period_q, e1.exact_per_period_qd,
                                    e1.finished[z], e1.per_period_q[z], e1.per_period_qd[z], e1.period,
                                    scales=e1.gravity_scales, drifting=e1.gravity_drifts)
        dc = e1.delay_check
        out.append(rules.exp1_delay(dc["rms_qd"], dc["saturated_ticks"], max(dc["radius"]), dc["delay_ticks"], e1.plant))
    if e2 is not None:
        out.append(rules.exp2_deflection_paper_way(e2.labels, e2.predicted[:, 1], e2.measured, e2.offset))
        out.append(rules.exp2_superposition(e2.labels, e2.superposition, e2.coriolis_share))
    if e3 is not None:
        out.append(rules.exp3_stable(e3.k_values, e3.finished, e3.drift_after_release))
        out.append(rules.exp3_remaining(e3.k_values, e3.remaining, e3.peak, e3.Omega))
        out += rules.exp3_smaller_faster(e3.k_values, e3.peak, e3.settle_time)
        K = [e3.K_eff[e3.k_values.index(kk)] for kk in e3.stiffness_k]
        out.append(rules.exp3_stiffness("model", e3.stiffness_k, e3.deflection, e3.predicted, e3.band, True, e3.tau_end, K))
        out.append(rules.exp3_stiffness("mismatched", e3.stiffness_k, e3.mismatched_deflection,
                                        e3.mismatched_predicted, e3.mismatched_band, False, e3.mismatched_tau_end, K))
        out.append(rules.exp3_observer(e3.k_values, e3.observer_error, e3.observer_unmodelled_error, e3.observer_allowed,
                                       e3.observer_friction, e3.observer_gain))
        out += rules.zero_stiffness("Exp. 3", e3.exact_finished, e3.exact_windows_q, e3.exact_windows_qd, e3.cad_finished,
                                    e3.cad_windows_q, e3.cad_windows_qd, ZERO_STIFFNESS_WINDOW, "windows",
                                    mismatch=e3.gravity_mismatch,
                                    extra=f"; the arm sags {_interval(e3.sag, 1, '.2f')} rad by the end")
        if e3.motor_deflection is not None:
            out.append(rules.exp3_motor_side(e3.stiffness_k, e3.motor_deflection, e3.motor_predicted, e3.motor_band,
                                             e3.series_predicted))
    if th is not None:
        out.append(rules.theory_decay(th.alpha, th.decay_dts, th.decay_rates, th.decay_max_rel_dev, th.plant))
        inside = np.asarray(th.gammas) > -1
        out.append(rules.theory_gamma(np.asarray(th.gammas)[inside], th.gamma_deflection[inside], th.gamma_predicted[inside],
                                      th.gamma_tolerance[inside], identity=th.plant == "rigid"))
        for g, gr in zip(np.asarray(th.gammas)[~inside], th.gamma_growth[~inside]):
            out.append(rules.theory_gamma_boundary(float(g), float(gr), th.gamma_linear_growth))
    if stability is not None:
        out.append(rules.stability_paper_gains(stability.plant, stability.cases, stability.radius, stability.finished,
                                               stability.delay_ticks))
    if ts is not None:
        out.append(rules.task_tracks(ts.stiffness, ts.finished, ts.final_error, ts.predicted, ts.band))
        out.append(rules.task_stiffer(ts.stiffness, ts.rms_position))
    return out
