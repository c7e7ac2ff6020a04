"""The three ways a generated scene is written: `clean` (one labeled mesh per object),
`overseg` (labeled object Xforms over unlabeled part meshes, some parts split further:
paper Sec. 6.1 "Bedroom-oversegmented") and `raw` (no labels, meaningless names and
grouping, what an online repository gives you, paired leaf by leaf with its annotated
twin). Optionally, identical repeats become native USD instances.

Output is a tree of `Prim`s in canonical units (metres, Z up); usdwrite converts units
and axes when it writes the stage.
"""

from __future__ import annotations

import math
import random
from dataclasses import dataclass, field

import numpy as np

from . import parts as P
from .layouts import Node
from .objects import ObjectModel
from .rooms import Scene
from .vocabulary import label_color

RAW_GREY = (0.6, 0.6, 0.6)
# Leaf counts of the over-segmented sets (bedrooms: issue 4): more parts are split until
# a room reaches the lower bound. Classrooms and libraries have no over-segmented set and
# are split as drawn.
OVERSEG_LEAF_TARGETS = {"bedroom": (60, 250), "living_room": (80, 320), "kitchen": (80, 320), "office": (100, 450),
                        "bathroom": (40, 160)}


@dataclass(eq=False)
class Prim:
    """A prim to write: an Xform or a Mesh, placed by translate + rotate about up."""

    name: str
    type: str  # "Xform" | "Mesh"
    label: str | None = None
    translate: tuple[float, float, float] | None = None
    rot_deg: float = 0.0
    children: list["Prim"] = field(default_factory=list)
    points: np.ndarray | None = None  # (N, 3) local metres
    tris: np.ndarray | None = None    # (M, 3)
    color: tuple[float, float, float] | None = None
    kind: str | None = None
    twin_path: str | None = None
    ref: str | None = None            # name of a prototype this prim instances
    proto_key: object | None = None   # identity of the geometry, for instancing
    attrs: dict[str, object] = field(default_factory=dict)  # extra custom attributes (scenegen:*)


@dataclass
class Stage:
    """A whole stage to write: the root prim, prototypes for instancing, layer data."""

    root: Prim
    prototypes: dict[str, Prim] = field(default_factory=dict)
    layer_data: dict[str, object] = field(default_factory=dict)


@dataclass(frozen=True)
class Leaf:
    """A mesh of an annotated stage with its world placement (for the raw twin)."""

    path: str
    points: np.ndarray
    tris: np.ndarray
    world_t: tuple[float, float, float]
    world_rot_deg: float
    object_path: str


class _Namer:
    def __init__(self) -> None:
        self.counts: dict[str, int] = {}

    def __call__(self, label: str) -> str:
        self.counts[label] = self.counts.get(label, 0) + 1
        return f"{label}_{self.counts[label]}"


def _segments(model: ObjectModel, rng: random.Random, split_p: float) -> list[list[P.Part]]:
    """Over-segmentation of one object: its parts, some split in two; a few objects
    (mattresses, pillows, rugs) come as one mesh, as they do in real downloads."""
    if model.label in ("mattress", "pillow", "rug", "blanket") and rng.random() < 0.8:
        return [list(model.parts)]
    out: list[list[P.Part]] = []
    for part in model.parts:
        if part.kind != "ellipsoid" and max(part.dims) > 0.15 and rng.random() < split_p:
            a, b = P.split(part, rng.uniform(0.3, 0.7))
            out += [[a], [b]]
        else:
            out.append([part])
    return out


def oversegment(scene: Scene, rng: random.Random, target: tuple[int, int] | None) -> dict[int, list[list[P.Part]]]:
    """Segments per distinct object model (identical repeats stay identical), with more
    splitting until the leaf count reaches target[0]."""
    models: list[ObjectModel] = []
    seen: set[int] = set()
    uses: dict[int, int] = {}
    for n in scene.root.objects():
        uses[id(n.obj)] = uses.get(id(n.obj), 0) + 1
        if id(n.obj) not in seen:
            seen.add(id(n.obj))
            models.append(n.obj)
    segs = {id(m): _segments(m, rng, 0.15) for m in models}

    def leaves() -> int:
        return sum(len(segs[id(m)]) * uses[id(m)] for m in models)

    if target is not None:
        for _ in range(500):
            if leaves() >= target[0]:
                break
            m = rng.choice(models)
            cand = [i for i, s in enumerate(segs[id(m)]) if len(s) == 1 and s[0].kind != "ellipsoid" and max(s[0].dims) > 0.12]
            if not cand:
                continue
            i = rng.choice(cand)
            a, b = P.split(segs[id(m)][i][0], rng.uniform(0.3, 0.7))
            segs[id(m)][i:i + 1] = [[a], [b]]
    return segs


def annotated(scene: Scene, variant: str, *, seed_tag: str = "") -> Stage:
    """The annotated stage of a scene, clean or over-segmented."""
    if variant not in ("clean", "overseg"):
        raise ValueError(f"unknown annotated variant {variant!r}")
    rng = random.Random(f"scenegen/1:variant:{variant}:{seed_tag}")
    segs = oversegment(scene, rng, OVERSEG_LEAF_TARGETS.get(scene.scene_type)) if variant == "overseg" else {}
    namer = _Namer()

    def convert(node: Node) -> Prim:
        name = namer(node.label)
        if node.obj is None:
            return Prim(name, "Xform", node.label, node.pos, node.rot_deg,
                        [convert(c) for c in node.children], kind="group")
        m = node.obj
        color = label_color(m.label)
        if variant == "clean":
            pts, tris = P.concat(m.parts)
            return Prim(name, "Mesh", m.label, node.pos, node.rot_deg, points=pts, tris=tris, color=color,
                        proto_key=id(m))
        kids, used = [], set()
        for seg in segs[id(m)]:
            pname = seg[0].name if len(seg) == 1 else "mesh"
            base, k = pname, 1
            while pname in used:
                k += 1
                pname = f"{base}_{k}"
            used.add(pname)
            pts, tris = P.concat(seg)
            kids.append(Prim(pname, "Mesh", None, points=pts, tris=tris, color=color))
        return Prim(name, "Xform", m.label, node.pos, node.rot_deg, kids, kind="component", proto_key=id(m))

    root = Prim(scene.scene_type, "Xform", scene.scene_type, None, 0.0,
                [convert(c) for c in scene.root.children], kind="assembly")
    return Stage(root, {}, {
        "scenegen:generator": "scenegen/1",
        "scenegen:scene_type": scene.scene_type,
        "scenegen:seed": scene.seed,
        "scenegen:variant": variant,
        "scenegen:hard": scene.hard,
        "scenegen:room_width_m": float(scene.width_m),
        "scenegen:room_depth_m": float(scene.depth_m),
    })


def instance_repeats(stage: Stage) -> Stage:
    """Objects whose geometry repeats in the scene become native instances of one
    prototype (kept under the class prim /prototypes, outside the default prim)."""
    uses: dict[object, list[Prim]] = {}

    def walk(p: Prim) -> None:
        if p.proto_key is not None:
            uses.setdefault(p.proto_key, []).append(p)
        for c in p.children:
            walk(c)

    walk(stage.root)
    protos: dict[str, Prim] = {}
    counter: dict[str, int] = {}
    for key, prims in uses.items():  # first-use order: deterministic
        if len(prims) < 2:
            continue
        first = prims[0]
        counter[first.label] = counter.get(first.label, 0) + 1
        pname = f"{first.label}_proto_{counter[first.label]}"
        if first.type == "Mesh":  # clean: the labeled mesh lives in the prototype
            proto = Prim(pname, "Xform", None, children=[Prim("geom", "Mesh", first.label, points=first.points,
                                                              tris=first.tris, color=first.color)])
        else:
            proto = Prim(pname, "Xform", None, children=first.children)
        protos[pname] = proto
        for p in prims:
            if p.type == "Mesh":
                p.type, p.label, p.points, p.tris, p.color = "Xform", None, None, None, None
            p.children = []
            p.ref = pname
            p.kind = "component"
    stage.prototypes = protos
    return stage


def leaves(stage: Stage) -> list[Leaf]:
    """Every mesh of an annotated stage with its path (instance-proxy paths inside
    instances) and world placement, in traversal order."""
    out: list[Leaf] = []

    def walk(p: Prim, path: str, t: np.ndarray, rot: float, obj_path: str) -> None:
        if p.translate is not None:
            a = math.radians(rot)
            lt = np.asarray(p.translate, dtype=float)
            t = t + np.array([lt[0] * math.cos(a) - lt[1] * math.sin(a), lt[0] * math.sin(a) + lt[1] * math.cos(a), lt[2]])
        rot = rot + p.rot_deg
        if p.label is not None and p.kind != "group" and p.kind != "assembly":
            obj_path = path
        kids = stage.prototypes[p.ref].children if p.ref else p.children
        if p.type == "Mesh":
            out.append(Leaf(path, p.points, p.tris, tuple(t), rot, obj_path or path))
        for c in kids:
            walk(c, f"{path}/{c.name}", t, rot, obj_path)

    walk(stage.root, f"/{stage.root.name}", np.zeros(3), 0.0, "")
    return out


def raw_twin(stage: Stage, *, seed_tag: str, annotated_file: str) -> Stage:
    """The unlabeled twin: the same leaves (same local points, same world placement),
    meaningless names, random meaningless grouping, leaves in random order."""
    rng = random.Random(f"scenegen/1:raw:{seed_tag}")
    lv = leaves(stage)
    ids = rng.sample(range(100, 100000), 2 * len(lv) + 10)
    next_id = iter(ids)

    @dataclass(eq=False)
    class Item:
        prim: Prim
        world: np.ndarray

    items: list[Item] = []
    by_object: dict[str, list[Item]] = {}
    for leaf in lv:
        p = Prim(f"mesh_{next(next_id)}", "Mesh", None, None, round(leaf.world_rot_deg % 360.0, 4), points=leaf.points,
                 tris=leaf.tris, color=RAW_GREY, twin_path=leaf.path)
        it = Item(p, np.asarray(leaf.world_t))
        items.append(it)
        by_object.setdefault(leaf.object_path, []).append(it)

    def make_group(members: list[Item]) -> Item:
        centre = np.round(np.mean([m.world for m in members], axis=0), 4)
        g = Prim(f"group_{next(next_id)}", "Xform", None, tuple(centre), 0.0)
        for m in members:
            m.prim.translate = tuple(np.round(m.world - centre, 6))
            g.children.append(m.prim)
        return Item(g, centre)

    # Some objects' parts come grouped (a component in the source file), most do not.
    pool: list[Item] = []
    for _obj, its in by_object.items():
        if len(its) > 1 and rng.random() < 0.4:
            pool.append(make_group(its))
        else:
            pool += its
    for _level in range(2):
        rng.shuffle(pool)
        nxt: list[Item] = []
        i = 0
        while i < len(pool):
            k = min(len(pool) - i, rng.choice((1, 1, 2, 3, 4, 6)))
            chunk = pool[i:i + k]
            i += k
            if k == 1:
                nxt.append(make_group(chunk) if rng.random() < 0.3 else chunk[0])
            elif rng.random() < 0.7:
                nxt.append(make_group(chunk))
            else:
                nxt += chunk
        pool = nxt
    rng.shuffle(pool)
    root = Prim(f"model_{next(next_id)}", "Xform", None, None, 0.0)
    for it in pool:
        it.prim.translate = tuple(np.round(it.world, 6))
        root.children.append(it.prim)
    return Stage(root, {}, {"scenegen:generator": "scenegen/1", "scenegen:annotated_twin": annotated_file})
