"""Primitive parts (boxes, cylinders, frustums, ellipsoids) that objects are built from.

A part keeps its recipe (kind, dimensions, placement) rather than only its triangles, so
the over-segmented variant can split it into two smaller parts of the same kind with the
same outer surface. Meshes come from trimesh's primitive constructors. Units are metres,
Z up, in the frame of the object that owns the part.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from functools import lru_cache

import numpy as np
import trimesh


@dataclass(frozen=True)
class Part:
    """One primitive in object-local coordinates.

    kind: "box" (dims = x, y, z extents), "cyl" (radius, height), "frustum" (bottom
    radius, top radius, height) or "ellipsoid" (x, y, z radii). The primitive is centred
    on `center`, its local z axis tilted by `tilt_x_deg` about x, then turned by
    `yaw_deg` about z.
    """

    name: str
    kind: str
    dims: tuple[float, ...]
    center: tuple[float, float, float]
    yaw_deg: float = 0.0
    tilt_x_deg: float = 0.0
    sections: int = 12

    def matrix(self) -> np.ndarray:
        t = np.eye(4)
        t[:3, 3] = self.center
        rz = trimesh.transformations.rotation_matrix(math.radians(self.yaw_deg), [0, 0, 1])
        rx = trimesh.transformations.rotation_matrix(math.radians(self.tilt_x_deg), [1, 0, 0])
        return t @ rz @ rx

    def mesh(self) -> tuple[np.ndarray, np.ndarray]:
        """(points (N, 3) float64, triangles (M, 3) int32) in object-local metres."""
        pts, tris = _unit_mesh(self.kind, self.dims, self.sections)
        m = self.matrix()
        world = pts @ m[:3, :3].T + m[:3, 3]
        return world, tris


def _r(x: float) -> float:
    return round(float(x), 5)


def box(name: str, size: tuple[float, float, float], center: tuple[float, float, float],
        yaw_deg: float = 0.0, tilt_x_deg: float = 0.0) -> Part:
    return Part(name, "box", tuple(_r(max(s, 0.004)) for s in size), tuple(_r(c) for c in center),
                _r(yaw_deg), _r(tilt_x_deg))


def box_from(name: str, lo: tuple[float, float, float], hi: tuple[float, float, float]) -> Part:
    """An axis-aligned box between two corners."""
    size = tuple(b - a for a, b in zip(lo, hi))
    center = tuple((a + b) / 2 for a, b in zip(lo, hi))
    return box(name, size, center)


def cyl(name: str, radius: float, height: float, center: tuple[float, float, float],
        sections: int = 12, tilt_x_deg: float = 0.0, yaw_deg: float = 0.0) -> Part:
    return Part(name, "cyl", (_r(max(radius, 0.003)), _r(max(height, 0.004))),
                tuple(_r(c) for c in center), _r(yaw_deg), _r(tilt_x_deg), sections)


def frustum(name: str, r_bottom: float, r_top: float, height: float,
            center: tuple[float, float, float], sections: int = 12) -> Part:
    return Part(name, "frustum", (_r(r_bottom), _r(r_top), _r(height)),
                tuple(_r(c) for c in center), 0.0, 0.0, sections)


def ellipsoid(name: str, radii: tuple[float, float, float],
              center: tuple[float, float, float]) -> Part:
    return Part(name, "ellipsoid", tuple(_r(r) for r in radii), tuple(_r(c) for c in center))


def leg_set(prefix: str, xs: tuple[float, float], ys: tuple[float, float], height: float,
            thickness: float, round_legs: bool, z0: float = 0.0) -> list[Part]:
    """Four legs at the corners (x0|x1) × (y0|y1), from z0 up by height."""
    out = []
    i = 0
    for x in xs:
        for y in ys:
            i += 1
            c = (x, y, z0 + height / 2)
            if round_legs:
                out.append(cyl(f"{prefix}_{i}", thickness / 2, height, c, sections=8))
            else:
                out.append(box(f"{prefix}_{i}", (thickness, thickness, height), c))
    return out


@lru_cache(maxsize=4096)
def _unit_mesh(kind: str, dims: tuple[float, ...], sections: int) -> tuple[np.ndarray, np.ndarray]:
    if kind == "box":
        m = trimesh.creation.box(extents=dims)
    elif kind == "cyl":
        m = trimesh.creation.cylinder(radius=dims[0], height=dims[1], sections=sections)
    elif kind == "frustum":
        r0, r1, h = dims
        m = trimesh.creation.cylinder(radius=max(r0, 1e-4), height=h, sections=sections)
        v = m.vertices.copy()
        top = v[:, 2] > 0
        v[top, :2] *= r1 / max(r0, 1e-4)
        m = trimesh.Trimesh(v, m.faces, process=False)
    elif kind == "ellipsoid":
        m = trimesh.creation.icosphere(subdivisions=1, radius=1.0)
        m = trimesh.Trimesh(m.vertices * np.asarray(dims), m.faces, process=False)
    else:
        raise ValueError(f"unknown part kind {kind!r}")
    pts = np.asarray(m.vertices, dtype=np.float64)
    tris = np.asarray(m.faces, dtype=np.int32)
    pts.setflags(write=False)
    tris.setflags(write=False)
    return pts, tris


def split(part: Part, fraction: float) -> tuple[Part, Part]:
    """Splits a part in two across its longest local axis (z for round parts) at
    `fraction` of its length; the two halves cover the same volume as the original.
    Ellipsoids are cut into two flattened halves (an approximation: they stay closed)."""
    f = min(max(fraction, 0.2), 0.8)
    if part.kind == "box":
        axis = int(np.argmax(part.dims))
        length = part.dims[axis]
        a_len, b_len = length * f, length * (1 - f)
        out = []
        for k, (ln, off) in enumerate(((a_len, -length / 2 + a_len / 2), (b_len, length / 2 - b_len / 2))):
            dims = list(part.dims)
            dims[axis] = ln
            local = np.zeros(3)
            local[axis] = off
            c = part.matrix()[:3, :3] @ local + np.asarray(part.center)
            out.append(replace(part, name=f"{part.name}_{'ab'[k]}", dims=tuple(_r(d) for d in dims),
                               center=tuple(_r(x) for x in c)))
        return out[0], out[1]
    if part.kind in ("cyl", "frustum"):
        h = part.dims[-1]
        a_len, b_len = h * f, h * (1 - f)
        if part.kind == "frustum":
            r0, r1 = part.dims[0], part.dims[1]
            rm = r0 + (r1 - r0) * f
            dims_a, dims_b = (r0, _r(rm), _r(a_len)), (_r(rm), r1, _r(b_len))
        else:
            dims_a, dims_b = (part.dims[0], _r(a_len)), (part.dims[0], _r(b_len))
        rot = part.matrix()[:3, :3]
        ca = rot @ np.array([0, 0, -h / 2 + a_len / 2]) + np.asarray(part.center)
        cb = rot @ np.array([0, 0, h / 2 - b_len / 2]) + np.asarray(part.center)
        return (replace(part, name=f"{part.name}_a", dims=dims_a, center=tuple(_r(x) for x in ca)),
                replace(part, name=f"{part.name}_b", dims=dims_b, center=tuple(_r(x) for x in cb)))
    if part.kind == "ellipsoid":
        rx, ry, rz = part.dims
        cx, cy, cz = part.center
        return (replace(part, name=f"{part.name}_a", dims=(rx, ry, _r(rz * f)), center=(cx, cy, _r(cz - rz * (1 - f)))),
                replace(part, name=f"{part.name}_b", dims=(rx, ry, _r(rz * (1 - f))), center=(cx, cy, _r(cz + rz * f))))
    raise ValueError(f"unknown part kind {part.kind!r}")


def scaled(part: Part, s: float) -> Part:
    """The part uniformly scaled by s about the object's origin (author scale jitter)."""
    return replace(part, dims=tuple(_r(d * s) for d in part.dims), center=tuple(_r(c * s) for c in part.center))


def moved(part: Part, t: tuple[float, float, float], rot_deg: float) -> Part:
    """The part carried into a parent frame: turned by rot_deg about +z, then moved by t
    (parts only ever turn about z after their own tilt, so this stays a Part)."""
    a = math.radians(rot_deg)
    x, y, z = part.center
    c = (x * math.cos(a) - y * math.sin(a) + t[0], x * math.sin(a) + y * math.cos(a) + t[1], z + t[2])
    return replace(part, center=tuple(_r(v) for v in c), yaw_deg=_r((part.yaw_deg + rot_deg) % 360.0))


def concat(parts: list[Part]) -> tuple[np.ndarray, np.ndarray]:
    """All parts as one mesh (the clean variant's single mesh per object)."""
    pts, tris, base = [], [], 0
    for p in parts:
        v, f = p.mesh()
        pts.append(v)
        tris.append(f + base)
        base += len(v)
    return np.concatenate(pts), np.concatenate(tris).astype(np.int32)
