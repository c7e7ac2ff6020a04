"""Type stub of the compiled engine module (bindings/python/src/lib.rs)."""

from collections.abc import Sequence
from os import PathLike
from typing import TypedDict

import numpy as np
import numpy.typing as npt

__all__ = ["parse", "convert", "convert_planned", "failed_record", "train", "energy", "version", "scene_types"]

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

def convert(
    input: str | PathLike[str],
    output: str | PathLike[str],
    *,
    grammar: str | PathLike[str] | None = None,
    scene_type: str | None = None,
    method: str = "hierarchical",
    min_confidence: float | None = None,
    self_contained: bool = False,
) -> str:
    """Convert the stage `input` to the labeled stage `output` in this process, as a batch worker
    does; returns {"hierarchy", "depends_on", "phases"} as JSON. The bridge's exceptions come back
    as they were raised."""

def convert_planned(
    item_json: str,
    *,
    grammar: str | PathLike[str] | None = None,
    scene_type: str | None = None,
    method: str = "hierarchical",
    timeout_secs: float = 600.0,
    warnings: list[str] | None = None,
    self_contained: bool = False,
    min_confidence: float | None = None,
    limits_json: str | None = None,
) -> str:
    """Convert one planned batch file in this process, as a local worker does; returns its report
    record (scenegrammar.batch-report/1) as JSON. A bad file's error is in the record."""

def failed_record(item_json: str, error: str) -> str:
    """The report record of a planned file that failed without an attempt, as JSON."""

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
