#!/usr/bin/env python3
"""ProcTHOR-1k houses to annotated USD stages in the project's convention (real-scenes
issue, item 6): a real, independently made set of rooms to develop and evaluate on.

    scripts/procthor_to_usd.py --procthor DIR --databases DIR --split train --out OUT

Reads `DIR/<split>.jsonl.gz` (GitHub `Ram81/procthor-1k`) and the asset database and
asset-group templates (`allenai/procthor`, `procthor/databases/`: `asset-database.json`);
fetches nothing. Writes `OUT/<scene_type>/<split>_<index>.usda`, one stage per house
(every house of ProcTHOR-1k is one room). The data and the stages stay out of the
repository. Use only the train split for development; val is for held-out evaluation.

The conversion, and the choices it makes where ProcTHOR says nothing:
- Frame: ProcTHOR (Unity) is left-handed, Y up, metres; a point (x, y, z) is written as
  (x, y, -z) in a right-handed Y-up stage (metersPerUnit 1), a turn of θ about Y as -θ.
- Objects: each a box of its asset's bounding box, centred on the object's position and
  turned about the up axis, one mesh with `semantic:label` (the asset's objectType in
  snake_case, with the renames of LABELS to the annotation guide's names).
- Groups: ProcTHOR places asset-group templates and numbers their members `room|g|i`;
  members of one placed template form one group, named by its member types (GROUPS). A
  group of one object (a floor plant) is just the object. A TV stand with its television
  inside a larger group is a `tv_unit` subgroup, as in the annotation guide.
- Small objects (`small|...`, clutter placed on receptacles: books, phones, cups) are
  objects directly below the room; `--no-small` drops them.
- Architecture (`--no-structure` drops it): under one `structure` group, the floor
  polygon (`floor`), each wall of the room cut around its openings (`wall`), and doors
  and windows as thin boxes filling their holes (`door`, `window`).
"""

from __future__ import annotations

import argparse
import gzip
import json
import math
import re
import sys
from collections import defaultdict
from pathlib import Path

import numpy as np
from pxr import Gf, Sdf, Usd, UsdGeom, Vt

SCENE_TYPES = {"Bedroom": "bedroom", "LivingRoom": "living_room", "Kitchen": "kitchen", "Bathroom": "bathroom"}

# objectType -> label, where the annotation guide has a name of its own.
LABELS = {
    "ArmChair": "armchair", "TVStand": "tv_stand", "Television": "tv", "HousePlant": "plant",
    "Painting": "picture", "GarbageCan": "trash_can", "Bed": "bed_frame", "CellPhone": "cell_phone",
    "TissueBox": "tissue_box", "KeyChain": "key_chain", "CD": "cd",
}

# Member types of a placed asset-group template -> group label.
GROUPS = {
    ("Chair", "DiningTable"): "dining_area",
    ("ArmChair", "FloorLamp"): "reading_area",
    ("Bed", "Pillow"): "bed",
    ("TVStand", "Television"): "tv_unit",
    ("Sofa", "TVStand", "Television"): "leisure_area",
    ("ArmChair", "Sofa", "TVStand", "Television"): "leisure_area",
    ("Chair", "Desk"): "study_area",
    ("Faucet", "Sink"): "sink_area",
}

WALL_THICKNESS_M = 0.05


def snake(name: str) -> str:
    return re.sub(r"(?<=[a-z0-9])(?=[A-Z])", "_", name).lower()


def label_of(object_type: str) -> str:
    return LABELS.get(object_type) or snake(object_type)


def to_usd(p) -> np.ndarray:
    """Unity (left-handed, Y up) to a right-handed Y-up stage."""
    p = np.asarray(p, dtype=np.float64)
    return p * np.array([1.0, 1.0, -1.0])


def box(size, center, yaw_deg: float) -> tuple[np.ndarray, np.ndarray]:
    """Points (8, 3) and triangles (12, 3) of a box, in the stage's frame."""
    sx, sy, sz = (max(float(v), 1e-3) / 2 for v in size)
    corners = np.array([[x, y, z] for x in (-sx, sx) for y in (-sy, sy) for z in (-sz, sz)])
    t = math.radians(-yaw_deg)  # a left-handed turn about Y, mirrored
    rot = np.array([[math.cos(t), 0, math.sin(t)], [0, 1, 0], [-math.sin(t), 0, math.cos(t)]])
    pts = corners @ rot.T + to_usd(center)
    quads = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    tris = [t for a, b, c, d in quads for t in ((a, b, c), (a, c, d))]
    return pts, np.array(tris)


def quad(p0, p1, p2, p3) -> tuple[np.ndarray, np.ndarray]:
    return to_usd([p0, p1, p2, p3]), np.array([(0, 1, 2), (0, 2, 3)])


class Writer:
    def __init__(self, path: Path, scene_type: str):
        self.layer = Sdf.Layer.CreateNew(str(path))
        self.stage = Usd.Stage.Open(self.layer)
        UsdGeom.SetStageUpAxis(self.stage, UsdGeom.Tokens.y)
        UsdGeom.SetStageMetersPerUnit(self.stage, 1.0)
        self.root = self.xform("/room", scene_type)
        self.stage.SetDefaultPrim(self.root)
        self.names: dict[str, int] = defaultdict(int)

    def unique(self, parent: str, label: str) -> str:
        base = re.sub(r"[^A-Za-z0-9_]", "_", label) or "node"
        self.names[f"{parent}/{base}"] += 1
        n = self.names[f"{parent}/{base}"]
        return f"{parent}/{base}" + (f"_{n}" if n > 1 else "")

    def xform(self, path: str, label: str) -> Usd.Prim:
        prim = UsdGeom.Xform.Define(self.stage, path).GetPrim()
        prim.CreateAttribute("semantic:label", Sdf.ValueTypeNames.String, custom=True).Set(label)
        return prim

    def group(self, parent: str, label: str) -> str:
        path = self.unique(parent, label)
        self.xform(path, label)
        return path

    def mesh(self, parent: str, label: str, pts: np.ndarray, tris: np.ndarray) -> None:
        path = self.unique(parent, label)
        m = UsdGeom.Mesh.Define(self.stage, path)
        m.CreatePointsAttr(Vt.Vec3fArray.FromNumpy(np.round(pts, 5).astype(np.float32)))
        m.CreateFaceVertexCountsAttr(Vt.IntArray.FromNumpy(np.full(len(tris), 3, dtype=np.int32)))
        m.CreateFaceVertexIndicesAttr(Vt.IntArray.FromNumpy(np.asarray(tris, dtype=np.int32).ravel()))
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        m.CreateExtentAttr(Vt.Vec3fArray([Gf.Vec3f(*map(float, lo)), Gf.Vec3f(*map(float, hi))]))
        m.CreateSubdivisionSchemeAttr(UsdGeom.Tokens.none)
        m.GetPrim().CreateAttribute("semantic:label", Sdf.ValueTypeNames.String, custom=True).Set(label)

    def save(self) -> None:
        self.layer.Save()


def object_mesh(w: Writer, parent: str, obj: dict, assets: dict) -> None:
    a = assets[obj["assetId"]]
    bb = a["boundingBox"]
    pts, tris = box((bb["x"], bb["y"], bb["z"]), [obj["position"][k] for k in "xyz"], obj["rotation"]["y"])
    w.mesh(parent, label_of(a["objectType"]), pts, tris)


def flatten(objects: list[dict]) -> list[dict]:
    out = []
    for o in objects:
        out.append(o)
        out.extend(flatten(o.get("children") or []))
    return out


def write_objects(w: Writer, house: dict, assets: dict, small: bool) -> int:
    groups: dict[str, list[dict]] = defaultdict(list)
    singles: list[dict] = []
    for o in flatten(house["objects"]):
        parts = o["id"].split("|")
        if parts[0] == "small":
            if small:
                singles.append(o)
        elif len(parts) == 3:
            groups["|".join(parts[:2])].append(o)
        else:
            singles.append(o)
    n = 0
    for key in sorted(groups, key=lambda k: [int(x) if x.isdigit() else x for x in k.split("|")]):
        members = groups[key]
        if len(members) == 1:
            singles.append(members[0])
            continue
        types = tuple(sorted({assets[o["assetId"]]["objectType"] for o in members}))
        g = w.group("/room", GROUPS.get(types) or "group_" + "_".join(snake(t) for t in types))
        tv = [o for o in members if assets[o["assetId"]]["objectType"] in ("TVStand", "Television")]
        nest_tv = len(tv) == 2 and len(types) > 2
        if nest_tv:
            unit = w.group(g, "tv_unit")
            for o in tv:
                object_mesh(w, unit, o, assets)
        for o in members:
            if not (nest_tv and o in tv):
                object_mesh(w, g, o, assets)
        n += len(members)
    for o in singles:
        object_mesh(w, "/room", o, assets)
        n += 1
    return n


def wall_ends(wall_id: str) -> tuple[np.ndarray, np.ndarray]:
    x0, z0, x1, z1 = (float(v) for v in wall_id.split("|")[2:6])
    return np.array([x0, 0.0, z0]), np.array([x1, 0.0, z1])


def write_structure(w: Writer, house: dict, assets: dict) -> None:
    room = house["rooms"][0]
    g = w.group("/room", "structure")
    floor = [[p["x"], 0.0, p["z"]] for p in room["floorPolygon"]]
    pts = to_usd(floor)
    w.mesh(g, "floor", pts, np.array([(0, i, i + 1) for i in range(1, len(floor) - 1)]))
    holes: dict[str, list[tuple[float, float, float, float]]] = defaultdict(list)
    openings = [("door", d) for d in house.get("doors", [])] + [("window", d) for d in house.get("windows", [])]
    for kind, d in openings:
        lo, hi = d["holePolygon"][0], d["holePolygon"][1]
        for wall_key in ("wall0", "wall1"):
            holes[d[wall_key]].append((lo["x"], hi["x"], lo["y"], hi["y"]))
        a, b = wall_ends(d["wall0"])
        along = (b - a) / max(np.linalg.norm(b - a), 1e-9)
        center = a + along * (lo["x"] + hi["x"]) / 2 + np.array([0.0, (lo["y"] + hi["y"]) / 2, 0.0])
        yaw = -math.degrees(math.atan2(along[2], along[0]))
        size = (hi["x"] - lo["x"], hi["y"] - lo["y"], WALL_THICKNESS_M)
        pts, tris = box(size, center, -yaw)
        w.mesh(g, kind, pts, tris)
    for wall in house.get("walls", []):
        if wall.get("roomId") != room["id"]:
            continue
        a, b = wall_ends(wall["id"])
        length = float(np.linalg.norm(b - a))
        height = max(p["y"] for p in wall["polygon"])
        if length < 1e-6 or height <= 0:
            continue
        along = (b - a) / length
        at = lambda s, y: a + along * s + np.array([0.0, y, 0.0])  # noqa: E731
        pieces, s = [], 0.0
        for x0, x1, y0, y1 in sorted(holes.get(wall["id"], [])):
            x0, x1, y0, y1 = max(x0, s), min(x1, length), max(y0, 0.0), min(y1, height)
            if x1 <= x0:
                continue
            pieces.append((s, x0, 0.0, height))
            pieces.append((x0, x1, 0.0, y0))
            pieces.append((x0, x1, y1, height))
            s = x1
        pieces.append((s, length, 0.0, height))
        for s0, s1, y0, y1 in pieces:
            if s1 - s0 > 1e-4 and y1 - y0 > 1e-4:
                pts, tris = quad(at(s0, y0), at(s1, y0), at(s1, y1), at(s0, y1))
                w.mesh(g, "wall", pts, tris)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--procthor", required=True, type=Path, help="folder with <split>.jsonl.gz (Ram81/procthor-1k)")
    p.add_argument("--databases", required=True, type=Path, help="procthor/databases/ of allenai/procthor")
    p.add_argument("--split", default="train", choices=["train", "val"])
    p.add_argument("--out", required=True, type=Path)
    p.add_argument("--limit", type=int, default=None, help="convert only the first N houses")
    p.add_argument("--no-small", action="store_true", help="drop small objects placed on receptacles")
    p.add_argument("--no-structure", action="store_true", help="drop floor, walls, doors and windows")
    args = p.parse_args(argv)
    source = args.procthor / f"{args.split}.jsonl.gz"
    db = args.databases / "asset-database.json"
    for f in (source, db):
        if not f.is_file():
            print(f"error: {f}: no such file", file=sys.stderr)
            return 2
    assets = {a["assetId"]: a for group in json.loads(db.read_text()).values() for a in group}
    counts: dict[str, int] = defaultdict(int)
    with gzip.open(source, "rt") as f:
        for i, line in enumerate(f):
            if args.limit is not None and i >= args.limit:
                break
            house = json.loads(line)
            if len(house["rooms"]) != 1:
                print(f"warning: {source}: house {i} has {len(house['rooms'])} rooms, skipped", file=sys.stderr)
                continue
            scene_type = SCENE_TYPES.get(house["rooms"][0]["roomType"], snake(house["rooms"][0]["roomType"]))
            out = args.out / scene_type / f"{args.split}_{i:04d}.usda"
            out.parent.mkdir(parents=True, exist_ok=True)
            missing = [o["assetId"] for o in flatten(house["objects"]) if o["assetId"] not in assets]
            if missing:
                print(f"warning: {source}: house {i}: asset {missing[0]} is not in {db}, skipped", file=sys.stderr)
                continue
            tmp = out.with_name(f".{out.name}.tmp.usda")
            w = Writer(tmp, scene_type)
            write_objects(w, house, assets, small=not args.no_small)
            if not args.no_structure:
                write_structure(w, house, assets)
            w.save()
            del w
            tmp.replace(out)
            counts[scene_type] += 1
    print(json.dumps({"split": args.split, "out": str(args.out), "scenes": dict(sorted(counts.items()))}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
