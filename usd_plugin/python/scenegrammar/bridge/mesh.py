"""Leaf geometry: polygon triangulation, gprim tessellation, the canonical frame.

Numbers only, no traversal: the export step feeds in arrays read from usd-core and
gets back world-space triangles in metres, Z up (docs/formats.md).
"""

from __future__ import annotations

import numpy as np

from .errors import BridgeError

Y_UP_TO_Z_UP = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])
"""Row-vector rotation +90 degrees about X: (x, y, z) -> (x, -z, y)."""


MAX_COORDINATE_M = 1e7
"""The largest world coordinate, in metres (10,000 km), as the engine's leaves reader
(`interchange::leaves::MAX_COORDINATE_M`): past it areas and energies overflow."""


def canonical_matrix(meters_per_unit: float, up_axis: str) -> np.ndarray:
    """4x4 row-vector matrix from stage units and axis to metres, Z up."""
    m = np.eye(4)
    rot = Y_UP_TO_Z_UP if up_axis == "Y" else np.eye(3)
    m[:3, :3] = rot * meters_per_unit
    return m


def triangulate(
    counts: np.ndarray,
    indices: np.ndarray,
    num_points: int,
    holes: np.ndarray | None,
    *,
    where: str,
    path: str,
) -> np.ndarray:
    """Fan-triangulate polygons (as usd-core's own triangulation does) into a (T, 3)
    int64 array of point indices. Faces with fewer than 3 vertices and hole faces are
    dropped. Raises BridgeError when counts and indices disagree or an index is out of
    range."""
    counts = np.asarray(counts, dtype=np.int64)
    indices = np.asarray(indices, dtype=np.int64)
    if counts.size and counts.min() < 0:
        raise BridgeError(path, f"{where}: negative faceVertexCounts entry")
    total = int(counts.sum())
    if total != indices.size:
        raise BridgeError(
            path,
            f"{where}: faceVertexCounts sum to {total} but faceVertexIndices has {indices.size} entries",
        )
    if indices.size:
        lo, hi = int(indices.min()), int(indices.max())
        if lo < 0 or hi >= num_points:
            bad = lo if lo < 0 else hi
            raise BridgeError(
                path, f"{where}: faceVertexIndices entry {bad} out of range for {num_points} points"
            )
    keep = counts >= 3
    if holes is not None and len(holes):
        holes = np.asarray(holes, dtype=np.int64)
        holes = holes[(holes >= 0) & (holes < counts.size)]
        keep[holes] = False
    if keep.all() and counts.size and (counts == 3).all():
        return indices.reshape(-1, 3)
    offsets = np.zeros(counts.size, dtype=np.int64)
    np.cumsum(counts[:-1], out=offsets[1:])
    ntri = np.where(keep, counts - 2, 0)
    num_tris = int(ntri.sum())
    face = np.repeat(np.arange(counts.size), ntri)
    first_tri = np.cumsum(ntri) - ntri
    k = np.arange(num_tris) - first_tri[face]
    base = offsets[face]
    return np.stack([indices[base], indices[base + k + 1], indices[base + k + 2]], axis=1)


def finish_leaf(
    points_local: np.ndarray,
    tris: np.ndarray,
    to_canonical: np.ndarray,
    *,
    left_handed: bool,
    where: str,
    path: str,
) -> tuple[np.ndarray, np.ndarray, float]:
    """Transform points with a 4x4 row-vector matrix (local -> canonical world), drop
    unused points, make winding right-handed in world space and compute the area.
    Returns (points (N, 3) float64, triangles (T, 3) uint32, area_m2)."""
    pts = np.asarray(points_local)
    if not np.isfinite(pts).all():
        bad = int(np.flatnonzero(~np.isfinite(pts).all(axis=1))[0])
        raise BridgeError(path, f"{where}: point {bad} is not finite (NaN or infinity)")
    if not np.isfinite(to_canonical).all():
        raise BridgeError(path, f"{where}: world transform is not finite")
    n = pts.shape[0]
    used = np.zeros(n, dtype=bool)
    used[tris.ravel()] = True
    if not used.all():
        remap = np.cumsum(used) - 1
        pts = pts[used]
        tris = remap[tris]
    world = pts.astype(np.float64) @ to_canonical[:3, :3] + to_canonical[3, :3]
    beyond = ~(np.abs(world) <= MAX_COORDINATE_M).all(axis=1)
    if beyond.any():
        bad = int(np.flatnonzero(beyond)[0])
        raise BridgeError(
            path, f"{where}: point {bad} lies beyond ±{MAX_COORDINATE_M:g} m in the world: no scene is that large "
            "(check metersPerUnit and the transforms)")
    flip = left_handed != (np.linalg.det(to_canonical[:3, :3]) < 0)
    tris = tris.astype(np.uint32, copy=False)
    if flip:
        tris = tris[:, [0, 2, 1]]
    tris = np.ascontiguousarray(tris)
    a = world[tris[:, 0]]
    e1 = world[tris[:, 1]] - a
    e2 = world[tris[:, 2]] - a
    area = 0.5 * float(np.linalg.norm(np.cross(e1, e2), axis=1).sum())
    return world, tris, area


# --- gprims ---------------------------------------------------------------------------
# Tessellated about the local Z axis, then turned to the gprim's axis. Resolution is a
# compromise between descriptor accuracy and leaf size; USD defines no tessellation.
SEGMENTS = 32
RINGS = 16


def _axis_turn(pts: np.ndarray, axis: str) -> np.ndarray:
    """Cyclic permutation (a rotation) taking local Z to `axis`."""
    if axis == "X":
        return pts[:, [2, 0, 1]]
    if axis == "Y":
        return pts[:, [1, 2, 0]]
    return pts


def _ring(radius: float, z: float, segments: int = SEGMENTS) -> np.ndarray:
    t = np.linspace(0.0, 2.0 * np.pi, segments, endpoint=False)
    return np.stack([radius * np.cos(t), radius * np.sin(t), np.full(segments, z)], axis=1)


def _lathe(profile: list[tuple[float, float]]) -> tuple[np.ndarray, np.ndarray]:
    """Surface of revolution about Z from a (radius, z) profile, bottom to top. Profile
    points with radius 0 become single pole vertices."""
    s = SEGMENTS
    pts = []
    rows = []  # per profile point: list of vertex indices (len 1 for poles, s otherwise)
    for r, z in profile:
        start = sum(len(p) for p in pts)
        if r <= 0.0:
            pts.append(np.array([[0.0, 0.0, z]]))
            rows.append(np.full(s, start))
        else:
            pts.append(_ring(r, z))
            rows.append(start + np.arange(s))
    tris = []
    nxt = np.roll(np.arange(s), -1)
    for lo, hi in zip(rows[:-1], rows[1:]):
        lo_pole = lo[0] == lo[-1]
        hi_pole = hi[0] == hi[-1]
        if not lo_pole:
            # lower-left, lower-right, upper-right (counter-clockwise seen from outside)
            tris.append(np.stack([lo, lo[nxt], hi[nxt]], axis=1))
        if not hi_pole:
            tris.append(np.stack([lo, hi[nxt], hi], axis=1))
    if not tris:  # every radius 0 (or negative): no surface, an empty leaf
        return np.concatenate(pts), np.zeros((0, 3), dtype=np.int64)
    return np.concatenate(pts), np.concatenate(tris)


def tessellate_cube(size: float) -> tuple[np.ndarray, np.ndarray]:
    h = size / 2.0
    pts = np.array(
        [[x, y, z] for z in (-h, h) for y in (-h, h) for x in (-h, h)], dtype=np.float64
    )
    quads = [(0, 2, 3, 1), (4, 5, 7, 6), (0, 1, 5, 4), (2, 6, 7, 3), (0, 4, 6, 2), (1, 3, 7, 5)]
    tris = []
    for a, b, c, d in quads:
        tris += [(a, b, c), (a, c, d)]
    return pts, np.array(tris, dtype=np.int64)


def tessellate_sphere(radius: float) -> tuple[np.ndarray, np.ndarray]:
    phi = np.linspace(-np.pi / 2, np.pi / 2, RINGS + 1)
    return _lathe([(radius * np.cos(p) if 0 < i < RINGS else 0.0, radius * np.sin(p)) for i, p in enumerate(phi)])


def tessellate_cylinder(radius: float, height: float, axis: str) -> tuple[np.ndarray, np.ndarray]:
    h = height / 2.0
    pts, tris = _lathe([(0.0, -h), (radius, -h), (radius, h), (0.0, h)])
    return _axis_turn(pts, axis), tris


def tessellate_cone(radius: float, height: float, axis: str) -> tuple[np.ndarray, np.ndarray]:
    h = height / 2.0
    pts, tris = _lathe([(0.0, -h), (radius, -h), (0.0, h)])
    return _axis_turn(pts, axis), tris


def tessellate_capsule(radius: float, height: float, axis: str) -> tuple[np.ndarray, np.ndarray]:
    """USD capsule: a cylinder of `height` capped by hemispheres of `radius`."""
    h = height / 2.0
    half = RINGS // 2
    profile = []
    for i, p in enumerate(np.linspace(-np.pi / 2, 0.0, half + 1)):
        profile.append((0.0 if i == 0 else radius * np.cos(p), -h + radius * np.sin(p)))
    for i, p in enumerate(np.linspace(0.0, np.pi / 2, half + 1)):
        profile.append((0.0 if i == half else radius * np.cos(p), h + radius * np.sin(p)))
    pts, tris = _lathe(profile)
    return _axis_turn(pts, axis), tris
