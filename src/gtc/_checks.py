"""Argument conversion shared by the Python wrappers.

The C++ core checks sizes and finiteness of state arguments with messages
that name the argument; here we turn gains and other numeric inputs into
float64 values and refuse, naming the argument, what is not a real number:
None, bool, strings, complex values, objects (`name: expected ..., got ...`).
Nothing is converted by dropping a part (numpy's complex -> float discards
the imaginary part; its str -> float parses text).
"""

from __future__ import annotations

import numbers

import numpy as np


def show(x) -> str:
    """A short description of a refused value."""
    if isinstance(x, np.ndarray):
        return f"an array of dtype {x.dtype} and shape {x.shape}"
    r = repr(x)
    return r if len(r) <= 60 else r[:57] + "..."


def number(name: str, x) -> float:
    """A real number (int, float, numpy real scalar or 0-d array) as a float, or
    ValueError naming `name` (None, bool, str, complex, arrays refused)."""
    v = x[()] if isinstance(x, np.ndarray) and x.ndim == 0 else x
    if isinstance(v, (bool, np.bool_)) or not isinstance(v, numbers.Real):
        raise ValueError(f"{name}: expected a real number, got {show(x)}")
    try:
        return float(v)
    except OverflowError:  # an int beyond the float range
        raise ValueError(f"{name}: expected a real number in the float range, got {show(x)}") from None


def flag(name: str, x) -> bool:
    """A bool (or numpy bool) as a bool, or ValueError naming `name`: a truthy string
    such as "no", a number or None is not taken for True or False."""
    if not isinstance(x, (bool, np.bool_)):
        raise ValueError(f"{name}: expected True or False, got {show(x)}")
    return bool(x)


def finite_number(name: str, x, *, minimum: float = -np.inf, strict: bool = False, unit: str = "") -> float:
    """number(), finite and >= minimum (> minimum if strict), else ValueError naming `name`."""
    v = number(name, x)
    if not (np.isfinite(v) and (v > minimum if strict else v >= minimum)):
        bound = "" if minimum == -np.inf else f" {'>' if strict else '>='} {minimum:g}"
        raise ValueError(f"{name}: expected a finite value{bound}{' ' + unit if unit else ''}, got {v}")
    return v


def whole(name: str, x, minimum: int = 0, maximum: int = 2**31 - 1) -> int:
    """A whole number in [minimum, maximum] (an int or an integral float; the default
    maximum is the C++ core's int), else ValueError naming `name`."""
    v = number(name, x)
    if not (np.isfinite(v) and v == int(v) and minimum <= v <= maximum):
        raise ValueError(f"{name}: expected a whole number >= {minimum}{'' if maximum == 2**31 - 1 else f' and <= {maximum}'}"
                         f"{' (the core takes a 32-bit int)' if np.isfinite(v) and v > maximum == 2**31 - 1 else ''}, got {show(x)}")
    return int(v)


def real_array(name: str, x, expected: str) -> np.ndarray:
    """x as a new float64 array, or ValueError naming `name` when x is not made of
    real numbers (`expected` says what was wanted)."""
    if x is None or isinstance(x, (str, bytes)):
        raise ValueError(f"{name}: expected {expected}, got {show(x)}")
    try:
        a = np.asarray(x)
        if a.dtype.kind == "O":  # a list of numbers and arrays, or of objects
            a = a.astype(np.float64)
    except (TypeError, ValueError, OverflowError):
        raise ValueError(f"{name}: expected {expected}, got {show(x)}") from None
    if a.dtype.kind not in "iuf":  # bool, complex, strings, dates
        raise ValueError(f"{name}: expected {expected} (real numbers), got {show(x)}")
    return np.array(a, dtype=np.float64)


def vector(name: str, x, n: int) -> np.ndarray:
    """Return x as a float64 array of shape (n,), or raise ValueError naming `name`."""
    a = real_array(name, x, f"an array of {n} numbers")
    if a.ndim == 0 and n == 1:
        a = a.reshape(1)
    if a.shape != (n,):
        raise ValueError(f"{name}: expected shape ({n},), got {a.shape}")
    return a


def diagonal(name: str, x, n: int, what: str = " (the diagonal)") -> np.ndarray:
    """A gain given as a scalar (broadcast) or its (n,) diagonal (`what` says so in
    messages), as a new float64 array, or ValueError naming `name`."""
    a = real_array(name, x, f"a scalar or shape ({n},) of numbers{what}")
    if a.ndim == 0:
        return np.full(n, float(a))
    if a.shape != (n,):
        raise ValueError(f"{name}: expected a scalar or shape ({n},){what}, got {a.shape}")
    return a


def finite(name: str, a: np.ndarray) -> np.ndarray:
    """a itself when every entry is finite, else ValueError naming `name` and the index."""
    bad = np.argwhere(~np.isfinite(a))
    if bad.size:
        i = tuple(int(k) for k in bad[0])
        where = f"[{', '.join(map(str, i))}]" if i else ""
        raise ValueError(f"{name}{where}: expected a finite value, got {a[i]}")
    return a
