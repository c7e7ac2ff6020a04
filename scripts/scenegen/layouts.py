"""Group layouts: the spatial rules inside each functional group of the annotation guide
(bedside groups at the bed head, chairs tucked under desks, chairs spaced evenly around
meeting tables, student desk groups in rows, objects supported on others).

Every builder returns a group Node in its own frame: metres, Z up, the group's back
(the side that goes against a wall) towards +y, its users facing it from -y.
"""

from __future__ import annotations

import math
import random
from dataclasses import dataclass, field

import numpy as np

from .objects import ObjectModel, U, build


@dataclass(eq=False)
class Node:
    """A node of the generated semantic tree: a group (children) or an object (obj),
    placed in its parent's frame by a translation and a turn about +z."""

    label: str
    children: list["Node"] = field(default_factory=list)
    obj: ObjectModel | None = None
    pos: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rot_deg: float = 0.0

    @property
    def is_object(self) -> bool:
        return self.obj is not None

    def at(self, x: float, y: float, z: float = 0.0, rot_deg: float = 0.0) -> "Node":
        self.pos = (round(x, 5), round(y, 5), round(z, 5))
        self.rot_deg = round(rot_deg % 360.0, 4)
        return self

    def objects(self):
        if self.obj is not None:
            yield self
        for c in self.children:
            yield from c.objects()


def obj(model: ObjectModel) -> Node:
    return Node(model.label, obj=model)


def rotated_bounds(bounds: np.ndarray, pos, rot_deg: float) -> np.ndarray:
    """Axis-aligned bounds, in the parent frame, of a box placed by (pos, rot_deg)."""
    c = np.array([[x, y, z] for x in bounds[:, 0] for y in bounds[:, 1] for z in bounds[:, 2]])
    a = math.radians(rot_deg)
    ca, sa = math.cos(a), math.sin(a)
    pts = np.column_stack([c[:, 0] * ca - c[:, 1] * sa, c[:, 0] * sa + c[:, 1] * ca, c[:, 2]]) + np.asarray(pos)
    return np.array([pts.min(axis=0), pts.max(axis=0)])


def own_bounds(node: Node) -> np.ndarray:
    """Bounds of a node in its own frame (before its own placement)."""
    if node.obj is not None:
        return node.obj.bounds
    boxes = [rotated_bounds(own_bounds(c), c.pos, c.rot_deg) for c in node.children]
    return np.array([np.min([b[0] for b in boxes], axis=0), np.max([b[1] for b in boxes], axis=0)])


def count_leaves(node: Node) -> int:
    return sum(1 for _ in node.objects())


def group(label: str, *children: Node) -> Node:
    return Node(label, list(children))


def _count(rng: random.Random, weights: dict[int, float]) -> int:
    keys = list(weights)
    return rng.choices(keys, weights=[weights[k] for k in keys])[0]


# --- bedroom ----------------------------------------------------------------------------

def sleeping_area(rng: random.Random, *, hard: bool, small: bool) -> Node:
    mw = rng.choice((0.9, 1.2, 1.4, 1.4, 1.6, 1.6, 1.8)) + U(rng, -0.03, 0.03)
    ml = U(rng, 1.9, 2.1)
    frame = build("bed_frame", rng, mattress_w=mw, mattress_l=ml)
    mattress = build("mattress", rng, width=mw, length=ml)
    my = frame.anchors["mattress_y"]
    bed = group("bed", obj(frame).at(0, 0), obj(mattress).at(0, my, frame.top_z))
    top = frame.top_z + mattress.top_z
    n_pillows = _count(rng, {0: 0.5, 1: 1.5, 2: 4, 3: 1.5, 4: 2.5} if not small else {0: 1, 1: 2, 2: 3})
    if n_pillows:
        pillow = build("pillow", rng)
        pw, pd = pillow.size[0], pillow.size[1]
        sw, sl = mw * mattress.scale, ml * mattress.scale  # the mattress as built (scale jitter)
        per_row = max(1, min(n_pillows, int((sw + 0.05) // (pw + 0.02))))
        for i in range(n_pillows):
            row, col = divmod(i, per_row)
            in_row = min(per_row, n_pillows - row * per_row)
            x = (col - (in_row - 1) / 2) * (sw / max(in_row, 1)) if in_row > 1 else 0.0
            y = my + sl / 2 - pd / 2 - 0.04 - row * (pd * 0.6)
            bed.children.append(obj(pillow).at(x, y, top + row * 0.05, U(rng, -4, 4)))
    if rng.random() < (0.8 if not small else 0.4):
        blanket = build("blanket", rng, width=mw, length=ml)
        drape = blanket.bounds[1][2] - 0.05
        bed.children.append(obj(blanket).at(0, my, max(0.02, top - drape + 0.04)))
    area = group("sleeping_area", bed)
    fb = frame.bounds
    n_side = _count(rng, {0: 0.5, 1: 3, 2: 6} if not small else {1: 1, 2: 2})
    sides = rng.sample((-1, 1), n_side)
    ns_model = None
    for sx in sorted(sides):
        if ns_model is None or rng.random() < 0.25:
            ns_model = build("nightstand", rng, hard=hard)
        ns = obj(ns_model).at(0, 0)
        bedside = group("bedside", ns)
        if rng.random() < 0.85:
            lamp = build("table_lamp", rng, hard=hard)
            bedside.children.append(obj(lamp).at(U(rng, -0.05, 0.05), U(rng, -0.05, 0.05) + 0.02, ns_model.top_z, U(rng, 0, 360)))
        gap = U(rng, 0.02, 0.12)
        x = sx * (fb[1][0] + gap + ns_model.size[0] / 2)
        y = fb[1][1] - ns_model.bounds[1][1] - 0.01
        area.children.append(bedside.at(x, y))
    return area


def storage_area_bedroom(rng: random.Random, *, hard: bool, small: bool) -> Node:
    labels: list[str] = []
    if small:
        labels = rng.sample(["closet", "dresser", "cabinet"], _count(rng, {1: 2, 2: 1}))
    else:
        while not labels:
            labels = (["closet"] * _count(rng, {0: 1, 1: 2, 2: 0.8}) + ["cabinet"] * _count(rng, {0: 2, 1: 1, 2: 0.5})
                      + ["dresser"] * _count(rng, {0: 1, 1: 1}) + ["trunk"] * _count(rng, {0: 3, 1: 1}))
        rng.shuffle(labels)
    cache: dict[str, ObjectModel] = {}
    models = []
    for lab in labels:  # a pair of closets or cabinets is usually a matching pair
        if lab not in cache or rng.random() < 0.3:
            cache[lab] = build(lab, rng, hard=hard)
        models.append(cache[lab])
    return row_of(rng, "storage_area", models)


def row_of(rng: random.Random, label: str, models: list[ObjectModel], gap=(0.02, 0.3), same_gap=False) -> Node:
    """Objects side by side along x, backs aligned on y = 0 (against a wall)."""
    total = sum(m.size[0] for m in models)
    gaps = [U(rng, *gap) for _ in models[1:]]
    if same_gap and gaps:
        gaps = [gaps[0]] * len(gaps)
    x = -(total + sum(gaps)) / 2
    out = group(label)
    for i, m in enumerate(models):
        cx = x - m.bounds[0][0]
        out.children.append(obj(m).at(cx, -m.bounds[1][1]))
        x += m.size[0] + (gaps[i] if i < len(gaps) else 0)
    return out


def computer(rng: random.Random) -> tuple[Node, float]:
    mon = build("monitor", rng)
    kb = build("keyboard", rng)
    c = group("computer", obj(mon).at(0, 0), obj(kb).at(U(rng, -0.05, 0.05), -U(rng, 0.22, 0.32), 0, U(rng, -5, 5)))
    return c, max(mon.size[0], kb.size[0])


def desk_with_chair(rng: random.Random, area_label: str, desk: ObjectModel, chair_label: str,
                    lamp_label: str | None, n_chairs: int, with_computer: bool, *, hard: bool,
                    chair_model: ObjectModel | None = None) -> Node:
    """A desk against the wall (back at y = 0) with its chairs tucked in at the front, a
    lamp at a back corner and a computer on the top."""
    w, d = desk.size[0], desk.size[1]
    area = group(area_label, obj(desk).at(0, -desk.bounds[1][1]))
    chair_m = chair_model or build(chair_label, rng, hard=hard)
    cd = chair_m.size[1]
    for i in range(n_chairs):
        x = 0.0 if n_chairs == 1 else (i - (n_chairs - 1) / 2) * (w / n_chairs)
        tuck = U(rng, 0.08, 0.2) * cd
        y = -d - cd / 2 + tuck
        area.children.append(obj(chair_m).at(x + U(rng, -0.04, 0.04), y, 0, 180 + U(rng, -8, 8)))
    side = rng.choice((-1, 1))
    if lamp_label:
        lamp = build(lamp_label, rng, hard=hard)
        while lamp.scale > 0.85 and lamp.scale != 1.0 and lamp.size[1] + 0.05 > d:  # jittered: keep it on the top
            lamp = lamp.scaled(max(0.85, lamp.scale * 0.98) / lamp.scale)
        area.children.append(obj(lamp).at(side * (w / 2 - lamp.size[0] / 2 - 0.04), -lamp.size[1] / 2 - 0.05, desk.top_z, U(rng, 130, 230)))
    if with_computer:
        comp, cw = computer(rng)
        area.children.append(comp.at(-side * min(0.12, max(0.0, w / 2 - cw / 2 - 0.05)), -0.2, desk.top_z))
    return area


def study_area_bedroom(rng: random.Random, *, hard: bool) -> Node:
    desk = build("desk", rng)
    return desk_with_chair(rng, "study_area", desk, "desk_chair", "desk_lamp" if rng.random() < 0.75 else None,
                           1, rng.random() < 0.7, hard=hard)


def lounge(rng: random.Random, label: str, *, sofa: bool, n_arm: int, table: bool,
           tv: bool = False, floor_lamp: bool = False) -> Node:
    """Seats around a coffee table: sofa at the back (+y), armchairs at the sides facing
    the table, a TV unit (or nothing) opposite the sofa."""
    area = group(label)
    ct = build("coffee_table", rng) if table else None
    tw, td = (ct.size[0], ct.size[1]) if ct else (0.9, 0.55)
    if ct:
        area.children.append(obj(ct).at(0, 0, 0, U(rng, -3, 3)))
    sofa_m = None
    if sofa:
        sofa_m = build("sofa", rng)
        area.children.append(obj(sofa_m).at(0, td / 2 + U(rng, 0.35, 0.55) + sofa_m.size[1] / 2))
    arm_m = build("armchair", rng) if n_arm else None
    slots = [(-1, 90.0), (1, -90.0), (0, 180.0)]
    for sx, rot in slots[:n_arm]:
        if sx == 0:
            area.children.append(obj(arm_m).at(0, -(td / 2 + U(rng, 0.35, 0.5) + arm_m.size[1] / 2), 0, rot + U(rng, -10, 10)))
        else:
            x = sx * (tw / 2 + U(rng, 0.3, 0.5) + arm_m.size[1] / 2)
            area.children.append(obj(arm_m).at(x, U(rng, -0.1, 0.1), 0, rot + U(rng, -15, 15)))
    if tv and n_arm < 3:
        stand = build("tv_stand", rng)
        tvm = build("tv", rng)
        unit = group("tv_unit", obj(stand).at(0, 0), obj(tvm).at(0, U(rng, -0.03, 0.03), stand.top_z))
        area.children.append(unit.at(0, -(td / 2 + U(rng, 1.0, 1.6) + stand.size[1] / 2), 0, 180))
    if floor_lamp:
        fl = build("floor_lamp", rng)
        x = (sofa_m.size[0] / 2 if sofa_m else tw / 2 + 0.6) + fl.size[0] / 2 + 0.1
        area.children.append(obj(fl).at(rng.choice((-1, 1)) * x, td / 2 + 0.5, 0))
    return area


def leisure_area(rng: random.Random) -> Node:
    while True:
        sofa = rng.random() < 0.7
        n_arm = _count(rng, {0: 1, 1: 1, 2: 1})
        table = rng.random() < 0.75
        tv = rng.random() < 0.5
        if sofa + n_arm + table + tv >= 2:
            return lounge(rng, "leisure_area", sofa=sofa, n_arm=n_arm, table=table, tv=tv)


# --- classroom --------------------------------------------------------------------------

def teacher_area(rng: random.Random, *, hard: bool) -> Node:
    """Students are towards -y: the teacher sits at +y behind the desk, facing them."""
    desk = build("teacher_desk", rng, hard=hard)
    chair_m = build("teacher_chair", rng, hard=hard)
    d = desk.size[1]
    area = group("teacher_area", obj(desk).at(0, 0, 0, 180))
    area.children.append(obj(chair_m).at(U(rng, -0.1, 0.1), d / 2 + chair_m.size[1] / 2 - U(rng, 0.05, 0.15), 0, U(rng, -10, 10)))
    if rng.random() < 0.6:
        comp, _ = computer(rng)
        area.children.append(comp.at(U(rng, -0.2, 0.2), 0.1, desk.top_z, 180))
    if rng.random() < 0.5:
        pod = build("podium", rng)
        x = rng.choice((-1, 1)) * (desk.size[0] / 2 + U(rng, 0.5, 0.9) + pod.size[0] / 2)
        area.children.append(obj(pod).at(x, U(rng, -0.3, 0.1), 0, 180 + U(rng, -15, 15)))
    return area


def student_area(rng: random.Random, n_groups: int, *, hard: bool) -> tuple[Node, float, float]:
    """Student desk groups in rows facing +y (the board). Returns the area and its
    footprint (width, depth)."""
    desk = build("student_desk", rng, hard=hard)
    chair_m = build("student_chair", rng, hard=hard)
    w = desk.size[0]
    two_chairs = w >= 1.0  # a double desk seats two
    if not hard and rng.random() < 0.4:  # double desks: rebuild wider
        desk = build("student_desk", rng, width=U(rng, 1.1, 1.3))
        w = desk.size[0]
        two_chairs = True
    n_chairs = 2 if two_chairs else 1
    cols = max(2, min(8, int(round(math.sqrt(n_groups * 1.4 * (0.7 / w))))))
    rows = math.ceil(n_groups / cols)
    aisle = U(rng, 0.4, 0.8)
    row_gap = U(rng, 0.35, 0.6)
    sx = w + aisle
    sy = desk.size[1] + chair_m.size[1] + row_gap
    area = group("student_area")
    k = 0
    for r in range(rows):
        for c in range(cols):
            if k >= n_groups:
                break
            k += 1
            g = group("student_desk_group", obj(desk).at(0, 0))
            for i in range(n_chairs):
                x = 0.0 if n_chairs == 1 else (i - 0.5) * (w / 2)
                g.children.append(obj(chair_m).at(x + U(rng, -0.03, 0.03),
                                                  -desk.size[1] / 2 - chair_m.size[1] / 2 + U(rng, 0.05, 0.12), 0,
                                                  180 + U(rng, -6, 6)))
            x = (c - (cols - 1) / 2) * sx
            y = -(r - (rows - 1) / 2) * sy
            area.children.append(g.at(x, y, 0, U(rng, -2, 2)))
    return area, cols * sx, rows * sy


def board_area(rng: random.Random) -> Node:
    n = _count(rng, {1: 3, 2: 1})
    boards = [build("whiteboard", rng)] * n
    area = group("board_area")
    total = sum(b.size[0] for b in boards) + 0.3 * (n - 1)
    x = -total / 2
    z = U(rng, 0.85, 0.95)
    for b in boards:
        area.children.append(obj(b).at(x + b.size[0] / 2, -b.bounds[1][1], z))
        x += b.size[0] + 0.3
    if rng.random() < 0.5:
        scr = build("projector_screen", rng)
        sx = rng.choice((-1, 1)) * (total / 2 + 0.3 + scr.size[0] / 2)
        area.children.append(obj(scr).at(sx, -scr.bounds[1][1] - 0.02, U(rng, 2.6, 2.9) - scr.size[2]))
    return area


def storage_area_classroom(rng: random.Random) -> Node:
    labels: list[str] = []
    while not labels:
        labels = (["cabinet"] * _count(rng, {0: 2, 1: 1, 2: 1, 3: 0.5}) + ["bookshelf"] * _count(rng, {0: 2, 1: 1, 2: 1, 3: 0.5}))
        n_lock = _count(rng, {0: 2, 2: 0.5, 3: 0.5, 4: 1, 6: 1})
    models: list[ObjectModel] = []
    cache: dict[str, ObjectModel] = {}
    for lab in labels:
        if lab not in cache or rng.random() < 0.3:
            cache[lab] = build(lab, rng)
        models.append(cache[lab])
    rng.shuffle(models)
    if n_lock:
        locker = build("locker", rng)
        models = models[: len(models) // 2] + [locker] * n_lock + models[len(models) // 2:]
    area = group("storage_area")
    x = -sum(m.size[0] for m in models) / 2 - 0.02 * len(models)
    for m in models:
        area.children.append(obj(m).at(x - m.bounds[0][0], -m.bounds[1][1]))
        x += m.size[0] + (0.0 if m.label == "locker" else U(rng, 0.05, 0.2))
    return area


# --- library ----------------------------------------------------------------------------

def study_area_library(rng: random.Random, *, hard: bool, small: bool, chair_model=None) -> Node:
    desk = build("study_desk", rng, hard=hard)
    n_chairs = 1 if small or desk.size[0] < 1.15 else _count(rng, {1: 2, 2: 1})
    lamp = "desk_lamp" if (not small and rng.random() < 0.6) else None
    area = desk_with_chair(rng, "study_area", desk, "study_chair", lamp, n_chairs, False, hard=hard,
                           chair_model=chair_model)
    if not small and rng.random() < 0.5:
        sb = build("short_bookshelf", rng, hard=hard)
        sx = rng.choice((-1, 1)) * (desk.size[0] / 2 + U(rng, 0.05, 0.3) + sb.size[0] / 2)
        area.children.append(obj(sb).at(sx, -sb.bounds[1][1]))
    return area


def _fit_jittered_chairs(chair: ObjectModel, table: ObjectModel, n: int) -> ObjectModel:
    """With author scale jitter (objects.scale_jitter) the chairs and the table are scaled
    independently, so a chair may no longer fit beside its neighbours at the table: shrink
    its jitter (2 % at a time, not below the jitter's lower bound) until neighbouring
    chairs are clear of each other. Without jitter the chair is returned as it is."""
    if chair.scale == 1.0 and table.scale == 1.0:
        return chair

    def clear(m: ObjectModel) -> bool:
        if table.design == "round":
            r = table.size[0] / 2 + m.size[1] / 2 - 0.12
            a = 2 * math.pi / max(min(n, 6), 2)
            other = rotated_bounds(m.bounds, (-r * math.sin(a), r * math.cos(a) - r, 0.0), math.degrees(a))
        else:
            ends = 2 if n >= 7 else (1 if n in (3, 5) else 0)
            other = rotated_bounds(m.bounds, (table.size[0] / max(math.ceil((n - ends) / 2), 1), 0.0, 0.0), 0.0)
        own = rotated_bounds(m.bounds, (0.0, 0.0, 0.0), 0.0)
        return bool(np.any(own[1][:2] + 0.01 <= other[0][:2]) or np.any(other[1][:2] + 0.01 <= own[0][:2]))

    while not clear(chair) and chair.scale > 0.85:
        chair = chair.scaled(max(0.85, chair.scale * 0.98) / chair.scale)
    return chair


def meeting_area(rng: random.Random, *, hard: bool, small: bool) -> Node:
    n = _count(rng, {3: 1, 4: 2, 5: 1, 6: 2, 7: 0.5, 8: 1.5} if not small else {3: 1, 4: 1})
    table = build("meeting_table", rng, design="round" if n <= 5 and rng.random() < 0.4 else None)
    if table.design == "round" and n > 6:
        n = 6
    chair_m = build("meeting_chair", rng, hard=hard)
    chair_m = _fit_jittered_chairs(chair_m, table, n)
    return chairs_around(rng, group("meeting_area", obj(table).at(0, 0, 0, 0)), table, chair_m, n)


def chairs_around(rng: random.Random, area: Node, table: ObjectModel, chair_m: ObjectModel, n: int) -> Node:
    """n chairs facing the table: evenly round a round one, along the sides (and at the
    ends from seven chairs, or one end for an odd count) of a rectangular one."""
    cd = chair_m.size[1]
    if table.design == "round":
        r = table.size[0] / 2 + cd / 2 - U(rng, 0.05, 0.12)
        phi0 = U(rng, 0, 360)
        for i in range(n):
            phi = phi0 + 360.0 * i / n
            a = math.radians(phi)
            area.children.append(obj(chair_m).at(r * math.cos(a), r * math.sin(a), 0, phi - 90))
        return area
    L, D = table.size[0], table.size[1]
    ends = 2 if n >= 7 else (1 if n in (3, 5) else 0)
    sides = n - ends
    top_n = math.ceil(sides / 2)
    bot_n = sides - top_n
    off = cd / 2 - U(rng, 0.05, 0.12)
    for cnt, y, rot in ((top_n, D / 2 + off, 0.0), (bot_n, -D / 2 - off, 180.0)):
        for i in range(cnt):
            x = -L / 2 + L * (i + 0.5) / cnt
            area.children.append(obj(chair_m).at(x, y, 0, rot))
    for k in range(ends):
        sx = 1 if k == 0 else -1
        area.children.append(obj(chair_m).at(sx * (L / 2 + off), 0, 0, -90 * sx))
    return area


def bookshelf_area(rng: random.Random, *, small: bool) -> Node:
    n = _count(rng, {2: 1, 3: 2, 4: 2, 5: 1.5, 6: 1.5, 8: 1} if not small else {2: 1, 3: 1})
    base = build("bookshelf", rng)
    models = [base if rng.random() < 0.8 else build("bookshelf", rng, width=base.size[0], height=base.size[2]) for _ in range(n)]
    if not small and n >= 4 and rng.random() < 0.4:  # free-standing double row, back to back
        half = n // 2
        front = row_of(rng, "bookshelf_area", models[:half], gap=(0.0, 0.01), same_gap=True)
        back = row_of(rng, "x", models[half:], gap=(0.0, 0.01), same_gap=True)
        for c in back.children:
            x, y, z = c.pos
            front.children.append(c.at(-x, -y, z, 180))
        return front
    return row_of(rng, "bookshelf_area", models, gap=(0.0, 0.01), same_gap=True)


def reading_area(rng: random.Random) -> Node:
    while True:
        sofa = rng.random() < 0.6
        n_arm = _count(rng, {0: 1, 1: 1, 2: 1.5, 3: 1})
        table = rng.random() < 0.8
        lamp = rng.random() < 0.5
        if sofa + n_arm + table + lamp >= 2:
            return lounge(rng, "reading_area", sofa=sofa, n_arm=n_arm, table=table, floor_lamp=lamp)


def service_area(rng: random.Random) -> Node:
    desk = build("service_desk", rng)
    chair_m = build("service_chair", rng)
    area = group("service_area", obj(desk).at(0, 0))
    area.children.append(obj(chair_m).at(U(rng, -0.3, 0.3), desk.size[1] / 2 - 0.05, 0, U(rng, -15, 15)))
    if rng.random() < 0.7:
        comp, _ = computer(rng)
        area.children.append(comp.at(U(rng, -0.4, 0.4), 0.1, desk.top_z, 180))
    return area


# --- living room ------------------------------------------------------------------------

def _flip(area: Node) -> Node:
    """The group turned by 180 degrees in its own frame (its front becomes its back)."""
    for c in area.children:
        x, y, z = c.pos
        c.at(-x, -y, z, c.rot_deg + 180)
    return area


def living_leisure_area(rng: random.Random) -> Node:
    """Seats round a coffee table with side tables at the sofa's ends; with a TV, half of
    the groups have the TV unit at the back, so it goes against the wall, the sofa facing
    it from the room."""
    while True:
        sofa = rng.random() < 0.9
        n_arm = _count(rng, {0: 1, 1: 1.2, 2: 1})
        table = rng.random() < 0.85
        tv = rng.random() < 0.65
        if sofa + n_arm >= 1 and sofa + n_arm + table + tv >= 2:
            break
    area = lounge(rng, "leisure_area", sofa=sofa, n_arm=n_arm, table=table, tv=tv)
    sofa_n = next((c for c in area.children if c.label == "sofa"), None)
    if sofa_n is not None:
        n_side = _count(rng, {0: 1, 1: 1.5, 2: 1.5})
        st = build("side_table", rng) if n_side else None
        for sx in rng.sample((-1, 1), n_side):
            x = sx * (sofa_n.obj.size[0] / 2 + U(rng, 0.03, 0.12) + st.size[0] / 2)
            area.children.append(obj(st).at(x, sofa_n.pos[1] + sofa_n.obj.size[1] / 2 - st.size[1] / 2 - 0.05))
    if tv and any(c.label == "tv_unit" for c in area.children) and rng.random() < 0.5:
        _flip(area)
    return area


def dining_area(rng: random.Random, weights: dict[int, float]) -> Node:
    """A dining table with its chairs round it (ProcTHOR's Chair + DiningTable group)."""
    n = _count(rng, weights)
    table = build("dining_table", rng, design="round" if n <= 4 and rng.random() < 0.4 else None)
    chair_m = _fit_jittered_chairs(build("chair", rng), table, n)
    return chairs_around(rng, group("dining_area", obj(table).at(0, 0, 0, 0)), table, chair_m, n)


def reading_corner(rng: random.Random) -> Node:
    """One or two armchairs turned towards each other, a side table between them and a
    floor lamp behind."""
    arm = build("armchair", rng)
    n = _count(rng, {1: 2, 2: 1})
    area = group("reading_area")
    st = build("side_table", rng) if rng.random() < 0.7 else None
    gap = (st.size[0] + 0.1) if st else U(rng, 0.2, 0.5)
    if n == 1:
        area.children.append(obj(arm).at(0, -arm.size[1] / 2 - 0.1, 0, U(rng, -20, 20)))
        if st:
            area.children.append(obj(st).at(arm.size[0] / 2 + 0.2 + st.size[0] / 2, -st.size[1] / 2 - 0.05))
    else:  # turned in towards each other by 10-25 degrees
        for sx in (-1, 1):
            x = sx * (gap / 2 + arm.size[0] / 2 + 0.2)
            area.children.append(obj(arm).at(x, -arm.size[1] / 2 - 0.15, 0, -sx * U(rng, 10, 25)))
        if st:
            area.children.append(obj(st).at(0, -st.size[1] / 2 - 0.05))
    if rng.random() < 0.7:
        fl = build("floor_lamp", rng)
        x = -(arm.size[0] / 2 + 0.25 + fl.size[0] / 2) if n == 1 else -(gap / 2 + arm.size[0] + 0.4 + fl.size[0] / 2)
        area.children.append(obj(fl).at(x, -fl.size[1] / 2 - 0.05))
    return area


def storage_row(rng: random.Random, counts: dict[str, dict[int, float]], gap=(0.02, 0.2)) -> Node:
    """A storage_area: at least one piece, drawn per label, matching pieces mostly
    repeated, side by side against a wall."""
    labels: list[str] = []
    while not labels:
        labels = [lab for lab, w in counts.items() for _ in range(_count(rng, w))]
    rng.shuffle(labels)
    cache: dict[str, ObjectModel] = {}
    models = []
    for lab in labels:
        if lab not in cache or rng.random() < 0.3:
            cache[lab] = build(lab, rng)
        models.append(cache[lab])
    return row_of(rng, "storage_area", models, gap=gap)


# --- kitchen ----------------------------------------------------------------------------

def _counter_run(rng: random.Random, label: str, models: list[ObjectModel]) -> Node:
    """Units side by side with no gaps, backs on the wall (y = 0)."""
    return row_of(rng, label, models, gap=(0.0, 0.0))


def _wall_units(rng: random.Random, run: Node, over: list[Node], p: float) -> None:
    """Wall cabinets over some of the counters of a run, as wide as the counter below,
    their bottoms 50-60 cm over the worktop."""
    z = None
    for n in over:
        if rng.random() < p:
            wc = build("wall_cabinet", rng, width=float(n.obj.size[0]) / n.obj.scale)
            if z is None:
                z = n.obj.top_z + U(rng, 0.5, 0.6)
            run.children.append(obj(wc).at(n.pos[0], -wc.bounds[1][1], z))


def cooking_area(rng: random.Random) -> Node:
    """Counters either side of the stove, the hood over the stove, wall cabinets over
    the counters, maybe a microwave on one of them."""
    left, right = _count(rng, {0: 1, 1: 2, 2: 1}), _count(rng, {0: 1, 1: 2, 2: 1})
    if left + right == 0:
        right = 1
    base = build("counter_top", rng)
    models = [base if rng.random() < 0.6 else build("counter_top", rng) for _ in range(left + right)]
    stove = build("stove", rng)
    area = _counter_run(rng, "cooking_area", models[:left] + [stove] + models[left:])
    counters = [c for c in area.children if c.label == "counter_top"]
    st = next(c for c in area.children if c.label == "stove")
    if rng.random() < 0.8:
        hood = build("range_hood", rng, width=max(0.6, float(stove.size[0]) / stove.scale))
        area.children.append(obj(hood).at(st.pos[0], -hood.bounds[1][1], stove.top_z + U(rng, 0.65, 0.75)))
    _wall_units(rng, area, counters, 0.7)
    if rng.random() < 0.5:
        c = max(counters, key=lambda n: float(n.obj.size[0]))
        mw = build("microwave", rng)
        if mw.size[0] < c.obj.size[0] - 0.04:
            area.children.append(obj(mw).at(c.pos[0], -0.03 - mw.bounds[1][1], c.obj.top_z, U(rng, -4, 4)))
    return area


def sink_area(rng: random.Random) -> Node:
    """The sink in the top of a counter, the dishwasher beside it, more counters, wall
    cabinets over some of them (not over the sink)."""
    sink_base = build("counter_top", rng, width=rng.choice((0.6, 0.8, 0.9)), design="doors")
    dish = build("dishwasher", rng) if rng.random() < 0.65 else None
    extra = _count(rng, {0: 1, 1: 2, 2: 1})
    other = build("counter_top", rng) if extra else None
    models = [sink_base] + ([dish] if dish else [])
    for _ in range(extra):
        if rng.random() < 0.5:
            models.append(other)
        else:
            models.insert(0, other)
    area = _counter_run(rng, "sink_area", models)
    base_n = next(c for c in area.children if c.obj is sink_base)
    sink = build("sink", rng, basin="kitchen", max_width=float(sink_base.size[0]) / sink_base.scale)
    area.children.append(obj(sink).at(base_n.pos[0], base_n.pos[1] - 0.01, sink_base.top_z))
    _wall_units(rng, area, [c for c in area.children if c.label == "counter_top" and c is not base_n], 0.5)
    return area


def breakfast_bar(rng: random.Random) -> Node:
    """One or two counter units with stools along their front."""
    unit = build("counter_top", rng)
    n_units = _count(rng, {1: 2, 2: 1})
    area = _counter_run(rng, "breakfast_bar", [unit] * n_units)
    stool = build("stool", rng)
    w = unit.size[0] * n_units
    n = max(2, min(4, int(w // (stool.size[0] + 0.2))))
    for i in range(n):
        x = (i - (n - 1) / 2) * (w / n)
        area.children.append(obj(stool).at(x + U(rng, -0.03, 0.03), -unit.size[1] - stool.size[1] / 2 - U(rng, 0.05, 0.15),
                                           0, 180 + U(rng, -20, 20)))
    return area


# --- office -----------------------------------------------------------------------------

def workstation(rng: random.Random, desk_width: float, chair_model: ObjectModel | None) -> Node:
    """A desk against the wall (or back to back with another) with its chair, mostly a
    computer, sometimes a lamp."""
    desk = build("desk", rng, width=desk_width + U(rng, -0.02, 0.02), depth=U(rng, 0.65, 0.85))
    return desk_with_chair(rng, "workstation", desk, "desk_chair", "desk_lamp" if rng.random() < 0.35 else None,
                           1, rng.random() < 0.85, hard=False, chair_model=chair_model)


def office_meeting_area(rng: random.Random) -> Node:
    """A compact meeting table (desk-sized: the desk's look-alike) with three to six
    chairs along its sides and one end."""
    n = _count(rng, {3: 1, 4: 2, 5: 1, 6: 1.5})
    per_side = math.ceil((n - (1 if n % 2 else 0)) / 2)
    table = build("meeting_table", rng, design=rng.choice(("four_leg", "trestle", "panel")),
                  length=U(rng, max(1.2, 0.62 * per_side), 2.0), depth=U(rng, 0.75, 1.0))
    chair_m = _fit_jittered_chairs(build("meeting_chair", rng), table, n)
    return chairs_around(rng, group("meeting_area", obj(table).at(0, 0, 0, 0)), table, chair_m, n)


# --- bathroom ---------------------------------------------------------------------------

def vanity_area(rng: random.Random) -> Node:
    """The vanity against the wall, one sink in its top (two on a wide one), the mirror
    over it."""
    vanity = build("vanity", rng)
    area = group("vanity_area", obj(vanity).at(0, -vanity.bounds[1][1]))
    n = 2 if vanity.size[0] > 1.15 and rng.random() < 0.6 else 1
    sink = build("sink", rng, basin="bathroom", max_width=float(vanity.size[0]) / vanity.scale / n * 0.6)
    for i in range(n):
        x = 0.0 if n == 1 else (i - 0.5) * vanity.size[0] / 2
        area.children.append(obj(sink).at(x, -vanity.size[1] / 2 + 0.02, vanity.top_z))
    if rng.random() < 0.85:
        mirror = build("mirror", rng, width=float(vanity.size[0]) * U(rng, 0.6, 0.95))
        area.children.append(obj(mirror).at(0, -mirror.bounds[1][1], vanity.top_z + U(rng, 0.25, 0.4)))
    return area


def bathing_area(rng: random.Random) -> Node:
    """A bathtub along the wall, maybe with a shower curtain along its front, or a
    corner shower (rarely both)."""
    area = group("bathing_area")
    tub = rng.random() < 0.65
    if tub:
        bt = build("bathtub", rng)
        area.children.append(obj(bt).at(0, -bt.bounds[1][1]))
        if rng.random() < 0.5:
            sc = build("shower_curtain", rng, width=float(bt.size[0]))
            area.children.append(obj(sc).at(0, -bt.size[1] - sc.bounds[0][1] + 0.02, bt.top_z))
    if not tub or rng.random() < 0.15:
        sh = build("shower", rng)
        x = 0.0 if not tub else own_bounds(area)[1][0] + 0.05 + sh.size[0] / 2
        area.children.append(obj(sh).at(x, -sh.bounds[1][1]))
    return area


def toilet_area(rng: random.Random) -> Node:
    toilet = build("toilet", rng)
    area = group("toilet_area", obj(toilet).at(0, -toilet.bounds[1][1]))
    if rng.random() < 0.8:
        tp = build("toilet_paper_hanger", rng)
        x = rng.choice((-1, 1)) * (toilet.size[0] / 2 + U(rng, 0.15, 0.3))
        area.children.append(obj(tp).at(x, -tp.bounds[1][1], U(rng, 0.6, 0.75)))
    return area
