"""The paper's Section 4 on the elastic LWR (issue 13, item 6): the same
experiments and rules as on the rigid plant, on elastic joints behind the joint
torque loop, with one tick of measurement delay and no invented armature.

    setup = elastic_setup()                   # paper_setup() with the elastic plant
    e1 = experiments.experiment1(setup)       # ... Exps. 1-3 and the theory unchanged
    st = stability(setup, e1, e3)             # the paper's gains: spectral radii, simulated runs

The plant (gtc.ElasticJoints.lwr4plus(), gtc.models.lwr4plus_elastic): the
link side is the same CAD (Exps. 1-2) or identified (Exp. 3) inertial set as on
the rigid plant, without armature; the rotor inertia B sits behind the spring
K_J; the joint torque loop runs at 3 kHz with motor inertia shaping B_theta =
B / 4; the rigid plant's joint friction acts on the motor side; the torque
sensor has 0.05 Nm noise; the controller measures the link as theta - tau_J /
K_J (the LWR's way) with the rigid setup's position noise and velocity filter,
one control tick late.

Where the elastic physics changes a predicted number
-----------------------------------------------------
Torque loop. With B theta'' + tau_J = tau_m - tau_f and tau_m = (B / B_theta)
(u - D K_J^-1 tau_J') + (1 - B / B_theta) tau_J:

    B_theta theta'' + tau_J + D K_J^-1 tau_J' = u - (B_theta / B) tau_f.

So (a) the motor friction the link sees is divided by B / B_theta
(Setup.seen_friction: the friction bands of Exp. 3 use it), and (b) with a stiff
spring (theta = q at low frequency) tau_J = u - B_theta qdd: the link moves like
a rigid arm with armature B_theta (Setup.reduced_robot: the slow poles behind
the Exp. 3 and gamma tolerances, and the model under which eq. (30) holds; a
controller whose model lacks B_theta sees its V decay more slowly).

Static deflection (Exp. 3, theory gamma). At rest tau_J = K_J (theta - q)
(D_J acts on velocities only) and the link balances g(q) = tau_J + tau_ext. The
controller measures q~ = theta - tau_J~ / K_J = q (up to sensor noise), so its
static law K_eff (q_des - q~) + g(q~) = u holds on the link position itself:

    link:  q - q_des = K_eff^-1 tau_ext              (unchanged: K_eff = K + H Omega)
    motor: theta_end - theta_before = (K_eff^-1 - K_J^-1) tau_ext
                                      + K_J^-1 (g(q_end) - g(q_before)),

because the spring torque drops by tau_ext (it stops holding what the push now
holds) while the link moves by K_eff^-1 tau_ext. The stiffness in series,
(K_eff^-1 + K_J^-1)^-1, is what a loop closed on the motor position theta alone
would give at the link; the LWR's estimate of the link position removes it.
Exp. 3's rule on the link is therefore unchanged, and the motor side gets its
own check (rules.within_band, planted in tests/test_verdicts.py), which tells
the two hypotheses apart: at K = 100 H K_eff / K_J is 0.13 on joints 1-3.
"""

from __future__ import annotations

import dataclasses
import warnings
from dataclasses import dataclass
from typing import Callable, Optional

import numpy as np

from . import experiments as ex
from ..analysis import tuning
from ..models.robot import Robot
from ..simulation.plant import ElasticJoints, Friction

TORQUE_NOISE = 0.05  # [Nm] torque-sensor noise: an assumption (no public value)
DELAY_TICKS = 1  # the measurement one control tick late


def elastic_setup(*, quick: bool = False) -> ex.Setup:
    """paper_setup() on the elastic plant: the same gains, trajectories, pushes,
    seeds and measurement, with one tick of delay; the link side without
    armature; the joint friction on the motor side (the parameter table)."""
    base = ex.paper_setup(quick=quick)
    return dataclasses.replace(
        base,
        plant_robot=Robot.lwr4plus("cad"),
        interaction_plant_robot=Robot.lwr4plus("identified"),
        friction=Friction(0.0, 0.0, 0.01),
        measurement=dataclasses.replace(base.measurement, delay_ticks=DELAY_TICKS),
        elastic=ElasticJoints.lwr4plus(torque_noise_std=TORQUE_NOISE),
    )


@dataclass(frozen=True)
class Stability:
    """The paper's gains at 1 kHz with delay_ticks of measurement delay on one plant."""

    plant: str
    cases: tuple  # labels, gamma > -1 only ("Exp. 1 k = 10", ...)
    radius: np.ndarray  # (cases,) spectral radius on the worst joint
    worst_joint: tuple  # (cases,) joint names
    finished: np.ndarray  # (runs,) the simulated runs of those gains with the delay
    delay_ticks: int
    dt: float  # the control period [s]
    joint_radius: Optional[np.ndarray] = None  # (cases, nv) spectral radius per joint (worst configuration)

    @property
    def rate(self) -> np.ndarray:
        """(cases,) ln(radius) / dt [1/s]: the slowest mode's growth (> 0) or decay (< 0)."""
        return np.log(self.radius) / self.dt


def stability(setup: ex.Setup, e1: Optional[ex.Exp1] = None, e3: Optional[ex.Exp3] = None,
              progress: Optional[Callable] = None, samples: Optional[int] = None) -> Stability:
    """The sampled-data analysis of every Exp. 1 and Exp. 3 gain set (K = k H, k > -Omega) with
    one tick of delay on the setup's plant (rigid: M_ii x'' = u per joint; elastic: the lifted
    multirate loop of tuning.elastic_sampled_data_margin), and the simulated runs with the delay:
    on the elastic plant Exps. 1 and 3 themselves (delayed); on the rigid plant the delayed K = 0
    run of Exp. 1 (its other runs have no delay)."""
    ex._progress(progress, f"stability: the paper's gains with {DELAY_TICKS} tick of delay, {setup.label} plant")
    samples = (8 if setup.quick else 30) if samples is None else samples
    robot, Om = setup.controller_robot, setup.Omega
    cases, radius, worst, per_joint = [], [], [], []
    for name, H, ks, plant_robot in (("Exp. 1", setup.H_tracking, setup.k_values, setup.plant_robot),
                                     ("Exp. 3", setup.H_interaction, setup.exp3_k_values, setup.interaction_plant_robot)):
        for k in ks:
            if k <= -Om:
                continue
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                if setup.elastic is None:
                    c = tuning.sampled_data_margin(plant_robot, H, Om, setup.dt, K=k * H, delay_ticks=DELAY_TICKS,
                                                   samples=samples, warn=False)
                else:
                    c = tuning.sampled_data_margin(robot, H, Om, setup.dt, K=k * H, delay_ticks=DELAY_TICKS,
                                                   samples=samples, warn=False, plant="elastic", elastic=setup.elastic,
                                                   plant_robot=plant_robot, velocity=setup.measurement.velocity,
                                                   velocity_cutoff=setup.measurement.velocity_cutoff)
            j = int(np.argmax(c.radius))
            cases.append(f"{name} k = {k:g}")
            radius.append(float(c.radius[j]))
            worst.append(robot.joint_names[j])
            per_joint.append(np.array(c.radius, float))
    finished = []
    if setup.elastic is not None and setup.measurement.delay_ticks == DELAY_TICKS:
        if e1 is not None:
            cert = np.asarray(e1.k_values, float) > -Om
            finished += list(np.asarray(e1.finished)[cert].ravel())
        if e3 is not None:
            cert = np.asarray(e3.k_values, float) > -Om
            finished += list(np.asarray(e3.finished)[cert].ravel())
    elif e1 is not None:
        finished.append(bool(e1.delay_check["success"]))
    return Stability(setup.label, tuple(cases), np.array(radius), tuple(worst), np.array(finished, bool), DELAY_TICKS,
                     setup.dt, np.array(per_joint).reshape(len(cases), robot.nv))
