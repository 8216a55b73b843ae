"""Is the elastic plant's stability answer about elasticity? (issue 25, item 6)

The paper's gains (Exps. 1 and 3, K = k H, k > -Omega) at 1 kHz with one tick
of measurement delay are unstable on the rigid plant with the invented
armature (gtc.paper.experiments.ARMATURE, 0.05 kg m^2 on joints 1-2) and
stable on the elastic plant. The elastic plant differs in two ways: springs
K_J, and a torque loop that makes the motor look like B_theta = B / 4 (about
17 times the invented armature on joints 1-4). This study tells the two apart:

    s = study(quick=False)          # (a) - (c) below
    print("\\n".join(lines(s)))      # every radius, the threshold armature
    v = verdict(s)                  # "stability.inertia_or_elasticity"

(a) the rigid plant with armature = B_theta (the elastic setup's shaped inertia,
    per joint): the sampled-data radius of every gain set
    (tuning.sampled_data_margin through gtc.paper.elastic.stability, the same
    analysis as stability.paper_gains), and one simulated delayed run per Exp. 1
    gain set (k > -Omega, the first noise seed), on this plant and, for
    contrast, on the invented armature;
(b) the rigid plant with the armature on the geometric path from the invented
    set to B, a(t) = ARMATURE^(1 - t) B^t per joint, t in [0, 1]: the worst
    radius per point, and per joint the smallest armature on the path at which
    every gain set is stable there (bisection in t; the rigid analysis is joint
    by joint, M_ii(q) + a_i, so each joint is bisected on its own);
(c) the elastic plant over B_theta in (0.1, 0.25, 1) B (the documented range
    0.1 B .. B) x K_J in (1e4, 1.5e4, 2e4) Nm/rad (the paper's 10k-20k),
    keeping the torque loop's design rule: D = 2 zeta sqrt(K_J B_theta) - D_J
    with zeta = 0.7 (gtc.models.lwr4plus_elastic) is redesigned at every point;
    and the rigid plant with armature = each B_theta beside it.

quick=True uses the quick setups (their trajectory, 8 instead of 30 sampled
configurations, fewer points on the path). The rigid analysis models each joint
as M_ii x'' = u with the true delayed velocity and the plant's M_ii in the
velocity gain H + M Omega (the controller's model has no armature: the simulated
runs carry that difference); the elastic one adds the springs,
the 3 kHz torque loop, the motor friction and the filtered-difference velocity
(tuning.elastic_sampled_data_margin). The simulated runs have all of the rigid
plant's friction, noise, velocity filter and torque limits.
"""

from __future__ import annotations

import dataclasses
import math
import time
import warnings
from dataclasses import dataclass
from typing import Callable, Optional

import numpy as np

from . import elastic as el
from . import experiments as ex
from . import verdicts
from ..models import lwr4plus_elastic as lwr
from ..simulation.scenario import Scenario, simulate

SHAPED_RATIOS = (0.1, lwr.SHAPED_RATIO, 1.0)  # B_theta / B: the documented range 0.1 B .. B and its value 0.25
STIFFNESSES = (1e4, lwr.STIFFNESS[0], 2e4)  # K_J [Nm/rad]: the paper's "around 10k to 20k" and the value 1.5e4
PATH_POINTS = 5  # points t of the armature path (quick: 3)
BISECTION_STEPS = 12  # the threshold on the path to 2^-12 in t


@dataclass(frozen=True)
class StabilityStudy:
    """The paper's gains at 1 kHz with delay_ticks of delay: rigid plant with several armatures,
    elastic plant over B_theta x K_J. Radii are the spectral radius on the worst joint, worst
    configuration (< 1 decays); cases are the gain sets' labels, the same on every plant."""

    cases: tuple  # ("Exp. 1 k = -25", ...): Exps. 1 and 3, k > -Omega
    joint_names: tuple
    delay_ticks: int
    dt: float  # [s]
    samples: int  # sampled configurations of every analysis
    invented_armature: np.ndarray  # (nv,) the rigid setup's ARMATURE [kg m^2]
    shaped_inertia: np.ndarray  # (nv,) B_theta of the elastic setup [kg m^2]
    motor_inertia: np.ndarray  # (nv,) B [kg m^2]
    # (a) the rigid plant with the invented armature and with armature B_theta
    rigid_invented: np.ndarray  # (cases,)
    rigid_shaped: np.ndarray  # (cases,)
    rigid_shaped_joint: tuple  # (cases,) the worst joint's name
    run_k: tuple  # Exp. 1's k of the simulated runs (k > -Omega)
    run_finished: np.ndarray  # (2, runs) bool: [invented, B_theta]
    run_saturated: np.ndarray  # (2, runs) ticks with a torque at its limit
    run_rms_q: np.ndarray  # (2, runs) RMS ||q_err|| [rad]
    run_rms_qd: np.ndarray  # (2, runs) RMS ||qd_err|| [rad/s]
    # (b) the armature path a(t) = ARMATURE^(1 - t) B^t
    path_t: np.ndarray  # (points,)
    path_armature: np.ndarray  # (points, nv) [kg m^2]
    path_radius: np.ndarray  # (points, cases)
    # (nv,) per joint the smallest armature on the path with every radius < 1 there [kg m^2]: the invented
    # value where that is already stable, nan where not even B is
    threshold_armature: np.ndarray
    # (c) the grid
    shaped_ratios: tuple  # B_theta / B
    stiffnesses: tuple  # K_J [Nm/rad]
    elastic_radius: np.ndarray  # (ratios, stiffnesses, cases)
    rigid_at_shaped: np.ndarray  # (ratios, cases): the rigid plant with armature = that B_theta
    elapsed: float  # [s]

    @property
    def documented(self) -> tuple:
        """(i, j): the grid point of the documented joints (B_theta = 0.25 B, K_J = 1.5e4 Nm/rad,
        gtc.models.lwr4plus_elastic), the elastic plant of gtc.paper.elastic.elastic_setup."""
        return list(self.shaped_ratios).index(lwr.SHAPED_RATIO), list(self.stiffnesses).index(lwr.STIFFNESS[0])

    @property
    def elastic_worst(self) -> np.ndarray:
        """(ratios, stiffnesses) the worst radius over the gain sets."""
        return self.elastic_radius.max(axis=-1)

    @property
    def run_stable(self) -> np.ndarray:
        """(2, runs) finished with no torque at its limit: the linear loop's answer (a run held at the
        torque limits is bounded by the saturation, not by the gains)."""
        return self.run_finished & (self.run_saturated == 0)

    @property
    def path_worst(self) -> np.ndarray:
        """(points,) the worst radius over the gain sets along the path."""
        return self.path_radius.max(axis=-1)


def path_armature(invented, B, t) -> np.ndarray:
    """(len(t), nv) the geometric path ARMATURE^(1 - t) B^t [kg m^2] (t = 0: invented, 1: B)."""
    t = np.atleast_1d(np.asarray(t, float))[:, None]
    return np.asarray(invented, float) ** (1 - t) * np.asarray(B, float) ** t


def designed_joints(joints, shaped_ratio: float, stiffness: float):
    """joints (gtc.ElasticJoints) with B_theta = shaped_ratio B and K_J = stiffness [Nm/rad] on every
    joint, the torque damping redesigned by the LWR's rule D = 2 zeta sqrt(K_J B_theta) - D_J
    (zeta = gtc.models.lwr4plus_elastic.TORQUE_LOOP_DAMPING_RATIO)."""
    n = np.size(joints.motor_inertia)
    p = joints.arrays(n)
    Bt = shaped_ratio * p["motor_inertia"]
    K_J = np.full(n, float(stiffness))
    D = 2 * lwr.TORQUE_LOOP_DAMPING_RATIO * np.sqrt(K_J * Bt) - p["damping"]
    return dataclasses.replace(joints, stiffness=K_J, shaped_inertia=Bt, torque_damping=D)


def rigid_setup(armature, *, quick: bool = False) -> ex.Setup:
    """paper_setup() with the plants' armature replaced (both link models: CAD for Exps. 1-2,
    identified for Exp. 3) [kg m^2]; everything else, the controller's model included, unchanged."""
    base = ex.paper_setup(quick=quick)
    a = np.asarray(armature, float)
    return dataclasses.replace(
        base, plant_robot=base.plant_robot.rebuilt(base.plant_robot.urdf, armature=a, source=f"{base.plant_robot.source}, armature varied"),
        interaction_plant_robot=base.interaction_plant_robot.rebuilt(
            base.interaction_plant_robot.urdf, armature=a, source=f"{base.interaction_plant_robot.source}, armature varied"))


def _runs(setup: ex.Setup):
    """One delayed Exp. 1 run per gain set k > -Omega (the first seed): finished, saturated ticks,
    RMS ||q_err||, RMS ||qd_err||."""
    delayed = dataclasses.replace(setup.measurement, delay_ticks=el.DELAY_TICKS)
    robot, traj = setup.controller_robot, setup.trajectory
    out = []
    for k in setup.k_values:
        if k <= -setup.Omega:
            continue
        sc = Scenario(robot=robot, controller=ex._gtc(robot, k, setup.Omega, setup.H_tracking), trajectory=traj,
                      duration=traj.duration, plant=setup.plant(measurement=delayed), dt=setup.dt, seed=setup.seeds[0],
                      max_error=3.0, name=f"stability K = {k:g} H")
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # runs predicted unstable are run on purpose
            r = simulate(sc, raise_on_failure=False)
        out.append((r.success, r.saturated_ticks, r.metrics["rms_q_err"], r.metrics["rms_qd_err"]))
    return np.array(out, float).T


def study(*, quick: bool = False, progress: Optional[Callable] = None, samples: Optional[int] = None) -> StabilityStudy:
    """(a) - (c) of the module docstring. samples: configurations of every analysis (None: those
    of gtc.paper.elastic.stability, 8 quick / 30 full)."""
    started = time.perf_counter()
    esetup = el.elastic_setup(quick=quick)
    base = ex.paper_setup(quick=quick)
    n = base.controller_robot.nv
    p = esetup.elastic.arrays(n)
    B = p["motor_inertia"]
    Bt = B if p["shaped_inertia"].size == 0 else p["shaped_inertia"]
    invented = np.asarray(ex.ARMATURE, float)

    def rigid(armature):
        return el.stability(rigid_setup(armature, quick=quick), samples=samples)

    # (a) the invented armature and B_theta
    ex._progress(progress, "stability study: the rigid plant with the invented armature and with armature B_theta")
    inv, shaped = rigid(invented), rigid(Bt)
    ex._progress(progress, "stability study: delayed Exp. 1 runs on both")
    runs = np.stack([_runs(rigid_setup(a, quick=quick)) for a in (invented, Bt)])
    # (b) the path and, per joint, the armature at which every gain set is stable there
    ex._progress(progress, "stability study: the armature from the invented set to B")
    t = np.linspace(0.0, 1.0, 3 if quick else PATH_POINTS)
    arm = path_armature(invented, B, t)
    on_path = [rigid(a) for a in arm]
    joint_worst = np.array([s.joint_radius.max(axis=0) for s in on_path])  # (points, nv)
    stable = joint_worst < 1.0
    threshold = np.full(n, math.nan)
    lo, hi = np.zeros(n), np.ones(n)
    for j in range(n):
        if stable[0, j]:
            threshold[j] = invented[j]
        elif stable[-1, j]:
            i = int(np.flatnonzero(stable[:, j])[0])  # the first stable point after an unstable one
            lo[j], hi[j] = t[i - 1], t[i]
    todo = np.flatnonzero(np.isnan(threshold) & stable[-1])
    # the rigid analysis is joint by joint (M_ii(q) + a_i): every joint bisects at once, each on its own t
    for _ in range(BISECTION_STEPS if todo.size else 0):
        mid = 0.5 * (lo + hi)
        a = np.array([path_armature(invented[j], B[j], mid[j])[0, 0] for j in range(n)])
        ok = rigid(a).joint_radius.max(axis=0) < 1.0
        hi = np.where(ok, mid, hi)
        lo = np.where(ok, lo, mid)
    for j in todo:
        threshold[j] = path_armature(invented[j], B[j], hi[j])[0, 0]
    # (c) the elastic grid, and the rigid plant at each B_theta
    ex._progress(progress, f"stability study: the elastic plant over {len(SHAPED_RATIOS)} B_theta x {len(STIFFNESSES)} K_J")
    grid = np.array([[el.stability(dataclasses.replace(esetup, elastic=designed_joints(esetup.elastic, r, K)),
                                   samples=samples).radius for K in STIFFNESSES] for r in SHAPED_RATIOS])
    rigid_at = np.array([rigid(r * B).radius for r in SHAPED_RATIOS])
    return StabilityStudy(
        inv.cases, tuple(base.controller_robot.joint_names), el.DELAY_TICKS, base.dt,
        (8 if quick else 30) if samples is None else samples, invented, Bt, B, inv.radius, shaped.radius,
        shaped.worst_joint, tuple(k for k in base.k_values if k > -base.Omega), runs[:, 0].astype(bool),
        runs[:, 1].astype(int), runs[:, 2], runs[:, 3], t, arm, np.array([s.radius for s in on_path]), threshold,
        SHAPED_RATIOS, STIFFNESSES, grid, rigid_at, time.perf_counter() - started)


def verdict(s: StabilityStudy) -> verdicts.Verdict:
    """The study's answer (gtc.paper.verdicts.stability_inertia_or_elasticity)."""
    return verdicts.stability_inertia_or_elasticity(
        s.cases, s.rigid_invented, s.rigid_shaped, s.run_stable[1], s.shaped_ratios, s.stiffnesses, s.elastic_radius,
        s.rigid_at_shaped, s.threshold_armature, s.shaped_inertia, s.joint_names, s.delay_ticks, s.invented_armature)


def lines(s: StabilityStudy) -> list[str]:
    """The study's numbers as text: per gain set the radius on each plant, the simulated runs, the
    path, the threshold armature per joint and the elastic grid."""
    out = [f"the paper's gains at {1 / s.dt:g} Hz with {s.delay_ticks} tick of delay: spectral radius on the worst joint "
           f"(< 1 decays), worst of {s.samples} sampled configurations",
           f"{'gain set':<18}{'rigid, invented':>17}{'rigid, B_theta':>16}{'elastic':>10}"]
    i, j = s.documented
    for c, a, b, e in zip(s.cases, s.rigid_invented, s.rigid_shaped, s.elastic_radius[i, j]):
        out.append(f"{c:<18}{a:>17.5f}{b:>16.5f}{e:>10.5f}")
    out.append(f"(elastic: B_theta = {s.shaped_ratios[i]:g} B, K_J = {s.stiffnesses[j]:g} Nm/rad)")
    out.append("delayed Exp. 1 runs on the rigid plant (k: finished, saturated ticks, RMS q_err [mrad], RMS qd_err [mrad/s]):")
    for name, row in (("invented", 0), ("B_theta", 1)):
        out.append(f"  {name:<9}" + "; ".join(
            f"k = {k:g}: {'yes' if f else 'NO'}, {sat}, {1e3 * q:.2f}, {1e3 * qd:.2f}" for k, f, sat, q, qd in
            zip(s.run_k, s.run_finished[row], s.run_saturated[row], s.run_rms_q[row], s.run_rms_qd[row])))
    out.append("armature path ARMATURE^(1-t) B^t: t, worst radius over the gain sets")
    out += [f"  t = {t:.2f}: {w:.5f}  (armature " + ", ".join(f"{x:.3g}" for x in a) + ")"
            for t, w, a in zip(s.path_t, s.path_worst, s.path_armature)]
    out.append("per joint the smallest armature on the path with every radius < 1 [kg m^2] (<=: already at the "
               "invented value; B_theta beside it): " + ", ".join(f"{n} {'<= ' if a == i else ''}{a:.3g} ({bt:.3g})" for n, a, bt, i in
                                        zip(s.joint_names, s.threshold_armature, s.shaped_inertia, s.invented_armature)))
    out.append("elastic plant, worst radius over the gain sets; the rigid plant with armature = B_theta in the last column")
    out.append(f"{'B_theta / B':<12}" + "".join(f"{'K_J = ' + format(K, 'g'):>14}" for K in s.stiffnesses) + f"{'rigid':>10}")
    for r, row, rr in zip(s.shaped_ratios, s.elastic_worst, s.rigid_at_shaped.max(axis=-1)):
        out.append(f"{r:<12g}" + "".join(f"{x:>14.5f}" for x in row) + f"{rr:>10.5f}")
    out.append(f"study time {s.elapsed:.1f} s")
    return out


def arrays(s: StabilityStudy) -> dict:
    """The raw arrays (for np.savez)."""
    return {f.name: np.asarray(getattr(s, f.name)) for f in dataclasses.fields(s)}
