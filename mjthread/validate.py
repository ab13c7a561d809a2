"""Argument checks for the public API: each failure is one ValueError naming the argument."""

from __future__ import annotations

import numpy as np

from mjthread.geometry import FIELD_HALF, MAX_RESOLUTION  # noqa: F401  (re-exported beside the other limits)

FIELD_TOLERANCE = 1e-9
"""States may stray this far outside the field (rounding) before they are rejected."""
MAX_BATCH = 10**6
"""The most states one call draws or makes (beyond it a batch would not fit in memory)."""
MAX_PICTURE = 4096
"""The largest picture side, pixels."""
MAX_FRAMES = 10_000
"""The most pictures of one manipulation."""
MAX_STEPS = 10**6
"""The most steps one manipulation may take (kinematic drag sub-steps, MuJoCo physics steps): a backend whose
options would pass it is refused when it is made, not hours into a run."""
MAX_PICTURE_BYTES = 2**30
"""The most RGB bytes one picture may hold (a tasks picture: count x size x size x 3)."""
MAX_SEED = 2**63 - 1
"""The largest seed (what JSON readers and int64 keep exactly)."""


def states(value, *, name: str = "states", n_nodes: int | None = None, batched: bool = True) -> np.ndarray:
    """A float64 array of thread states, (B, n, 2) if batched else (n, 2), finite, in the field."""
    arr = _float_array(value, name)
    want = 3 if batched else 2
    shape_text = "(B, n, 2)" if batched else "(n, 2)"
    if arr.ndim != want or arr.shape[-1] != 2 or arr.shape[-2] < 2:
        raise ValueError(f"{name} must have shape {shape_text} with n >= 2, got {arr.shape}")
    if n_nodes is not None and arr.shape[-2] != n_nodes:
        raise ValueError(f"{name} has {arr.shape[-2]} nodes per thread, this backend has {n_nodes}")
    return in_field(arr, name)


def in_field(arr: np.ndarray, name: str = "states") -> np.ndarray:
    """`arr` (node positions, float64) if they are finite and in the field (within FIELD_TOLERANCE)."""
    _finite(arr, name)
    if np.abs(arr).max(initial=0.0) > FIELD_HALF + FIELD_TOLERANCE:
        raise ValueError(f"{name} has nodes outside the field [-{FIELD_HALF:g}, {FIELD_HALF:g}]^2")
    return arr


def nodes(value, *, batch: int, n_nodes: int, name: str = "node") -> np.ndarray:
    """Grasped node per state, (B,) int64 in [-1, n); -1 means no manipulation."""
    arr = np.asarray(value)
    if arr.shape != (batch,):
        raise ValueError(f"{name} must have shape ({batch},), got {arr.shape}")
    if arr.size and not np.issubdtype(arr.dtype, np.integer):
        raise ValueError(f"{name} must hold integers, got dtype {arr.dtype}")
    arr = arr.astype(np.int64)
    if arr.size and (arr.min() < -1 or arr.max() >= n_nodes):
        raise ValueError(f"{name} must lie in [-1, {n_nodes - 1}] (-1 = no manipulation), got {arr.min()}..{arr.max()}")
    return arr


def node(value, n_nodes: int, name: str = "node") -> int:
    """One grasped node: an integer (Python or numpy) in [-1, n_nodes); -1 means no manipulation."""
    return integer(value, name, -1, n_nodes - 1)


def targets(value, *, batch: int, name: str = "target") -> np.ndarray:
    """Place position per state, (B, 2) float64, finite (clipped to the field by the caller)."""
    arr = _float_array(value, name)
    if arr.shape != (batch, 2):
        raise ValueError(f"{name} must have shape ({batch}, 2), got {arr.shape}")
    _finite(arr, name)
    return arr


def integer(value, name: str, low: int, high: int) -> int:
    """An integer (Python or numpy, not bool) in [low, high]."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)):
        raise ValueError(f"{name} must be an integer in {low}..{high}, got {value!r}")
    if not low <= value <= high:
        raise ValueError(f"{name} must be an integer in {low}..{high}, got {value}")
    return int(value)


def number(value, name: str, low: float = -np.inf, high: float = np.inf, *, open_high: bool = False) -> float:
    """A finite real number (Python or numpy, not bool or complex) in [low, high] (or [low, high))."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ValueError(f"{name} must be a number, got {value!r}")
    if not (np.isfinite(value) and low <= value and (value < high if open_high else value <= high)):
        raise ValueError(f"{name} must be a finite number{_bound(low, high, open_high)}, got {value!r}")
    return float(value)


def _bound(low: float, high: float, open_high: bool) -> str:
    """The range text of `number`: " in [low, high]", " >= low", " <= high" or nothing."""
    below = "<" if open_high else "<="
    if np.isfinite(low) and np.isfinite(high):
        return f" in [{low:g}, {high:g}{')' if open_high else ']'}"
    return f" >= {low:g}" if np.isfinite(low) else f" {below} {high:g}" if np.isfinite(high) else ""


def choice(value, name: str, options) -> str:
    """`value` if it is one of the strings `options`."""
    if not isinstance(value, str) or value not in options:
        raise ValueError(f"{name} must be one of {', '.join(options)}, got {value!r}")
    return value


def boolean(value, name: str) -> bool:
    """True or False (Python or numpy)."""
    if not isinstance(value, (bool, np.bool_)):
        raise ValueError(f"{name} must be true or false, got {value!r}")
    return bool(value)


def positive_int(value, name: str, minimum: int = 1) -> int:
    """An integer >= minimum."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)):
        raise ValueError(f"{name} must be an integer, got {value!r}")
    if value < minimum:
        raise ValueError(f"{name} must be >= {minimum}, got {value}")
    return int(value)


def instance(value, name: str, kind: type, items: type | None = None):
    """`value` if it is a `kind` (with `items`: a collection of `items`); else a ValueError naming `name`."""
    what = kind.__name__ if items is None else f"{kind.__name__} of {items.__name__} items"
    if not isinstance(value, kind):
        raise ValueError(f"{name} must be of type {what}, got {type(value).__name__}")
    bad = [type(v).__name__ for v in value if not isinstance(v, items)] if items is not None else []
    if bad:
        raise ValueError(f"{name} must be of type {what}, got an item of type {bad[0]}")
    return value


def has(value, name: str, methods: tuple[str, ...], what: str):
    """`value` if it is None or has each of `methods`; else a ValueError naming `name` and saying `what` it must be."""
    if value is not None and not all(callable(getattr(value, m, None)) for m in methods):
        raise ValueError(f"{name} must be {what}, or None, got {type(value).__name__}")
    return value


def agrees(record: dict, expected: dict, source: str, prefix: str = "") -> None:
    """ValueError naming the first field of `expected` (name -> value) that `record` holds otherwise;
    `source` names where the expected values come from."""
    for name, want in expected.items():
        if record.get(name) != want:
            raise ValueError(f"{prefix}{name} {record.get(name)!r} differs from {source}'s {want!r}")


def real(value, name: str, dtype=np.float64) -> np.ndarray:
    """`value` as an array of `dtype` (None: its own numeric dtype, no copy): real (not complex), numeric and finite."""
    arr = _float_array(value, name, dtype)
    _finite(arr, name)
    return arr


def rasters(value, name: str = "rasters", *, batched: bool = True) -> np.ndarray:
    """Binary rasters as bool: (B, R, R) if batched else (R, R), real and finite, R in 1..1024."""
    arr = real(value, name, None)
    want = 3 if batched else 2
    if arr.ndim != want or arr.shape[-1] != arr.shape[-2] or not 1 <= arr.shape[-1] <= 1024:
        raise ValueError(f"{name} must be {'(B, R, R)' if batched else '(R, R)'} square rasters with R in 1..1024, got shape {arr.shape}")
    return arr != 0


def _float_array(value, name: str, dtype=np.float64) -> np.ndarray:
    if np.iscomplexobj(value):
        raise ValueError(f"{name} must hold real numbers, got complex values")
    try:
        arr = np.asarray(value, dtype=dtype)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be a numeric array: {exc}") from None
    if arr.dtype.kind not in "biuf":
        raise ValueError(f"{name} must be a numeric array, got dtype {arr.dtype}")
    return arr


def _finite(arr: np.ndarray, name: str) -> None:
    if not np.isfinite(arr).all():
        raise ValueError(f"{name} contains NaN or infinite values")


def odd(value, name: str, high: int) -> int:
    """An odd integer (Python or numpy) in [1, high]: a kernel side."""
    value = integer(value, name, 1, high)
    if value % 2 == 0:
        raise ValueError(f"{name} must be odd, got {value}")
    return value


def keys(data, name: str, required, what: str = "an object") -> dict:
    """`data` if it is a dict of exactly the keys `required`; else a ValueError naming `name` and
    the missing or unexpected keys."""
    if not isinstance(data, dict):
        raise ValueError(f"{name}: expected {what} with keys {', '.join(required)}, got {type(data).__name__}")
    missing, extra = [k for k in required if k not in data], sorted(map(str, set(data) - set(required)))
    if missing or extra:
        raise ValueError(f"{name}: " + "; ".join(([f"lacks {', '.join(missing)}"] if missing else [])
                                                 + ([f"unexpected key {', '.join(map(repr, extra))}"] if extra else []))
                         + f" (expected keys {', '.join(required)})")
    return data


MAX_NAME = 100
"""The longest policy name (a file name NAME.json)."""


def file_name(value, name: str, error: type = ValueError) -> str:
    """`value` if it is a plain file stem: non-empty, printable, no folders, not hidden, no .json
    ending and at most MAX_NAME characters; else an `error` (a ValueError) naming `name`."""
    if not isinstance(value, str) or not value.strip() or any(c in "/\\" or not c.isprintable() for c in value) \
            or value.startswith("."):
        raise error(f"{name} {value!r}: a policy name is a plain file name (no folders)")
    if value.lower().endswith(".json"):
        raise error(f"{name} {value!r}: a policy name has no .json ending (the file is NAME.json)")
    if len(value) > MAX_NAME:
        raise error(f"{name} {value[:40]!r}...: a policy name has at most {MAX_NAME} characters, got {len(value)}")
    return value
