"""The velocity claim, investigated (issue 13, item 7): the paper measured a
lower velocity error for negative K than for SLC (Fig. 1b: "in contrast, the
velocity error is lower"); neither simulated plant reproduces it. Which
property of the real arm, if any, would?

    st = velocity_study(quick=False)       # one factor at a time around the elastic Exp. 1
    st.answer                              # the variants where negative K lowers it, from the data

Each variant changes one thing of gtc.paper.elastic.elastic_setup()'s plant or
measurement: joint stiffness K_J (the paper's 1e4-2e4 Nm/rad and a softer
5e3), the torque loop (no inertia shaping B_theta = B, strong shaping B_theta =
B / 10, a 1 kHz and a 10 kHz loop), position noise (none, 5x), encoder
quantization (a 4096-count motor encoder; a 16384-count link encoder), the
velocity measurement (the true velocity, the difference filtered at 50 Hz and
at 1 kHz) and the delay (0 and 2 ticks); the rigid plant of gtc reproduce is
the reference (quick mode: one variant per factor, QUICK). Every variant runs Exp. 1's gains and trajectory for K = k H,
k in K_VALUES, with several noise seeds, and is judged by the rule of the
verdict exp1.negative_k_velocity (gtc.paper.rules.negative_k_smaller: every
seed of every negative k below every seed of SLC), once on the true velocity
error (the simulation's) and once on the measured one (what the paper could
record: the controller's velocity signal minus qd_des).
"""

from __future__ import annotations

import dataclasses
import math
import warnings
from dataclasses import dataclass
from typing import Callable, Optional

import numpy as np

from . import experiments as ex
from . import rules
from .elastic import elastic_setup
from .verdicts import Verdict, _interval
from ..control.trajectory import SumOfCosines
from ..simulation.scenario import Scenario, simulate

K_VALUES = (-25.0, -15.0, 0.0)  # the paper's negative parameterizations (-Omega < k < 0) and SLC
# quick mode (gtc reproduce --quick): one variant per factor, one trajectory period
QUICK = ("elastic baseline", "K_J = 10000 Nm/rad", "no inertia shaping (B_theta = B)", "no position noise",
         "link encoder 16384 counts", "true velocity", "delay 2 ticks", "rigid plant (gtc reproduce)")


def variants(setup: ex.Setup) -> list:
    """(label, factor, Setup) one factor at a time around the elastic setup; the rigid plant last."""
    el, m = setup.elastic, setup.measurement
    B = el.arrays(setup.controller_robot.nv)["motor_inertia"]
    rep = dataclasses.replace
    out = [("elastic baseline", "baseline", setup)]

    def joints(label, factor, **changes):
        out.append((label, factor, rep(setup, elastic=rep(el, **changes))))

    def meas(label, factor, **changes):
        out.append((label, factor, rep(setup, measurement=rep(m, **changes))))

    for k_j in (5e3, 1e4, 2e4):
        joints(f"K_J = {k_j:g} Nm/rad", "joint stiffness", stiffness=k_j)
    joints("no inertia shaping (B_theta = B)", "torque loop", shaped_inertia=tuple(B))
    joints("B_theta = B / 10", "torque loop", shaped_inertia=tuple(0.1 * B))
    joints("torque loop 1 kHz", "torque loop", torque_rate=1000.0)
    joints("torque loop 10 kHz", "torque loop", torque_rate=10000.0)
    meas("no position noise", "noise", q_noise_std=0.0)
    meas(f"position noise {5 * m.q_noise_std:g} rad", "noise", q_noise_std=5 * m.q_noise_std)
    joints("motor encoder 4096 counts", "quantization", encoder_counts=4096)
    joints("link encoder 16384 counts", "quantization", position_sensor="link", encoder_counts=16384)
    meas("true velocity", "velocity filter", velocity="true")
    meas("filtered difference 50 Hz", "velocity filter", velocity_cutoff=50.0)
    meas("filtered difference 1 kHz", "velocity filter", velocity_cutoff=1000.0)
    meas("no delay", "delay", delay_ticks=0)
    meas("delay 2 ticks", "delay", delay_ticks=2)
    out.append(("rigid plant (gtc reproduce)", "reference", ex.paper_setup(quick=setup.quick)))
    return out


@dataclass(frozen=True)
class VelocityStudy:
    labels: tuple
    factors: tuple
    k_values: tuple
    seeds: tuple
    rms_qd: np.ndarray  # (variants, len(k), seeds) RMS ||qd_err|| with the true velocity [rad/s]
    rms_qd_measured: np.ndarray  # (variants, len(k), seeds) with the controller's measured velocity
    finished: np.ndarray  # (variants, len(k), seeds)
    Omega: float
    duration: float

    def lower(self, measured: bool = False) -> list:
        """Per variant, the negative k whose velocity error is below SLC's beyond the seed spread."""
        x = self.rms_qd_measured if measured else self.rms_qd
        return [rules.lower_in(self.k_values, v, self.Omega) for v in x]


def velocity_study(quick: bool = False, progress: Optional[Callable] = None) -> VelocityStudy:
    base = elastic_setup(quick=quick)
    seeds = base.seeds
    # whole periods of the trajectory (5 s): one in quick mode (and the QUICK variants), three otherwise
    duration = 5.0 if quick else 15.0
    vs = [v for v in variants(base) if not quick or v[0] in QUICK]
    shape = (len(vs), len(K_VALUES), len(seeds))
    rq, rqm, fin = np.zeros(shape), np.zeros(shape), np.zeros(shape, bool)
    for i, (label, _, setup) in enumerate(vs):
        ex._progress(progress, f"velocity study: {label}  [{i + 1}/{len(vs)}]")
        t = setup.trajectory
        traj = SumOfCosines(t.q0, t.amplitudes, t.periods, duration)
        for a, k in enumerate(K_VALUES):
            for b, seed in enumerate(seeds):
                sc = Scenario(robot=setup.controller_robot, controller=ex._gtc(setup.controller_robot, k, setup.Omega,
                                                                               setup.H_tracking),
                              trajectory=traj, duration=duration, plant=setup.plant(), dt=setup.dt, seed=seed,
                              max_error=3.0, name=f"velocity {label} K = {k:g} H")
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    r = simulate(sc, raise_on_failure=False)
                fin[i, a, b] = r.success
                rq[i, a, b] = r.metrics["rms_qd_err"]
                rqm[i, a, b] = ex._rms(np.linalg.norm(r.qd_meas - r.qd_des, axis=1))
    return VelocityStudy(tuple(v[0] for v in vs), tuple(v[1] for v in vs), K_VALUES, tuple(seeds), rq, rqm, fin,
                         base.Omega, duration)


def velocity_verdict(labels, k, rms_qd, rms_qd_measured, finished, Omega: float) -> Verdict:
    """Does any variant make negative K lower the velocity error as the paper measured? rms_qd,
    rms_qd_measured, finished: (variants, len(k), seeds). A variant counts when every run finished
    and rules.negative_k_smaller holds for it (all negative k below SLC, every seed), on the
    true or on the measured velocity error."""
    fin = np.asarray(finished, bool)
    found, partial = [], []
    for lab, rq, rqm, f in zip(labels, np.asarray(rms_qd, float), np.asarray(rms_qd_measured, float), fin):
        if not f.all():
            continue
        for name, x in (("true", rq), ("measured", rqm)):
            if rules.negative_k_smaller(k, x, Omega):
                found.append(f"{lab} ({name} velocity)")
            elif rules.lower_in(k, x, Omega):
                partial.append(f"{lab} ({name}: k = {', '.join(f'{kk:g}' for kk in rules.lower_in(k, x, Omega))})")
    i0 = int(np.flatnonzero(np.asarray(k, float) == 0)[0])
    ratios = np.asarray(rms_qd, float).mean(axis=2) / np.asarray(rms_qd, float).mean(axis=2)[:, [i0]]
    neg = rules.negative_k(k, Omega)
    lo, hi = np.min(ratios[:, neg]), np.max(ratios[:, neg])
    measured = (("variants where every negative K is below SLC: " + "; ".join(found)) if found else "none of them")
    measured += (f"; only some negative K below SLC: {'; '.join(partial)}" if partial else "")
    measured += (f". Negative-K / SLC ratio of the true velocity error over the {len(labels)} variants "
                 f"{lo:.3f}-{hi:.3f}; {int((~fin).sum())} of {fin.size} runs did not finish")
    return Verdict(
        "velocity.claim", "Velocity study", "negative K lowers the velocity error (Fig. 1b) under some property of the "
        "real arm: joint stiffness, torque loop, noise, quantization, velocity filter or delay",
        measured, bool(found), "a variant reproduces the claim when all its runs finished and every seed of every "
        "negative k lies below every seed of SLC (seed intervals disjoint: the study runs the nominal plant, its seeds vary the noise only), true or measured velocity",
        "one factor at a time around the elastic plant of gtc reproduce", paper_claim=False)


@dataclass
class SweepClaim:
    """The velocity claim over the rows of a gtc sweep (examples/sweep_velocity_claim.toml)."""

    groups: int  # parameter sets (every sweep parameter but k) with SLC and a negative k
    reproduce: list  # the parameter sets where every negative k lowers the velocity error below SLC
    incomplete: int  # sets with a run that did not finish (not judged)
    ratio_range: tuple  # (min, max) of rms_qd_err(negative k) / rms_qd_err(SLC) over the judged sets
    answer: str


def sweep_claim(rows, Omega: float = 30.0) -> SweepClaim:
    """Group the sweep's rows by every parameter but k; a group reproduces the claim when
    all its runs finished and the velocity error of every k in -Omega < k < 0 is below
    SLC's (k = 0): the rule of exp1.negative_k_velocity (rules.negative_k_smaller) with
    one run per k. Groups without SLC or without a negative k are not counted."""
    from ..analysis.sweep import PARAMS

    keys = [p for p in PARAMS if p != "k"]
    groups: dict = {}
    for r in rows:
        ident = tuple((p, r[p]) for p in keys if not (isinstance(r[p], float) and math.isnan(r[p])))
        groups.setdefault(ident, []).append(r)
    n, found, incomplete, ratios = 0, [], 0, []
    for ident, rs in groups.items():
        k = np.array([r["k"] for r in rs], float)
        if not (k == 0).any() or not len(rules.negative_k(k, Omega)):
            continue
        n += 1
        if any(r["diverged"] or r["error"] or not math.isfinite(r["rms_qd_err"]) for r in rs):
            incomplete += 1
            continue
        values = [[r["rms_qd_err"]] for r in rs]
        i0 = int(np.flatnonzero(k == 0)[0])
        ratios += [values[j][0] / values[i0][0] for j in rules.negative_k(k, Omega)]
        if rules.negative_k_smaller(k, values, Omega):
            found.append(dict(ident))
    lo, hi = (min(ratios), max(ratios)) if ratios else (math.nan, math.nan)
    answer = (f"{len(found)} of {n} parameter sets reproduce the claim" if found else
              f"none of the {n} parameter sets reproduces the claim")
    answer += (f" (negative-k / SLC velocity error {lo:.3f}-{hi:.3f}"
               f"{f'; {incomplete} sets with a run that did not finish' if incomplete else ''})")
    return SweepClaim(n, found, incomplete, (lo, hi), answer)
