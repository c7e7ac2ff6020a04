"""Writing a generated stage as .usda with usd-core, in metres/Z-up or centimetres/Y-up.

Values are rounded before they are written (0.01 mm for points and translations) so
the text is short and stable; the file is written to a temporary name and renamed, so a
failed run never leaves a partial file. Same Stage in, same bytes out.
"""

from __future__ import annotations

import math
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from pxr import Gf, Sdf, Usd, UsdGeom, Vt

from .variants import Prim, Stage

LABEL_ATTR = "semantic:label"
TWIN_ATTR = "semantic:twinPath"
PROTOTYPES = "prototypes"


@dataclass(frozen=True)
class Frame:
    """The stage's units and up axis. Canonical (generator) frame: metres, Z up.
    Y up: canonical (x, y, z) is written as (x, z, -y), the inverse of the bridge's
    import rotation (x, y, z) -> (x, -z, y); turns about up become rotateY."""

    meters_per_unit: float = 1.0
    up_axis: str = "Z"

    @property
    def decimals(self) -> int:
        return 5 + int(round(math.log10(self.meters_per_unit)))

    def points(self, p_m: np.ndarray) -> np.ndarray:
        p = np.asarray(p_m, dtype=np.float64)
        if self.up_axis == "Y":
            p = np.column_stack([p[:, 0], p[:, 2], -p[:, 1]])
        return np.round(p / self.meters_per_unit, self.decimals) + 0.0  # + 0.0: no "-0"

    def vector(self, v_m) -> tuple[float, float, float]:
        return tuple(float(x) for x in self.points(np.asarray([v_m]))[0])


Z_UP_M = Frame(1.0, "Z")
Y_UP_CM = Frame(0.01, "Y")


def stage_text(stage: Stage, frame: Frame = Z_UP_M) -> str:
    layer = Sdf.Layer.CreateAnonymous("scenegen.usda")
    st = Usd.Stage.Open(layer)
    UsdGeom.SetStageUpAxis(st, UsdGeom.Tokens.y if frame.up_axis == "Y" else UsdGeom.Tokens.z)
    UsdGeom.SetStageMetersPerUnit(st, frame.meters_per_unit)
    if stage.prototypes:
        st.CreateClassPrim(f"/{PROTOTYPES}")
        for name, proto in stage.prototypes.items():
            _define(st, proto, f"/{PROTOTYPES}/{name}", frame)
    root = _define(st, stage.root, f"/{stage.root.name}", frame)
    st.SetDefaultPrim(root)
    data = dict(stage.layer_data)
    data["scenegen:up_axis"] = frame.up_axis
    data["scenegen:meters_per_unit"] = float(frame.meters_per_unit)
    layer.customLayerData = data
    text = layer.ExportToString()
    del st
    return text


def write_stage(stage: Stage, path: str | os.PathLike, frame: Frame = Z_UP_M) -> None:
    text = stage_text(stage, frame)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8", newline="\n") as f:
            f.write(text)
        os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes 0600 files
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _define(st: Usd.Stage, p: Prim, path: str, frame: Frame) -> Usd.Prim:
    if p.type == "Mesh":
        gprim = UsdGeom.Mesh.Define(st, path)
        prim = gprim.GetPrim()
        pts = frame.points(p.points).astype(np.float32)
        tris = np.asarray(p.tris, dtype=np.int32)
        gprim.CreatePointsAttr(Vt.Vec3fArray.FromNumpy(pts))
        gprim.CreateFaceVertexCountsAttr(Vt.IntArray.FromNumpy(np.full(len(tris), 3, dtype=np.int32)))
        gprim.CreateFaceVertexIndicesAttr(Vt.IntArray.FromNumpy(tris.ravel()))
        gprim.CreateExtentAttr(Vt.Vec3fArray([Gf.Vec3f(*map(float, pts.min(axis=0))), Gf.Vec3f(*map(float, pts.max(axis=0)))]))
        gprim.CreateSubdivisionSchemeAttr(UsdGeom.Tokens.none)
        if p.color is not None:
            gprim.CreateDisplayColorPrimvar(UsdGeom.Tokens.constant).Set(
                Vt.Vec3fArray([Gf.Vec3f(*(round(c, 3) for c in p.color))]))
        xf: UsdGeom.Xformable = gprim
    else:
        xf = UsdGeom.Xform.Define(st, path)
        prim = xf.GetPrim()
    if p.translate is not None:
        xf.AddTranslateOp().Set(Gf.Vec3d(*_rounded(frame.vector(p.translate), frame.decimals + 1)))
        rot = round(float(p.rot_deg) % 360.0, 4)
        (xf.AddRotateYOp() if frame.up_axis == "Y" else xf.AddRotateZOp()).Set(rot)
    if p.kind:
        Usd.ModelAPI(prim).SetKind(p.kind)
    if p.label is not None:
        prim.CreateAttribute(LABEL_ATTR, Sdf.ValueTypeNames.String, custom=True).Set(p.label)
    if p.twin_path is not None:
        prim.CreateAttribute(TWIN_ATTR, Sdf.ValueTypeNames.String, custom=True).Set(p.twin_path)
    for name, value in p.attrs.items():
        if isinstance(value, str):
            prim.CreateAttribute(name, Sdf.ValueTypeNames.String, custom=True).Set(value)
        elif isinstance(value, (bool, np.bool_)):
            prim.CreateAttribute(name, Sdf.ValueTypeNames.Bool, custom=True).Set(bool(value))
        elif isinstance(value, (int, np.integer)):
            prim.CreateAttribute(name, Sdf.ValueTypeNames.Int, custom=True).Set(int(value))
        else:
            prim.CreateAttribute(name, Sdf.ValueTypeNames.Double, custom=True).Set(float(value))
    if p.ref is not None:
        prim.GetReferences().AddInternalReference(Sdf.Path(f"/{PROTOTYPES}/{p.ref}"))
        prim.SetInstanceable(True)
    for c in p.children:
        _define(st, c, f"{path}/{c.name}", frame)
    return prim


def _rounded(v, decimals: int) -> tuple[float, ...]:
    return tuple(round(x, decimals) + 0.0 for x in v)
