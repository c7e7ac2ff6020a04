"""Type stub of the compiled engine module (src/python.rs)."""

from collections.abc import Sequence
from os import PathLike

import numpy as np
import numpy.typing as npt

def parse(
    *,
    scene_id: str,
    leaf_ids: list[str],
    points: list[npt.NDArray[np.float64]],
    triangles: list[npt.NDArray[np.uint32]],
    grammar: str | PathLike[str] | None = None,
    scene_type: str | None = None,
    method: str = "hierarchical",
    truth_json: str | None = None,
    source_path: str | None = None,
    meters_per_unit: float = 1.0,
    up_axis: str = "Z",
    time_code: float | None = None,
    areas: Sequence[float] | None = None,
) -> str:
    """Parse one scene; returns the hierarchy document (scenegrammar.hierarchy/1) as JSON."""

def version() -> str: ...
def scene_types() -> list[str]: ...
