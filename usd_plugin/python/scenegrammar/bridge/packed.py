"""Flat numeric arrays of a leaves file: a JSON list of numbers, or the array's
little-endian bytes in base64, `{"dtype": "float64", "base64": "..."}` (points) and
`{"dtype": "uint32", ...}` (triangles). The export writes the packed form: decimal text
of a million triangles' points took 1.7 s to write, the bytes take a tenth of that."""

from __future__ import annotations

import base64
from typing import Any

import numpy as np

#: The one dtype each leaf array is packed as.
DTYPES = {"points": "float64", "triangles": "uint32"}


def pack(a: np.ndarray, dtype: str) -> dict[str, str]:
    """`a`, flattened, as little-endian `dtype` bytes in base64."""
    raw = np.ascontiguousarray(a, dtype=np.dtype(dtype).newbyteorder("<")).tobytes()
    return {"dtype": dtype, "base64": base64.b64encode(raw).decode("ascii")}


def unpack(value: Any, dtype: str) -> np.ndarray:
    """A flat array of `dtype` from either form (a list, or packed as `dtype`)."""
    if isinstance(value, dict):
        if value.get("dtype") != dtype or set(value) != {"dtype", "base64"}:
            raise ValueError(f"a packed array must be {{'dtype': {dtype!r}, 'base64': ...}}, found keys {sorted(value)}")
        raw = base64.b64decode(value["base64"], validate=True)
        return np.frombuffer(raw, dtype=np.dtype(dtype).newbyteorder("<")).astype(dtype)
    return np.asarray(value, dtype=dtype)


def leaf_arrays(leaf: dict[str, Any]) -> tuple[np.ndarray, np.ndarray]:
    """A leaves file's leaf as `export_stage` gives it: (N, 3) float64 points and (T, 3)
    uint32 triangles, from either form."""
    return (unpack(leaf["points"], DTYPES["points"]).reshape(-1, 3),
            unpack(leaf["triangles"], DTYPES["triangles"]).reshape(-1, 3))
