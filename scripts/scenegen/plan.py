"""Plan-view pictures (PNG, Pillow) of USD scenes, coloured by object label, to show that
generated scenes look like rooms. Reads any stage: units and up axis are converted to
metres, Z up; unlabeled meshes (raw files) keep their displayColor or grey.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw, ImageFont
from pxr import Usd, UsdGeom

from .vocabulary import label_color


@dataclass
class MeshView:
    label: str | None
    points_world: np.ndarray  # (N, 3) metres, Z up
    tris: np.ndarray
    color: tuple[float, float, float]


def _label_of(prim: Usd.Prim) -> str | None:
    """The nearest label on the prim or its ancestors that names an object (the mesh's
    own label, or its over-segmented object's)."""
    p = prim
    while p and not p.IsPseudoRoot():
        a = p.GetAttribute("semantic:label")
        if a and a.HasAuthoredValue():
            return a.Get()
        p = p.GetParent()
    return None


def read_meshes(path: str | Path) -> tuple[list[MeshView], dict]:
    stage = Usd.Stage.Open(str(path))
    mpu = UsdGeom.GetStageMetersPerUnit(stage)
    up = UsdGeom.GetStageUpAxis(stage)
    cache = UsdGeom.XformCache(Usd.TimeCode.Default())
    out: list[MeshView] = []
    for prim in Usd.PrimRange(stage.GetPseudoRoot(), Usd.TraverseInstanceProxies(Usd.PrimDefaultPredicate)):
        if not prim.IsA(UsdGeom.Mesh):
            continue
        mesh = UsdGeom.Mesh(prim)
        pts = np.asarray(mesh.GetPointsAttr().Get(), dtype=np.float64)
        m = np.asarray(cache.GetLocalToWorldTransform(prim))
        world = (pts @ m[:3, :3] + m[3, :3]) * mpu
        if up == UsdGeom.Tokens.y:
            world = np.column_stack([world[:, 0], -world[:, 2], world[:, 1]])
        counts = np.asarray(mesh.GetFaceVertexCountsAttr().Get())
        idx = np.asarray(mesh.GetFaceVertexIndicesAttr().Get())
        tris, k = [], 0
        for c in counts:  # fan-triangulate
            for j in range(1, c - 1):
                tris.append((idx[k], idx[k + j], idx[k + j + 1]))
            k += c
        label = _label_of(prim)
        if label is not None:
            color = label_color(label)
        else:
            dc = mesh.GetDisplayColorPrimvar().Get() if mesh.GetDisplayColorPrimvar() else None
            color = tuple(dc[0]) if dc else (0.6, 0.6, 0.6)
        out.append(MeshView(label, world, np.asarray(tris, dtype=np.int64).reshape(-1, 3), color))
    info = dict(stage.GetRootLayer().customLayerData)
    return out, info


def render_plan(path: str | Path, out_png: str | Path, *, size_px: int = 900, title: str | None = None) -> None:
    meshes, info = read_meshes(path)
    meshes = [m for m in meshes if m.label != "ceiling"]  # realistic stages: see into the room
    labeled = [m for m in meshes if m.label is not None]
    all_pts = np.concatenate([m.points_world for m in meshes]) if meshes else np.zeros((1, 3))
    w = info.get("scenegen:room_width_m")
    d = info.get("scenegen:room_depth_m")
    if w and d:
        x0, x1, y0, y1 = -w / 2, w / 2, -d / 2, d / 2
    else:
        x0, y0 = all_pts[:, 0].min(), all_pts[:, 1].min()
        x1, y1 = all_pts[:, 0].max(), all_pts[:, 1].max()
    pad = 30
    scale = (size_px - 2 * pad) / max(x1 - x0, y1 - y0)
    legend_w = 230
    W = int((x1 - x0) * scale) + 2 * pad + legend_w
    H = max(int((y1 - y0) * scale) + 2 * pad + 30, 120)
    img = Image.new("RGB", (W, H), (250, 250, 247))
    dr = ImageDraw.Draw(img)
    try:
        font = ImageFont.load_default(size=14)
    except TypeError:  # Pillow without FreeType
        font = ImageFont.load_default()

    def px(p):
        return (pad + (p[0] - x0) * scale, 30 + pad + (y1 - p[1]) * scale)

    dr.rectangle([px((x0, y1)), px((x1, y0))], fill=(236, 232, 222), outline=(60, 60, 60), width=3)
    zmax = max(float(all_pts[:, 2].max()), 1e-6)
    faces = []
    for m in meshes:
        p = m.points_world
        for t in m.tris:
            a, b, c = p[t[0]], p[t[1]], p[t[2]]
            n = np.cross(b - a, c - a)
            nz = abs(n[2]) / (np.linalg.norm(n) + 1e-12)
            if nz < 0.2:  # walls of parts: drawn by their neighbours' tops
                continue
            zc = (a[2] + b[2] + c[2]) / 3
            faces.append((zc, (a, b, c), m.color, nz))
    faces.sort(key=lambda f: f[0])
    for zc, tri, color, nz in faces:
        shade = 0.55 + 0.45 * max(zc / zmax, 0.0) ** 0.5
        rgb = tuple(int(255 * min(1.0, ch * shade)) for ch in color)
        dr.polygon([px(v) for v in tri], fill=rgb)
    if title is None:
        hard = " hard" if info.get("scenegen:hard") else ""
        title = f"{Path(path).name}  {info.get('scenegen:scene_type', '')}  {info.get('scenegen:variant', '')}{hard}"
    dr.text((pad, 8), f"{title}   room {x1 - x0:.1f} m x {y1 - y0:.1f} m, {len(meshes)} leaves", fill=(20, 20, 20), font=font)
    labels = sorted({m.label for m in labeled})
    lx = W - legend_w + 10
    for i, lab in enumerate(labels):
        y = 40 + i * 19
        dr.rectangle([lx, y, lx + 14, y + 14], fill=tuple(int(255 * c) for c in label_color(lab)), outline=(40, 40, 40))
        dr.text((lx + 22, y), lab, fill=(20, 20, 20), font=font)
    # 1 m scale bar
    sx, sy = pad, H - 12
    dr.line([(sx, sy), (sx + scale, sy)], fill=(20, 20, 20), width=3)
    dr.text((sx + scale + 6, sy - 9), "1 m", fill=(20, 20, 20), font=font)
    Path(out_png).parent.mkdir(parents=True, exist_ok=True)
    img.save(out_png, optimize=True)
