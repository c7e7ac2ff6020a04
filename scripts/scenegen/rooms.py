"""Room assembly: choose the groups of a scene, size a room for them, and place them
without collisions (backs against walls, free-standing groups turned as a whole), then
the loose objects under the scene root (rugs, plants, pictures, ...).

Room frame: metres, Z up, origin at the centre of the floor, walls at x = ±width/2 and
y = ±depth/2. Leaf-count targets per scene kind are met by resampling the contents.
"""

from __future__ import annotations

import math
import random
from dataclasses import dataclass

import numpy as np

from . import layouts as L
from .layouts import Node, group, obj, own_bounds, rotated_bounds
from .objects import U, build, scale_jitter

# Leaf-count targets of the clean variant (issue 4).
LEAF_TARGETS = {"bedroom": (15, 60), "classroom": (40, 150), "library": (40, 200),
                "living_room": (12, 45), "kitchen": (12, 45), "office": (15, 60), "bathroom": (8, 30)}
SMALL_LEAF_TARGET = (4, 10)

WALL_ROT = {"N": 0.0, "E": -90.0, "S": 180.0, "W": 90.0}


@dataclass
class Scene:
    """A generated scene: the semantic tree in the room frame and the room's size."""

    scene_type: str
    seed: int
    hard: bool
    small: bool
    root: Node
    width_m: float
    depth_m: float
    layout: str = "standard"   # "standard" | "study_corner" (realistic.study_corner)
    jitter: bool = False       # objects built with author scale jitter (objects.scale_jitter)


class Room:
    """Axis-aligned occupancy of a rectangular room: each placed thing is a box with a
    z range, so a picture may hang above a bed; rugs only collide with rugs."""

    def __init__(self, width: float, depth: float, rng: random.Random) -> None:
        self.w, self.d, self.rng = width, depth, rng
        self.boxes: list[tuple[np.ndarray, str]] = []

    def fits(self, b: np.ndarray, layer: str, margin: float) -> bool:
        eps = 1e-6
        if b[0][0] < -self.w / 2 - eps or b[1][0] > self.w / 2 + eps or b[0][1] < -self.d / 2 - eps or b[1][1] > self.d / 2 + eps:
            return False
        for o, olayer in self.boxes:
            if (layer == "rug") != (olayer == "rug"):
                continue
            if (b[0][0] - margin < o[1][0] and o[0][0] < b[1][0] + margin and b[0][1] - margin < o[1][1]
                    and o[0][1] < b[1][1] + margin and b[0][2] < o[1][2] and o[0][2] < b[1][2]):
                return False
        return True

    def put(self, node: Node, x: float, y: float, z: float, rot: float, layer: str = "floor",
            margin: float = 0.1) -> bool:
        b = rotated_bounds(own_bounds(node), (x, y, z), rot)
        if not self.fits(b, layer, margin):
            return False
        node.at(x, y, z, rot)
        self.boxes.append((rotated_bounds(own_bounds(node), node.pos, node.rot_deg), layer))
        return True

    def on_wall(self, node: Node, *, walls: str = "NESW", z: float = 0.0, gap: float = 0.01,
                margin: float = 0.1, tries: int = 25, center: bool = False) -> bool:
        order = list(walls)
        self.rng.shuffle(order)
        for wall in order:
            rot = WALL_ROT[wall]
            b = rotated_bounds(own_bounds(node), (0, 0, z), rot)
            for t in range(tries):
                f = 0.5 if center and t == 0 else self.rng.random()
                if wall in "NS":
                    lo, hi = -self.w / 2 - b[0][0], self.w / 2 - b[1][0]
                    if hi < lo:
                        break
                    x = lo + (hi - lo) * f
                    y = self.d / 2 - gap - b[1][1] if wall == "N" else -self.d / 2 + gap - b[0][1]
                else:
                    lo, hi = -self.d / 2 - b[0][1], self.d / 2 - b[1][1]
                    if hi < lo:
                        break
                    y = lo + (hi - lo) * f
                    x = self.w / 2 - gap - b[1][0] if wall == "E" else -self.w / 2 + gap - b[0][0]
                if self.put(node, x, y, z, rot, margin=margin):
                    return True
        return False

    def free(self, node: Node, *, rot: float | None = None, quarter: bool = False, tries: int = 60,
             margin: float = 0.3, layer: str = "floor", near_center: bool = False) -> bool:
        for _ in range(tries):
            r = rot if rot is not None else (self.rng.choice((0, 90, 180, 270)) + U(self.rng, -4, 4) if quarter else U(self.rng, 0, 360))
            b = rotated_bounds(own_bounds(node), (0, 0, 0), r)
            lo_x, hi_x = -self.w / 2 - b[0][0], self.w / 2 - b[1][0]
            lo_y, hi_y = -self.d / 2 - b[0][1], self.d / 2 - b[1][1]
            if hi_x < lo_x or hi_y < lo_y:
                continue
            s = 0.35 if near_center else 1.0
            x = (lo_x + hi_x) / 2 + (hi_x - lo_x) / 2 * s * U(self.rng, -1, 1)
            y = (lo_y + hi_y) / 2 + (hi_y - lo_y) / 2 * s * U(self.rng, -1, 1)
            if self.put(node, x, y, 0.0, r, layer=layer, margin=margin):
                return True
        return False

    def corner(self, node: Node, *, margin: float = 0.05) -> bool:
        corners = [(1, 1), (1, -1), (-1, 1), (-1, -1)]
        self.rng.shuffle(corners)
        b = own_bounds(node)
        for cx, cy in corners:
            x = cx * (self.w / 2 - 0.05) - (b[1][0] if cx > 0 else b[0][0])
            y = cy * (self.d / 2 - 0.05) - (b[1][1] if cy > 0 else b[0][1])
            if self.put(node, x, y, 0.0, U(self.rng, 0, 360) if node.label == "plant" else 0.0, margin=margin):
                return True
        return False


def _room_size(rng: random.Random, nodes: list[Node], factor: tuple[float, float], min_side: float) -> tuple[float, float]:
    area = 0.0
    longest = 0.0
    for n in nodes:
        b = own_bounds(n)
        sx, sy = b[1][0] - b[0][0], b[1][1] - b[0][1]
        area += (sx + 0.6) * (sy + 0.6)
        longest = max(longest, sx, sy)
    area *= U(rng, *factor)
    aspect = U(rng, 1.0, 1.5)
    w = max(math.sqrt(area * aspect), longest + 0.6, min_side)
    d = max(area / w, longest * 0.6 + 0.6, min_side)
    if rng.random() < 0.5:
        w, d = d, w
    return round(w, 2), round(d, 2)


def _turn_room(root: Node, w: float, d: float, quarter_turns: int) -> tuple[float, float]:
    """Rotates a whole room about its centre by multiples of 90 degrees."""
    theta = 90.0 * quarter_turns
    a = math.radians(theta)
    ca, sa = round(math.cos(a)), round(math.sin(a))
    for c in root.children:
        x, y, z = c.pos
        c.at(x * ca - y * sa, x * sa + y * ca, z, c.rot_deg + theta)
    return (d, w) if quarter_turns % 2 else (w, d)


def _misc(rng: random.Random, room: Room, labels_counts: list[tuple[str, int]],
          hints: dict[str, dict] | None = None) -> list[Node]:
    """Loose objects under the scene root; those that do not fit are left out. `hints`
    are keyword hints to the builders, per label (bath mats as rugs)."""
    out: list[Node] = []
    for label, n in labels_counts:
        model = None
        for _ in range(n):
            if model is None or rng.random() < 0.5:
                model = build(label, rng, **(hints or {}).get(label, {}))
            node = obj(model)
            ok = False
            if label == "rug":
                ok = room.free(node, quarter=True, margin=0.0, layer="rug", near_center=True)
            elif label == "picture":
                ok = room.on_wall(node, z=U(rng, 1.25, 1.7), gap=0.005, margin=0.15)
            elif label == "clock":
                ok = room.on_wall(node, z=U(rng, 2.0, 2.3), gap=0.005)
            elif label == "curtain":
                ok = room.on_wall(node, gap=0.01, margin=0.05)
            elif label == "whiteboard":
                ok = room.on_wall(node, z=U(rng, 0.85, 0.95), gap=0.005, margin=0.1)
            elif label == "towel_holder":
                ok = room.on_wall(node, z=U(rng, 0.6, 0.85), gap=0.005, margin=0.1)
            elif label in ("plant", "floor_lamp"):
                ok = room.corner(node) or room.on_wall(node, gap=0.1, margin=0.1)
            else:
                ok = room.on_wall(node, gap=0.05, margin=0.1)
            if ok:
                out.append(node)
    return out


def _c(rng: random.Random, weights: dict[int, float]) -> int:
    return L._count(rng, weights)


# --- per scene type ---------------------------------------------------------------------

def _bedroom(rng: random.Random, hard: bool, small: bool) -> tuple[Node, float, float]:
    sleeping = L.sleeping_area(rng, hard=hard, small=small)
    storages: list[Node] = []
    study = leisure = None
    if small:
        if rng.random() < 0.6:
            storages.append(L.storage_area_bedroom(rng, hard=hard, small=True))
    else:
        storages = [L.storage_area_bedroom(rng, hard=hard, small=False) for _ in range(_c(rng, {0: 0.6, 1: 3, 2: 2}))]
        study = L.study_area_bedroom(rng, hard=hard) if rng.random() < 0.7 else None
        leisure = L.leisure_area(rng) if rng.random() < 0.5 else None
    groups = [sleeping, *storages] + [g for g in (study, leisure) if g is not None]
    w, d = _room_size(rng, groups, (1.5, 2.1), 2.8)
    for _attempt in range(20):
        room = Room(w, d, rng)
        ok = room.on_wall(sleeping, margin=0.3, center=True)
        for s in storages:
            ok = ok and room.on_wall(s, margin=0.25)
        if study is not None:
            ok = ok and room.on_wall(study, margin=0.3)
        if leisure is not None:
            ok = ok and (room.on_wall(leisure, margin=0.3) or room.free(leisure, quarter=True))
        if ok:
            break
        w, d = round(w * 1.07, 2), round(d * 1.07, 2)
    else:
        raise RuntimeError("bedroom: could not place the groups")
    misc = [] if small else _misc(rng, room, [
        ("curtain", _c(rng, {0: 0.5, 1: 2, 2: 2})), ("picture", _c(rng, {0: 0.5, 1: 1.5, 2: 2, 3: 2})),
        ("plant", _c(rng, {0: 0.7, 1: 2, 2: 1.5, 3: 1.2})), ("floor_lamp", _c(rng, {0: 1.2, 1: 1})),
        ("rug", _c(rng, {0: 0.7, 1: 2, 2: 1}))])
    root = group("bedroom", *groups, *_order(misc, ("rug", "plant", "curtain", "floor_lamp", "picture")))
    return root, w, d


def _order(nodes: list[Node], labels: tuple[str, ...]) -> list[Node]:
    return sorted(nodes, key=lambda n: labels.index(n.label))


def _classroom(rng: random.Random, hard: bool, small: bool) -> tuple[Node, float, float]:
    n_groups = rng.randint(14, 30)
    student, sw, sd = L.student_area(rng, n_groups, hard=hard)
    teacher = L.teacher_area(rng, hard=hard)
    board = L.board_area(rng) if rng.random() < 0.9 else None
    storage = L.storage_area_classroom(rng) if rng.random() < 0.8 else None
    front = U(rng, 2.6, 3.4)
    back = U(rng, 1.0, 1.5) + (0.6 if storage is not None else 0.0)
    sb = own_bounds(student)
    w = round(max(sb[1][0] - sb[0][0] + 2 * U(rng, 0.8, 1.4), 6.0), 2)
    d = round(sb[1][1] - sb[0][1] + front + back, 2)
    for _attempt in range(20):
        room = Room(w, d, rng)
        ok = room.put(student, U(rng, -0.2, 0.2), d / 2 - front - sb[1][1], 0.0, 0.0, margin=0.2)
        if board is not None:
            ok = ok and room.on_wall(board, walls="N", gap=0.005, center=True, margin=0.05)
        tb = own_bounds(teacher)
        placed = False
        for _ in range(40):
            x = U(rng, -w / 2 - tb[0][0] + 0.3, w / 2 - tb[1][0] - 0.3)
            y = U(rng, d / 2 - front - tb[0][1] + 0.6, d / 2 - tb[1][1] - 0.5)
            if room.put(teacher, x, y, 0.0, U(rng, -8, 8), margin=0.2):
                placed = True
                break
        ok = ok and placed
        if storage is not None:
            ok = ok and room.on_wall(storage, walls="SEW" if rng.random() < 0.3 else "S", margin=0.2)
        if ok:
            break
        w, d = round(w * 1.06, 2), round(d * 1.06, 2)
    else:
        raise RuntimeError("classroom: could not place the groups")
    misc = _misc(rng, room, [("plant", _c(rng, {0: 1, 1: 1, 2: 1, 3: 0.5})), ("clock", _c(rng, {0: 1, 1: 2})),
                             ("trash_can", _c(rng, {0: 1, 1: 2, 2: 1}))])
    groups = [teacher, student] + [g for g in (board, storage) if g is not None]
    root = group("classroom", *groups, *_order(misc, ("plant", "clock", "trash_can")))
    w, d = _turn_room(root, w, d, rng.randrange(4))
    return root, w, d


def _library(rng: random.Random, hard: bool, small: bool) -> tuple[Node, float, float]:
    if small:
        n_study, n_meet, n_shelf, n_read, service = rng.randint(1, 2), _c(rng, {0: 1, 1: 1}), 1, 0, False
    else:
        n_study = rng.randint(4, 8)
        n_meet = _c(rng, {0: 0.5, 1: 2, 2: 2, 3: 1})
        n_shelf = _c(rng, {1: 0.5, 2: 2, 3: 2, 4: 1.5})
        n_read = _c(rng, {0: 1, 1: 2, 2: 1})
        service = rng.random() < 0.7
    chair = build("study_chair", rng, hard=hard) if rng.random() < 0.7 else None
    studies = [L.study_area_library(rng, hard=hard, small=small, chair_model=chair) for _ in range(n_study)]
    meetings = [L.meeting_area(rng, hard=hard, small=small) for _ in range(n_meet)]
    shelves = [L.bookshelf_area(rng, small=small) for _ in range(n_shelf)]
    readings = [L.reading_area(rng) for _ in range(n_read)]
    serv = L.service_area(rng) if service else None
    groups = studies + meetings + shelves + readings + ([serv] if serv else [])
    w, d = _room_size(rng, groups, (1.5, 2.0), 4.0)
    for _attempt in range(25):
        room = Room(w, d, rng)
        ok = True
        for s in shelves:
            double = any(c.rot_deg == 180 for c in s.children)
            ok = ok and (room.free(s, quarter=True, margin=0.8) if double else room.on_wall(s, margin=0.4))
        if serv is not None:
            ok = ok and room.on_wall(serv, margin=0.6, gap=0.6)
        for m in meetings:
            ok = ok and room.free(m, margin=0.4)
        for r in readings:
            ok = ok and room.free(r, margin=0.4)
        for s in studies:
            ok = ok and (room.on_wall(s, margin=0.35) if rng.random() < 0.6 else
                         (room.free(s, quarter=True, margin=0.5) or room.on_wall(s, margin=0.35)))
        if ok:
            break
        w, d = round(w * 1.06, 2), round(d * 1.06, 2)
    else:
        raise RuntimeError("library: could not place the groups")
    misc = [] if small else _misc(rng, room, [("plant", _c(rng, {0: 1, 1: 1, 2: 1.5, 3: 1, 4: 0.5})),
                                              ("rug", _c(rng, {0: 1, 1: 1.5, 2: 1})),
                                              ("trash_can", _c(rng, {0: 1, 1: 2, 2: 1}))])
    order = studies + meetings + shelves + readings + ([serv] if serv else [])
    root = group("library", *order, *_order(misc, ("plant", "rug", "trash_can")))
    return root, w, d


def _living_room(rng: random.Random, hard: bool, small: bool) -> tuple[Node, float, float]:
    leisure = L.living_leisure_area(rng)
    dining = L.dining_area(rng, {2: 1, 4: 2, 6: 1}) if rng.random() < 0.5 else None
    reading = L.reading_corner(rng) if rng.random() < 0.4 else None
    storages = [L.storage_row(rng, {"bookshelf": {0: 1.5, 1: 1, 2: 0.5}, "shelving_unit": {0: 2, 1: 1},
                                    "cabinet": {0: 1.5, 1: 1, 2: 0.3}})
                for _ in range(_c(rng, {0: 0.5, 1: 2, 2: 0.7}))]
    groups = [leisure] + [g for g in (dining, reading) if g is not None] + storages
    w, d = _room_size(rng, groups, (1.6, 2.2), 3.2)
    for _attempt in range(20):
        room = Room(w, d, rng)
        ok = room.on_wall(leisure, margin=0.3, center=True) or room.free(leisure, quarter=True, margin=0.4)
        for s in storages:
            ok = ok and room.on_wall(s, margin=0.25)
        if reading is not None:
            ok = ok and room.on_wall(reading, margin=0.3)
        if dining is not None:
            ok = ok and room.free(dining, margin=0.4)
        if ok:
            break
        w, d = round(w * 1.07, 2), round(d * 1.07, 2)
    else:
        raise RuntimeError("living_room: could not place the groups")
    misc = _misc(rng, room, [
        ("curtain", _c(rng, {0: 0.5, 1: 2, 2: 2})), ("picture", _c(rng, {0: 0.5, 1: 1.5, 2: 2, 3: 1, 4: 0.5})),
        ("plant", _c(rng, {0: 0.5, 1: 2, 2: 1.5, 3: 1, 4: 0.3})), ("floor_lamp", _c(rng, {0: 1, 1: 1, 2: 0.3})),
        ("rug", _c(rng, {0: 0.5, 1: 2, 2: 0.7}))])
    root = group("living_room", *groups, *_order(misc, ("rug", "plant", "curtain", "floor_lamp", "picture")))
    return root, w, d


def _kitchen(rng: random.Random, hard: bool, small: bool) -> tuple[Node, float, float]:
    cooking = L.cooking_area(rng)
    sink = L.sink_area(rng)
    r = rng.random()  # a dining table, a breakfast bar, or (now and then) both
    dining = L.dining_area(rng, {2: 2, 3: 1, 4: 2, 6: 0.5}) if r < 0.55 else None
    bar = L.breakfast_bar(rng) if r >= 0.45 else None
    fridge = obj(build("fridge", rng))
    groups = [cooking, sink] + [g for g in (dining, bar) if g is not None]
    w, d = _room_size(rng, groups + [fridge], (1.5, 2.0), 2.6)
    for _attempt in range(20):
        room = Room(w, d, rng)
        ok = room.on_wall(cooking, margin=0.1) and room.on_wall(sink, margin=0.1) and room.on_wall(fridge, margin=0.05)
        if bar is not None:
            ok = ok and (room.free(bar, quarter=True, margin=0.5) or room.on_wall(bar, margin=0.5))
        if dining is not None:
            ok = ok and room.free(dining, margin=0.4)
        if ok:
            break
        w, d = round(w * 1.07, 2), round(d * 1.07, 2)
    else:
        raise RuntimeError("kitchen: could not place the groups")
    misc = _misc(rng, room, [("shelving_unit", _c(rng, {0: 2, 1: 1})), ("trash_can", _c(rng, {0: 0.5, 1: 2, 2: 0.5})),
                             ("plant", _c(rng, {0: 1.5, 1: 1, 2: 0.5}))])
    root = group("kitchen", *groups, fridge, *_order(misc, ("shelving_unit", "trash_can", "plant")))
    return root, w, d


def _back_to_back(room: Room, a: Node, b: Node, gap: float = 0.06, tries: int = 60) -> bool:
    """Two wall-type groups free-standing back to back (two workstations sharing one
    desk line): b turned by 180 degrees, `gap` behind a; placed only if both fit."""
    for _ in range(tries):
        r = room.rng.choice((0.0, 90.0, 180.0, 270.0))
        ba = rotated_bounds(own_bounds(a), (0, 0, 0), r)
        lo_x, hi_x = -room.w / 2 - ba[0][0], room.w / 2 - ba[1][0]
        lo_y, hi_y = -room.d / 2 - ba[0][1], room.d / 2 - ba[1][1]
        if hi_x < lo_x or hi_y < lo_y:
            continue
        x, y = U(room.rng, lo_x, hi_x), U(room.rng, lo_y, hi_y)
        t = math.radians(r)
        bx, by = x - gap * math.sin(t), y + gap * math.cos(t)
        if (room.fits(rotated_bounds(own_bounds(a), (x, y, 0.0), r), "floor", 0.5)
                and room.fits(rotated_bounds(own_bounds(b), (bx, by, 0.0), r + 180), "floor", 0.5)):
            return room.put(a, x, y, 0.0, r, margin=0.5) and room.put(b, bx, by, 0.0, r + 180, margin=0.0)
    return False


def _office(rng: random.Random, hard: bool, small: bool) -> tuple[Node, float, float]:
    n_ws = rng.randint(2, 6)
    desk_w = U(rng, 1.2, 1.8)  # one desk model size per office, as bought
    chair = build("desk_chair", rng) if rng.random() < 0.8 else None
    stations = [L.workstation(rng, desk_w, chair) for _ in range(n_ws)]
    meeting = L.office_meeting_area(rng) if rng.random() < 0.5 else None
    storages = [L.storage_row(rng, {"filing_cabinet": {0: 1, 1: 1, 2: 1, 3: 0.5}, "bookshelf": {0: 1.5, 1: 1, 2: 0.5},
                                    "cabinet": {0: 1.5, 1: 1}})
                for _ in range(_c(rng, {1: 2, 2: 1}))]
    groups = stations + ([meeting] if meeting is not None else []) + storages
    w, d = _room_size(rng, groups, (1.5, 2.0), 3.5)
    for _attempt in range(25):
        room = Room(w, d, rng)
        ok = True
        for s in storages:
            ok = ok and room.on_wall(s, margin=0.3)
        if meeting is not None:
            ok = ok and room.free(meeting, margin=0.4)
        i = 0
        while ok and i < len(stations):
            if i + 1 < len(stations) and rng.random() < 0.5:
                ok = _back_to_back(room, stations[i], stations[i + 1])
                i += 2
            else:
                ok = room.on_wall(stations[i], margin=0.35)
                i += 1
        if ok:
            break
        w, d = round(w * 1.06, 2), round(d * 1.06, 2)
    else:
        raise RuntimeError("office: could not place the groups")
    misc = _misc(rng, room, [("whiteboard", _c(rng, {0: 1, 1: 1})), ("printer", _c(rng, {0: 1, 1: 1.5})),
                             ("plant", _c(rng, {0: 1, 1: 1.5, 2: 1, 3: 0.5, 4: 0.3})),
                             ("trash_can", _c(rng, {0: 0.5, 1: 1.5, 2: 1, 3: 0.5})), ("clock", _c(rng, {0: 1, 1: 1}))])
    root = group("office", *groups, *_order(misc, ("whiteboard", "printer", "plant", "trash_can", "clock")))
    return root, w, d


def _bathroom(rng: random.Random, hard: bool, small: bool) -> tuple[Node, float, float]:
    vanity = L.vanity_area(rng)
    bathing = L.bathing_area(rng)
    toilet = L.toilet_area(rng)
    groups = [vanity, bathing, toilet]
    w, d = _room_size(rng, groups, (1.4, 1.9), 1.8)
    for _attempt in range(25):
        room = Room(w, d, rng)
        ok = room.on_wall(bathing, margin=0.1) and room.on_wall(vanity, margin=0.2) and room.on_wall(toilet, margin=0.2)
        if ok:
            break
        w, d = round(w * 1.07, 2), round(d * 1.07, 2)
    else:
        raise RuntimeError("bathroom: could not place the groups")
    misc = _misc(rng, room, [("cabinet", _c(rng, {0: 1.5, 1: 1, 2: 0.3})), ("towel_holder", _c(rng, {0: 0.3, 1: 2, 2: 1.5, 3: 0.5})),
                             ("laundry_hamper", _c(rng, {0: 1.5, 1: 1})), ("trash_can", _c(rng, {0: 0.5, 1: 1})),
                             ("rug", _c(rng, {0: 0.5, 1: 2, 2: 0.5})), ("plant", _c(rng, {0: 2, 1: 1}))],
                 hints={"rug": {"bath_mat": True}})
    order = ("cabinet", "towel_holder", "laundry_hamper", "trash_can", "rug", "plant")
    root = group("bathroom", *groups, *_order(misc, order))
    return root, w, d


ASSEMBLERS = {"bedroom": _bedroom, "classroom": _classroom, "library": _library, "living_room": _living_room,
              "kitchen": _kitchen, "office": _office, "bathroom": _bathroom}


def scene_rng(scene_type: str, seed: int, hard: bool, small: bool) -> random.Random:
    """The one source of randomness of a scene (string seeds are hashed with SHA-512 by
    `random`, so they are stable across runs and platforms)."""
    return random.Random(f"scenegen/1:{scene_type}:{'small' if small else 'full'}:{'hard' if hard else 'std'}:{seed}")


def generate(scene_type: str, seed: int, *, hard: bool = False, small: bool = False, jitter: bool = False) -> Scene:
    """One scene of the given type, its clean leaf count within the targets. With jitter,
    every object is built scaled by its own factor (objects.scale_jitter, the realistic
    variant's author scale jitter) before the layouts place it, so the room is another one
    than without (same draws, other sizes, so other placements)."""
    if scene_type not in ASSEMBLERS:
        raise ValueError(f"unknown scene type {scene_type!r}; expected one of {sorted(ASSEMBLERS)}")
    if jitter:
        with scale_jitter(f"{scene_type}:{seed}:{hard}:{small}"):
            scene = generate(scene_type, seed, hard=hard, small=small)
        scene.jitter = True
        return scene
    rng = scene_rng(scene_type, seed, hard, small)
    lo, hi = SMALL_LEAF_TARGET if small else LEAF_TARGETS[scene_type]
    for _ in range(200):
        root, w, d = ASSEMBLERS[scene_type](rng, hard, small)
        if lo <= L.count_leaves(root) <= hi:
            return Scene(scene_type, seed, hard, small, root, w, d)
    raise RuntimeError(f"{scene_type} seed {seed}: no sample met the leaf target {lo}-{hi}")
