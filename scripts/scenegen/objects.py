"""Per-label object builders: each object is several primitive parts with randomised,
plausible real-world dimensions, drawn from one of several design families per label.

Object-local frame: metres, Z up, origin at the centre of the footprint on the floor
(wall-mounted objects: at the bottom of the object), the object's front facing -y and
its back at +y. Look-alike labels (annotation guide ⚠) share design families; with
`hard=True` the pairs of vocabulary.HARD_PAIRS are drawn from one shared distribution of
designs and sizes, so that only context tells them apart.
"""

from __future__ import annotations

import random
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Callable, Iterator

import numpy as np

from .parts import Part, box, box_from, concat, cyl, ellipsoid, frustum, leg_set, scaled


@dataclass(eq=False)
class ObjectModel:
    """One object's geometry: parts in object-local metres. Layouts reuse one model for
    identical repeats (a row of student chairs), which the instanced option exploits."""

    label: str
    design: str
    parts: list[Part]
    top_z: float = 0.0                     # height of the surface things stand on
    anchors: dict[str, float] = field(default_factory=dict)  # fitting points for layouts
    scale: float = 1.0                     # author scale jitter (realistic variant), 1 otherwise
    bounds: np.ndarray = field(init=False)  # (2, 3) min/max corners

    def __post_init__(self) -> None:
        pts, _ = concat(self.parts)
        self.bounds = np.array([pts.min(axis=0), pts.max(axis=0)])

    @property
    def size(self) -> np.ndarray:
        return self.bounds[1] - self.bounds[0]

    def scaled(self, s: float) -> "ObjectModel":
        """The same object uniformly scaled by s about its origin (the centre of its base)."""
        return ObjectModel(self.label, self.design, [scaled(p, s) for p in self.parts], top_z=self.top_z * s,
                           anchors={k: v * s for k, v in self.anchors.items()}, scale=self.scale * s)


Rng = random.Random


def U(rng: Rng, a: float, b: float) -> float:
    return rng.uniform(a, b)


def pick(rng: Rng, weighted: dict[str, float]) -> str:
    keys = list(weighted)
    return rng.choices(keys, weights=[weighted[k] for k in keys])[0]


# --- chairs -----------------------------------------------------------------------------

@dataclass
class ChairDims:
    seat_w: float
    seat_d: float
    seat_h: float
    back_h: float
    leg_t: float


def chair(label: str, rng: Rng, design: str, d: ChairDims) -> ObjectModel:
    w, dp, sh, bh, lt = d.seat_w, d.seat_d, d.seat_h, d.back_h, d.leg_t
    seat_t = U(rng, 0.03, 0.06)
    parts: list[Part] = []
    if design == "office":
        hub_h = U(rng, 0.05, 0.08)
        parts.append(cyl("hub", 0.04, hub_h, (0, 0, hub_h / 2 + 0.03), sections=8))
        arm_len = max(w, dp) * U(rng, 0.55, 0.62)
        for i in range(5):
            yaw = 90 + i * 72
            c = np.array([np.cos(np.radians(yaw)), np.sin(np.radians(yaw))]) * arm_len / 2
            parts.append(box(f"star_{i + 1}", (0.04, arm_len, 0.035), (c[0], c[1], 0.045), yaw_deg=yaw - 90))
        stem_h = sh - seat_t - hub_h - 0.03
        parts.append(cyl("stem", 0.022, stem_h, (0, 0, 0.03 + hub_h + stem_h / 2), sections=8))
        parts.append(box("seat", (w, dp, seat_t), (0, 0, sh - seat_t / 2)))
        parts.append(box("back_post", (0.05, 0.03, 0.22), (0, dp / 2 + 0.01, sh - 0.02), tilt_x_deg=-8))
        parts.append(box("back", (w * U(rng, 0.85, 1.0), 0.05, bh), (0, dp / 2 + 0.03, sh + 0.08 + bh / 2), tilt_x_deg=-8))
    elif design == "sled":
        parts.append(box("seat", (w, dp, seat_t), (0, 0, sh - seat_t / 2)))
        for side, x in (("l", -w / 2 + lt / 2), ("r", w / 2 - lt / 2)):
            parts.append(box(f"runner_{side}", (lt, dp * 1.05, lt), (x, 0, lt / 2)))
            parts.append(box(f"upright_front_{side}", (lt, lt, sh - seat_t), (x, -dp / 2 + lt, (sh - seat_t) / 2)))
            parts.append(box(f"upright_back_{side}", (lt, lt, sh + bh), (x, dp / 2 - lt / 2, (sh + bh) / 2)))
        parts.append(box("back", (w, 0.025, bh * 0.55), (0, dp / 2, sh + bh * 0.7)))
    else:  # four_leg, four_leg_arms
        legs = leg_set("leg", (-w / 2 + lt / 2, w / 2 - lt / 2), (-dp / 2 + lt / 2, dp / 2 - lt / 2),
                       sh - seat_t, lt, rng.random() < 0.5)
        parts += legs
        parts.append(box("seat", (w, dp, seat_t), (0, 0, sh - seat_t / 2)))
        rail = rng.random() < 0.5
        if rail:
            parts.append(box("back_rail_l", (lt, lt, bh), (-w / 2 + lt / 2, dp / 2 - lt / 2, sh + bh / 2)))
            parts.append(box("back_rail_r", (lt, lt, bh), (w / 2 - lt / 2, dp / 2 - lt / 2, sh + bh / 2)))
            parts.append(box("back", (w, 0.025, bh * 0.5), (0, dp / 2 - lt / 2, sh + bh * 0.72)))
        else:
            parts.append(box("back", (w, 0.035, bh), (0, dp / 2 - 0.0175, sh + bh / 2), tilt_x_deg=-6))
        if design == "four_leg_arms":
            arm_h = U(rng, 0.2, 0.26)
            for side, x in (("l", -w / 2 - 0.02), ("r", w / 2 + 0.02)):
                parts.append(box(f"arm_post_{side}", (0.03, 0.03, arm_h), (x, -dp / 2 + 0.08, sh + arm_h / 2)))
                parts.append(box(f"arm_{side}", (0.05, dp * 0.85, 0.03), (x, 0, sh + arm_h)))
    return ObjectModel(label, design, parts)


def chair_dims(rng: Rng, seat_w=(0.42, 0.5), seat_d=(0.4, 0.48), seat_h=(0.42, 0.48),
               back_h=(0.35, 0.5), leg_t=(0.025, 0.04)) -> ChairDims:
    return ChairDims(U(rng, *seat_w), U(rng, *seat_d), U(rng, *seat_h), U(rng, *back_h), U(rng, *leg_t))


def upholstered(label: str, rng: Rng, width: float, n_cushions: int) -> ObjectModel:
    depth = U(rng, 0.78, 0.95)
    base_h = U(rng, 0.22, 0.3)
    leg_h = U(rng, 0.05, 0.12)
    arm_w = U(rng, 0.1, 0.2)
    back_d = U(rng, 0.15, 0.25)
    seat_h = base_h + leg_h + U(rng, 0.1, 0.16)
    back_top = seat_h + U(rng, 0.35, 0.5)
    arm_top = seat_h + U(rng, 0.15, 0.25)
    parts = leg_set("leg", (-width / 2 + 0.06, width / 2 - 0.06), (-depth / 2 + 0.06, depth / 2 - 0.06),
                    leg_h, 0.04, rng.random() < 0.5)
    parts.append(box_from("base", (-width / 2, -depth / 2, leg_h), (width / 2, depth / 2, leg_h + base_h)))
    inner = width - 2 * arm_w
    cw = inner / n_cushions
    for i in range(n_cushions):
        x0 = -inner / 2 + i * cw
        parts.append(box_from(f"cushion_{i + 1}", (x0 + 0.005, -depth / 2 + 0.02, leg_h + base_h),
                              (x0 + cw - 0.005, depth / 2 - back_d, seat_h)))
    parts.append(box_from("back", (-width / 2, depth / 2 - back_d, leg_h + base_h), (width / 2, depth / 2, back_top)))
    parts.append(box_from("arm_l", (-width / 2, -depth / 2, leg_h + base_h), (-width / 2 + arm_w, depth / 2 - back_d, arm_top)))
    parts.append(box_from("arm_r", (width / 2 - arm_w, -depth / 2, leg_h + base_h), (width / 2, depth / 2 - back_d, arm_top)))
    return ObjectModel(label, f"upholstered_{n_cushions}", parts, top_z=seat_h)


# --- tables and desks -------------------------------------------------------------------

def table(label: str, rng: Rng, design: str, w: float, dp: float, h: float) -> ObjectModel:
    top_t = U(rng, 0.025, 0.045)
    lt = U(rng, 0.035, 0.06)
    parts: list[Part] = []
    if design == "round":
        r = w / 2
        parts.append(cyl("top", r, top_t, (0, 0, h - top_t / 2), sections=20))
        parts.append(cyl("column", U(rng, 0.04, 0.07), h - top_t - 0.04, (0, 0, (h - top_t) / 2 + 0.02), sections=10))
        parts.append(cyl("foot", r * U(rng, 0.35, 0.5), 0.04, (0, 0, 0.02), sections=16))
        return ObjectModel(label, design, parts, top_z=h)
    parts.append(box("top", (w, dp, top_t), (0, 0, h - top_t / 2)))
    leg_h = h - top_t
    inset = U(rng, 0.02, 0.06)
    xs = (-w / 2 + inset + lt / 2, w / 2 - inset - lt / 2)
    ys = (-dp / 2 + inset + lt / 2, dp / 2 - inset - lt / 2)
    if design == "four_leg":
        parts += leg_set("leg", xs, ys, leg_h, lt, rng.random() < 0.4)
        if rng.random() < 0.5:
            parts.append(box("apron", (w - 2 * inset, 0.02, 0.08), (0, ys[1], leg_h - 0.04)))
    elif design == "panel":
        pt = U(rng, 0.02, 0.04)
        parts.append(box("side_l", (pt, dp * 0.95, leg_h), (xs[0], 0, leg_h / 2)))
        parts.append(box("side_r", (pt, dp * 0.95, leg_h), (xs[1], 0, leg_h / 2)))
        parts.append(box("modesty", (w - 2 * inset - pt, 0.018, leg_h * 0.5), (0, dp / 2 - 0.06, leg_h * 0.7)))
    elif design == "pedestal":
        pw = min(U(rng, 0.36, 0.45), w * 0.4)
        px = w / 2 - inset - pw / 2
        parts.append(box("pedestal", (pw, dp * 0.9, leg_h), (px, 0, leg_h / 2)))
        n = rng.choice((2, 3))
        dh = leg_h * 0.9 / n
        for i in range(n):
            parts.append(box(f"drawer_{i + 1}", (pw * 0.9, 0.02, dh * 0.85), (px, -dp * 0.45 - 0.01, leg_h * 0.05 + dh * (i + 0.5))))
        parts += [p for p in leg_set("leg", (xs[0],), ys, leg_h, lt, False)]
    elif design == "trestle":
        for side, x in (("l", xs[0]), ("r", xs[1])):
            parts.append(box(f"post_{side}", (lt, lt * 1.5, leg_h - 0.05), (x, 0, (leg_h - 0.05) / 2 + 0.05)))
            parts.append(box(f"foot_{side}", (lt * 1.2, dp * 0.85, 0.05), (x, 0, 0.025)))
            parts.append(box(f"cleat_{side}", (lt * 1.2, dp * 0.8, 0.04), (x, 0, leg_h - 0.02)))
        parts.append(box("stretcher", (w - 2 * inset, 0.03, 0.06), (0, 0, 0.2)))
    elif design == "tray":  # student desk with a book tray under the top
        parts += leg_set("leg", xs, ys, leg_h, lt * 0.7, True)
        parts.append(box("tray", (w - 2 * inset - lt, dp - 2 * inset - lt, 0.12), (0, 0.03, leg_h - 0.1)))
    elif design in ("open_shelf", "shelf_back"):
        return shelf_unit(label, rng, design, w, dp, h)
    else:
        raise ValueError(f"unknown table design {design!r}")
    return ObjectModel(label, design, parts, top_z=h)


def shelf_unit(label: str, rng: Rng, design: str, w: float, dp: float, h: float,
               n_shelves: int | None = None, books: bool = True) -> ObjectModel:
    """Bookshelves and short bookshelves: sides, top, bottom, shelves, optional back."""
    t = U(rng, 0.018, 0.03)
    parts = [
        box_from("side_l", (-w / 2, -dp / 2, 0), (-w / 2 + t, dp / 2, h)),
        box_from("side_r", (w / 2 - t, -dp / 2, 0), (w / 2, dp / 2, h)),
        box_from("top", (-w / 2 + t, -dp / 2, h - t), (w / 2 - t, dp / 2, h)),
        box_from("bottom", (-w / 2 + t, -dp / 2, 0.0), (w / 2 - t, dp / 2, max(0.06, t))),
    ]
    if design != "open_shelf":
        parts.append(box_from("back", (-w / 2 + t, dp / 2 - 0.01, 0), (w / 2 - t, dp / 2, h - t)))
    n = n_shelves if n_shelves is not None else max(1, int(round((h - 0.1) / U(rng, 0.3, 0.4))) - 1)
    step = (h - t - 0.06) / (n + 1)
    levels = [0.06 + step * i for i in range(n + 1)]
    for i, z in enumerate(levels[1:], start=1):
        parts.append(box_from(f"shelf_{i}", (-w / 2 + t, -dp / 2 + 0.01, z - t / 2), (w / 2 - t, dp / 2 - 0.01, z + t / 2)))
    if books:
        for i, z in enumerate(levels):
            if rng.random() < 0.6:
                bw = (w - 2 * t) * U(rng, 0.3, 0.9)
                bx = -w / 2 + t + bw / 2 + ((w - 2 * t) - bw) * rng.random()
                bh = min(step * U(rng, 0.55, 0.85), 0.3)
                parts.append(box(f"books_{i + 1}", (bw, dp * 0.75, bh), (bx, 0, z + t / 2 + bh / 2)))
    return ObjectModel(label, design, parts, top_z=h)


# --- case goods: nightstands, cabinets, dressers, closets, stands, lockers ---------------

def case(label: str, rng: Rng, design: str, w: float, dp: float, h: float,
         rows: int = 0, cols: int = 1) -> ObjectModel:
    top_t = U(rng, 0.02, 0.04)
    parts: list[Part] = []
    z0 = 0.0
    if design == "legged":
        z0 = U(rng, 0.1, 0.22) if h > 0.5 else U(rng, 0.06, 0.12)
        parts += leg_set("leg", (-w / 2 + 0.03, w / 2 - 0.03), (-dp / 2 + 0.03, dp / 2 - 0.03), z0, 0.03, rng.random() < 0.5)
    elif h > 0.6 and rng.random() < 0.5:
        z0 = U(rng, 0.05, 0.1)
        parts.append(box_from("plinth", (-w / 2 + 0.02, -dp / 2 + 0.03, 0), (w / 2 - 0.02, dp / 2 - 0.01, z0)))
    body_h = h - top_t - z0
    if design == "open":
        t = 0.02
        parts += [
            box_from("side_l", (-w / 2, -dp / 2, z0), (-w / 2 + t, dp / 2, h - top_t)),
            box_from("side_r", (w / 2 - t, -dp / 2, z0), (w / 2, dp / 2, h - top_t)),
            box_from("bottom", (-w / 2 + t, -dp / 2, z0), (w / 2 - t, dp / 2, z0 + t)),
            box_from("back", (-w / 2 + t, dp / 2 - 0.012, z0), (w / 2 - t, dp / 2, h - top_t)),
            box_from("shelf", (-w / 2 + t, -dp / 2, z0 + body_h * 0.5 - t / 2), (w / 2 - t, dp / 2, z0 + body_h * 0.5 + t / 2)),
        ]
        if rng.random() < 0.5:
            parts.append(box_from("drawer_1", (-w / 2 + t, -dp / 2 - 0.015, z0 + body_h * 0.72), (w / 2 - t, -dp / 2, z0 + body_h * 0.98)))
    else:
        parts.append(box_from("body", (-w / 2, -dp / 2 + 0.02, z0), (w / 2, dp / 2, h - top_t)))
        if design == "doors":
            n = cols if cols > 1 else (1 if w < 0.55 else 2)
            dw = w / n
            for i in range(n):
                x0 = -w / 2 + i * dw
                parts.append(box_from(f"door_{i + 1}", (x0 + 0.004, -dp / 2, z0 + 0.01), (x0 + dw - 0.004, -dp / 2 + 0.02, h - top_t - 0.01)))
                hx = x0 + dw - 0.05 if i % 2 == 0 else x0 + 0.05
                if n == 1:
                    hx = x0 + dw - 0.05
                parts.append(box(f"handle_{i + 1}", (0.015, 0.025, min(0.3, body_h * 0.2)), (hx, -dp / 2 - 0.012, z0 + body_h * 0.55)))
        else:  # drawers, legged
            n = rows or max(1, min(5, int(round(body_h / U(rng, 0.16, 0.26)))))
            dh = body_h / n
            for c in range(cols):
                cw = w / cols
                x0 = -w / 2 + c * cw
                for r in range(n):
                    parts.append(box_from(f"drawer_{c * n + r + 1}", (x0 + 0.006, -dp / 2, z0 + r * dh + 0.006),
                                          (x0 + cw - 0.006, -dp / 2 + 0.02, z0 + (r + 1) * dh - 0.006)))
                    if rng.random() < 0.7 or r == 0:
                        parts.append(box(f"pull_{c * n + r + 1}", (min(0.12, cw * 0.3), 0.02, 0.015),
                                         (x0 + cw / 2, -dp / 2 - 0.01, z0 + (r + 0.6) * dh)))
    parts.append(box_from("top", (-w / 2 - 0.01, -dp / 2 - 0.01, h - top_t), (w / 2 + 0.01, dp / 2 + 0.005, h)))
    return ObjectModel(label, design, parts, top_z=h)


# --- lamps ------------------------------------------------------------------------------

def lamp(label: str, rng: Rng, design: str, h: float, shade_r: float) -> ObjectModel:
    parts: list[Part] = []
    base_r = shade_r * U(rng, 0.55, 0.85)
    base_h = U(rng, 0.02, 0.04) if h < 1.0 else U(rng, 0.03, 0.05)
    if design == "square":
        parts.append(box("base", (base_r * 1.6, base_r * 1.6, base_h), (0, 0, base_h / 2)))
    else:
        parts.append(cyl("base", base_r, base_h, (0, 0, base_h / 2), sections=12))
    shade_h = shade_r * U(rng, 0.9, 1.3)
    if design == "architect":
        a1 = h * 0.5
        tilt = U(rng, 15, 30)
        parts.append(cyl("lower_arm", 0.012, a1, (0, 0.02, base_h + a1 * 0.48), tilt_x_deg=tilt, sections=6))
        top_y = 0.02 - a1 * np.sin(np.radians(tilt))
        top_z = base_h + a1 * np.cos(np.radians(tilt)) * 0.98
        a2 = h * 0.42
        parts.append(cyl("upper_arm", 0.01, a2, (0, top_y - a2 * 0.35, top_z + a2 * 0.3), tilt_x_deg=-55, sections=6))
        hy = top_y - a2 * 0.75
        hz = min(h - shade_h / 2, top_z + a2 * 0.55)
        parts.append(frustum("head", shade_r * 0.35, shade_r * 0.8, shade_h, (0, hy, hz - shade_h * 0.1), sections=12))
        parts.append(ellipsoid("bulb", (shade_r * 0.25,) * 3, (0, hy, hz - shade_h * 0.5)))
        return ObjectModel(label, design, parts, top_z=h)
    stem_h = h - base_h - shade_h * 0.7
    if design == "urn":
        body_h = stem_h * U(rng, 0.45, 0.65)
        parts.append(ellipsoid("body", (base_r * 0.9, base_r * 0.9, body_h / 2), (0, 0, base_h + body_h / 2)))
        neck = stem_h - body_h
        parts.append(cyl("stem", 0.012, neck, (0, 0, base_h + body_h + neck / 2), sections=6))
    elif design == "square":
        parts.append(box("stem", (0.025, 0.025, stem_h), (0, 0, base_h + stem_h / 2)))
    else:
        parts.append(cyl("stem", U(rng, 0.008, 0.016), stem_h, (0, 0, base_h + stem_h / 2), sections=6))
    sz = h - shade_h / 2
    if design == "square":
        parts.append(box("shade", (shade_r * 1.7, shade_r * 1.7, shade_h), (0, 0, sz)))
    else:
        parts.append(frustum("shade", shade_r, shade_r * U(rng, 0.55, 0.8), shade_h, (0, 0, sz), sections=14))
    parts.append(cyl("finial", 0.01, 0.03, (0, 0, h + 0.015), sections=6))
    return ObjectModel(label, design, parts, top_z=h)


# --- builders per label -----------------------------------------------------------------

Builder = Callable[..., ObjectModel]


def _chair_shared(label: str, rng: Rng) -> ObjectModel:
    design = pick(rng, {"four_leg": 1, "four_leg_arms": 1, "sled": 1, "office": 1})
    return chair(label, rng, design, chair_dims(rng, seat_w=(0.42, 0.56), seat_d=(0.4, 0.5), seat_h=(0.42, 0.48)))


def _study_desk_shared(label: str, rng: Rng) -> ObjectModel:
    """The hard short_bookshelf / study_desk distribution: desk and low-shelf designs,
    one size distribution, drawn independently."""
    design = pick(rng, {"four_leg": 1, "panel": 1, "trestle": 1, "open_shelf": 1, "shelf_back": 1})
    return table(label, rng, design, U(rng, 0.8, 1.5), U(rng, 0.35, 0.75), U(rng, 0.72, 1.05))


def _nightstand_shared(label: str, rng: Rng) -> ObjectModel:
    design = pick(rng, {"drawers": 1, "legged": 1, "open": 1, "doors": 1})
    return case(label, rng, design, U(rng, 0.4, 0.9), U(rng, 0.35, 0.55), U(rng, 0.45, 1.0))


def _lamp_shared(label: str, rng: Rng) -> ObjectModel:
    design = pick(rng, {"classic": 1, "urn": 1, "square": 1, "architect": 1})
    return lamp(label, rng, design, U(rng, 0.32, 0.65), U(rng, 0.07, 0.2))


def _desk_shared(label: str, rng: Rng) -> ObjectModel:
    design = pick(rng, {"four_leg": 1, "panel": 1, "pedestal": 1, "tray": 1})
    return table(label, rng, design, U(rng, 0.6, 1.8), U(rng, 0.45, 0.8), U(rng, 0.7, 0.78))


def _teacher_chair_shared(label: str, rng: Rng) -> ObjectModel:
    design = pick(rng, {"four_leg": 1, "sled": 1, "office": 1, "four_leg_arms": 1})
    return chair(label, rng, design, chair_dims(rng, seat_w=(0.38, 0.52), seat_d=(0.36, 0.48), seat_h=(0.38, 0.48)))


HARD_SHARED: dict[str, Builder] = {
    "table_lamp": _lamp_shared, "desk_lamp": _lamp_shared,
    "nightstand": _nightstand_shared, "cabinet": _nightstand_shared,
    "study_chair": _chair_shared, "meeting_chair": _chair_shared,
    "short_bookshelf": _study_desk_shared, "study_desk": _study_desk_shared,
    "teacher_desk": _desk_shared, "student_desk": _desk_shared,
    "teacher_chair": _teacher_chair_shared, "student_chair": _teacher_chair_shared,
}


def _bed_frame(rng: Rng, mattress_w: float, mattress_l: float) -> ObjectModel:
    design = pick(rng, {"platform": 1, "legged": 1.2, "footboard": 0.8})
    side = U(rng, 0.02, 0.06)
    hb_t = U(rng, 0.04, 0.1)
    w = mattress_w + 2 * side
    ln = mattress_l + 2 * side + hb_t
    top = U(rng, 0.25, 0.42)
    hb_h = top + U(rng, 0.55, 0.9)
    y0, y1 = -ln / 2, ln / 2
    parts: list[Part] = [box_from("headboard", (-w / 2, y1 - hb_t, 0), (w / 2, y1, hb_h))]
    if design == "platform":
        parts.append(box_from("base", (-w / 2, y0, 0.03), (w / 2, y1 - hb_t, top)))
        parts.append(box_from("plinth", (-w / 2 + 0.05, y0 + 0.05, 0), (w / 2 - 0.05, y1 - hb_t - 0.05, 0.03)))
    else:
        rail_h = U(rng, 0.12, 0.2)
        leg_t = U(rng, 0.05, 0.08)
        parts += leg_set("leg", (-w / 2 + leg_t / 2, w / 2 - leg_t / 2), (y0 + leg_t / 2, y1 - hb_t - leg_t / 2),
                         top - rail_h, leg_t, rng.random() < 0.3)
        parts.append(box_from("rail_l", (-w / 2, y0, top - rail_h), (-w / 2 + side, y1 - hb_t, top)))
        parts.append(box_from("rail_r", (w / 2 - side, y0, top - rail_h), (w / 2, y1 - hb_t, top)))
        parts.append(box_from("rail_foot", (-w / 2 + side, y0, top - rail_h), (w / 2 - side, y0 + side, top)))
        parts.append(box_from("slats", (-w / 2 + side, y0 + side, top - 0.04), (w / 2 - side, y1 - hb_t, top - 0.02)))
        if design == "footboard":
            parts.append(box_from("footboard", (-w / 2, y0 - 0.04, 0), (w / 2, y0, top + U(rng, 0.15, 0.4))))
    return ObjectModel("bed_frame", design, parts, top_z=top,
                       anchors={"mattress_y": y1 - hb_t - side - mattress_l / 2})


def build(label: str, rng: Rng, *, hard: bool = False, **kw) -> ObjectModel:
    """One object of `label`. With hard=True, labels of a look-alike pair come from their
    shared distribution. Keyword hints let layouts fit objects together (bed sizes).
    Inside `scale_jitter` the object comes uniformly scaled (before the layouts place it)."""
    if hard and label in HARD_SHARED:
        model = HARD_SHARED[label](label, rng)
    else:
        model = _BUILDERS[label](rng, **kw)
    if _JITTER is not None:
        s = _JITTER.factor(label)
        if s != 1.0:
            model = model.scaled(s)
    return model


# --- author scale jitter (the realistic variant) ----------------------------------------

SCALE_JITTER = (0.85, 1.25)
# Not furniture: fitted to the room or its walls (the curtain to its window, the board to
# its wall), left at their real sizes.
JITTER_EXEMPT = frozenset({"rug", "curtain", "picture", "clock", "whiteboard", "projector_screen", "shower_curtain"})
# Built to fit the bed frame: one factor for the whole bed (the factor of its frame).
BED_PARTS = frozenset({"mattress", "pillow", "blanket"})
# Fitted units that one installer lines up (a kitchen's base and wall units and the
# appliances and sinks between them, a vanity and its basins): one factor for all of them,
# the first one's, so a run of counters keeps one height. A shower curtain is fitted to its bathtub: factor 1.
FITTED = frozenset({"counter_top", "dishwasher", "stove", "sink", "wall_cabinet", "range_hood", "vanity"})


class ScaleJitter:
    """Draws the uniform scale factor of each object built while it is active, from its
    own random stream (the scene's stream is not touched, so the same objects are built;
    layouts then place them by their scaled bounds, which keeps the room collision-free)."""

    def __init__(self, tag: str) -> None:
        self.rng = random.Random(f"scenegen/1:scale:{tag}")
        self.bed = 1.0
        self.fitted: float | None = None

    def factor(self, label: str) -> float:
        if label in JITTER_EXEMPT:
            return 1.0
        if label in BED_PARTS:
            return self.bed
        if label in FITTED and self.fitted is not None:
            return self.fitted
        s = round(self.rng.uniform(*SCALE_JITTER), 4)
        if label in FITTED:
            self.fitted = s
        if label == "bed_frame":
            self.bed = s
        return s


_JITTER: ScaleJitter | None = None


@contextmanager
def scale_jitter(tag: str) -> Iterator[ScaleJitter]:
    """Objects built inside come scaled by a factor in SCALE_JITTER (see ScaleJitter)."""
    global _JITTER
    prev, _JITTER = _JITTER, ScaleJitter(tag)
    try:
        yield _JITTER
    finally:
        _JITTER = prev


def _b_nightstand(rng: Rng, **_):
    design = pick(rng, {"drawers": 2, "legged": 1.5, "open": 1})
    return case("nightstand", rng, design, U(rng, 0.4, 0.66), U(rng, 0.35, 0.5), U(rng, 0.45, 0.75))


def _b_cabinet(rng: Rng, **_):
    design = pick(rng, {"doors": 2, "drawers": 1, "legged": 0.5})
    return case("cabinet", rng, design, U(rng, 0.5, 1.0), U(rng, 0.38, 0.58), U(rng, 0.6, 1.15))


def _b_table_lamp(rng: Rng, **_):
    design = pick(rng, {"classic": 2, "urn": 2, "square": 1, "architect": 0.3})
    return lamp("table_lamp", rng, design, U(rng, 0.4, 0.65), U(rng, 0.12, 0.2))


def _b_desk_lamp(rng: Rng, **_):
    design = pick(rng, {"classic": 0.7, "square": 0.5, "architect": 2, "urn": 0.2})
    return lamp("desk_lamp", rng, design, U(rng, 0.32, 0.58), U(rng, 0.08, 0.16))


def _b_floor_lamp(rng: Rng, **_):
    design = pick(rng, {"classic": 2, "square": 1, "architect": 0.5})
    return lamp("floor_lamp", rng, design, U(rng, 1.45, 1.85), U(rng, 0.16, 0.26))


def _b_mattress(rng: Rng, *, width: float, length: float, **_):
    t = U(rng, 0.18, 0.3)
    top = U(rng, 0.03, 0.06)
    parts = [box_from("body", (-width / 2, -length / 2, 0), (width / 2, length / 2, t - top)),
             box_from("topper", (-width / 2 + 0.01, -length / 2 + 0.01, t - top), (width / 2 - 0.01, length / 2 - 0.01, t))]
    return ObjectModel("mattress", "box", parts, top_z=t)


def _b_pillow(rng: Rng, **_):
    w, d, h = U(rng, 0.5, 0.75), U(rng, 0.32, 0.5), U(rng, 0.1, 0.18)
    design = pick(rng, {"puffy": 1, "slab": 1})
    if design == "puffy":
        parts = [box("core", (w * 0.9, d * 0.85, h * 0.5), (0, 0, h * 0.25)),
                 ellipsoid("puff", (w / 2, d / 2, h / 2), (0, 0, h / 2))]
    else:
        parts = [box("core", (w, d, h * 0.7), (0, 0, h * 0.35)),
                 box("top", (w * 0.9, d * 0.85, h * 0.3), (0, 0, h * 0.85))]
    return ObjectModel("pillow", design, parts)


def _b_blanket(rng: Rng, *, width: float, length: float, **_):
    drape = U(rng, 0.15, 0.3)
    t = U(rng, 0.02, 0.05)
    cover = length * U(rng, 0.6, 0.82)
    y0 = -length / 2 - 0.02
    y1 = y0 + cover
    parts = [box_from("top", (-width / 2 - t, y0, drape), (width / 2 + t, y1, drape + t)),
             box_from("side_l", (-width / 2 - t, y0, 0), (-width / 2, y1, drape)),
             box_from("side_r", (width / 2, y0, 0), (width / 2 + t, y1, drape)),
             box_from("foot", (-width / 2 - t, y0 - t, 0), (width / 2 + t, y0, drape + t))]
    if rng.random() < 0.6:
        parts.append(cyl("fold", t * 1.5, width + 2 * t, (0, y1, drape + t), tilt_x_deg=90, yaw_deg=90, sections=8))
    return ObjectModel("blanket", "draped", parts)


def _b_closet(rng: Rng, **_):
    w, d, h = U(rng, 0.9, 2.0), U(rng, 0.55, 0.65), U(rng, 1.9, 2.3)
    if rng.random() < 0.6:
        return case("closet", rng, "doors", w, d, h, cols=2 if w < 1.4 else 3)
    # Sliding doors: two panels on two tracks, overlapping in the middle.
    parts = [box_from("body", (-w / 2, -d / 2 + 0.05, 0), (w / 2, d / 2, h - 0.04)),
             box_from("top_rail", (-w / 2, -d / 2, h - 0.08), (w / 2, d / 2, h)),
             box_from("bottom_rail", (-w / 2, -d / 2, 0), (w / 2, -d / 2 + 0.05, 0.04))]
    dw = w / 2 + 0.04
    for i, (x0, y0) in enumerate(((-w / 2, -d / 2 + 0.025), (w / 2 - dw, -d / 2))):
        parts.append(box_from(f"door_{i + 1}", (x0, y0, 0.04), (x0 + dw, y0 + 0.022, h - 0.08)))
        parts.append(box(f"pull_{i + 1}", (0.02, 0.01, 0.35), (x0 + (0.05 if i else dw - 0.05), y0 - 0.005, h * 0.5)))
    return ObjectModel("closet", "sliding", parts, top_z=h)


def _b_dresser(rng: Rng, **_):
    w = U(rng, 0.9, 1.6)
    return case("dresser", rng, pick(rng, {"drawers": 2, "legged": 1}), w, U(rng, 0.45, 0.55), U(rng, 0.75, 1.0),
                rows=rng.choice((3, 4)), cols=2 if w > 1.1 else 1)


def _b_trunk(rng: Rng, **_):
    w, d, h = U(rng, 0.7, 1.1), U(rng, 0.4, 0.55), U(rng, 0.35, 0.5)
    parts = [box_from("body", (-w / 2, -d / 2, 0), (w / 2, d / 2, h))]
    if rng.random() < 0.5:
        parts.append(cyl("lid", d / 2, w, (0, 0, h), tilt_x_deg=90, yaw_deg=90, sections=10))
    else:
        parts.append(box_from("lid", (-w / 2 - 0.01, -d / 2 - 0.01, h), (w / 2 + 0.01, d / 2 + 0.01, h + 0.06)))
    for i, x in enumerate((-w / 4, w / 4)):
        parts.append(box(f"strap_{i + 1}", (0.05, d + 0.01, h + 0.005), (x, 0, h / 2)))
    for i, x in enumerate((-w / 2 - 0.01, w / 2 + 0.01)):
        parts.append(box(f"handle_{i + 1}", (0.02, 0.12, 0.03), (x, 0, h * 0.7)))
    return ObjectModel("trunk", "chest", parts, top_z=h)


def _b_desk(rng: Rng, **kw):
    design = pick(rng, {"four_leg": 1, "panel": 1, "pedestal": 1.5})
    w = kw.get("width") or U(rng, 1.0, 1.5)
    return table("desk", rng, design, w, kw.get("depth") or U(rng, 0.55, 0.75), U(rng, 0.72, 0.78))


def _b_desk_chair(rng: Rng, **_):
    design = pick(rng, {"office": 2, "four_leg": 1, "four_leg_arms": 0.5})
    return chair("desk_chair", rng, design, chair_dims(rng, seat_w=(0.44, 0.52)))


def _b_monitor(rng: Rng, **_):
    w, h = U(rng, 0.45, 0.7), U(rng, 0.28, 0.42)
    base_w = U(rng, 0.18, 0.28)
    lift = U(rng, 0.08, 0.15)
    parts = [box("base", (base_w, U(rng, 0.15, 0.22), 0.015), (0, 0, 0.0075)),
             box("neck", (0.05, 0.03, lift + h * 0.4), (0, 0.03, (lift + h * 0.4) / 2)),
             box("screen", (w, U(rng, 0.02, 0.05), h), (0, 0, lift + h / 2)),
             box("bezel", (w * 0.98, 0.004, h * 0.96), (0, -0.02, lift + h / 2))]
    return ObjectModel("monitor", "flat", parts)


def _b_keyboard(rng: Rng, **_):
    w, d = U(rng, 0.36, 0.46), U(rng, 0.12, 0.16)
    parts = [box("case", (w, d, 0.018), (0, 0, 0.009)),
             box("keys", (w * 0.94, d * 0.82, 0.01), (0, 0.005, 0.023))]
    if rng.random() < 0.4:
        parts.append(box("rest", (w * 0.9, 0.06, 0.015), (0, -d / 2 - 0.03, 0.0075)))
    return ObjectModel("keyboard", "flat", parts)


def _b_sofa(rng: Rng, **_):
    n = rng.choice((2, 3, 3))
    return upholstered("sofa", rng, U(rng, 1.5, 2.3) if n == 3 else U(rng, 1.3, 1.7), n)


def _b_armchair(rng: Rng, **_):
    if rng.random() < 0.65:
        return upholstered("armchair", rng, U(rng, 0.72, 0.95), 1)
    # Wooden-frame lounge chair with loose cushions.
    m = chair("armchair", rng, "four_leg_arms", chair_dims(rng, seat_w=(0.55, 0.66), seat_d=(0.52, 0.62),
                                                          seat_h=(0.36, 0.42), back_h=(0.4, 0.5), leg_t=(0.04, 0.05)))
    parts = list(m.parts)
    seat = next(p for p in parts if p.name == "seat")
    top = seat.center[2] + seat.dims[2] / 2
    parts.append(box("seat_cushion", (seat.dims[0] * 0.95, seat.dims[1] * 0.9, 0.09), (0, -0.01, top + 0.045)))
    parts.append(box("back_cushion", (seat.dims[0] * 0.9, 0.09, 0.38), (0, seat.dims[1] / 2 - 0.07, top + 0.09 + 0.19), tilt_x_deg=-10))
    return ObjectModel("armchair", "frame", parts, top_z=top + 0.09)


def _b_coffee_table(rng: Rng, **_):
    design = pick(rng, {"four_leg": 2, "round": 1})
    w = U(rng, 0.8, 1.3) if design != "round" else U(rng, 0.6, 0.95)
    m = table("coffee_table", rng, design, w, U(rng, 0.5, 0.75), U(rng, 0.38, 0.5))
    if design == "four_leg" and rng.random() < 0.6:
        m.parts.append(box("shelf", (w * 0.85, m.size[1] * 0.8, 0.02), (0, 0, 0.12)))
        m = ObjectModel(m.label, "shelf", m.parts, top_z=m.top_z)
    return m


def _b_tv_stand(rng: Rng, **_):
    design = pick(rng, {"doors": 1, "open": 1, "legged": 1, "drawers": 0.5})
    return case("tv_stand", rng, design, U(rng, 1.2, 2.0), U(rng, 0.35, 0.5), U(rng, 0.4, 0.6))


def _b_tv(rng: Rng, **_):
    w = U(rng, 0.8, 1.45)
    h = w * 0.5625
    parts = [box("panel", (w, U(rng, 0.04, 0.08), h), (0, 0, 0.08 + h / 2)),
             box("screen", (w * 0.97, 0.004, h * 0.95), (0, -0.03, 0.08 + h / 2))]
    if rng.random() < 0.5:
        parts += [box("foot_l", (0.05, 0.22, 0.08), (-w * 0.4, 0, 0.04)), box("foot_r", (0.05, 0.22, 0.08), (w * 0.4, 0, 0.04))]
    else:
        parts += [box("base", (w * 0.3, 0.22, 0.02), (0, 0, 0.01)), box("neck", (0.06, 0.04, 0.1), (0, 0.01, 0.05))]
    return ObjectModel("tv", "flat", parts)


def _b_rug(rng: Rng, **kw):
    if kw.get("bath_mat"):
        kw = {"width": U(rng, 0.5, 0.9), "depth": U(rng, 0.4, 0.6)}
    w = kw.get("width") or U(rng, 1.2, 3.0)
    d = kw.get("depth") or U(rng, 0.8, 2.0)
    if rng.random() < 0.25:
        r = min(w, d) / 2
        parts = [cyl("field", r, 0.008, (0, 0, 0.004), sections=24), cyl("border", r * 0.9, 0.01, (0, 0, 0.005), sections=24)]
        return ObjectModel("rug", "round", parts)
    parts = [box_from("field", (-w / 2, -d / 2, 0), (w / 2, d / 2, 0.01)),
             box_from("fringe_a", (-w / 2 - 0.05, -d / 2, 0), (-w / 2, d / 2, 0.005)),
             box_from("fringe_b", (w / 2, -d / 2, 0), (w / 2 + 0.05, d / 2, 0.005))]
    return ObjectModel("rug", "rect", parts)


def _b_plant(rng: Rng, **_):
    design = pick(rng, {"tree": 1, "bush": 1, "tall": 1})
    pot_r, pot_h = U(rng, 0.12, 0.25), U(rng, 0.2, 0.45)
    parts = [frustum("pot", pot_r * 0.75, pot_r, pot_h, (0, 0, pot_h / 2), sections=12),
             cyl("soil", pot_r * 0.92, 0.02, (0, 0, pot_h - 0.02), sections=12)]
    if design == "bush":
        for i in range(rng.choice((2, 3))):
            rr = pot_r * U(rng, 1.0, 1.6)
            parts.append(ellipsoid(f"leaves_{i + 1}", (rr, rr, rr * 0.8),
                                   (U(rng, -0.5, 0.5) * pot_r, U(rng, -0.5, 0.5) * pot_r, pot_h + rr * 0.6 + i * 0.05)))
    else:
        th = U(rng, 0.4, 1.1) if design == "tree" else U(rng, 0.8, 1.3)
        parts.append(cyl("trunk", 0.02, th, (0, 0, pot_h + th / 2), sections=6))
        cr = U(rng, 0.25, 0.45)
        parts.append(ellipsoid("crown", (cr, cr, cr * (1.0 if design == "tree" else 1.6)), (0, 0, pot_h + th)))
    return ObjectModel("plant", design, parts)


def _b_curtain(rng: Rng, **kw):
    w = kw.get("width") or U(rng, 1.2, 2.4)
    h = U(rng, 2.2, 2.6)
    parts = [cyl("rod", 0.015, w + 0.2, (0, 0.05, h), tilt_x_deg=90, yaw_deg=90, sections=8)]
    panel_w = w * U(rng, 0.22, 0.4)
    folds = rng.choice((2, 3))
    for side, sx in (("l", -1), ("r", 1)):
        x_in = sx * (w / 2 - panel_w)
        fw = panel_w / folds
        for f in range(folds):
            x0 = min(x_in, sx * w / 2) + f * fw
            y = 0.02 + (0.03 if f % 2 else 0.0)
            parts.append(box_from(f"panel_{side}_{f + 1}", (x0, y - 0.01, 0.02), (x0 + fw, y + 0.01, h - 0.03)))
    return ObjectModel("curtain", "panels", parts)


def _b_picture(rng: Rng, **_):
    w, h = U(rng, 0.4, 1.2), U(rng, 0.3, 0.9)
    f = U(rng, 0.02, 0.05)
    d = 0.03
    parts = [box_from("canvas", (-w / 2 + f, 0.005, f), (w / 2 - f, d, h - f)),
             box_from("frame_top", (-w / 2, 0, h - f), (w / 2, d, h)),
             box_from("frame_bottom", (-w / 2, 0, 0), (w / 2, d, f)),
             box_from("frame_l", (-w / 2, 0, f), (-w / 2 + f, d, h - f)),
             box_from("frame_r", (w / 2 - f, 0, f), (w / 2, d, h - f))]
    return ObjectModel("picture", "framed", parts)


def _b_teacher_desk(rng: Rng, **_):
    design = pick(rng, {"pedestal": 2, "panel": 1})
    return table("teacher_desk", rng, design, U(rng, 1.2, 1.8), U(rng, 0.6, 0.8), U(rng, 0.72, 0.78))


def _b_teacher_chair(rng: Rng, **_):
    design = pick(rng, {"office": 2, "four_leg_arms": 1})
    return chair("teacher_chair", rng, design, chair_dims(rng, seat_w=(0.46, 0.54), back_h=(0.45, 0.6)))


def _b_podium(rng: Rng, **_):
    w, d, h = U(rng, 0.5, 0.7), U(rng, 0.4, 0.55), U(rng, 1.05, 1.2)
    parts = [box_from("plinth", (-w / 2 - 0.03, -d / 2 - 0.03, 0), (w / 2 + 0.03, d / 2 + 0.03, 0.06)),
             box_from("body", (-w / 2, -d / 2 + 0.05, 0.06), (w / 2, d / 2, h - 0.08)),
             box("desk", (w + 0.06, d + 0.05, 0.03), (0, -0.02, h - 0.05), tilt_x_deg=-12),
             box("ledge", (w + 0.06, 0.03, 0.03), (0, -d / 2 - 0.03, h - 0.1))]
    return ObjectModel("podium", "lectern", parts, top_z=h)


def _b_student_desk(rng: Rng, **kw):
    w = kw.get("width") or U(rng, 0.6, 0.75)
    design = pick(rng, {"tray": 2, "four_leg": 1, "panel": 0.5})
    return table("student_desk", rng, design, w, U(rng, 0.45, 0.55), U(rng, 0.68, 0.76))


def _b_student_chair(rng: Rng, **_):
    design = pick(rng, {"four_leg": 1.5, "sled": 1.5})
    return chair("student_chair", rng, design, chair_dims(rng, seat_w=(0.38, 0.45), seat_d=(0.36, 0.43), seat_h=(0.38, 0.46)))


def _b_whiteboard(rng: Rng, **_):
    w, h = U(rng, 1.8, 3.6), U(rng, 1.0, 1.2)
    f = 0.02
    parts = [box_from("board", (-w / 2, 0.005, 0), (w / 2, 0.02, h)),
             box_from("frame_top", (-w / 2 - f, 0, h), (w / 2 + f, 0.025, h + f)),
             box_from("frame_bottom", (-w / 2 - f, 0, -f), (w / 2 + f, 0.025, 0)),
             box_from("frame_l", (-w / 2 - f, 0, 0), (-w / 2, 0.025, h)),
             box_from("frame_r", (w / 2, 0, 0), (w / 2 + f, 0.025, h)),
             box_from("tray", (-w * 0.4, -0.06, -f - 0.02), (w * 0.4, 0.0, -f))]
    return ObjectModel("whiteboard", "framed", parts)


def _b_projector_screen(rng: Rng, **_):
    w, h = U(rng, 1.5, 2.5), U(rng, 1.1, 1.7)
    parts = [box_from("screen", (-w / 2, 0.03, 0), (w / 2, 0.035, h)),
             cyl("case", 0.05, w + 0.15, (0, 0.04, h + 0.05), tilt_x_deg=90, yaw_deg=90, sections=10),
             box_from("bar", (-w / 2, 0.02, -0.03), (w / 2, 0.045, 0.0))]
    return ObjectModel("projector_screen", "roller", parts)


def _b_bookshelf(rng: Rng, **kw):
    w = kw.get("width") or U(rng, 0.8, 1.2)
    design = pick(rng, {"shelf_back": 3, "open_shelf": 1})
    return shelf_unit("bookshelf", rng, design, w, U(rng, 0.28, 0.4), kw.get("height") or U(rng, 1.8, 2.2))


def _b_short_bookshelf(rng: Rng, **_):
    design = pick(rng, {"shelf_back": 2, "open_shelf": 1})
    return shelf_unit("short_bookshelf", rng, design, U(rng, 0.8, 1.3), U(rng, 0.3, 0.5), U(rng, 0.75, 1.1))


def _b_locker(rng: Rng, **_):
    w, d, h = U(rng, 0.3, 0.45), U(rng, 0.45, 0.5), U(rng, 1.75, 1.9)
    parts = [box_from("plinth", (-w / 2, -d / 2 + 0.03, 0), (w / 2, d / 2, 0.1)),
             box_from("body", (-w / 2, -d / 2 + 0.02, 0.1), (w / 2, d / 2, h)),
             box_from("door", (-w / 2 + 0.01, -d / 2, 0.12), (w / 2 - 0.01, -d / 2 + 0.02, h - 0.02)),
             box("handle", (0.02, 0.025, 0.12), (w / 2 - 0.05, -d / 2 - 0.012, h * 0.55))]
    for i in range(3):
        parts.append(box(f"vent_{i + 1}", (w * 0.5, 0.01, 0.015), (0, -d / 2 - 0.005, h - 0.15 - i * 0.04)))
    return ObjectModel("locker", "single", parts, top_z=h)


def _b_clock(rng: Rng, **_):
    r = U(rng, 0.14, 0.2)
    parts = [cyl("face", r, 0.03, (0, 0.015, r), tilt_x_deg=90, sections=16),
             cyl("rim", r * 1.06, 0.015, (0, 0.03, r), tilt_x_deg=90, sections=16),
             box("hand_h", (0.012, 0.004, r * 0.5), (0, -0.004, r + r * 0.25)),
             box("hand_m", (r * 0.75, 0.004, 0.01), (r * 0.37, -0.006, r))]
    return ObjectModel("clock", "round", parts)


def _b_trash_can(rng: Rng, **_):
    h = U(rng, 0.3, 0.7)
    if rng.random() < 0.5:
        r = U(rng, 0.12, 0.2)
        parts = [frustum("bin", r * 0.85, r, h, (0, 0, h / 2), sections=12),
                 cyl("rim", r * 1.04, 0.02, (0, 0, h - 0.01), sections=12),
                 cyl("foot", r * 0.85, 0.015, (0, 0, 0.0075), sections=12)]
        return ObjectModel("trash_can", "round", parts)
    w, d = U(rng, 0.22, 0.36), U(rng, 0.2, 0.3)
    parts = [box_from("bin", (-w / 2, -d / 2, 0), (w / 2, d / 2, h - 0.04)),
             box_from("lid", (-w / 2 - 0.01, -d / 2 - 0.01, h - 0.04), (w / 2 + 0.01, d / 2 + 0.01, h)),
             box("flap", (w * 0.6, 0.01, 0.08), (0, -d / 2 - 0.012, h - 0.1))]
    return ObjectModel("trash_can", "square", parts)


def _b_study_desk(rng: Rng, **_):
    design = pick(rng, {"four_leg": 1, "panel": 1, "trestle": 1})
    return table("study_desk", rng, design, U(rng, 1.0, 1.6), U(rng, 0.5, 0.8), U(rng, 0.72, 0.78))


def _b_study_chair(rng: Rng, **_):
    design = pick(rng, {"four_leg": 2, "sled": 1.5, "four_leg_arms": 0.3})
    return chair("study_chair", rng, design, chair_dims(rng, seat_w=(0.42, 0.52), seat_d=(0.4, 0.48)))


def _b_meeting_chair(rng: Rng, **_):
    design = pick(rng, {"four_leg_arms": 2, "office": 1.5, "four_leg": 0.3})
    return chair("meeting_chair", rng, design, chair_dims(rng, seat_w=(0.45, 0.56), seat_d=(0.42, 0.5), back_h=(0.38, 0.55)))


def _b_meeting_table(rng: Rng, **kw):
    design = kw.get("design") or pick(rng, {"four_leg": 1.5, "trestle": 1, "round": 1})
    if design == "round":
        w = U(rng, 1.1, 1.6)
        return table("meeting_table", rng, "round", w, w, U(rng, 0.72, 0.76))
    w = kw.get("length") or U(rng, 1.6, 3.0)
    return table("meeting_table", rng, design, w, kw.get("depth") or U(rng, 0.9, 1.3), U(rng, 0.72, 0.76))


def _b_service_desk(rng: Rng, **_):
    w, d, h = U(rng, 1.6, 2.6), U(rng, 0.7, 0.9), U(rng, 1.0, 1.1)
    parts = [box_from("plinth", (-w / 2 + 0.03, -d / 2 + 0.05, 0), (w / 2 - 0.03, d / 2, 0.08)),
             box_from("body", (-w / 2, -d / 2 + 0.03, 0.08), (w / 2, -d / 2 + 0.1, h - 0.03)),
             box_from("end_l", (-w / 2, -d / 2 + 0.1, 0.08), (-w / 2 + 0.04, d / 2, h - 0.03)),
             box_from("end_r", (w / 2 - 0.04, -d / 2 + 0.1, 0.08), (w / 2, d / 2, h - 0.03)),
             box_from("work_top", (-w / 2 + 0.04, -d / 2 + 0.1, 0.72), (w / 2 - 0.04, d / 2, 0.75)),
             box_from("counter", (-w / 2 - 0.02, -d / 2 - 0.05, h - 0.03), (w / 2 + 0.02, -d / 2 + 0.25, h))]
    return ObjectModel("service_desk", "counter", parts, top_z=0.75)


def _b_service_chair(rng: Rng, **_):
    m = chair("service_chair", rng, "office", chair_dims(rng, seat_h=(0.58, 0.68), back_h=(0.35, 0.45)))
    m.parts.append(cyl("foot_ring", 0.2, 0.02, (0, 0, 0.25), sections=12))
    return ObjectModel("service_chair", "drafting", m.parts, top_z=m.top_z)


# --- living rooms ------------------------------------------------------------------------

def _b_side_table(rng: Rng, **_):
    """A small table beside a seat: coffee-table designs at nightstand sizes, or a small
    case (look-alike of the coffee table and the cabinet)."""
    design = pick(rng, {"four_leg": 1.5, "round": 1, "drawers": 0.8, "open": 0.7})
    w, d, h = U(rng, 0.4, 0.65), U(rng, 0.35, 0.55), U(rng, 0.45, 0.65)
    if design in ("drawers", "open"):
        return case("side_table", rng, design, w, d, h)
    return table("side_table", rng, design, w, d, h)


def _b_dining_table(rng: Rng, **kw):
    design = kw.get("design") or pick(rng, {"four_leg": 2, "trestle": 1, "round": 1})
    if design == "round":
        w = U(rng, 0.9, 1.3)
        return table("dining_table", rng, "round", w, w, U(rng, 0.73, 0.77))
    return table("dining_table", rng, design, U(rng, 1.2, 2.0), U(rng, 0.8, 1.0), U(rng, 0.73, 0.77))


def _b_chair(rng: Rng, **_):
    """A dining chair (ProcTHOR's Chair)."""
    design = pick(rng, {"four_leg": 2, "four_leg_arms": 0.5, "sled": 0.7})
    return chair("chair", rng, design, chair_dims(rng, seat_w=(0.42, 0.5), seat_d=(0.42, 0.5), seat_h=(0.44, 0.48),
                                                  back_h=(0.4, 0.55)))


def _b_shelving_unit(rng: Rng, **_):
    """An open rack: four posts and shelves, no back and no books (the bookshelf's
    look-alike by size)."""
    w, d, h = U(rng, 0.6, 1.2), U(rng, 0.3, 0.45), U(rng, 0.8, 1.9)
    pt = U(rng, 0.025, 0.04)
    parts = leg_set("post", (-w / 2 + pt / 2, w / 2 - pt / 2), (-d / 2 + pt / 2, d / 2 - pt / 2), h, pt, rng.random() < 0.5)
    n = max(2, int(round(h / U(rng, 0.35, 0.45))))
    st = U(rng, 0.015, 0.03)
    for i in range(n + 1):
        z = 0.08 + (h - 0.08 - st) * i / n
        parts.append(box_from(f"shelf_{i + 1}", (-w / 2, -d / 2, z), (w / 2, d / 2, z + st)))
    return ObjectModel("shelving_unit", "rack", parts, top_z=h)


# --- kitchens ---------------------------------------------------------------------------

def _b_counter_top(rng: Rng, **kw):
    """A base unit under its piece of worktop (ProcTHOR's CounterTop): doors or drawers
    over a toe kick, 60 cm deep, 86-92 cm high (the dishwasher's look-alike)."""
    w = kw.get("width") or rng.choice((0.4, 0.45, 0.6, 0.6, 0.8, 0.9))
    design = kw.get("design") or pick(rng, {"doors": 2, "drawers": 1})
    d, h = U(rng, 0.58, 0.64), U(rng, 0.86, 0.92)
    top_t = U(rng, 0.03, 0.04)
    kick = U(rng, 0.08, 0.12)
    body_h = h - top_t - kick
    parts = [box_from("plinth", (-w / 2 + 0.005, -d / 2 + 0.05, 0), (w / 2 - 0.005, d / 2, kick)),
             box_from("body", (-w / 2, -d / 2 + 0.02, kick), (w / 2, d / 2, h - top_t)),
             box_from("top", (-w / 2, -d / 2 - 0.02, h - top_t), (w / 2, d / 2, h))]
    if design == "doors":
        n = 1 if w < 0.6 else 2
        dw = w / n
        for i in range(n):
            x0 = -w / 2 + i * dw
            parts.append(box_from(f"door_{i + 1}", (x0 + 0.003, -d / 2, kick + 0.005), (x0 + dw - 0.003, -d / 2 + 0.02, h - top_t - 0.005)))
            hx = x0 + dw - 0.04 if i % 2 == 0 or n == 1 else x0 + 0.04
            parts.append(box(f"handle_{i + 1}", (0.012, 0.025, 0.14), (hx, -d / 2 - 0.012, h - top_t - 0.12)))
    else:
        rows = rng.choice((3, 4))
        dh = body_h / rows
        for r in range(rows):
            z0 = kick + r * dh
            parts.append(box_from(f"drawer_{r + 1}", (-w / 2 + 0.003, -d / 2, z0 + 0.003), (w / 2 - 0.003, -d / 2 + 0.02, z0 + dh - 0.003)))
            parts.append(box(f"pull_{r + 1}", (min(0.3, w * 0.5), 0.02, 0.012), (0, -d / 2 - 0.01, z0 + dh * 0.75)))
    return ObjectModel("counter_top", design, parts, top_z=h)


def _b_dishwasher(rng: Rng, **_):
    """A built-in dishwasher under its piece of worktop: the counter's footprint and
    height, one full-height door with a bar handle and a control strip."""
    w, d, h = rng.choice((0.45, 0.6, 0.6)), U(rng, 0.58, 0.64), U(rng, 0.86, 0.92)
    top_t, kick = U(rng, 0.03, 0.04), U(rng, 0.08, 0.12)
    parts = [box_from("plinth", (-w / 2 + 0.005, -d / 2 + 0.05, 0), (w / 2 - 0.005, d / 2, kick)),
             box_from("body", (-w / 2, -d / 2 + 0.02, kick), (w / 2, d / 2, h - top_t)),
             box_from("top", (-w / 2, -d / 2 - 0.02, h - top_t), (w / 2, d / 2, h)),
             box_from("door_1", (-w / 2 + 0.003, -d / 2, kick + 0.005), (w / 2 - 0.003, -d / 2 + 0.02, h - top_t - 0.1)),
             box_from("panel", (-w / 2 + 0.003, -d / 2, h - top_t - 0.095), (w / 2 - 0.003, -d / 2 + 0.02, h - top_t - 0.005)),
             box("handle_1", (w * U(rng, 0.5, 0.8), 0.03, 0.02), (0, -d / 2 - 0.015, h - top_t - 0.13))]
    return ObjectModel("dishwasher", "built_in", parts, top_z=h)


def _b_stove(rng: Rng, **_):
    """A free-standing range: oven body with door, window and bar handle, a cooktop with
    four to six burners, knobs on the front or on a backguard."""
    w = rng.choice((0.5, 0.6, 0.6, 0.76, 0.9))
    d, h = U(rng, 0.6, 0.66), U(rng, 0.88, 0.93)
    top_t = U(rng, 0.02, 0.035)
    parts = [box_from("body", (-w / 2, -d / 2 + 0.02, 0.03), (w / 2, d / 2, h - top_t)),
             box_from("plinth", (-w / 2 + 0.01, -d / 2 + 0.04, 0), (w / 2 - 0.01, d / 2 - 0.02, 0.03)),
             box_from("cooktop", (-w / 2, -d / 2, h - top_t), (w / 2, d / 2, h)),
             box_from("door_1", (-w / 2 + 0.01, -d / 2, 0.1), (w / 2 - 0.01, -d / 2 + 0.02, h - 0.2)),
             box_from("window", (-w / 2 + 0.08, -d / 2 - 0.004, 0.25), (w / 2 - 0.08, -d / 2, h - 0.32)),
             box("handle_1", (w * 0.75, 0.03, 0.022), (0, -d / 2 - 0.02, h - 0.24))]
    n_burn = 6 if w >= 0.76 and rng.random() < 0.6 else 4
    cols = n_burn // 2
    for i in range(n_burn):
        c, r = divmod(i, 2)
        x = (c - (cols - 1) / 2) * (w / cols)
        y = (r - 0.5) * d * 0.45
        parts.append(cyl(f"burner_{i + 1}", U(rng, 0.045, 0.1), 0.012, (x, y, h + 0.006), sections=12))
    backguard = rng.random() < 0.5
    if backguard:
        parts.append(box_from("backguard", (-w / 2, d / 2 - 0.06, h), (w / 2, d / 2, h + U(rng, 0.08, 0.15))))
    for i in range(n_burn):
        x = (i - (n_burn - 1) / 2) * (w * 0.8 / n_burn)
        if backguard:
            parts.append(cyl(f"knob_{i + 1}", 0.018, 0.02, (x, d / 2 - 0.07, h + 0.05), tilt_x_deg=90, sections=8))
        else:
            parts.append(cyl(f"knob_{i + 1}", 0.018, 0.02, (x, -d / 2 - 0.01, h - 0.1), tilt_x_deg=90, sections=8))
    return ObjectModel("stove", "range", parts, top_z=h)


def _b_range_hood(rng: Rng, **kw):
    """Wall-mounted (origin at its bottom, back at +y): a canopy with a chimney, or a
    slim under-cabinet hood (the wall cabinet's look-alike)."""
    w = kw.get("width") or U(rng, 0.6, 0.9)
    d = U(rng, 0.45, 0.52)
    if rng.random() < 0.6:
        ch = U(rng, 0.4, 0.7)
        cw = U(rng, 0.25, 0.32)
        parts = [box_from("canopy", (-w / 2, -d / 2, 0), (w / 2, d / 2, U(rng, 0.06, 0.1))),
                 frustum("funnel", w * 0.42, cw * 0.6, 0.2, (0, 0.02, 0.18), sections=4),
                 box_from("chimney", (-cw / 2, d / 2 - 0.25, 0.25), (cw / 2, d / 2, 0.25 + ch))]
        design = "chimney"
    else:
        parts = [box_from("body", (-w / 2, -d / 2 + 0.15, 0), (w / 2, d / 2, U(rng, 0.3, 0.45))),
                 box_from("visor", (-w / 2, -d / 2, 0), (w / 2, -d / 2 + 0.15, 0.04))]
        design = "slim"
    parts.append(box_from("filter", (-w / 2 + 0.03, -d / 2 + 0.03, -0.005), (w / 2 - 0.03, d / 2 - 0.03, 0.0)))
    return ObjectModel("range_hood", design, parts)


def _b_wall_cabinet(rng: Rng, **kw):
    """A wall unit over the counters (origin at its bottom, back at +y)."""
    w = kw.get("width") or rng.choice((0.4, 0.6, 0.8))
    return case("wall_cabinet", rng, "doors", w, U(rng, 0.3, 0.36), U(rng, 0.55, 0.78))


def _b_microwave(rng: Rng, **_):
    w, d, h = U(rng, 0.44, 0.55), U(rng, 0.33, 0.42), U(rng, 0.25, 0.32)
    pw = w * U(rng, 0.22, 0.28)
    parts = [box_from("body", (-w / 2, -d / 2 + 0.02, 0.01), (w / 2, d / 2, h)),
             box_from("door_1", (-w / 2, -d / 2, 0.015), (w / 2 - pw, -d / 2 + 0.02, h - 0.005)),
             box_from("window", (-w / 2 + 0.04, -d / 2 - 0.003, 0.05), (w / 2 - pw - 0.06, -d / 2, h - 0.05)),
             box_from("panel", (w / 2 - pw, -d / 2, 0.015), (w / 2, -d / 2 + 0.02, h - 0.005)),
             box("handle_1", (0.02, 0.025, h * 0.6), (w / 2 - pw - 0.03, -d / 2 - 0.012, h / 2))]
    parts += leg_set("foot", (-w / 2 + 0.04, w / 2 - 0.04), (-d / 2 + 0.05, d / 2 - 0.05), 0.01, 0.02, True)
    return ObjectModel("microwave", "countertop", parts, top_z=h)


def _b_fridge(rng: Rng, **_):
    """A fridge-freezer: freezer at the top or the bottom, or side by side when wide."""
    w, d, h = U(rng, 0.6, 0.92), U(rng, 0.62, 0.75), U(rng, 1.7, 1.95)
    design = pick(rng, {"top_freezer": 1, "bottom_freezer": 1.5, "side_by_side": 0.8 if w > 0.8 else 0.0})
    parts = [box_from("body", (-w / 2, -d / 2 + 0.05, 0.06), (w / 2, d / 2, h)),
             box_from("grille", (-w / 2 + 0.02, -d / 2 + 0.06, 0), (w / 2 - 0.02, d / 2 - 0.02, 0.06))]
    if design == "side_by_side":
        doors = [(-w / 2, 0.0, 0.06, h), (0.0, w / 2, 0.06, h)]
    else:
        split = 0.06 + (h - 0.06) * (U(rng, 0.3, 0.4) if design == "bottom_freezer" else U(rng, 0.68, 0.75))
        doors = [(-w / 2, w / 2, 0.06, split), (-w / 2, w / 2, split, h)]
    hx = w / 2 - 0.06 if rng.random() < 0.5 else -w / 2 + 0.06
    for i, (x0, x1, z0, z1) in enumerate(doors):
        parts.append(box_from(f"door_{i + 1}", (x0 + 0.004, -d / 2, z0 + 0.004), (x1 - 0.004, -d / 2 + 0.05, z1 - 0.004)))
        x = (x1 - 0.05 if i == 0 else x0 + 0.05) if design == "side_by_side" else hx
        ln = min(0.5, (z1 - z0) * 0.6)
        zc = z1 - ln / 2 - 0.08 if z0 < 0.5 and design != "side_by_side" else (z0 + z1) / 2
        parts.append(box(f"handle_{i + 1}", (0.025, 0.035, ln), (x, -d / 2 - 0.02, zc)))
    return ObjectModel("fridge", design, parts, top_z=h)


def _b_sink(rng: Rng, *, basin: str = "kitchen", max_width: float = 1.0, **_):
    """A sink set into (or on) the top it stands on, with its tap; origin on that top, the
    bowl below it (drop-in) or above it (a bathroom's vessel basin)."""
    if basin == "kitchen":
        design = "double" if max_width >= 0.8 and rng.random() < 0.35 else "single"
        w = min(U(rng, 0.5, 0.62) if design == "single" else U(rng, 0.76, 0.86), max_width - 0.06)
        d = U(rng, 0.45, 0.52)
        depth = U(rng, 0.16, 0.22)
    else:
        design = pick(rng, {"drop_in": 1.5, "vessel": 1})
        w = min(U(rng, 0.42, 0.6), max_width)
        d = U(rng, 0.34, 0.42)
        depth = U(rng, 0.12, 0.17)
    parts: list[Part] = []
    if design == "vessel":
        r = min(w, d * 1.6) / 2 * 0.8
        parts.append(ellipsoid("bowl", (r, r * 0.8, depth * 0.6), (0, -0.03, depth * 0.45)))
        parts.append(cyl("drain", 0.025, 0.01, (0, -0.03, 0.005), sections=10))
    else:
        parts.append(box_from("rim", (-w / 2, -d / 2, 0), (w / 2, d / 2, 0.012)))
        bowls = 2 if design == "double" else 1
        bw = (w - 0.06 - 0.03 * (bowls - 1)) / bowls
        for i in range(bowls):
            x0 = -w / 2 + 0.03 + i * (bw + 0.03)
            parts.append(box_from(f"bowl_{i + 1}", (x0, -d / 2 + 0.04, -depth), (x0 + bw, d / 2 - 0.08, 0.0)))
    tap_h = U(rng, 0.18, 0.32) if basin == "kitchen" or design == "vessel" else U(rng, 0.1, 0.18)
    ty = d / 2 - 0.04
    reach = U(rng, 0.12, 0.2)
    parts += [cyl("tap_base", 0.025, 0.02, (0, ty, 0.01), sections=10),
              cyl("tap_column", 0.014, tap_h, (0, ty, 0.02 + tap_h / 2), sections=8),
              box("tap_spout", (0.022, reach, 0.022), (0, ty - reach / 2, 0.02 + tap_h)),
              box("tap_lever", (0.014, 0.06, 0.012), (0.03, ty + 0.01, 0.02 + tap_h * 0.7), tilt_x_deg=20)]
    return ObjectModel("sink", design, parts)


def _b_stool(rng: Rng, **_):
    """A counter stool: four legs with foot rails, or a pedestal; now and then a low back
    (the chair's look-alike)."""
    sh = U(rng, 0.6, 0.7)
    r = U(rng, 0.16, 0.2)
    seat_t = U(rng, 0.03, 0.05)
    if rng.random() < 0.5:
        parts = [cyl("foot", r * U(rng, 1.0, 1.2), 0.03, (0, 0, 0.015), sections=14),
                 cyl("column", 0.03, sh - seat_t - 0.03, (0, 0, 0.03 + (sh - seat_t - 0.03) / 2), sections=8),
                 cyl("footrest", r * 0.9, 0.015, (0, 0, sh * 0.4), sections=14)]
        design = "pedestal"
    else:
        lt = U(rng, 0.025, 0.035)
        k = r * 0.75
        parts = leg_set("leg", (-k, k), (-k, k), sh - seat_t, lt, rng.random() < 0.5)
        parts += [box("footrest_f", (2 * k, lt, lt), (0, -k, sh * 0.35)), box("footrest_b", (2 * k, lt, lt), (0, k, sh * 0.35))]
        design = "four_leg"
    parts.append(cyl("seat", r, seat_t, (0, 0, sh - seat_t / 2), sections=16))
    if rng.random() < 0.35:
        parts.append(box("back", (r * 1.6, 0.03, U(rng, 0.15, 0.25)), (0, r * 0.9, sh + 0.14), tilt_x_deg=-8))
    return ObjectModel("stool", design, parts, top_z=sh)


# --- offices ----------------------------------------------------------------------------

def _b_filing_cabinet(rng: Rng, **_):
    """Two to four deep file drawers (the cabinet's and the printer's look-alike)."""
    rows = rng.choice((2, 3, 4))
    h = {2: U(rng, 0.68, 0.74), 3: U(rng, 0.98, 1.05), 4: U(rng, 1.28, 1.36)}[rows]
    return case("filing_cabinet", rng, "drawers", U(rng, 0.38, 0.5), U(rng, 0.5, 0.65), h, rows=rows)


def _b_printer(rng: Rng, **_):
    """A floor-standing office printer: paper drawers in a base, the print engine, an
    output tray, a scanner lid and a tilted control panel."""
    w, d = U(rng, 0.5, 0.65), U(rng, 0.5, 0.65)
    base_h = U(rng, 0.3, 0.55)
    h = base_h + U(rng, 0.45, 0.6)
    parts = [box_from("base", (-w / 2, -d / 2 + 0.02, 0.04), (w / 2, d / 2, base_h))]
    parts += leg_set("caster", (-w / 2 + 0.04, w / 2 - 0.04), (-d / 2 + 0.06, d / 2 - 0.04), 0.04, 0.04, True)
    n = rng.choice((1, 2, 3))
    dh = (base_h - 0.05) / n
    for i in range(n):
        parts.append(box_from(f"drawer_{i + 1}", (-w / 2 + 0.01, -d / 2, 0.05 + i * dh + 0.004), (w / 2 - 0.01, -d / 2 + 0.02, 0.05 + (i + 1) * dh - 0.004)))
    parts += [box_from("engine", (-w / 2, -d / 2 + 0.02, base_h), (w / 2, d / 2, h - 0.08)),
              box_from("tray", (-w * 0.3, -d / 2 + 0.05, h - 0.2), (w * 0.3, d / 2 - 0.1, h - 0.17)),
              box_from("lid", (-w / 2, -d / 2 + 0.02, h - 0.08), (w / 2, d / 2, h)),
              box("panel", (w * 0.4, 0.12, 0.03), (w * 0.2, -d / 2 - 0.04, h - 0.06), tilt_x_deg=25)]
    return ObjectModel("printer", "floor", parts, top_z=h)


# --- bathrooms --------------------------------------------------------------------------

def _b_vanity(rng: Rng, **_):
    """The sink's base unit (the cabinet's look-alike: the same case designs, counter
    height)."""
    design = pick(rng, {"doors": 2, "drawers": 1, "legged": 0.5})
    return case("vanity", rng, design, U(rng, 0.6, 1.3), U(rng, 0.45, 0.55), U(rng, 0.8, 0.88))


def _b_mirror(rng: Rng, **kw):
    """Wall-mounted (origin at its bottom, back at +y): framed, round or a bare glass."""
    w = min(kw.get("width") or U(rng, 0.5, 1.0), 1.2)
    h = U(rng, 0.6, 0.95)
    design = pick(rng, {"framed": 1, "round": 0.6, "bare": 0.8})
    if design == "round":
        r = min(w, h) / 2
        parts = [cyl("glass", r * 0.92, 0.006, (0, 0.01, r), tilt_x_deg=90, sections=24),
                 cyl("rim", r, 0.02, (0, 0.015, r), tilt_x_deg=90, sections=24)]
    elif design == "framed":
        f = U(rng, 0.02, 0.05)
        parts = [box_from("glass", (-w / 2 + f, 0.008, f), (w / 2 - f, 0.014, h - f)),
                 box_from("frame_top", (-w / 2, 0, h - f), (w / 2, 0.025, h)),
                 box_from("frame_bottom", (-w / 2, 0, 0), (w / 2, 0.025, f)),
                 box_from("frame_l", (-w / 2, 0, f), (-w / 2 + f, 0.025, h - f)),
                 box_from("frame_r", (w / 2 - f, 0, f), (w / 2, 0.025, h - f))]
    else:
        parts = [box_from("glass", (-w / 2, 0.0, 0), (w / 2, 0.006, h)),
                 box_from("backing", (-w / 2 + 0.03, 0.006, 0.03), (w / 2 - 0.03, 0.02, h - 0.03))]
    return ObjectModel("mirror", design, parts)


def _b_bathtub(rng: Rng, **_):
    """A bathtub as its walls round a hollow basin: built in behind an apron, or
    free-standing on four feet; the tap at one end."""
    w, d = U(rng, 1.5, 1.8), U(rng, 0.7, 0.8)
    design = pick(rng, {"built_in": 2, "freestanding": 1})
    z0 = U(rng, 0.08, 0.14) if design == "freestanding" else 0.0
    h = U(rng, 0.5, 0.6)
    t = U(rng, 0.05, 0.09)
    parts = [box_from("bottom", (-w / 2 + t, -d / 2 + t, z0), (w / 2 - t, d / 2 - t, z0 + 0.05)),
             box_from("wall_front", (-w / 2, -d / 2, z0), (w / 2, -d / 2 + t, h)),
             box_from("wall_back", (-w / 2, d / 2 - t, z0), (w / 2, d / 2, h)),
             box_from("wall_l", (-w / 2, -d / 2 + t, z0), (-w / 2 + t, d / 2 - t, h)),
             box_from("wall_r", (w / 2 - t, -d / 2 + t, z0), (w / 2, d / 2 - t, h))]
    if design == "freestanding":
        parts += [ellipsoid(f"foot_{i + 1}", (0.04, 0.04, z0 / 2), (x, y, z0 / 2))
                  for i, (x, y) in enumerate((x, y) for x in (-w / 2 + 0.15, w / 2 - 0.15) for y in (-d / 2 + 0.12, d / 2 - 0.12))]
    else:
        parts.append(box_from("apron", (-w / 2, -d / 2 - 0.02, 0), (w / 2, -d / 2, h)))
    end = rng.choice((-1, 1))
    parts += [cyl("tap_column", 0.016, 0.12, (end * (w / 2 - t / 2), d / 2 - t / 2 - 0.05, h + 0.06), sections=8),
              box("tap_spout", (0.14, 0.025, 0.025), (end * (w / 2 - t / 2 - 0.07), d / 2 - t / 2 - 0.05, h + 0.12)),
              cyl("drain", 0.03, 0.006, (end * (w / 2 - t - 0.12), 0, z0 + 0.053), sections=10)]
    return ObjectModel("bathtub", design, parts, top_z=h)


def _b_shower(rng: Rng, **_):
    """A corner shower: a tray, glass panels at the front and one side, a door handle,
    the shower head on its arm and the mixer on the back wall."""
    w, d = U(rng, 0.8, 1.0), U(rng, 0.8, 1.0)
    th = U(rng, 0.04, 0.12)
    gh = U(rng, 1.85, 2.0)
    side = rng.choice((-1, 1))
    parts = [box_from("tray", (-w / 2, -d / 2, 0), (w / 2, d / 2, th)),
             box_from("glass_front", (-w / 2, -d / 2, th), (w / 2, -d / 2 + 0.008, th + gh)),
             box_from("glass_side", (side * w / 2 - (0.008 if side > 0 else 0.0), -d / 2 + 0.008, th),
                      (side * w / 2 + (0.0 if side > 0 else 0.008), d / 2, th + gh)),
             box("handle", (0.02, 0.04, 0.3), (-side * w * 0.2, -d / 2 - 0.02, th + 1.0)),
             cyl("head", U(rng, 0.08, 0.13), 0.015, (0, d / 2 - 0.3, th + gh - 0.05), sections=14),
             box("arm", (0.02, 0.3, 0.02), (0, d / 2 - 0.15, th + gh - 0.03)),
             box("mixer", (0.16, 0.05, 0.08), (0, d / 2 - 0.025, th + 1.05))]
    return ObjectModel("shower", "corner", parts, top_z=th)


def _b_shower_curtain(rng: Rng, *, width: float, **_):
    """Hung along a bathtub's front (origin on the rim, back at +y): a rod over the tub's
    length and the curtain drawn to one end in folds."""
    h = U(rng, 1.5, 1.7)
    parts = [cyl("rod", 0.012, width, (0, 0.01, h), tilt_x_deg=90, yaw_deg=90, sections=8)]
    drawn = width * U(rng, 0.25, 0.6)
    folds = rng.choice((3, 4, 5))
    fw = drawn / folds
    x0 = -width / 2 if rng.random() < 0.5 else width / 2 - drawn
    for f in range(folds):
        y = 0.01 + (0.025 if f % 2 else -0.01)
        parts.append(box_from(f"panel_{f + 1}", (x0 + f * fw, y - 0.005, U(rng, -0.3, -0.1)), (x0 + (f + 1) * fw, y + 0.005, h - 0.02)))
    return ObjectModel("shower_curtain", "drawn", parts)


def _b_toilet(rng: Rng, **_):
    """A close-coupled toilet (pedestal, bowl, seat and lid, cistern with its button) or
    a wall-hung one (bowl off the floor, the cistern in the wall behind a flush plate)."""
    w, dp = U(rng, 0.35, 0.4), U(rng, 0.62, 0.72)
    seat_h = U(rng, 0.39, 0.43)
    design = pick(rng, {"close_coupled": 2, "wall_hung": 1})
    by = -dp / 2 + dp * 0.42
    parts = [ellipsoid("bowl", (w / 2, dp * 0.32, 0.12), (0, by, seat_h - 0.1)),
             ellipsoid("seat", (w / 2 + 0.01, dp * 0.33, 0.02), (0, by, seat_h)),
             box("lid", (w * 0.9, 0.04, 0.4), (0, dp / 2 - 0.18, seat_h + 0.2), tilt_x_deg=-10)]
    if design == "close_coupled":
        th = U(rng, 0.32, 0.42)
        parts += [frustum("pedestal", w * 0.3, w * 0.4, seat_h - 0.12, (0, by + 0.05, (seat_h - 0.12) / 2), sections=12),
                  box_from("cistern", (-w / 2 - 0.02, dp / 2 - 0.18, seat_h - 0.05), (w / 2 + 0.02, dp / 2, seat_h - 0.05 + th)),
                  cyl("button", 0.025, 0.015, (0, dp / 2 - 0.09, seat_h - 0.05 + th + 0.0075), sections=10)]
    else:
        parts += [box_from("bracket", (-w * 0.3, by, seat_h - 0.25), (w * 0.3, dp / 2, seat_h - 0.05)),
                  box_from("flush_plate", (-0.12, dp / 2 - 0.01, seat_h + 0.55), (0.12, dp / 2, seat_h + 0.71))]
    return ObjectModel("toilet", design, parts, top_z=seat_h)


def _b_toilet_paper_hanger(rng: Rng, **_):
    """Wall-mounted (origin at its bottom, back at +y): a plate, the arm and a roll."""
    rr = U(rng, 0.05, 0.06)
    parts = [box_from("plate", (-0.03, -0.012, 0), (0.03, 0.0, 0.06)),
             cyl("arm", 0.008, 0.14, (0, -0.012 - rr, 0.03 + rr * 0.3), tilt_x_deg=90, yaw_deg=90, sections=8),
             cyl("roll", rr, U(rng, 0.095, 0.11), (0.07, -0.012 - rr, 0.03 + rr * 0.3), tilt_x_deg=90, yaw_deg=90, sections=14)]
    return ObjectModel("toilet_paper_hanger", "arm", parts)


def _b_towel_holder(rng: Rng, **_):
    """Wall-mounted (origin at its bottom, back at +y): a bar on two posts, or two bars,
    mostly with a towel over it."""
    w = U(rng, 0.4, 0.7)
    bars = 2 if rng.random() < 0.3 else 1
    zt = U(rng, 0.35, 0.6)
    parts: list[Part] = []
    for b in range(bars):
        y, z = -0.06 - 0.08 * b, zt - 0.04 * b
        parts.append(cyl(f"bar_{b + 1}", 0.01, w, (0, y, z), tilt_x_deg=90, yaw_deg=90, sections=8))
    for i, x in enumerate((-w / 2, w / 2)):
        parts.append(box_from(f"post_{i + 1}", (x - 0.012, -0.06 - 0.08 * (bars - 1) - 0.01, zt - 0.03 - 0.04 * (bars - 1)),
                              (x + 0.012, 0.0, zt + 0.015)))
    if rng.random() < 0.75:
        tw = w * U(rng, 0.6, 0.9)
        drop = min(zt - 0.02, U(rng, 0.3, 0.55))
        y = -0.06
        parts += [box_from("towel_front", (-tw / 2, y - 0.025, zt - drop), (tw / 2, y - 0.012, zt + 0.012)),
                  box_from("towel_back", (-tw / 2, y + 0.012, zt - drop * U(rng, 0.7, 1.0)), (tw / 2, y + 0.025, zt + 0.012))]
    return ObjectModel("towel_holder", "bar", parts)


def _b_laundry_hamper(rng: Rng, **_):
    """A round or square basket with a lid (the trash can's look-alike)."""
    h = U(rng, 0.5, 0.7)
    if rng.random() < 0.5:
        r = U(rng, 0.18, 0.25)
        parts = [frustum("basket", r * 0.9, r, h - 0.04, (0, 0, (h - 0.04) / 2), sections=14),
                 cyl("lid", r * 1.03, 0.04, (0, 0, h - 0.02), sections=14)]
        return ObjectModel("laundry_hamper", "round", parts)
    w, d = U(rng, 0.35, 0.5), U(rng, 0.3, 0.4)
    parts = [box_from("basket", (-w / 2, -d / 2, 0), (w / 2, d / 2, h - 0.04)),
             box_from("lid", (-w / 2 - 0.01, -d / 2 - 0.01, h - 0.04), (w / 2 + 0.01, d / 2 + 0.01, h)),
             box("handle", (0.1, 0.02, 0.02), (0, 0, h + 0.01))]
    return ObjectModel("laundry_hamper", "square", parts)


_BUILDERS: dict[str, Builder] = {
    "nightstand": _b_nightstand, "cabinet": _b_cabinet, "table_lamp": _b_table_lamp,
    "desk_lamp": _b_desk_lamp, "floor_lamp": _b_floor_lamp, "mattress": _b_mattress,
    "pillow": _b_pillow, "blanket": _b_blanket, "closet": _b_closet, "dresser": _b_dresser,
    "trunk": _b_trunk, "desk": _b_desk, "desk_chair": _b_desk_chair, "monitor": _b_monitor,
    "keyboard": _b_keyboard, "sofa": _b_sofa, "armchair": _b_armchair,
    "coffee_table": _b_coffee_table, "tv_stand": _b_tv_stand, "tv": _b_tv, "rug": _b_rug,
    "plant": _b_plant, "curtain": _b_curtain, "picture": _b_picture,
    "teacher_desk": _b_teacher_desk, "teacher_chair": _b_teacher_chair, "podium": _b_podium,
    "student_desk": _b_student_desk, "student_chair": _b_student_chair,
    "whiteboard": _b_whiteboard, "projector_screen": _b_projector_screen,
    "bookshelf": _b_bookshelf, "short_bookshelf": _b_short_bookshelf, "locker": _b_locker,
    "clock": _b_clock, "trash_can": _b_trash_can, "study_desk": _b_study_desk,
    "study_chair": _b_study_chair, "meeting_chair": _b_meeting_chair,
    "meeting_table": _b_meeting_table, "service_desk": _b_service_desk,
    "service_chair": _b_service_chair,
    "side_table": _b_side_table, "dining_table": _b_dining_table, "chair": _b_chair,
    "shelving_unit": _b_shelving_unit, "counter_top": _b_counter_top, "dishwasher": _b_dishwasher,
    "stove": _b_stove, "range_hood": _b_range_hood, "wall_cabinet": _b_wall_cabinet,
    "microwave": _b_microwave, "fridge": _b_fridge, "sink": _b_sink, "stool": _b_stool,
    "filing_cabinet": _b_filing_cabinet, "printer": _b_printer, "vanity": _b_vanity,
    "mirror": _b_mirror, "bathtub": _b_bathtub, "shower": _b_shower,
    "shower_curtain": _b_shower_curtain, "toilet": _b_toilet,
    "toilet_paper_hanger": _b_toilet_paper_hanger, "towel_holder": _b_towel_holder,
    "laundry_hamper": _b_laundry_hamper,
    "bed_frame": lambda rng, *, mattress_w, mattress_l, **_: _bed_frame(rng, mattress_w, mattress_l),
}
