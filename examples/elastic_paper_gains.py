"""Are the paper's exact gains stable at 1 kHz with one tick of delay on the elastic LWR, and is that about elasticity?

The analysis is the stability study of gtc reproduce (gtc.paper.stability): the
sampled-data spectral radius of every Exp. 1 and Exp. 3 gain set (K = k H,
k > -Omega) on the rigid plant with the invented armature, with armature
B_theta (the torque loop's shaped motor inertia) and along the path from the
invented armature to B, and on the elastic plant over B_theta x K_J (the
documented ranges, the torque damping redesigned for damping ratio 0.7). Its
answer, stability.inertia_or_elasticity, is printed with the numbers.

Then the simulator (gtc.simulate on the elastic setup of gtc reproduce,
gtc.paper.elastic.elastic_setup: CAD links without armature, Exp. 3 on the
identified ones, the LWR's joints and 3 kHz torque loop, friction on the motor
side, torque-sensor and position noise, filtered-difference velocity, one tick
of delay) runs each gain set, K = -H Omega included (no position feedback:
marginal by design, left out of the analysis), and is checked against the
study's radii on that plant.

    python examples/elastic_paper_gains.py [--quick]
"""

from __future__ import annotations

import argparse
import dataclasses
import math

import numpy as np

import gtc
from gtc.paper import elastic as el
from gtc.paper import experiments as ex
from gtc.paper import stability


def growth(result, window: float, start: float, dt: float):
    """max |q_err| over the last `window` [s] / over the window from `start` [s]:
    about 1 or less for a bounded loop (a periodic error or a remaining deviation)."""
    e = np.abs(result.q_err).max(axis=1)
    n, k = int(round(window / dt)), int(round(start / dt))
    return e[-n:].max() / e[k:k + n].max()


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="the quick setups, short runs (a check)")
    args = ap.parse_args(argv)
    study = stability.study(quick=args.quick)
    print("\n".join(stability.lines(study)))
    v = stability.verdict(study)
    print(f"{v.key}: {v.status} (answer: {v.measured.split(':')[0]}; the numbers above)")

    # the simulator on the elastic setup, against the study's radii there
    setup = el.elastic_setup(quick=args.quick)
    i, j = study.documented  # the grid point of the elastic setup's joints
    radius = dict(zip(study.cases, study.elastic_radius[i, j]))
    duration = 5.0 if args.quick else 10.0
    traj = dataclasses.replace(setup.trajectory, duration=duration)
    robot, Om, push = setup.controller_robot, setup.Omega, setup.exp3_push
    print(f"\nthe simulator on the elastic LWR IV+ ({duration:g} s of Exp. 1's trajectory; Exp. 3's push)")
    print(f"{'case':<16}{'radius':>10}{'predicted':>11}{'simulated':>11}{'RMS q_err':>12}{'RMS qd_err':>12}{'growth':>9}")
    print(f"{'':<16}{'(< 1)':>10}{'':>11}{'':>11}{'[mrad]':>12}{'[mrad/s]':>12}{'':>9}")
    agree = True
    for name, H, ks in (("Exp. 1", setup.H_tracking, setup.k_values), ("Exp. 3", setup.H_interaction, setup.exp3_k_values)):
        for k in ks:
            label = f"{name} k = {k:g}"
            # K = -H Omega has no position feedback (a pole at 1): marginal, a constant disturbance may drift
            predicted = "marginal" if k <= -Om else ("stable" if radius[label] < 1 else "unstable")
            if name == "Exp. 1":
                sc = gtc.Scenario(robot=robot, controller=ex._gtc(robot, k, Om, H), trajectory=traj, duration=duration,
                                  plant=setup.plant(), dt=setup.dt, seed=setup.seeds[0], max_error=3.0, name=label)
            else:
                # on the controller's own link model, as in gtc reproduce: at zero stiffness any gravity-model
                # error is an uncompensated torque and the arm sags without bound
                sc = gtc.Scenario(robot=robot, controller=ex._gtc(robot, k, Om, H), trajectory=gtc.Hold(setup.exp3_q),
                                  duration=push.t_end + 5.0, plant=setup.plant(robot=setup.interaction_plant_robot),
                                  disturbances=[push], dt=setup.dt, seed=setup.seeds[0], max_error=3.0, name=label)
            r = gtc.simulate(sc, raise_on_failure=False)
            # the last 2.5 s (a period of the motion) against the first; Exp. 3: against the 2.5 s after the push
            g = growth(r, 2.5, 0.0 if name == "Exp. 1" else push.t_end, setup.dt) if r.success else math.inf
            # simulated: diverged (stopped), drifts (the error grows, but slowly: no run-away), or bounded
            simulated = "diverged" if not r.success else ("drifts" if g > 1.5 else "bounded")
            agree &= simulated in {"stable": ("bounded",), "marginal": ("bounded", "drifts"),
                                   "unstable": ("diverged", "drifts")}[predicted]
            m = r.metrics
            shown = f"{radius[label]:.5f}" if label in radius else "1"  # K_eff = 0: by design
            print(f"{label:<16}{shown:>10}{predicted:>11}{simulated:>11}{1e3 * m['rms_q_err']:>12.2f}"
                  f"{1e3 * m['rms_qd_err']:>12.2f}{g:>9.2f}")
    print(f"analysis and simulation {'agree on every case' if agree else 'DISAGREE'}")
    return 0 if agree else 1


if __name__ == "__main__":
    raise SystemExit(main())
