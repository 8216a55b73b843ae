"""Velocities and accelerations from sampled positions, by zero-phase filtering.

The choice: a Butterworth low-pass run forward and backward (scipy.signal.sosfiltfilt),
then central differences (numpy.gradient, second order inside and at the ends).

- Zero phase: the forward-backward pass has no delay, so q, qd, qdd and the torque stay
  aligned in time (a lag of one period already biases a fit, since tau(t) would be
  matched with q(t - lag)).
- Butterworth: maximally flat pass band, so the excitation's harmonics (well below the
  cutoff) pass with a gain of 1 - O((f / f_c)^(2 order)), while measurement noise and
  quantization above the cutoff are cut at 2 * order * 20 dB per decade (the double pass
  squares the magnitude).
- Central differences after the filter: second-order accurate (error ~ (2 pi f dt)^2 / 6
  relative, 4e-6 at 1 Hz and 1 kHz), zero phase themselves, and cheap; the filter has
  already removed the high frequencies that differentiation amplifies.
The default cutoff, 20 Hz, sits well above an excitation's harmonics and the tracking
loop's transients (a few Hz): at 10 Hz a 4 s LWR run's base parameters came out 14% off
(the loop's ringing attenuated and the regressor, nonlinear in q, not commuting with the
filter), at 20 Hz 1.6%.
A Savitzky-Golay derivative would also be zero phase, but its stop band has side lobes
(noise leaks through at high frequencies) and its window couples smoothing and order.

The torque should go through the same filter (filter_signal) so that both sides of
tau = Y pi see the same attenuation (parallel filtering). The first and last `edge`
samples carry the filter's start-up transient; identify drops them.
"""

from __future__ import annotations

import math

import numpy as np

from .. import _checks

ORDER = 4  # the Butterworth order (the forward-backward pass doubles it)


def _sos(dt: float, cutoff: float):
    from scipy.signal import butter

    _checks.finite_number("dt", dt, minimum=0.0, strict=True, unit="[s]")
    _checks.finite_number("cutoff", cutoff, minimum=0.0, strict=True, unit="[Hz]")
    nyquist = 0.5 / dt
    if not cutoff < nyquist:
        raise ValueError(f"cutoff: expected below the Nyquist frequency 1 / (2 dt) = {nyquist:g} Hz, got {cutoff:g} Hz")
    return butter(ORDER, cutoff, btype="low", fs=1.0 / dt, output="sos")


def edge(dt: float, cutoff: float) -> int:
    """The samples at each end that carry the filter's transient: three periods of the cutoff."""
    return int(math.ceil(3.0 / (cutoff * dt)))


def _signal(name: str, x) -> np.ndarray:
    a = np.asarray(x, dtype=np.float64)
    if a.ndim == 1:
        a = a[:, None]
    if a.ndim != 2:
        raise ValueError(f"{name}: expected shape (T,) or (T, n), got {a.shape}")
    if not np.all(np.isfinite(a)):
        bad = int(np.argwhere(~np.isfinite(a))[0, 0])
        raise ValueError(f"{name}: expected finite values, got a non-finite one at sample {bad}")
    return a


def filter_signal(x, dt: float, cutoff: float, *, name: str = "x") -> np.ndarray:
    """x (T, n) low-passed at cutoff [Hz] with zero phase (sampling period dt [s]);
    name: the argument's name in errors."""
    from scipy.signal import sosfiltfilt

    sos = _sos(dt, cutoff)
    a = _signal(name, x)
    pad = 3 * (2 * len(sos) + 1)
    if a.shape[0] <= pad:
        raise ValueError(f"{name}: expected more than {pad} samples for the zero-phase filter, got {a.shape[0]}")
    # odd extension over `edge` samples: the start-up transient is 10x smaller than with the default 27
    return sosfiltfilt(sos, a, axis=0, padlen=min(edge(dt, cutoff), a.shape[0] - 1))


def differentiate(q, dt: float, cutoff: float = 20.0):
    """(q_f, qd, qdd) from positions q (T, n) [rad] sampled every dt [s]: q low-passed at
    cutoff [Hz] forward and backward (4th-order Butterworth, zero phase), then central
    differences: qd [rad/s], qdd [rad/s^2], each (T, n). See the module docstring."""
    qf = filter_signal(q, dt, cutoff, name="q")
    qd = np.gradient(qf, dt, axis=0, edge_order=2)
    qdd = np.gradient(qd, dt, axis=0, edge_order=2)
    return qf, qd, qdd
