"""MuJoCo as an independent plant, for cross-checking the Pinocchio plant.

MuJoCo loads the plant robot's URDF itself (its own parser, its own dynamics)
and integrates with its RK4 at dt / substeps; the controller runs from a
Python loop at dt with a zero-order hold, the same as gtc's own plant. It
covers the rigid-body plant with armature, joint external torques and torque
limits; the other realism options are refused (they are gtc's own models).
"""

from __future__ import annotations

import math

import numpy as np


def _refuse_unsupported(sc):
    p = sc.plant
    m = p.measurement
    unsupported = []
    if p.friction is not None:
        unsupported.append("friction")
    if m.q_noise_std or m.qd_noise_std or m.velocity != "true" or m.delay_ticks:
        unsupported.append("measurement")
    if p.integrator != "rk4":
        unsupported.append("integrator")
    if any(type(d).__name__ == "FramePush" for d in sc.disturbances):
        unsupported.append("FramePush disturbances")
    if unsupported:
        raise ValueError(f"plant.engine: 'mujoco' supports the rigid-body plant only; remove {', '.join(unsupported)}")


def simulate_mujoco(sc, plant_robot, q0, qd0, q_des, qd_des, qdd_des, tau_ext) -> dict:
    import mujoco

    from .control import GTC
    from .observer import MomentumObserver
    from .simulation import _python_torque

    _refuse_unsupported(sc)
    if plant_robot.urdf is None:
        raise ValueError("plant.engine: 'mujoco' needs a robot built from a URDF")
    model = mujoco.MjModel.from_xml_string(plant_robot.urdf)
    names = [model.joint(i).name for i in range(model.njnt)]
    if names != plant_robot.joint_names:
        raise ValueError(f"plant.engine: MuJoCo's joints {names} differ from the robot's {plant_robot.joint_names} (locked joints are not supported)")
    model.dof_armature[:] = plant_robot.armature
    model.opt.integrator = mujoco.mjtIntegrator.mjINT_RK4
    model.opt.timestep = sc.dt / sc.plant.substeps
    model.jnt_limited[:] = 0  # gtc's plant has no joint-limit contacts either
    data = mujoco.MjData(model)
    data.qpos[:], data.qvel[:] = q0, qd0

    T, n = q_des.shape
    if sc.plant.torque_limits is True:
        limit = plant_robot.torque_limit
    elif sc.plant.torque_limits is False or sc.plant.torque_limits is None:
        limit = np.full(n, np.inf)
    else:
        limit = np.broadcast_to(np.asarray(sc.plant.torque_limits, dtype=float), (n,))
    torque = _python_torque(sc.controller)
    gtc_family = isinstance(sc.controller, GTC) and sc.log_lyapunov
    observer = None if sc.observer_gain is None else MomentumObserver(sc.robot, gain=sc.observer_gain, dt=sc.dt)
    if observer is not None:
        observer.reset(q0, qd0)
    log = {k: np.zeros((T, n)) for k in ("q", "qd", "q_meas", "qd_meas", "q_des", "qd_des", "qdd_des", "tau_cmd", "tau_applied", "tau_ext", "tau_ext_hat", "s")}
    log["t"], log["V"] = np.zeros(T), np.zeros(T)
    failure, f_time, f_joint, f_value, saturated = "none", 0.0, -1, 0.0, 0
    per_joint = np.zeros(n, dtype=int)
    k = -1
    for k in range(T):
        t = k * sc.dt
        q, qd = data.qpos.copy(), data.qvel.copy()
        log["t"][k] = t
        for name, v in (("q", q), ("qd", qd), ("q_meas", q), ("qd_meas", qd), ("q_des", q_des[k]), ("qd_des", qd_des[k]), ("qdd_des", qdd_des[k])):
            log[name][k] = v
        if gtc_family:
            tau, internals = sc.controller.torque_and_internals(q, qd, q_des[k], qd_des[k], qdd_des[k], t=t)
            log["s"][k], log["V"][k] = internals.s, internals.V
        else:
            tau = np.asarray(torque(t, q, qd, q_des[k], qd_des[k], qdd_des[k]), dtype=float)
            log["s"][k], log["V"][k] = np.nan, np.nan
        log["tau_cmd"][k] = tau
        log["tau_ext_hat"][k] = np.nan if observer is None else observer.update(q, qd, tau)
        applied = np.clip(tau, -limit, limit)
        over = np.abs(tau) > limit
        per_joint += over
        saturated += bool(over.any())
        log["tau_applied"][k], log["tau_ext"][k] = applied, tau_ext[k]
        data.qfrc_applied[:] = applied + tau_ext[k]
        for _ in range(sc.plant.substeps):
            mujoco.mj_step(model, data)
        if not (np.all(np.isfinite(data.qpos)) and np.all(np.isfinite(data.qvel))):
            bad = np.flatnonzero(~(np.isfinite(data.qpos) & np.isfinite(data.qvel)))
            failure, f_time, f_joint, f_value = "non-finite state", t + sc.dt, int(bad[0]), math.nan
            break
        e = data.qpos - q_des[min(k + 1, T - 1)]
        big = np.flatnonzero(np.abs(e) > sc.max_error)
        if big.size:
            failure, f_time, f_joint, f_value = "runaway error", t + sc.dt, int(big[0]), float(e[big[0]])
            break
    ticks = k + 1
    out = {name: v[:ticks] for name, v in log.items()}
    out.update(ticks=ticks, failure=failure, failure_time=f_time, failure_joint=f_joint, failure_value=f_value,
               saturated_ticks=saturated, saturated_ticks_per_joint=per_joint)
    return out
