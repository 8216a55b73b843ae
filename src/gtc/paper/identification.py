"""Identification on gtc's own LWR (issue 24, item 4): does an identified model remove
the zero-stiffness sag that the controller's gravity-model error causes?

    from gtc.paper.identification import lwr_study
    s = lwr_study()          # python -m gtc.paper.identification [--quick] prints the numbers

The setup is the paper's (gtc.paper.experiments.paper_setup), nothing invented here:

1. excitation: gtc.identification.excitation.excite on the controller's model (the
   identified set, Robot.lwr4plus()), around Exp. 1's start, within its limits;
2. two records of that excitation on Exps. 1-2's plant (the CAD set with the paper's
   armature, viscous + Coulomb friction, torque limits, the measured position's noise),
   tracked by the identified-set GTC with Exp. 1's gains at K = 10 H; the first (noise
   seed 1) to identify from, the second (seed 2) held out;
3. gtc.identification.identify on the first record with the identified set as the prior
   (derivatives by the zero-phase filter from the noisy measured q, the torque the plant
   got), validate on the second;
4. against the CAD set the plant used: the base-parameter relative error
   |pi_b(theta) - pi_b(theta_cad)| / |pi_b(theta_cad)| (both projected onto the same base,
   gtc.identification.base_parameters of the prior), the armature and friction per joint
   (with which armatures the data can see on their own: the others enter only in a base
   combination, split by the prior), the relative gravity error at Exp. 3's pose, and the
   held-out torque RMS of the prior, OLS and the consistent estimate;
5. Exp. 3's zero-stiffness hold (K = -H Omega, H = Exp. 3's, the pose exp3_q, no push, as
   experiment3's sag run; seed 1, 7 s) on the CAD plant, twice: with the identified-set
   controller (the known sag, exp3.zero_stiffness.cad_gravity) and with a GTC on the identified model
   (Robot.from_urdf of the written URDF, which reads its side file's armature). The sag
   is ||q(T) - q_des|| at the end of the run [rad], experiment3's measure. For scale, the
   same hold on a plant equal to the controller's model (the identified set plus the
   plant's armature, Exp. 3's own plant): the noise-driven wander, with no model error.

What "the sag disappears" means, fixed before the first full run: the identified model's
sag is below 1 % of the identified-set controller's sag in the same hold
(DISAPPEARS_BELOW = 0.01). The report gives the ratio either way, and the wander.
"""

from __future__ import annotations

import tempfile
import warnings
from pathlib import Path

import numpy as np

from ..control.trajectory import Hold, SumOfCosines
from ..identification import identify, samples_from_result, validate
from ..identification.excitation import excite
from ..models.robot import Robot
from ..simulation.scenario import Scenario, simulate
from .experiments import _gtc, paper_setup

# the sag "disappears" below this fraction of the identified-set controller's sag (module docstring)
DISAPPEARS_BELOW = 0.01
# Exp. 1's gains: K = k H_tracking [1/s]
TRACKING_K = 10.0


def _theta_of_plant(setup) -> np.ndarray:
    """The plant's full theta: the CAD set's bodies and armature, the plant's friction."""
    theta = setup.plant_robot.inertial_parameters(armature=True, friction=True)
    n = setup.plant_robot.nv
    theta[-2 * n:-n] = np.asarray(setup.friction.viscous, float)
    theta[-n:] = np.asarray(setup.friction.coulomb, float)
    return theta


def _record(setup, trajectory, seed: int, name: str):
    robot = setup.controller_robot
    sc = Scenario(robot=robot, controller=_gtc(robot, TRACKING_K, setup.Omega, setup.H_tracking), trajectory=trajectory,
                  duration=trajectory.duration, plant=setup.plant(), dt=setup.dt, seed=seed, max_error=3.0, name=name)
    return simulate(sc, raise_on_failure=False)


def _sag_hold(setup, controller_robot: Robot, plant_robot: Robot, name: str):
    """experiment3's sag run (K = -H Omega, no push) with another controller model."""
    H, Om = setup.H_interaction, setup.Omega
    sc = Scenario(robot=controller_robot, controller=_gtc(controller_robot, -Om, Om, H), trajectory=Hold(setup.exp3_q),
                  duration=setup.exp3_duration, plant=setup.plant(robot=plant_robot), disturbances=[], dt=setup.dt,
                  seed=setup.seeds[0], observer_gain=setup.observer_gain, max_error=3.0, name=name)
    return simulate(sc, raise_on_failure=False)


def alone(base, indices) -> list:
    """Whether each parameter theta_i (i in indices) is identifiable on its own: e_i in the
    row space of the base map theta -> pi_b(theta) (otherwise only a combination with
    others is, and its split comes from the prior)."""
    p = len(base.names)
    P = np.column_stack([base.project(e) for e in np.eye(p)])  # (r, p)
    out = []
    for i in indices:
        e = np.zeros(p)
        e[i] = 1.0
        c = np.linalg.lstsq(P.T, e, rcond=None)[0]
        out.append(bool(np.linalg.norm(P.T @ c - e) < 1e-8))
    return out


def sag_of(result, q_des) -> float:
    """||q(T) - q_des|| at the end of a hold [rad] (experiment3's sag)."""
    return float(np.linalg.norm(np.asarray(result.q)[-1] - np.asarray(q_des, float)))


def lwr_study(quick: bool = False) -> dict:
    """The study of the module docstring; a dict of its numbers and runs (units in the
    keys' comments below). quick=True (tests): a shorter excitation optimization (10
    SLSQP iterations instead of 50) and records of 2 periods instead of 4, every other
    setting the same."""
    setup = paper_setup(quick=quick)
    ctrl = setup.controller_robot
    n = ctrl.nv
    period, periods = 10.0, (2 if quick else 4)
    ex = excite(ctrl, setup.trajectory.q0, period=period, iterations=10 if quick else 50)
    tr = ex.trajectory
    trajectory = SumOfCosines(tr.q0, tr.amplitudes, tr.periods, period * periods)
    rec = _record(setup, trajectory, setup.seeds[0], "identification record")
    held = _record(setup, trajectory, setup.seeds[1], "identification held-out record")
    runs = [samples_from_result(r, source=f"seed {s}") for r, s in ((rec, setup.seeds[0]), (held, setup.seeds[1]))]
    ident = identify([runs[0]], ctrl)
    val = validate(ident, runs[1])

    # against the plant's own parameters, on the prior's base
    base = ident.base  # gtc.identification.base_parameters of the prior
    theta_cad = _theta_of_plant(setup)
    ref = base.project(theta_cad)

    def rel(theta):
        return float(np.linalg.norm(base.project(theta) - ref) / np.linalg.norm(ref))

    e_hat, e_cad, e_ols = ident.extras(ident.theta), ident.extras(theta_cad), ident.extras(ident.theta_ols)

    # the identified model, from the files gtc writes (the URDF and its side file)
    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / "lwr_identified.urdf"
        ident.write(path)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            model = Robot.from_urdf(str(path))
    sag_runs = {
        "prior": _sag_hold(setup, ctrl, setup.plant_robot, "sag, identified-set controller"),
        "identified": _sag_hold(setup, model, setup.plant_robot, "sag, identified-model controller"),
        "no_mismatch": _sag_hold(setup, ctrl, setup.interaction_plant_robot, "zero-stiffness wander, no model error"),
    }
    # the gravity error at the hold's pose, relative (experiment3's gravity_mismatch)
    g_cad = setup.plant_robot.gravity(setup.exp3_q)
    gravity = {k: float(np.linalg.norm(r.gravity(setup.exp3_q) - g_cad) / np.linalg.norm(g_cad))
               for k, r in (("prior", ctrl), ("identified", model))}
    sags = {k: sag_of(r, setup.exp3_q) for k, r in sag_runs.items()}
    ratio = sags["identified"] / sags["prior"]
    return {
        "excitation": {"condition": ex.condition, "initial_condition": ex.initial_condition, "period": period,
                       "periods": periods, "limits": ex.limits, "trajectory": trajectory},
        "records_finished": [bool(rec.success), bool(held.success)],
        "base_rank": base.rank,
        "lambda": ident.lam,
        # |pi_b(theta) - pi_b(theta_cad)| / |pi_b(theta_cad)|, dimensionless
        "base_error": {"prior": rel(ident.theta_prior), "ols": rel(ident.theta_ols), "consistent": rel(ident.theta)},
        "min_eigenvalue": ident.min_eigenvalues(ident.theta).tolist(),  # per body [kg m^2], > 0: physical
        "min_eigenvalue_ols": ident.min_eigenvalues(ident.theta_ols).tolist(),
        # per joint: [kg m^2], [Nm s/rad], [Nm]
        "joint_names": list(ctrl.joint_names),
        "armature": {"plant": e_cad["armature"].tolist(), "identified": e_hat["armature"].tolist(),
                     "ols": e_ols["armature"].tolist(), "model": model.armature.tolist(),
                     "alone": alone(base, range(10 * n, 11 * n))},
        "viscous": {"plant": e_cad["viscous"].tolist(), "identified": e_hat["viscous"].tolist(),
                    "ols": e_ols["viscous"].tolist()},
        "coulomb": {"plant": e_cad["coulomb"].tolist(), "identified": e_hat["coulomb"].tolist(),
                    "ols": e_ols["coulomb"].tolist()},
        "validation": val,  # held-out torque RMS [Nm] (gtc.identification.validate)
        "gravity_mismatch": gravity,  # ||g(q) - g_cad(q)|| / ||g_cad(q)|| at exp3_q
        "sag": sags,  # [rad]
        "sag_ratio": ratio,
        "sag_disappears": bool(ratio < DISAPPEARS_BELOW),
        "disappears_below": DISAPPEARS_BELOW,
        "identification": ident,
        "model": model,
        "results": {"record": rec, "held_out": held, **{f"sag_{k}": r for k, r in sag_runs.items()}},
        "setup": setup,
    }


def study_text(s: dict) -> str:
    """The study's numbers, as the closing note gives them."""
    ex, be, v = s["excitation"], s["base_error"], s["validation"]
    lines = [
        f"excitation: {ex['periods']} x {ex['period']:g} s, cond(Y_base) {ex['initial_condition']:.4g} -> "
        f"{ex['condition']:.4g}; records finished: {s['records_finished']}",
        f"base parameters ({s['base_rank']}): relative error to the CAD plant's: prior {be['prior']:.4g}, "
        f"OLS {be['ols']:.4g}, consistent {be['consistent']:.4g} (lambda {s['lambda']:.3g})",
        f"consistent estimate: min pseudo-inertia eigenvalue {min(s['min_eigenvalue']):.3g} kg m^2 (OLS "
        f"{min(s['min_eigenvalue_ols']):.3g})",
        f"  {'joint':<12}{'armature [kg m^2]':>20}{'viscous [Nm s/rad]':>20}{'Coulomb [Nm]':>20}",
        f"  {'':<12}{'plant / identified':>20}{'plant / identified':>20}{'plant / identified':>20}",
    ]
    for j, name in enumerate(s["joint_names"]):
        cells = "".join(f"{s[k]['plant'][j]:>9.4g} / {s[k]['identified'][j]:<8.4g}" for k in ("armature", "viscous", "coulomb"))
        lines.append(f"  {name:<12}{cells}" + ("" if s["armature"]["alone"][j] else "  (armature: only in a combination)"))
    lines.append("held-out torque RMS [Nm]: " + ", ".join(f"{k} {v[k]['rms_all']:.4g}" for k in ("prior", "ols", "consistent")))
    lines.append("  per joint: " + "; ".join(
        f"{name} " + "/".join(f"{v[k]['rms'][j]:.3g}" for k in ("prior", "ols", "consistent"))
        for j, name in enumerate(v["joint_names"])) + " (prior/OLS/consistent)")
    gm = s["gravity_mismatch"]
    lines.append(f"gravity error at Exp. 3's pose, relative to the CAD plant's: identified set {gm['prior']:.4g}, "
                 f"identified model {gm['identified']:.4g}")
    sg = s["sag"]
    lines.append(f"zero-stiffness sag on the CAD plant: identified-set controller {sg['prior']:.4g} rad, identified model "
                 f"{sg['identified']:.4g} rad (ratio {s['sag_ratio']:.3g}); no model error (wander) {sg['no_mismatch']:.3g} rad")
    lines.append(f"the sag disappears (below {100 * s['disappears_below']:g} % of the identified-set's): "
                 + ("yes" if s["sag_disappears"] else "no"))
    return "\n".join(lines)


if __name__ == "__main__":
    import sys

    print(study_text(lwr_study(quick="--quick" in sys.argv[1:])))
