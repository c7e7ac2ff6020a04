"""Type stub of the compiled engine module (src/python.rs)."""

from collections.abc import Sequence
from os import PathLike
from typing import TypedDict

import numpy as np
import numpy.typing as npt

__all__ = ["parse", "train", "energy", "version", "scene_types"]

class SceneArrays(TypedDict):
    """One scene as `engine._scene_arrays` builds it from a leaves document."""

    scene_id: str
    leaf_ids: list[str]
    points: list[npt.NDArray[np.float64]]
    triangles: list[npt.NDArray[np.uint32]]
    truth_json: str | None
    source_path: str | None
    meters_per_unit: float
    up_axis: str
    time_code: float | None
    areas: Sequence[float] | None

def parse(
    scene: SceneArrays,
    *,
    grammar: str | PathLike[str] | None = None,
    scene_type: str | None = None,
    method: str = "hierarchical",
    min_confidence: float | None = None,
) -> str:
    """Parse one scene; returns the hierarchy document (scenegrammar.hierarchy/1) as JSON. Nodes
    less confident than `min_confidence` are written `unknown`."""

def train(
    scenes: list[SceneArrays],
    *,
    output: str | PathLike[str] | None = None,
    scene_type: str | None = None,
    flat: bool = False,
    calibrate: bool = True,
) -> str:
    """Learn a grammar from annotated scenes (its confidence calibrated on held-out scenes unless
    `calibrate` is false); returns the grammar file (scenegrammar.grammar/2) as JSON."""

def energy(
    scene: SceneArrays,
    *,
    grammar: str | PathLike[str] | None = None,
    scene_type: str | None = None,
    hierarchy_json: str | None = None,
) -> str:
    """Score a hierarchy (the scene's truth, or hierarchy_json); returns a hierarchy document of method truth."""

def version() -> str: ...
def scene_types() -> list[str]: ...
