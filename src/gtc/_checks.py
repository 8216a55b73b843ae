"""Argument conversion shared by the Python wrappers.

The C++ core checks sizes and finiteness with messages that name the
argument; here we only turn inputs into float64 arrays and refuse what the
core cannot see (wrong number of dimensions, non-numeric values).
"""

from __future__ import annotations

import numpy as np


def vector(name: str, x, n: int) -> np.ndarray:
    """Return x as a float64 array of shape (n,), or raise ValueError naming `name`."""
    try:
        a = np.asarray(x, dtype=np.float64)
    except (TypeError, ValueError) as e:
        raise ValueError(f"{name}: expected an array of {n} numbers, got {x!r}") from e
    if a.ndim == 0 and n == 1:
        a = a.reshape(1)
    if a.shape != (n,):
        raise ValueError(f"{name}: expected shape ({n},), got {a.shape}")
    return a
