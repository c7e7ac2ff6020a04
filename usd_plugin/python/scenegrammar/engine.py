"""The engine in-process: export a stage, parse it, author the result, with no temporary
files; train a grammar and score a hierarchy the same way. Needs the compiled extension
(`scripts/build-python-extension`). Errors are `scenegrammar.InputError` (refused input)
or `scenegrammar.InternalError` (a bug)."""

from __future__ import annotations

import json
import os
from collections.abc import Callable, Iterable
from typing import Any, TypeVar

import numpy as np

from . import _engine
from .bridge import author_into_layer, author_stage, export_stage
from .bridge.packed import unpack
from .errors import InputError, InternalError

T = TypeVar("T")


def _engine_call(call: Callable[[], T]) -> T:
    """The compiled engine's ValueError (bad input) and RuntimeError (a bug) as
    scenegrammar's own errors. What the bridge raised inside a `convert` comes back as
    it was: the engine raises exactly those two types, never a subclass."""
    try:
        return call()
    except Exception as exc:
        if type(exc) is ValueError:
            raise InputError(str(exc)) from exc
        if type(exc) is RuntimeError:
            raise InternalError(str(exc)) from exc
        raise


def _points(value: Any, leaf_id: str) -> np.ndarray:
    """(N, 3) float64 from any array-like of numbers: float32 or float64 arrays, nested
    lists, or a leaves file's flat list or packed form."""
    try:
        a = np.ascontiguousarray(unpack(value, "float64") if isinstance(value, dict) else value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise InputError(f"leaf {leaf_id!r}: points are not numbers: {exc}") from None
    if a.ndim == 1 and a.size % 3 == 0:
        a = a.reshape(-1, 3)
    if a.ndim != 2 or a.shape[1] != 3:
        raise InputError(f"leaf {leaf_id!r}: points must be (N, 3), found shape {a.shape}")
    return a


def _triangles(value: Any, leaf_id: str, n_points: int) -> np.ndarray:
    """(T, 3) uint32 from any array-like of integers (or a leaves file's packed form),
    each a vertex of the leaf."""
    try:
        a = np.asarray(unpack(value, "uint32") if isinstance(value, dict) else value)
    except (TypeError, ValueError) as exc:
        raise InputError(f"leaf {leaf_id!r}: triangles are not integers: {exc}") from None
    if a.size and not np.issubdtype(a.dtype, np.integer):
        raise InputError(f"leaf {leaf_id!r}: triangles must be integers, found {a.dtype}")
    if a.size % 3 or (a.ndim == 2 and a.shape[1] != 3) or a.ndim > 2:
        raise InputError(f"leaf {leaf_id!r}: triangles must be (T, 3), found shape {a.shape}")
    a = a.reshape(-1, 3)
    if a.size and (a.min() < 0 or a.max() >= n_points):
        raise InputError(f"leaf {leaf_id!r}: triangle vertex out of range for {n_points} points")
    return np.ascontiguousarray(a, dtype=np.uint32)


def _scene_arrays(doc: dict[str, Any]) -> dict[str, Any]:
    """A leaves document (as `export_stage` returns it, or built by hand: points as
    float32 or float64 arrays or lists, triangles as integer arrays or lists) as the
    compiled engine takes a scene."""
    try:
        leaves, source = doc["leaves"], doc["source"]
        points = [_points(leaf["points"], leaf["id"]) for leaf in leaves]
        triangles = [_triangles(leaf["triangles"], leaf["id"], len(p)) for leaf, p in zip(leaves, points)]
        return {
            "scene_id": doc["scene_id"],
            "leaf_ids": [leaf["id"] for leaf in leaves],
            "points": points,
            "triangles": triangles,
            "truth_json": json.dumps(doc["truth"]) if doc.get("truth") else None,
            "source_path": source.get("path"),
            "meters_per_unit": source["meters_per_unit"],
            "up_axis": source["up_axis"],
            "time_code": source.get("time_code"),
            # The bridge's areas, as the command line reads them from the leaves file.
            "areas": [float(leaf["area_m2"]) for leaf in leaves] if all("area_m2" in leaf for leaf in leaves) else None,
        }
    except KeyError as exc:
        raise InputError(f"not a leaves document: no {exc.args[0]!r}") from None


def _document(scene: str | os.PathLike[str] | Any, *, truth_optional: bool) -> dict[str, Any]:
    """A scene given as a stage path, a live `Usd.Stage` or a leaves document."""
    if isinstance(scene, dict):
        return scene
    return export_stage(scene, truth_optional=truth_optional)


def _fspath(path: str | os.PathLike[str] | None) -> str | None:
    return os.fspath(path) if path is not None else None


def parse_document(
    doc: dict[str, Any],
    *,
    grammar: str | os.PathLike[str] | None = None,
    scene_type: str | None = None,
    method: str = "hierarchical",
    min_confidence: float | None = None,
) -> dict[str, Any]:
    """Parses a leaves document into a hierarchy document; nodes less confident than
    `min_confidence` are written `unknown` (`parsed_as` naming the label they were given).
    A floor of several rooms comes back as `house → room → ...`, each room parsed on its
    own (docs/formats.md, "Several rooms")."""
    arrays = _scene_arrays(doc)
    text = _engine_call(lambda: _engine.parse(arrays, grammar=_fspath(grammar), scene_type=scene_type, method=method,
                                              min_confidence=min_confidence))
    return json.loads(text)


def train(
    scenes: Iterable[str | os.PathLike[str] | Any],
    out_path: str | os.PathLike[str] | None = None,
    *,
    scene_type: str | None = None,
    flat: bool = False,
    calibrate: bool = True,
) -> dict[str, Any]:
    """Learns a grammar from annotated scenes, as `scenegrammar train` does: each a stage
    path, a live `Usd.Stage` or a leaves document with a `truth`, labeled in any
    convention the bridge reads; its confidence calibrated on held-out scenes unless
    `calibrate` is false. Returns the grammar document and writes it to `out_path`
    (atomically) when given; an unannotated scene is refused, naming it."""
    docs = [_document(s, truth_optional=False) for s in scenes]
    for d in docs:
        if not d.get("truth"):
            raise InputError(f"{d.get('scene_id', '?')}: not annotated (no label in any convention read); "
                             "train needs annotated scenes")
    arrays = [_scene_arrays(d) for d in docs]
    text = _engine_call(lambda: _engine.train(arrays, output=_fspath(out_path), scene_type=scene_type, flat=flat,
                                                        calibrate=calibrate))
    return json.loads(text)


def energy(
    scene: str | os.PathLike[str] | Any,
    hierarchy: dict[str, Any] | None = None,
    *,
    grammar: str | os.PathLike[str] | None = None,
    scene_type: str | None = None,
) -> dict[str, Any]:
    """The energy of a scene's hierarchy under one grammar, term by term (as
    `scenegrammar energy --json`): of `hierarchy` (a hierarchy document, as `parse_stage`
    returns) when given, else of the scene's annotation. The scene is a stage path, a
    live `Usd.Stage` or a leaves document. Returns a hierarchy document of method
    `truth` whose nodes carry their energies."""
    arrays = _scene_arrays(_document(scene, truth_optional=hierarchy is not None))
    text = _engine_call(lambda: _engine.energy(arrays, grammar=_fspath(grammar), scene_type=scene_type,
                                               hierarchy_json=json.dumps(hierarchy) if hierarchy is not None else None))
    return json.loads(text)


def convert(
    input: str | os.PathLike[str],
    output: str | os.PathLike[str],
    *,
    grammar: str | os.PathLike[str] | None = None,
    scene_type: str | None = None,
    method: str = "hierarchical",
    min_confidence: float | None = None,
    self_contained: bool = False,
) -> dict[str, Any]:
    """Converts the stage file `input` to the labeled stage `output` through the one
    pipeline a batch worker runs (`crates/core/src/pipeline.rs`), with usd-core in this process.
    Returns `{"hierarchy": the hierarchy document, "depends_on": the input layer the
    output sublayers, "phases": seconds of export, engine and author}`. An error names
    the file; the output may not replace the input or a layer it depends on."""
    text = _engine_call(lambda: _engine.convert(os.fspath(input), os.fspath(output), grammar=_fspath(grammar),
                                                scene_type=scene_type, method=method, min_confidence=min_confidence,
                                                self_contained=self_contained))
    return json.loads(text)


def parse_stage(
    stage: str | os.PathLike[str] | Any,
    out_path: str | os.PathLike[str] | None,
    *,
    grammar: str | os.PathLike[str] | None = None,
    scene_type: str | None = None,
    method: str = "hierarchical",
    layer: Any = None,
    min_confidence: float | None = None,
) -> dict[str, Any]:
    """Parses a stage, given by path or live (a `Usd.Stage`, as a DCC holds it), and
    writes the labeled stage to `out_path`, or into `layer` (an `Sdf.Layer`, its content
    replaced: `bridge.author_into_layer`), or, with neither, nowhere; returns the
    hierarchy document. The output sublayers its input, so a live stage written out
    must be saved first: a root layer with unsaved edits, or in memory only, is refused."""
    if out_path is not None and layer is not None:
        raise InputError("give out_path or layer, not both")
    if out_path is not None and isinstance(stage, (str, os.PathLike)):
        return convert(stage, out_path, grammar=grammar, scene_type=scene_type, method=method,
                       min_confidence=min_confidence)["hierarchy"]
    doc = export_stage(stage, truth_optional=True)
    hierarchy = parse_document(doc, grammar=grammar, scene_type=scene_type, method=method,
                               min_confidence=min_confidence)
    if out_path is not None:
        author_stage(_saved_path(stage), hierarchy, out_path, leaves_doc=doc)
    elif layer is not None:
        author_into_layer(_saved_path(stage), hierarchy, layer, leaves_doc=doc)
    return hierarchy


def _saved_path(stage: str | os.PathLike[str] | Any) -> str | os.PathLike[str]:
    """The file an output may sublayer for `stage`."""
    if isinstance(stage, (str, os.PathLike)):
        return stage
    layer = stage.GetRootLayer()
    if not layer.realPath or layer.anonymous:
        raise InputError(f"{layer.identifier}: the stage is in memory only; save it to write a labeled stage "
                         "that sublayers it (or pass out_path=None for the hierarchy alone)")
    if layer.dirty:
        raise InputError(f"{layer.realPath}: the stage has unsaved edits; save it first, or the labeled stage "
                         "would sublayer the file as it is on disk")
    return layer.realPath
