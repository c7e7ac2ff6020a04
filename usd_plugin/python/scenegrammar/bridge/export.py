"""Export: a USD stage to a leaves document (schemas/leaves.schema.json).

Resolves what usd-core composes (references, payloads loaded, selected variants,
sublayers, native instances, PointInstancers), keeps the renderable meshes and basic
gprims, and writes their world-space triangles in the canonical frame (metres, Z up),
with the true hierarchy when the stage follows the annotated-USD convention.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import re
import tempfile
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Any

import numpy as np
from pxr import Gf, Sdf, Tf, Usd, UsdGeom

from . import mesh as geom
from . import packed
from .errors import MAX_CHARS, BridgeError, one_line, warn
from .hierarchy import DEFAULT_TAXONOMY, ChainCache, ChainLink, NodeKey, TruthEntry, build_truth, uncached_ancestors

LEAVES_FORMAT = "scenegrammar.leaves/1"
ALL_PURPOSES = ("default", "render", "proxy", "guide")
DEFAULT_PURPOSES = ("default", "render")

_GPRIM_TYPES = ("Mesh", "Cube", "Sphere", "Cylinder", "Cone", "Capsule", "Plane")


# --- opening ----------------------------------------------------------------------------


_PXR_NAMESPACE = re.compile(r"pxrInternal_v\w+?__pxrReserved__(?:_pegtl)?::")
_PARSE_LOCATION = re.compile(r"(?P<file>.+?):(?P<line>\d+):(?P<column>\d+): (?P<what>.*)", re.S)


def _tf_message(exc: BaseException, path: str | os.PathLike[str]) -> str:
    """The first error of a Tf.ErrorException, without usd-core's C++ location and
    namespaces. A text-format parse error (`/abs/room.usda:7:12: parse error ...`) is
    preferred and given as `line 7, column 12: ...`: the line is what the user needs."""
    texts, undecodable = [], False
    for error in exc.args:
        text, bad_bytes = _tf_error_text(error)
        texts.append(text)
        undecodable = undecodable or bad_bytes
    messages = [t.split(" : '", 1)[1].rstrip().removesuffix("'") for t in texts
                if t.startswith("Error in ") and " : '" in t]
    located = [m for m in map(_PARSE_LOCATION.fullmatch, messages) if m]
    if located:
        m = located[0]
        where = f"line {m['line']}, column {m['column']}"
        if Path(m["file"]).resolve() != Path(path).resolve():
            where = f"{m['file']}, {where}"
        text = f"{where}: {'not valid UTF-8 text: ' if undecodable else ''}{m['what']}"
    else:
        text = messages[0] if messages else " ".join(texts).strip() or type(exc).__name__
    return one_line(_PXR_NAMESPACE.sub("", text), max_chars=MAX_CHARS - 100)


def _tf_error_text(error: object) -> tuple[str, bool]:
    """A usd-core error as text, and whether it held bytes that are not UTF-8: usd-core
    quotes the offending text of a parse error (and a crate file's strings are not
    checked), and Python cannot decode them (str() raises)."""
    try:
        return str(error), False
    except UnicodeDecodeError as exc:
        return bytes(exc.object).decode("utf-8", "replace"), True


def composition_text(error: object) -> str:
    """A Pcp composition error's text without the anonymous session layer usd-core names
    in every site (`,@anon:0x55d0…:a-session.usda@`), which differs from run to run, and
    without C++ namespaces (a sublayer's parse error names its parser's rules)."""
    return _PXR_NAMESPACE.sub("", re.sub(r",@anon:[^@]*@", "", _tf_error_text(error)[0])).strip()


def stage_and_name(source: str | os.PathLike[str] | Usd.Stage) -> tuple[Usd.Stage, str]:
    """A stage given by path (opened, every payload loaded) or live (a DCC's, used as it
    is, unsaved edits included), and the name messages give it."""
    if isinstance(source, Usd.Stage):
        layer = source.GetRootLayer()
        return source, layer.realPath or layer.identifier
    return open_stage(source), os.fspath(source)


def open_stage(path: str | os.PathLike[str]) -> Usd.Stage:
    """Open `path` with every payload loaded. Raises BridgeError for a missing file, a
    file usd-core has no format for, and a file it cannot read."""
    p = Path(path)
    if not p.exists():
        raise BridgeError(path, "no such file")
    if p.is_dir():
        raise BridgeError(path, "is a directory, not a USD file")
    if not os.access(p, os.R_OK):
        raise BridgeError(path, "permission denied: cannot read the file")
    if p.stat().st_size == 0:
        raise BridgeError(path, "empty file (0 bytes), not a USD stage")
    if not p.suffix or not Sdf.FileFormat.FindByExtension(p.suffix.lstrip(".")):
        raise BridgeError(path, f"not a USD file (usd-core has no file format for '{p.suffix or p.name}')")
    try:
        stage = Usd.Stage.Open(str(p), Usd.Stage.LoadAll)
    except Tf.ErrorException as exc:
        raise BridgeError(path, f"not a valid USD file: {_tf_message(exc, path)}") from None
    if stage is None:
        raise BridgeError(path, "usd-core could not open the stage")
    try:
        errors = stage.GetCompositionErrors()
    except AttributeError:  # older usd-core
        errors = []
    for err in errors[:10]:
        warn(path, f"composition: {composition_text(err)}")
    return stage


@contextlib.contextmanager
def _usd_errors(path: str, where: str) -> Iterator[None]:
    """usd-core's errors on reading a prim (an xformOp whose value is not of its op's
    type) as bad input: one line naming the file and the prim."""
    try:
        yield
    except Tf.ErrorException as exc:
        problem = _tf_message(exc, path).removesuffix(" Returning identity matrix.")
        raise BridgeError(path, f"{where}: cannot compute its transform: {problem}") from None


@dataclass(frozen=True)
class Limits:
    """Per-file caps, as the engine's `--max-meshes`, `--max-triangles`, `--max-instances`
    and `--max-depth` give them (None: no cap). The walk stops at the first prim past a
    cap, before any more geometry is read, so a hostile file costs little."""

    meshes: int | None = None
    triangles: int | None = None
    instances: int | None = None
    depth: int | None = None


NO_LIMITS = Limits()


def _over(path: str, what: str, limit: int, flag: str) -> BridgeError:
    return BridgeError(path, f"more than {limit:,} {what}, the limit (raise it with {flag})")


@dataclass(frozen=True)
class Frame:
    """The stage's units and axis, and the matrix to the canonical frame."""

    meters_per_unit: float
    up_axis: str
    to_canonical: np.ndarray  # 4x4 row-vector


def stage_frame(stage: Usd.Stage, path: str) -> Frame:
    mpu = float(UsdGeom.GetStageMetersPerUnit(stage))
    if not UsdGeom.StageHasAuthoredMetersPerUnit(stage):
        warn(path, f"metersPerUnit is not authored; using usd-core's fallback {mpu}")
    if not (math.isfinite(mpu) and mpu > 0):
        raise BridgeError(path, f"metersPerUnit must be positive, found {mpu}")
    up = str(UsdGeom.GetStageUpAxis(stage))
    if up not in ("Y", "Z"):
        raise BridgeError(path, f"upAxis must be Y or Z, found {up!r}")
    return Frame(mpu, up, geom.canonical_matrix(mpu, up))


# --- leaf enumeration --------------------------------------------------------------------


@dataclass
class LeafSource:
    """A leaf before its geometry is read: where it is and how it sits in the world."""

    id: str
    prim: Usd.Prim  # the mesh or gprim (for point instances, the prototype's)
    instance_index: int | None
    world: np.ndarray  # 4x4 local-to-world, stage units, row vectors
    key: NodeKey
    chain: tuple[ChainLink, ...]
    instancer: Usd.Prim | None = None
    time_varying: bool = False


def _np_matrix(m: Gf.Matrix4d) -> np.ndarray:
    return np.array(m, dtype=np.float64)


def _is_leaf_type(prim: Usd.Prim) -> bool:
    return prim.GetTypeName() in _GPRIM_TYPES or (
        prim.IsA(UsdGeom.Gprim) and any(prim.IsA(getattr(UsdGeom, t)) for t in _GPRIM_TYPES)
    )


class _Walker:
    """One traversal of a stage, yielding LeafSources in namespace order."""

    def __init__(self, stage: Usd.Stage, time: Usd.TimeCode, purposes: Sequence[str], path: str, limits: Limits,
                 chains: ChainCache):
        self.stage = stage
        self.limits = limits
        self.instances = 0
        self.time = time
        self.purposes = set(purposes)
        self.path = path
        self.xcache = UsdGeom.XformCache(time)
        self.chains = chains
        self._xform_varies: dict[str, bool] = {}
        self._skipped_types: set[str] = set()

    def _world(self, prim: Usd.Prim, relative_to: Usd.Prim | None = None) -> np.ndarray:
        """Local-to-world (or to `relative_to`, an ancestor, its own transform excluded)."""
        with _usd_errors(self.path, str(prim.GetPath())):
            if relative_to is None:
                return _np_matrix(self.xcache.GetLocalToWorldTransform(prim))
            return _np_matrix(self.xcache.ComputeRelativeTransform(prim, relative_to)[0])

    def _visible_here(self, prim: Usd.Prim) -> bool:
        """False when the prim's own visibility is invisible (which hides its subtree)."""
        if not prim.IsA(UsdGeom.Imageable):
            return True
        vis = UsdGeom.Imageable(prim).GetVisibilityAttr().Get(self.time)
        return vis != UsdGeom.Tokens.invisible

    def _purpose_kept(self, prim: Usd.Prim) -> bool:
        return str(UsdGeom.Imageable(prim).ComputePurpose()) in self.purposes

    def _xform_might_vary(self, prim: Usd.Prim) -> bool:
        pending, hit = uncached_ancestors(prim, self._xform_varies)
        varies = bool(hit)
        for key, p in pending:
            varies = varies or (p.IsA(UsdGeom.Xformable) and UsdGeom.Xformable(p).TransformMightBeTimeVarying())
            self._xform_varies[key] = varies
        return varies

    def _attrs_vary(self, prim: Usd.Prim) -> bool:
        return any(a.ValueMightBeTimeVarying() for a in prim.GetAuthoredAttributes())

    def _leaf_prims_under(self, root: Usd.Prim) -> Iterator[Usd.Prim]:
        """Renderable leaf prims in `root`'s subtree (root included)."""
        it = iter(Usd.PrimRange(root, Usd.TraverseInstanceProxies(Usd.PrimDefaultPredicate)))
        depth = self.limits.depth
        for prim in it:
            if depth is not None and prim.GetPath().pathElementCount > depth:
                raise _over(self.path, "levels of prims", depth, "--max-depth")
            if not self._visible_here(prim):
                it.PruneChildren()
                continue
            if prim.IsA(UsdGeom.PointInstancer):
                yield prim
                it.PruneChildren()
                continue
            if prim.IsA(UsdGeom.Gprim):
                if _is_leaf_type(prim):
                    if self._purpose_kept(prim):
                        yield prim
                else:
                    self._skipped_types.add(prim.GetTypeName())

    def leaves(self) -> Iterator[LeafSource]:
        cap = self.limits.meshes
        for count, source in enumerate(self._sources(), start=1):
            if cap is not None and count > cap:
                raise _over(self.path, "meshes", cap, "--max-meshes")
            yield source

    def _sources(self) -> Iterator[LeafSource]:
        for prim in self._leaf_prims_under(self.stage.GetPseudoRoot()):
            if prim.IsA(UsdGeom.PointInstancer):
                if self._purpose_kept(prim):
                    yield from self._instances(prim)
                continue
            path = str(prim.GetPath())
            yield LeafSource(
                id=path,
                prim=prim,
                instance_index=None,
                world=self._world(prim),
                key=(path, None),
                chain=self.chains.chain(prim),
                time_varying=self._xform_might_vary(prim) or self._attrs_vary(prim),
            )
        if self._skipped_types:
            warn(self.path, "not tessellated, skipped: " + ", ".join(sorted(self._skipped_types)))

    def _instances(self, prim: Usd.Prim) -> Iterator[LeafSource]:
        pi = UsdGeom.PointInstancer(prim)
        t = self.time
        where = str(prim.GetPath())
        protos = list(pi.GetPrototypesRel().GetForwardedTargets())
        proto_indices = _array(pi.GetProtoIndicesAttr(), t, columns=None, where=where, path=self.path)
        if not proto_indices.size or not protos:
            return
        proto_indices = proto_indices.astype(np.int64)
        self.instances += proto_indices.size
        if self.limits.instances is not None and self.instances > self.limits.instances:
            raise _over(self.path, "point instances", self.limits.instances, "--max-instances")
        lo, hi = int(proto_indices.min()), int(proto_indices.max())
        if lo < 0 or hi >= len(protos):
            raise BridgeError(
                self.path,
                f"{where}: protoIndices entry {lo if lo < 0 else hi} out of range for {len(protos)} prototypes",
            )
        with _usd_errors(self.path, where):
            xforms = pi.ComputeInstanceTransformsAtTime(
                t, t, UsdGeom.PointInstancer.IncludeProtoXform, UsdGeom.PointInstancer.IgnoreMask
            )
        xforms = np.array(xforms, dtype=np.float64).reshape(-1, 4, 4)
        if xforms.shape[0] != proto_indices.size:
            raise BridgeError(
                self.path,
                f"{where}: positions, orientations and scales do not match the {proto_indices.size} protoIndices",
            )
        with _usd_errors(self.path, where):
            mask = list(pi.ComputeMaskAtTime(t))
        instancer_world = self._world(prim)
        varies = self._xform_might_vary(prim) or self._attrs_vary(prim)
        # Per prototype: its leaf prims and their transform relative to the prototype root.
        per_proto: list[list[tuple[Usd.Prim, np.ndarray, bool]]] = []
        for proto_path in protos:
            root = self.stage.GetPrimAtPath(proto_path)
            entries: list[tuple[Usd.Prim, np.ndarray, bool]] = []
            if root and root.IsActive():
                for leaf in self._leaf_prims_under(root):
                    if leaf.IsA(UsdGeom.PointInstancer):
                        warn(self.path, f"{leaf.GetPath()}: nested PointInstancer in a prototype, skipped")
                        continue
                    # The transforms below the root (whose own is in `xforms`), composed
                    # rather than found by inverting the root's: a zero scale is valid USD.
                    rel = np.eye(4) if leaf == root else self._world(leaf, relative_to=root)
                    entries.append((leaf, rel, self._xform_might_vary(leaf) or self._attrs_vary(leaf)))
            per_proto.append(entries)
        for i in range(proto_indices.size):
            if mask and not mask[i]:
                continue
            inst_world = xforms[i] @ instancer_world
            for leaf, rel, leaf_varies in per_proto[proto_indices[i]]:
                lp = str(leaf.GetPath())
                yield LeafSource(
                    id=f"{lp}[{i}]",
                    prim=leaf,
                    instance_index=i,
                    world=rel @ inst_world,
                    key=(lp, i),
                    chain=self.chains.instance_chain(prim, leaf, i),
                    instancer=prim,
                    time_varying=varies or leaf_varies,
                )


def _first_sample_time(stage: Usd.Stage, sources: Sequence[LeafSource]) -> float | None:
    if stage.HasAuthoredTimeCodeRange():
        return float(stage.GetStartTimeCode())
    times: list[float] = []
    for s in sources:
        if not s.time_varying:
            continue
        p = s.prim
        while p and not p.IsPseudoRoot():
            if p.IsA(UsdGeom.Xformable):
                ts = UsdGeom.Xformable(p).GetTimeSamples()
                if ts:
                    times.append(ts[0])
            p = p.GetParent()
        for prim in (s.prim, s.instancer):
            if prim is None:
                continue
            for a in prim.GetAuthoredAttributes():
                ts = a.GetTimeSamples()
                if ts:
                    times.append(ts[0])
    return min(times) if times else None


def collect_leaves(
    stage: Usd.Stage,
    *,
    path: str,
    time_code: float | None,
    purposes: Sequence[str] = DEFAULT_PURPOSES,
    limits: Limits = NO_LIMITS,
    labels: ChainCache | None = None,
) -> tuple[list[LeafSource], Usd.TimeCode]:
    """All leaves of the stage, at `time_code`; for None, the default time, or the
    first frame (startTimeCode, else the earliest time sample) when the leaves are
    animated, since the default time ignores time samples. `labels` reads each leaf's
    chain of labels (default: every convention, `class` taxonomy, tolerant of bad labels:
    for callers that need no annotation)."""
    bad = set(purposes) - set(ALL_PURPOSES)
    if bad or not purposes:
        raise BridgeError(path, f"unknown purpose {sorted(bad)[0] if bad else '(none)'}; choose from {', '.join(ALL_PURPOSES)}")
    chains = labels if labels is not None else ChainCache(tolerant=True)
    if time_code is not None:
        t = Usd.TimeCode(float(time_code))
        return list(_Walker(stage, t, purposes, path, limits, chains).leaves()), t
    t = Usd.TimeCode.Default()
    sources = list(_Walker(stage, t, purposes, path, limits, chains).leaves())
    if any(s.time_varying for s in sources):
        first = _first_sample_time(stage, sources)
        if first is not None:
            t = Usd.TimeCode(first)
            warn(path, f"stage is animated; reading time code {first:g} (use --time to choose)")
            sources = list(_Walker(stage, t, purposes, path, limits, chains).leaves())
    return sources, t


# --- geometry --------------------------------------------------------------------------


def _get(attr: Usd.Attribute, t: Usd.TimeCode, fallback: Any = None) -> Any:
    v = attr.Get(t) if attr else None
    return fallback if v is None else v


def _authored_type(attr: Usd.Attribute, value: Any) -> str:
    """The type a layer gave the attribute (`string points`), which GetTypeName does not
    say for a schema attribute (it gives the schema's)."""
    for spec in attr.GetPropertyStack(Usd.TimeCode.Default()):
        return str(spec.typeName)
    return type(value).__name__


def _array(attr: Usd.Attribute, t: Usd.TimeCode, *, columns: int | None, where: str, path: str) -> np.ndarray:
    """The attribute's array at `t` (empty when it has none): integers (`columns` None),
    or rows of `columns` numbers. A value of another type, which usd-core returns as
    authored (`string points = "abc"`, `float[] faceVertexCounts`), is refused."""
    value = attr.Get(t) if attr else None
    if value is None:
        return np.zeros((0,) if columns is None else (0, columns))
    arr = np.asarray(value)
    if columns is None:
        ok = arr.ndim == 1 and (arr.size == 0 or np.issubdtype(arr.dtype, np.integer))
        expected = "an array of integers (int[])"
    else:
        ok = arr.size == 0 or (arr.ndim == 2 and arr.shape[1] == columns and np.issubdtype(arr.dtype, np.number))
        expected = f"an array of {columns}-vectors (point{columns}f[])"
    if not ok:
        raise BridgeError(path, f"{where}: {attr.GetName()} must be {expected}, found {_authored_type(attr, value)}")
    return arr.reshape(0, columns) if columns is not None and arr.size == 0 else arr


def _number(attr: Usd.Attribute, t: Usd.TimeCode, fallback: float, *, where: str, path: str) -> float:
    """A gprim's size, radius, height, width or length at `t`; refused unless a number."""
    value = _get(attr, t, fallback)
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise BridgeError(path, f"{where}: {attr.GetName()} must be a number (double), found {_authored_type(attr, value)}")
    return float(value)


def leaf_geometry(
    src: LeafSource, t: Usd.TimeCode, frame: Frame, path: str
) -> tuple[np.ndarray, np.ndarray, float] | None:
    """World-space canonical points (N, 3) float64, triangles (T, 3) uint32 and area in
    m^2 of one leaf; None for an empty mesh."""
    prim = src.prim
    to_canonical = src.world @ frame.to_canonical
    type_name = prim.GetTypeName()
    left_handed = False
    if prim.IsA(UsdGeom.Mesh):
        m = UsdGeom.Mesh(prim)
        counts = _array(m.GetFaceVertexCountsAttr(), t, columns=None, where=src.id, path=path)
        indices = _array(m.GetFaceVertexIndicesAttr(), t, columns=None, where=src.id, path=path)
        if not counts.size and not indices.size:
            return None
        pts = _array(m.GetPointsAttr(), t, columns=3, where=src.id, path=path).astype(np.float32)
        holes = _array(m.GetHoleIndicesAttr(), t, columns=None, where=src.id, path=path)
        tris = geom.triangulate(
            counts.astype(np.int64),
            indices.astype(np.int64),
            pts.shape[0],
            holes if holes.size else None,
            where=src.id,
            path=path,
        )
        left_handed = m.GetOrientationAttr().Get(t) == UsdGeom.Tokens.leftHanded
    else:
        g = UsdGeom.Gprim(prim)
        if type_name == "Cube":
            pts, tris = geom.tessellate_cube(_number(UsdGeom.Cube(prim).GetSizeAttr(), t, 2.0, where=src.id, path=path))
        elif type_name == "Sphere":
            pts, tris = geom.tessellate_sphere(_number(UsdGeom.Sphere(prim).GetRadiusAttr(), t, 1.0, where=src.id, path=path))
        elif type_name in ("Cylinder", "Cone", "Capsule"):
            schema = getattr(UsdGeom, type_name)(prim)
            r = _number(schema.GetRadiusAttr(), t, 1.0 if type_name != "Capsule" else 0.5, where=src.id, path=path)
            h = _number(schema.GetHeightAttr(), t, 2.0 if type_name != "Capsule" else 1.0, where=src.id, path=path)
            axis = str(_get(schema.GetAxisAttr(), t, "Z"))
            fn = {"Cylinder": geom.tessellate_cylinder, "Cone": geom.tessellate_cone, "Capsule": geom.tessellate_capsule}[type_name]
            pts, tris = fn(r, h, axis)
        elif type_name == "Plane":
            pl = UsdGeom.Plane(prim)
            w = _number(pl.GetWidthAttr(), t, 2.0, where=src.id, path=path) / 2
            ln = _number(pl.GetLengthAttr(), t, 2.0, where=src.id, path=path) / 2
            axis = str(_get(pl.GetAxisAttr(), t, "Z"))
            # Counter-clockwise seen from +axis (the plane's normal), as usd-core's extent.
            if axis == "X":
                pts = np.array([[0, -ln, -w], [0, ln, -w], [0, ln, w], [0, -ln, w]], dtype=np.float64)
            elif axis == "Y":
                pts = np.array([[-w, 0, -ln], [-w, 0, ln], [w, 0, ln], [w, 0, -ln]], dtype=np.float64)
            else:
                pts = np.array([[-w, -ln, 0], [w, -ln, 0], [w, ln, 0], [-w, ln, 0]], dtype=np.float64)
            tris = np.array([[0, 1, 2], [0, 2, 3]])
        else:  # pragma: no cover - _is_leaf_type filters
            return None
        left_handed = g.GetOrientationAttr().Get(t) == UsdGeom.Tokens.leftHanded
    if tris.shape[0] == 0:
        return None
    return geom.finish_leaf(pts, tris, to_canonical, left_handed=left_handed, where=src.id, path=path)


# --- the document ----------------------------------------------------------------------


class _Export:
    """The export of one stage, produced in order: header, leaves (one at a time),
    truth. Only one leaf's geometry is alive at a time unless the caller keeps them."""

    def __init__(
        self,
        path: str | os.PathLike[str] | Usd.Stage,
        *,
        time_code: float | None,
        purposes: Sequence[str],
        scene_id: str | None,
        lenient: bool,
        limits: Limits = NO_LIMITS,
        truth_optional: bool = False,
        taxonomy: str = DEFAULT_TAXONOMY,
    ) -> None:
        self.stage, self.path = stage_and_name(path)
        self.lenient = lenient
        self.limits = limits
        self.with_truth = True
        self.frame = stage_frame(self.stage, self.path)
        labels = ChainCache(taxonomy, tolerant=truth_optional)
        self.sources, self.time = collect_leaves(
            self.stage, path=self.path, time_code=time_code, purposes=purposes, limits=limits, labels=labels
        )
        if not self.sources:
            raise BridgeError(self.path, "no renderable meshes (no visible Mesh or gprim with a kept purpose)")
        seen: set[str] = set()
        for s in self.sources:
            if s.id in seen:  # pragma: no cover - paths are unique by construction
                raise BridgeError(self.path, f"duplicate leaf id {s.id}")
            seen.add(s.id)
        # Fail fast on convention errors before any geometry is read; an export for a
        # parse, which needs no annotation, ignores a broken one instead.
        self.dropped: set[str] = set()
        try:
            if labels.bad is not None:
                raise labels.bad
            _, self.dropped = build_truth(self._entries(self.sources), path=self.path, lenient=lenient)
        except BridgeError as exc:
            if not truth_optional:
                raise
            warn(self.path, f"annotation ignored: {exc.problem}")
            self.with_truth = False
        self.scene_id = scene_id or Path(self.path).stem
        self.kept: list[LeafSource] = []

    @staticmethod
    def _entries(sources: Sequence[LeafSource]) -> list[TruthEntry]:
        return [TruthEntry(s.id, s.key, s.chain) for s in sources]

    def header(self) -> dict[str, Any]:
        t = None if self.time.IsDefault() else float(self.time.GetValue())
        return {
            "format": LEAVES_FORMAT,
            "scene_id": self.scene_id,
            "source": {
                "path": self.path,
                "meters_per_unit": self.frame.meters_per_unit,
                "up_axis": self.frame.up_axis,
                "time_code": t,
            },
        }

    def leaves(self) -> Iterator[dict[str, Any]]:
        triangles, cap = 0, self.limits.triangles
        for src in self.sources:
            if src.id in self.dropped:
                continue
            g = leaf_geometry(src, self.time, self.frame, self.path)
            if g is None:
                warn(self.path, f"{src.id}: empty mesh, skipped")
                continue
            points, tris, area = g
            triangles += len(tris)
            if cap is not None and triangles > cap:
                raise _over(self.path, "triangles", cap, "--max-triangles")
            self.kept.append(src)
            yield {
                "id": src.id,
                "prim_path": str(src.prim.GetPath()),
                "instance_index": src.instance_index,
                "points": points,
                "triangles": tris,
                "area_m2": area,
            }
        if not self.kept:
            raise BridgeError(self.path, "no renderable meshes (every mesh is empty)")

    def truth(self, prims: bool = False) -> dict[str, Any] | None:
        if not self.with_truth:
            return None
        truth, _ = build_truth(self._entries(self.kept), path=self.path, lenient=True, prims=prims)
        return truth


def export_stage(
    path: str | os.PathLike[str] | Usd.Stage,
    *,
    time_code: float | None = None,
    purposes: Sequence[str] = DEFAULT_PURPOSES,
    scene_id: str | None = None,
    lenient: bool = False,
    truth_optional: bool = False,
    taxonomy: str = DEFAULT_TAXONOMY,
    truth_prims: bool = False,
    limits: Limits = NO_LIMITS,
) -> dict[str, Any]:
    """The leaves document of the stage at `path`, or of a live `Usd.Stage`. Leaves carry `points` as (N, 3)
    float64 and `triangles` as (T, 3) uint32 numpy arrays; `write_json_atomic` writes
    them as the flat lists of schemas/leaves.schema.json. With `truth_optional` an
    annotation that breaks the convention is ignored with a warning, not refused (a parse
    needs no annotation, so its conventions must not stop one). Labels are read in every
    convention (`hierarchy.label_attributes`), UsdSemantics' in `taxonomy`. With
    `truth_prims` each truth node names its prim (`"prim"`), outside the leaves schema.
    A stage over one of `limits` is refused at the first prim past it."""
    ex = _Export(path, time_code=time_code, purposes=purposes, scene_id=scene_id, lenient=lenient, limits=limits,
                 truth_optional=truth_optional, taxonomy=taxonomy)
    doc = ex.header()
    doc["leaves"] = list(ex.leaves())
    doc["truth"] = ex.truth(prims=truth_prims)
    return doc


def export_to_file(
    path: str | os.PathLike[str],
    out: str | os.PathLike[str],
    *,
    time_code: float | None = None,
    purposes: Sequence[str] = DEFAULT_PURPOSES,
    scene_id: str | None = None,
    lenient: bool = False,
    limits: Limits = NO_LIMITS,
    truth_optional: bool = False,
    taxonomy: str = DEFAULT_TAXONOMY,
) -> int:
    """Export straight to a JSON file, streaming: one leaf's geometry in memory at a
    time. Returns the number of leaves written. The file appears complete or not at
    all."""
    ex = _Export(path, time_code=time_code, purposes=purposes, scene_id=scene_id, lenient=lenient, limits=limits,
                 truth_optional=truth_optional, taxonomy=taxonomy)

    def body(f: IO[str]) -> None:
        _write_document(f, ex.header(), ex.leaves(), ex.truth)

    _atomic_text(out, body)
    return len(ex.kept)


# --- JSON writing ----------------------------------------------------------------------


def _plain(value: Any) -> Any:
    if isinstance(value, np.ndarray):
        return value.ravel().tolist()
    if isinstance(value, np.generic):
        return value.item()
    raise TypeError(f"not JSON serialisable: {type(value).__name__}")


def _dumps(value: Any) -> str:
    return json.dumps(value, separators=(",", ":"), allow_nan=False, default=_plain)


def _write_document(
    f: IO[str],
    head: dict[str, Any],
    leaves: Iterator[dict[str, Any]] | Sequence[dict[str, Any]],
    truth: Callable[[], Any] | Any,
) -> None:
    f.write("{")
    for k, v in head.items():
        f.write(f"{json.dumps(k)}:{_dumps(v)},")
    f.write('"leaves":[')
    for i, leaf in enumerate(leaves):
        if i:
            f.write(",\n")
        f.write(_dumps({k: packed.pack(v, packed.DTYPES[k]) if k in packed.DTYPES else v for k, v in leaf.items()}))
    f.write("]")
    t = truth() if callable(truth) else truth
    f.write(f',"truth":{_dumps(t)}')
    f.write("}\n")


def default_mode(path: str | os.PathLike[str]) -> None:
    """Give a file made by `tempfile.mkstemp` (mode 0600) the mode a plain `open` would
    have given it under the umask, before it is renamed into place as an output."""
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(path, 0o666 & ~umask)


def _atomic_text(out: str | os.PathLike[str], body: Callable[[IO[str]], None]) -> None:
    out_path = Path(out)
    directory = out_path.parent if str(out_path.parent) else Path(".")
    if not directory.is_dir():
        raise BridgeError(out, "output directory does not exist")
    fd, tmp = tempfile.mkstemp(prefix=f".{out_path.name}.", suffix=".tmp", dir=directory)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            body(f)
        default_mode(tmp)
        os.replace(tmp, out_path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise


def write_json_atomic(doc: dict[str, Any], path: str | os.PathLike[str]) -> None:
    """Write a JSON document (numpy arrays become flat lists) to `path` through a
    temporary file in the same directory and os.replace. A leaves document is written
    one leaf per line."""
    if isinstance(doc.get("leaves"), list) and doc.get("format") == LEAVES_FORMAT:
        head = {k: v for k, v in doc.items() if k not in ("leaves", "truth")}
        _atomic_text(path, lambda f: _write_document(f, head, doc["leaves"], doc.get("truth")))
    else:
        _atomic_text(path, lambda f: (f.write(_dumps(doc)), f.write("\n")))
