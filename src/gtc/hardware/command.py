"""The command filter: what a torque interface requires of every command, in one place.

Franka's FCI (and, alike, KUKA's FRI in torque mode) adds its own gravity
compensation to the command and stops the robot when the command breaks one of
its rules. In the external-loop API nothing checks them before they leave
(writeOnce only rejects non-finite values), so gtc does, on every tick, between
the control law and the wire:

  1. finite:     a non-finite command is never sent; the filter sends the safe
                 command instead and the run stops (`CommandFilter.step` says so)
  2. magnitude:  |tau_d,i| <= tau_max,i                        [Nm]
  3. rate:       |tau_d,i - tau_prev,i| <= rate_max dt          [Nm per tick]
                 tau_prev: the robot's own record of the last command it
                 received (RobotState.tau_J_d), so a lost packet is judged as
                 the robot judges it
  4. start:      tau_d = 0 at the first tick (then the rate rule ramps it up)

A limit that acts is not silent: each tick's flags are returned, counted per
joint (`rate_limited`, `saturated`), kept in the run's log and printed.
FCI's numbers: rate_max = 1000 Nm/s ("controller_torque_discontinuity" above
it), tau_max = (87, 87, 87, 87, 12, 12, 12) Nm.
"""

from __future__ import annotations

import numpy as np

FCI_MAX_TORQUE_RATE = 1000.0  # [Nm/s]: FCI's limit on d tau_d / dt


class CommandFilter:
    """The FCI rules on the torque command (module docstring). Preallocated:
    `step` allocates nothing.

    torque_limits: tau_max per joint [Nm], (n,), > 0.
    max_rate: the largest |d tau_d / dt| [Nm/s], > 0.
    dt: the control period [s]."""

    def __init__(self, torque_limits, max_rate: float, dt: float):
        lim = np.asarray(torque_limits, dtype=float)
        if lim.ndim != 1 or not np.all(np.isfinite(lim) & (lim > 0)):
            raise ValueError(f"torque_limits: expected finite limits > 0 per joint [Nm], got {torque_limits!r}")
        if not (np.isfinite(max_rate) and max_rate > 0):
            raise ValueError(f"max_torque_rate: expected a finite rate > 0 [Nm/s], got {max_rate!r}")
        if not (np.isfinite(dt) and dt > 0):
            raise ValueError(f"dt: expected a control period > 0 [s], got {dt!r}")
        self.n = lim.size
        self.torque_limits = lim
        self.max_rate = float(max_rate)
        self.dt = float(dt)
        self.step_max = self.max_rate * self.dt  # [Nm per tick]
        self.rate_limited = np.zeros(self.n, dtype=np.int64)  # ticks per joint on which rule 3 acted
        self.saturated = np.zeros(self.n, dtype=np.int64)  # ticks per joint on which rule 2 acted
        self.non_finite = 0  # commands refused by rule 1
        self._neg_limits = -lim
        self._lo, self._hi, self._abs = np.empty(self.n), np.empty(self.n), np.empty(self.n)
        self._rate, self._sat = np.zeros(self.n, dtype=bool), np.zeros(self.n, dtype=bool)

    def step(self, tau, tau_prev, out: np.ndarray, safe=None) -> tuple:
        """Write the command to send into `out` (n,); return (finite, rate_limited,
        saturated): `finite` False means `tau` was not finite and `safe`
        (default: tau_prev, i.e. no change) was filtered instead; the other two
        say whether rules 3 and 2 changed the command on this tick."""
        finite = bool(np.isfinite(tau).all())
        if not finite:
            self.non_finite += 1
            tau = tau_prev if safe is None else safe
        # rule 3 about the robot's last command, then rule 2: the result obeys both
        # (|tau_prev| <= tau_max holds by induction from the zero start); plain ufuncs
        # with out=, a few microseconds per tick
        np.subtract(tau_prev, self.step_max, out=self._lo)
        np.add(tau_prev, self.step_max, out=self._hi)
        np.minimum(tau, self._hi, out=out)
        np.maximum(out, self._lo, out=out)
        np.not_equal(out, tau, out=self._rate)
        np.abs(out, out=self._abs)
        np.greater(self._abs, self.torque_limits, out=self._sat)
        np.minimum(out, self.torque_limits, out=out)
        np.maximum(out, self._neg_limits, out=out)
        rate, sat = bool(self._rate.any()), bool(self._sat.any())
        if rate:
            self.rate_limited += self._rate
        if sat:
            self.saturated += self._sat
        return finite, rate, sat

    def check(self, tau_sent: np.ndarray, tau_prev: np.ndarray, tol: float = 1e-9) -> list:
        """The rules broken by a logged command series (T, n) against the previous
        commands (T, n) (e.g. tau_J_d of each tick): a list of one-line findings,
        empty when every tick obeys rules 1-3. For tests and the run's own log."""
        out = []
        tau_sent, tau_prev = np.asarray(tau_sent), np.asarray(tau_prev)
        if not np.all(np.isfinite(tau_sent)):
            out.append("a non-finite command was sent")
        over = np.abs(tau_sent) - self.torque_limits
        if np.any(over > tol):
            k, j = np.unravel_index(np.argmax(over), over.shape)
            out.append(f"|tau_d| above its limit at tick {k}, joint {j}: {tau_sent[k, j]:.6g} Nm (limit {self.torque_limits[j]:g})")
        jump = np.abs(tau_sent - tau_prev) - self.step_max
        if np.any(jump > tol):
            k, j = np.unravel_index(np.argmax(jump), jump.shape)
            out.append(f"|d tau_d| above {self.step_max:g} Nm per tick at tick {k}, joint {j}: "
                       f"{abs(tau_sent[k, j] - tau_prev[k, j]):.6g} Nm")
        return out
