"""The engine in-process: export a stage, parse it, author the result, with no temporary
files. Needs the compiled extension (`scripts/build-python-extension`)."""

from __future__ import annotations

import json
import os
from typing import Any

from . import _engine
from .bridge import author_stage, export_stage


def parse_document(
    doc: dict[str, Any],
    *,
    grammar: str | os.PathLike[str] | None = None,
    scene_type: str | None = None,
    method: str = "hierarchical",
) -> dict[str, Any]:
    """Parses a leaves document (as `export_stage` returns it) into a hierarchy document."""
    leaves = doc["leaves"]
    text = _engine.parse(
        scene_id=doc["scene_id"],
        leaf_ids=[leaf["id"] for leaf in leaves],
        points=[leaf["points"] for leaf in leaves],
        triangles=[leaf["triangles"] for leaf in leaves],
        grammar=os.fspath(grammar) if grammar is not None else None,
        scene_type=scene_type,
        method=method,
        truth_json=json.dumps(doc["truth"]) if doc.get("truth") else None,
        source_path=doc["source"].get("path"),
        meters_per_unit=doc["source"]["meters_per_unit"],
        up_axis=doc["source"]["up_axis"],
        time_code=doc["source"].get("time_code"),
        # The bridge's areas, as the command line reads them from the leaves file.
        areas=[float(leaf["area_m2"]) for leaf in leaves] if all("area_m2" in leaf for leaf in leaves) else None,
    )
    return json.loads(text)


def parse_stage(
    stage_path: str | os.PathLike[str],
    out_path: str | os.PathLike[str],
    *,
    grammar: str | os.PathLike[str] | None = None,
    scene_type: str | None = None,
    method: str = "hierarchical",
) -> dict[str, Any]:
    """Parses the stage at `stage_path` and writes the labeled stage to `out_path`;
    returns the hierarchy document."""
    doc = export_stage(stage_path, truth_optional=True)
    hierarchy = parse_document(doc, grammar=grammar, scene_type=scene_type, method=method)
    author_stage(stage_path, hierarchy, out_path, leaves_doc=doc)
    return hierarchy
