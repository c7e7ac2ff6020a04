"""Correct: a labeled stage and `{prim path: label}` to a new stage with those labels.

The corrections file is one JSON object, each key the path of a labeled prim (a node of
the parse: an object or a group, the root included), each value its right label
(`schemas/corrections.schema.json`). The new stage's root layer sublayers the labeled
stage (or, self-contained, holds the composed result flattened) and, over each corrected
prim, sets the label in every convention the prim carries (`semantic:label`,
UsdSemantics' `semantics:labels:<taxonomy>`, Isaac's legacy `semanticData`), so they
agree and `train` reads the correction; its `semantic:confidence` becomes 1 (a person
checked it) and its `semantic:parsedAs` is blocked (the label is no longer the parser's).
`customLayerData["scenegrammar"]["corrections"]` counts them. The input is never
modified; the output appears complete or not at all.
"""

from __future__ import annotations

import os
import tempfile
import unicodedata
from pathlib import Path
from typing import Any

from pxr import Sdf, Usd

from .author import OUTPUT_EXTENSIONS, _asset_path, _write_flattened
from .errors import BridgeError
from .export import open_stage
from .hierarchy import label_attributes, label_of, read_json
from .schema import CONFIDENCE_ATTR, LABEL_ATTR, PARSED_AS_ATTR


def load_corrections(path: str | os.PathLike[str]) -> dict[str, str]:
    """The corrections file at `path`, checked: an object of prim paths to labels."""
    doc = read_json(path)
    if not isinstance(doc, dict) or not doc:
        raise BridgeError(path, 'must be a JSON object of prim paths to labels, {"/room/group_1/chair_2": "armchair"}')
    for prim, label in doc.items():
        if not Sdf.Path.IsValidPathString(prim) or not prim.startswith("/"):
            raise BridgeError(path, f"{prim!r} is not an absolute prim path")
        if not isinstance(label, str) or not label or any(
                c.isspace() or unicodedata.category(c) == "Cc" for c in label):
            raise BridgeError(path, f"{prim}: the label must be a non-empty string without spaces, found {label!r}")
    return dict(doc)


def _set_label(prim: Usd.Prim, label: str, where: str) -> None:
    attrs = label_attributes(prim, taxonomy=_taxonomy_of(prim))
    if not attrs:
        raise BridgeError(where, f"{prim.GetPath()} carries no label: only a node of the parse can be corrected")
    for attr in attrs:
        if attr.GetName() == LABEL_ATTR or attr.GetName().endswith(":params:semanticData"):
            attr.Set(label)
        else:
            attr.Set([label])
    prim.CreateAttribute(CONFIDENCE_ATTR, Sdf.ValueTypeNames.Float).Set(1.0)
    parsed_as = prim.GetAttribute(PARSED_AS_ATTR)
    if parsed_as and parsed_as.HasAuthoredValue():
        parsed_as.Block()


def _taxonomy_of(prim: Usd.Prim) -> str:
    """The taxonomy the prim's UsdSemantics labels are in (`class` unless it has others)."""
    names = [a.GetName() for a in prim.GetAttributes() if a.GetName().startswith("semantics:labels:")]
    return names[0].split(":", 2)[2] if names else "class"


def correct_stage(
    stage_path: str | os.PathLike[str],
    corrections: dict[str, str],
    out_path: str | os.PathLike[str],
    *,
    corrections_path: str | os.PathLike[str] = "corrections",
    self_contained: bool = False,
) -> dict[str, Any]:
    """Write `out_path`: the stage at `stage_path` with `corrections` applied (module
    docstring). Returns {"out", "corrected", "changed"}: corrections applied, and how many
    of them changed a label."""
    src_path = os.fspath(stage_path)
    where = os.fspath(corrections_path)
    out = Path(out_path)
    if out.suffix.lower() not in OUTPUT_EXTENSIONS[:3]:
        raise BridgeError(out_path, f"output must end in {', '.join(OUTPUT_EXTENSIONS[:3])}")
    out_dir = out.parent if str(out.parent) else Path(".")
    if not out_dir.is_dir():
        raise BridgeError(out_path, "output directory does not exist")
    stage = open_stage(src_path)
    used = {Path(layer.realPath).resolve() for layer in stage.GetUsedLayers() if layer.realPath}
    if out.resolve() in used:
        raise BridgeError(out_path, "output would overwrite an input layer")
    for path in corrections:
        prim = stage.GetPrimAtPath(path)
        if not prim:
            raise BridgeError(where, f"{path} is not a prim of {src_path}")
        if label_of(prim, _taxonomy_of(prim)) is None:
            raise BridgeError(where, f"{path} carries no label in {src_path}: only a node of the parse can be corrected")
    changed = sum(label_of(stage.GetPrimAtPath(p), _taxonomy_of(stage.GetPrimAtPath(p))) != lab
                  for p, lab in corrections.items())

    fd, tmp = tempfile.mkstemp(prefix=f".{out.stem}.", suffix=out.suffix, dir=out_dir)
    os.close(fd)
    os.unlink(tmp)
    layer_file = Path(tmp)
    try:
        new = Usd.Stage.CreateNew(str(layer_file), load=Usd.Stage.LoadAll)
        layer = new.GetRootLayer()
        src_asset = _asset_path(Path(src_path).resolve(), out_dir.resolve())
        layer.subLayerPaths.append(src_asset)
        src_layer = stage.GetRootLayer()
        for key in ("upAxis", "metersPerUnit", "timeCodesPerSecond", "framesPerSecond", "startTimeCode",
                    "endTimeCode", "defaultPrim"):
            if src_layer.pseudoRoot.HasInfo(key):
                layer.pseudoRoot.SetInfo(key, src_layer.pseudoRoot.GetInfo(key))
        provenance = dict(src_layer.customLayerData.get("scenegrammar", {}))
        provenance.update(corrected_from=src_asset, corrections=len(corrections))
        layer.customLayerData = {"scenegrammar": provenance}
        layer.documentation = f"{len(corrections)} labels corrected over {Path(src_path).name}"
        for path, label in sorted(corrections.items()):
            _set_label(new.GetPrimAtPath(path), label, where)
        if self_contained:
            _write_flattened(new, layer_file, src_path)
        else:
            layer.Save()
        try:
            os.replace(layer_file, out)
        except OSError as exc:
            raise BridgeError(out, f"cannot write the output: {exc.strerror or exc}") from None
    finally:
        if layer_file.exists():
            layer_file.unlink()
    return {"out": os.fspath(out), "corrected": len(corrections), "changed": int(changed)}
