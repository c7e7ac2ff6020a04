"""The `realistic` variant: what a real DCC export of the same room looks like (GitHub
issue "Real scenes", item 6). The annotated twin keeps the project's convention (labeled
object prims over unlabeled meshes, groups as in the guide); the raw twin comes from the
same raw mechanism as the other variants (`variants.raw_twin`).

What it models, and the choices it makes:
- Parts by material, not by the part model: each object is one mesh per material (a
  chair's legs and frame one `wood_oak` mesh, its seat another; a lamp's shade one mesh,
  base and stem another), so most objects have 1-4 meshes. `_roles` is the material
  assignment per object family. 40 % of the case goods (and the sofas' cushions) are
  rigged assets: every drawer, door, pull and cushion a mesh of its own.
- Objects of many meshes: a keyboard is its case plus one mesh per key (40-110 keys on
  a grid on top of the case; in the study corner a full-size board with printed legends
  as meshes of their own, 150-200 key meshes); a bookshelf (also a short bookshelf) holds
  every book as its own mesh (10-60 per bookshelf, standing in rows on the shelves, some
  leaning, some lying); curtains have one mesh per ring on the rod; half of the plants
  have one mesh per leaf; 60 % of the slatted bed frames one mesh per slat; an office
  chair's casters are a mesh.
- Bedding: the pillows and the blanket of a bed are one mesh, labeled `blanket` (the
  guide has no label for bedding as a whole, and `blanket` is the larger part of it); a
  bed without a blanket in the scene gets one, so every realistic bed is bed_frame +
  mattress + blanket and there are no `pillow` objects.
- Clutter outside the vocabulary: 3-12 objects per room (vases, clocks, stacks of
  books, speakers, wall mirrors, chandeliers and pendant lights, boxes, bottles, bowls,
  laptops, globes, candles, mugs; standing photo frames only where `picture` is not in the
  scene type's vocabulary, clocks only where `clock` is not, waste bins only where
  `trash_can` is not, wall mirrors only where `mirror` is not; soap bottles, towels, pots,
  kettles and cutting boards only in the rooms of CLUTTER_ROOMS), 1-3 meshes each, on furniture tops, on the floor, on walls or
  hanging from the ceiling. Each is a direct child of the room root labeled `unknown`,
  with `scenegen:kind` holding what it is. Some are shaped to be confused with vocabulary
  objects (a floor vase with branches vs a plant, a floor speaker or a storage box vs a
  nightstand, a pendant shade vs a lamp shade, a laptop vs a keyboard).
- Architecture: a `structure` group below the root with a `floor` slab, the walls cut
  around one door and one or two windows (one `wall` object per piece: left of, right
  of, above and below each opening; some rooms add a skirting board as a second mesh of
  the pieces that reach the floor), a `ceiling`, a `door` (leaf, jambs, handle: meshes by
  material) and each `window` (frame and glass, one mesh). Windows go behind the curtains
  when there are any; the door and the other windows where no furniture stands in front.
  Walls stand outside the room bounds, so the furniture is inside the walls.
- Author scale jitter: every object is built scaled by a factor in [0.85, 1.25] about
  its base before the layouts place it (`rooms.generate(jitter=True)`), so rooms stay
  collision-free; the factor is the object prim's `scenegen:scale`. Rugs, curtains,
  pictures, clocks and boards (fitted to the room) keep factor 1; a bed's mattress and
  bedding share its frame's factor.
- Duplicate back-faces: about 15 % of meshes carry every triangle twice, the second with
  reversed winding (half of them over the same points, half over duplicated points).
- Floating or sunk objects: about 20 % of the floor-standing objects (vocabulary and
  clutter) are offset vertically by 0.5-2.5 cm up or down; whatever stands on them moves
  with them.
- Names: meshes are named as exporters name them (`Mesh_012`, `polySurface34`,
  `Box017`, `wood_oak_003`), two naming styles per scene; each mesh has the constant
  `displayColor` of its material and a `scenegen:material` attribute.

Deterministic from the scene seed: the realistic pass draws from
`random.Random("scenegen/1:variant:realistic:<seed tag>[:<attempt>]")`, the jitter from its
own stream (objects.ScaleJitter). When a room's mesh count misses LEAF_TARGETS the pass is
drawn again (next attempt) with more or less detail; LEAF_LIMITS is what is guaranteed.
"""

from __future__ import annotations

import colorsys
import hashlib
import math
import random
from dataclasses import dataclass
from typing import Callable

import numpy as np

from . import layouts as L
from . import parts as P
from .layouts import Node, group, obj, rotated_bounds
from .objects import ObjectModel, U, build, scale_jitter
from .parts import Part, box, box_from, cyl, ellipsoid, frustum
from .rooms import WALL_ROT, Room, Scene, _misc, _order, _room_size
from .variants import Prim, Stage, _Namer
from .vocabulary import vocabulary

VARIANT = "realistic"
ARCHITECTURE = ("floor", "wall", "ceiling", "door", "window")
UNKNOWN = "unknown"
STRUCTURE = "structure"
KIND_ATTR = "scenegen:kind"
SCALE_ATTR = "scenegen:scale"
MATERIAL_ATTR = "scenegen:material"

BACKFACE_P = 0.15
RIGGED_P = 0.4
SLATS_P = 0.6
FLOAT_P = 0.20
FLOAT_RANGE = (0.005, 0.025)
CLUTTER_COUNT = (3, 12)

# Mesh counts of the realistic stages (annotated twin), per room kind: the pass aims at
# LEAF_TARGETS (drawing the detail again, with more or less of it, up to ATTEMPTS times);
# LEAF_LIMITS is what a stage is guaranteed to have (the datasets' `leaf_target`), for the
# rare room too bare to reach the aim (a bedroom of a bed, two nightstands and a dresser).
LEAF_TARGETS = {"bedroom": (120, 350), "classroom": (150, 700), "library": (300, 1600),
                "study_corner": (600, 750), "living_room": (120, 400), "kitchen": (100, 300),
                "office": (150, 700), "bathroom": (60, 200)}
LEAF_LIMITS = {"bedroom": (90, 350), "classroom": (150, 700), "library": (300, 1600),
               "study_corner": (550, 800), "living_room": (90, 400), "kitchen": (80, 300),
               "office": (120, 700), "bathroom": (45, 200)}
ATTEMPTS = 16

WALL_MOUNTED = frozenset({"picture", "clock", "curtain", "whiteboard", "projector_screen", "mirror", "towel_holder",
                          "toilet_paper_hanger", "range_hood", "wall_cabinet", "shower_curtain"})


# --- materials ----------------------------------------------------------------------------

WOODS = ("wood_oak", "wood_walnut", "wood_pine", "wood_birch", "wood_cherry", "wood_ash")
METALS = ("metal_chrome", "metal_black", "metal_brushed", "metal_brass")
FABRICS = ("fabric_linen", "fabric_grey", "fabric_blue", "fabric_green", "fabric_beige", "velvet_red",
           "leather_brown", "leather_black")
PAINTS = ("paint_white", "paint_grey", "paint_navy", "lacquer_white")
COVERS = tuple(f"book_cover_{i:02d}" for i in range(1, 11))

MATERIAL_RGB: dict[str, tuple[float, float, float]] = {
    "wood_oak": (0.72, 0.55, 0.36), "wood_walnut": (0.42, 0.28, 0.18), "wood_pine": (0.86, 0.71, 0.49),
    "wood_birch": (0.88, 0.79, 0.63), "wood_cherry": (0.6, 0.31, 0.2), "wood_ash": (0.8, 0.73, 0.6),
    "wood_black": (0.16, 0.14, 0.13), "wood_door": (0.66, 0.5, 0.34), "wood_floor_oak": (0.7, 0.54, 0.38),
    "wood_floor_dark": (0.38, 0.27, 0.19), "metal_chrome": (0.8, 0.81, 0.83), "metal_black": (0.12, 0.12, 0.13),
    "metal_brushed": (0.62, 0.63, 0.65), "metal_brass": (0.78, 0.62, 0.3), "aluminium": (0.75, 0.76, 0.78),
    "metal_painted_grey": (0.52, 0.55, 0.58), "metal_painted_blue": (0.26, 0.4, 0.6),
    "metal_painted_green": (0.33, 0.5, 0.4), "fabric_linen": (0.82, 0.78, 0.7), "fabric_grey": (0.5, 0.5, 0.52),
    "fabric_blue": (0.25, 0.35, 0.55), "fabric_green": (0.35, 0.5, 0.38), "fabric_beige": (0.78, 0.7, 0.58),
    "velvet_red": (0.55, 0.12, 0.15), "leather_brown": (0.4, 0.24, 0.14), "leather_black": (0.1, 0.09, 0.09),
    "fabric_mesh_black": (0.13, 0.13, 0.14), "plastic_black": (0.08, 0.08, 0.08), "plastic_white": (0.92, 0.92, 0.9),
    "plastic_grey": (0.55, 0.56, 0.58), "plastic_keycap_black": (0.1, 0.1, 0.11),
    "plastic_keycap_white": (0.9, 0.9, 0.88), "print_white": (0.97, 0.97, 0.97), "print_black": (0.05, 0.05, 0.05),
    "paint_white": (0.93, 0.93, 0.91), "paint_grey": (0.6, 0.61, 0.62), "paint_navy": (0.16, 0.2, 0.34),
    "lacquer_white": (0.96, 0.95, 0.93), "paint_wall_white": (0.94, 0.93, 0.9), "paint_wall_beige": (0.87, 0.81, 0.7),
    "paint_wall_grey": (0.78, 0.79, 0.8), "paint_wall_green": (0.72, 0.8, 0.72), "plaster_ceiling": (0.97, 0.97, 0.96),
    "glass_clear": (0.8, 0.9, 0.92), "glass_frosted": (0.92, 0.93, 0.94), "glass_screen": (0.05, 0.06, 0.08),
    "mirror": (0.85, 0.88, 0.9), "ceramic_white": (0.95, 0.95, 0.93), "ceramic_blue": (0.3, 0.45, 0.7),
    "ceramic_green": (0.4, 0.6, 0.5), "terracotta": (0.72, 0.4, 0.27), "soil_dark": (0.25, 0.18, 0.12),
    "bark": (0.4, 0.3, 0.2), "foliage_green": (0.25, 0.55, 0.25), "foliage_dark": (0.15, 0.38, 0.18),
    "fabric_mattress": (0.93, 0.92, 0.88), "fabric_bedding_white": (0.96, 0.96, 0.95),
    "fabric_bedding_blue": (0.55, 0.65, 0.8), "fabric_bedding_grey": (0.66, 0.66, 0.68),
    "fabric_bedding_rose": (0.85, 0.65, 0.66), "fabric_curtain_cream": (0.9, 0.86, 0.75),
    "fabric_curtain_blue": (0.3, 0.4, 0.6), "fabric_curtain_grey": (0.55, 0.55, 0.57),
    "wool_rug_red": (0.6, 0.2, 0.18), "wool_rug_grey": (0.5, 0.5, 0.5), "wool_rug_blue": (0.22, 0.3, 0.5),
    "wool_rug_beige": (0.8, 0.72, 0.6), "wool_fringe": (0.9, 0.87, 0.8), "canvas_print": (0.55, 0.5, 0.62),
    "paper_white": (0.98, 0.98, 0.96), "melamine_white": (0.99, 0.99, 0.99), "fabric_screen_white": (0.97, 0.97, 0.97),
    "stone_marble": (0.9, 0.89, 0.87), "laminate_white": (0.93, 0.93, 0.92), "laminate_grey": (0.62, 0.62, 0.6),
    "hardboard_white": (0.9, 0.9, 0.88), "carpet_grey": (0.45, 0.46, 0.48), "carpet_beige": (0.72, 0.66, 0.56),
    "tile_grey": (0.68, 0.68, 0.66), "vinyl_beige": (0.8, 0.75, 0.65), "window_frame_white": (0.95, 0.95, 0.95),
    "window_frame_alu": (0.7, 0.71, 0.73), "window_frame_wood": (0.6, 0.45, 0.3), "gold_leaf": (0.83, 0.68, 0.3),
    "fabric_shade_white": (0.97, 0.95, 0.9), "fabric_shade_beige": (0.88, 0.8, 0.66),
    "fabric_shade_grey": (0.6, 0.6, 0.6), "fabric_grille_black": (0.1, 0.1, 0.1), "cardboard": (0.7, 0.55, 0.38),
    "globe_print": (0.3, 0.5, 0.7), "wax_white": (0.96, 0.94, 0.88), "fruit_red": (0.75, 0.15, 0.12),
    "fruit_yellow": (0.9, 0.8, 0.2), "photo_print": (0.5, 0.55, 0.45), "crystal": (0.9, 0.95, 1.0),
    "stone_granite": (0.3, 0.3, 0.32), "enamel_black": (0.07, 0.07, 0.08), "porcelain_white": (0.97, 0.97, 0.96),
    "acrylic_white": (0.95, 0.95, 0.94), "fabric_towel_white": (0.95, 0.95, 0.93), "fabric_towel_blue": (0.45, 0.6, 0.78),
    "fabric_towel_grey": (0.62, 0.63, 0.65), "plastic_shower_white": (0.93, 0.95, 0.96), "paper_roll": (0.98, 0.97, 0.95),
    "wicker": (0.72, 0.6, 0.42), "steel_stainless": (0.74, 0.75, 0.76), "liquid_blue": (0.35, 0.55, 0.85),
}
for _i, _c in enumerate(COVERS):
    MATERIAL_RGB[_c] = colorsys.hsv_to_rgb((_i * 0.137) % 1.0, 0.55, 0.45 + 0.05 * (_i % 5))


def material_color(name: str) -> tuple[float, float, float]:
    if name in MATERIAL_RGB:
        return MATERIAL_RGB[name]
    h = int(hashlib.md5(name.encode()).hexdigest()[:8], 16)
    return colorsys.hsv_to_rgb((h % 360) / 360.0, 0.4, 0.75)


Roles = Callable[[str], "str | None"]

CHAIRS = frozenset({"desk_chair", "student_chair", "teacher_chair", "study_chair", "meeting_chair", "service_chair",
                    "chair", "stool"})
# Kitchen and bathroom units whose fronts are painted or lacquered boards, not wood.
UNIT_FRONTS = ("paint_white", "lacquer_white", "paint_grey", "paint_navy", "laminate_white", "laminate_grey")
WORKTOPS = ("stone_marble", "laminate_white", "laminate_grey", "wood_oak", "stone_granite")
APPLIANCE = ("metal_brushed", "paint_white", "metal_black")
TABLE_DESIGNS = frozenset({"four_leg", "panel", "pedestal", "trestle", "tray", "round", "shelf"})
SHELF_DESIGNS = frozenset({"open_shelf", "shelf_back"})
CASE_DESIGNS = frozenset({"drawers", "doors", "legged", "open", "sliding"})


def _roles(m: ObjectModel, rng: random.Random) -> Roles:
    """The material of each part of an object, by family: a function of the part name
    (None: the part is replaced by separate meshes, e.g. a bookshelf's blocks of books)."""
    ch = rng.choice
    lab, des = m.label, m.design
    if lab in CHAIRS or (lab == "armchair" and des == "frame"):
        if des in ("office", "drafting"):
            base = ch(("metal_chrome", "plastic_black", "metal_black", "aluminium"))
            seat = ch(("fabric_mesh_black", "fabric_grey", "leather_black", "fabric_blue"))
            return lambda n: seat if n in ("seat", "back") else base
        frame = ch(WOODS + ("metal_black", "metal_chrome"))
        seat = frame if rng.random() < 0.4 else ch(("plastic_black", "plastic_white", "fabric_grey", "fabric_blue",
                                                    "leather_brown") + WOODS)
        back = seat if rng.random() < 0.7 else frame
        cushion = ch(FABRICS)

        def chair(n: str) -> str:
            if n == "seat":
                return seat
            if n == "back":
                return back
            return cushion if "cushion" in n else frame
        return chair
    if des in SHELF_DESIGNS:
        carcass = ch(WOODS + ("paint_white", "lacquer_white"))
        back = carcass if rng.random() < 0.5 else "hardboard_white"
        return lambda n: None if n.startswith("books") else (back if n == "back" else carcass)
    if des.startswith("upholstered"):
        legs = ch(WOODS + ("metal_black", "metal_chrome"))
        body = ch(FABRICS)
        cush = body if rng.random() < 0.5 else ch(FABRICS)
        return lambda n: legs if n.startswith("leg") else (cush if n.startswith("cushion") else body)
    if lab == "bed_frame":
        frame = ch(WOODS + ("paint_white",))
        head = frame if rng.random() < 0.6 else ch(FABRICS)
        slats = frame if rng.random() < 0.5 else "wood_pine"
        return lambda n: head if n == "headboard" else (slats if n == "slats" else frame)
    if lab == "mattress":
        return lambda n: "fabric_mattress"
    if lab in ("blanket", "pillow"):
        bedding = ch(("fabric_bedding_white", "fabric_bedding_blue", "fabric_bedding_grey", "fabric_bedding_rose"))
        return lambda n: bedding
    if lab == "service_desk":
        counter = ch(("stone_marble", "laminate_white", "laminate_grey") + WOODS)
        work = ch(("laminate_white", "laminate_grey"))
        body = ch(WOODS + PAINTS)
        return lambda n: counter if n == "counter" else (work if n == "work_top" else body)
    if des in TABLE_DESIGNS and lab not in ("rug",):
        top = ch(WOODS + ("laminate_white", "laminate_grey") + (("glass_clear", "stone_marble") if lab == "coffee_table" else ()))
        support = top if rng.random() < 0.45 and not top.startswith("glass") else ch(METALS[:3] + WOODS + ("paint_white",))
        front = support if rng.random() < 0.6 else ch(("paint_white", "lacquer_white", "wood_walnut"))
        tray = ch(("plastic_grey", "plastic_black", "metal_painted_grey"))

        def table(n: str) -> str:
            if n == "top":
                return top
            if n.startswith("drawer"):
                return front
            return tray if n == "tray" else support
        return table
    if lab in ("counter_top", "dishwasher", "stove", "fridge", "microwave", "range_hood"):
        return _appliance_roles(m, rng)
    if lab in ("sink", "toilet", "bathtub", "shower", "shower_curtain", "towel_holder", "toilet_paper_hanger", "mirror"):
        return _bathroom_roles(m, rng)
    if lab == "shelving_unit":
        posts = ch(METALS[:3] + WOODS)
        shelf = posts if rng.random() < 0.5 else ch(WOODS + ("glass_clear", "paint_white"))
        return lambda n: shelf if n.startswith("shelf") else posts
    if lab == "filing_cabinet":
        body = ch(("metal_painted_grey", "paint_white", "metal_black", "metal_painted_blue"))
        return lambda n: ("metal_chrome" if n.startswith("pull") else body)
    if lab == "printer":
        body = ch(("plastic_white", "plastic_grey", "plastic_black"))
        trim = ch(("plastic_grey", "plastic_black"))
        return lambda n: trim if n in ("tray", "panel") or n.startswith("caster") else body
    if lab == "laundry_hamper":
        basket = ch(("wicker", "plastic_white", "fabric_grey", "fabric_linen"))
        lid = basket if rng.random() < 0.6 else ch(("wood_oak", "plastic_white"))
        return lambda n: basket if n == "basket" else lid
    if lab == "locker":
        body = ch(("metal_painted_grey", "metal_painted_blue", "metal_painted_green"))
        door = body if rng.random() < 0.6 else ch(("metal_painted_grey", "metal_painted_blue", "paint_white"))
        return lambda n: door if n == "door" else ("metal_chrome" if n.startswith(("handle", "vent")) else body)
    if lab == "trunk":
        body = ch(WOODS + ("leather_brown",))
        strap = ch(("leather_brown", "leather_black"))
        return lambda n: strap if n.startswith("strap") else ("metal_brass" if n.startswith("handle") else body)
    if des in CASE_DESIGNS:
        carcass = ch(WOODS + ("paint_white", "lacquer_white", "paint_grey"))
        top = carcass if rng.random() < 0.7 else ch(WOODS + ("stone_marble", "laminate_white"))
        front = carcass if rng.random() < 0.5 else ch(("paint_white", "lacquer_white", "paint_navy", "wood_walnut")
                                                      + (("mirror",) if lab == "closet" else ()))
        hw = ch(("metal_brushed", "metal_chrome", "metal_black", "metal_brass"))
        legs = carcass if rng.random() < 0.6 else ch(("metal_black", "metal_brass"))

        def case(n: str) -> str:
            if n == "top":
                return top
            if n.startswith(("drawer", "door")):
                return front
            if n.startswith(("handle", "pull", "vent")):
                return hw
            if n.startswith("leg"):
                return legs
            return "aluminium" if n in ("top_rail", "bottom_rail") else carcass
        return case
    if lab in ("table_lamp", "desk_lamp", "floor_lamp"):
        shade = ch(("metal_black", "metal_painted_grey", "metal_chrome")) if des == "architect" else \
            ch(("fabric_shade_white", "fabric_shade_beige", "fabric_shade_grey"))
        body = ch(("metal_brass", "metal_chrome", "metal_black", "ceramic_white", "ceramic_blue", "wood_oak"))
        urn = ch(("ceramic_white", "ceramic_blue", "ceramic_green", "glass_clear"))
        stem = body if body.startswith("metal") else ch(METALS)

        def lamp(n: str) -> str:
            if n in ("shade", "head"):
                return shade
            if n == "bulb":
                return "glass_frosted"
            if n == "body":
                return urn
            return stem if n in ("stem", "finial", "lower_arm", "upper_arm") else body
        return lamp
    if lab == "monitor":
        body = ch(("plastic_black", "plastic_black", "plastic_white", "aluminium"))
        return lambda n: "glass_screen" if n == "bezel" else body
    if lab == "keyboard":
        case_m = ch(("plastic_black", "plastic_white", "aluminium", "plastic_grey"))
        return lambda n: None if n == "keys" else case_m
    if lab == "tv":
        panel = ch(("plastic_black", "metal_black"))
        stand = panel if rng.random() < 0.5 else ch(("metal_black", "metal_chrome", "aluminium"))
        return lambda n: "glass_screen" if n == "screen" else (panel if n == "panel" else stand)
    if lab == "rug":
        field_m = ch(("wool_rug_red", "wool_rug_grey", "wool_rug_blue", "wool_rug_beige"))
        edge = field_m if rng.random() < 0.4 else ch(("wool_fringe", "wool_rug_grey", "wool_rug_beige"))
        return lambda n: field_m if n == "field" else edge
    if lab == "plant":
        pot = ch(("terracotta", "ceramic_white", "ceramic_blue", "plastic_black", "ceramic_green"))
        leaves = ch(("foliage_green", "foliage_dark"))
        return lambda n: pot if n == "pot" else ("soil_dark" if n == "soil" else ("bark" if n == "trunk" else leaves))
    if lab == "curtain":
        rod = ch(METALS + ("wood_walnut",))
        cloth = ch(("fabric_curtain_cream", "fabric_curtain_blue", "fabric_curtain_grey", "fabric_linen"))
        return lambda n: rod if n in ("rod", "ring") else cloth
    if lab == "picture":
        frame = ch(WOODS + ("metal_black", "gold_leaf", "paint_white"))
        return lambda n: "canvas_print" if n == "canvas" else frame
    if lab == "whiteboard":
        frame = ch(("aluminium", "metal_chrome", "plastic_grey"))
        return lambda n: "melamine_white" if n == "board" else frame
    if lab == "projector_screen":
        case_m = ch(("aluminium", "metal_black", "plastic_white"))
        return lambda n: "fabric_screen_white" if n == "screen" else case_m
    if lab == "podium":
        body = ch(WOODS)
        desk = body if rng.random() < 0.6 else ch(WOODS + ("laminate_grey",))
        return lambda n: desk if n in ("desk", "ledge") else body
    if lab == "clock":
        rim = ch(("plastic_black", "plastic_white", "metal_chrome", "wood_walnut"))
        return lambda n: "paper_white" if n == "face" else ("metal_black" if n.startswith("hand") else rim)
    if lab == "trash_can":
        bin_m = ch(("plastic_grey", "plastic_black", "metal_brushed", "metal_painted_blue"))
        rim = bin_m if rng.random() < 0.5 else ch(("plastic_black", "plastic_grey"))
        return lambda n: bin_m if n == "bin" else rim
    single = ch(WOODS + PAINTS + ("plastic_grey",))
    return lambda n: single


def _appliance_roles(m: ObjectModel, rng: random.Random) -> Roles:
    """Kitchen units and appliances: a worktop, painted fronts over a carcass, metal or
    enamel bodies, black cooktops and knobs, glass windows, metal handles."""
    ch = rng.choice
    lab = m.label
    top = ch(WORKTOPS)
    body = ch(APPLIANCE)
    carcass = ch(("melamine_white", "laminate_grey") + WOODS[:2])
    front = ch(UNIT_FRONTS + WOODS[:3])
    hw = ch(("metal_brushed", "metal_chrome", "metal_black"))
    plastic = ch(("plastic_black", "plastic_grey"))

    def roles(n: str) -> str:
        if n == "top":
            return top
        if n.startswith(("handle", "pull")):
            return hw
        if n in ("cooktop", "panel", "filter") or n.startswith(("burner", "knob")):
            return "enamel_black" if n.startswith("burner") or n == "cooktop" else plastic
        if n == "window":
            return "glass_screen"
        if lab in ("counter_top", "dishwasher") and n in ("body", "plinth"):
            return carcass
        if lab == "counter_top":
            return front
        return body
    return roles


def _bathroom_roles(m: ObjectModel, rng: random.Random) -> Roles:
    """Sanitary ware in porcelain (acrylic tubs), chrome taps and fittings, glass, towels
    and curtains in fabric."""
    ch = rng.choice
    lab = m.label
    ware = "acrylic_white" if lab in ("bathtub", "shower") else ch(("porcelain_white", "porcelain_white", "ceramic_white",
                                                                    "stone_marble"))
    metal = ch(("metal_chrome", "metal_brushed", "metal_black", "metal_brass"))
    towel = ch(("fabric_towel_white", "fabric_towel_blue", "fabric_towel_grey"))
    frame = ch(WOODS + ("metal_black", "paint_white", "metal_chrome"))
    cloth = ch(("plastic_shower_white", "fabric_curtain_grey", "fabric_curtain_blue", "fabric_linen"))
    seat = ware if rng.random() < 0.7 else "plastic_white"
    apron = ware if rng.random() < 0.7 else ch(WOODS + ("paint_white",))

    def roles(n: str) -> str:
        if n.startswith(("tap", "drain", "button", "flush", "arm", "head", "mixer", "handle", "rod", "bar", "post",
                         "plate", "foot")):
            return metal
        if n.startswith("glass"):
            return "mirror" if lab == "mirror" else "glass_clear"
        if n.startswith("towel"):
            return towel
        if n == "roll":
            return "paper_roll"
        if n.startswith("panel"):
            return cloth
        if lab == "mirror":
            return frame if n != "backing" else "hardboard_white"
        if n in ("seat", "lid") and lab == "toilet":
            return seat
        return apron if n == "apron" else ware
    return roles


def by_material(parts: list[Part], roles: Roles, separate: Callable[[str], bool] = lambda n: False
                ) -> list[tuple[str, list[Part]]]:
    """Parts merged per material, in order of first use (None: left out); parts for which
    `separate` holds stay meshes of their own (the movable fronts of rigged assets)."""
    out: dict[object, tuple[str, list[Part]]] = {}
    for i, p in enumerate(parts):
        mat = roles(p.name)
        if mat is not None:
            out.setdefault((mat, i) if separate(p.name) else mat, (mat, []))[1].append(p)
    return list(out.values())


def _is_front(name: str) -> bool:
    return name.startswith(("drawer_", "door_", "pull_", "handle_", "cushion_"))


def bed_slats(m: ObjectModel, rng: random.Random) -> list[Part]:
    """The bed frame's slat deck as the separate slats it is made of."""
    deck = next((p for p in m.parts if p.name == "slats"), None)
    if deck is None:
        return []
    (w, ln, t), (cx, cy, cz) = deck.dims, deck.center
    n = rng.randint(10, 16)
    pitch = ln / n
    sw = pitch * rng.uniform(0.45, 0.7)
    return [box("slat", (w, sw, t), (cx, cy - ln / 2 + pitch * (i + 0.5), cz)) for i in range(n)]


# --- objects of many meshes ---------------------------------------------------------------

def keyboard_keys(m: ObjectModel, rng: random.Random, n_keys: int, n_legends: int = 0) -> list[tuple[str, list[Part]]]:
    """Key caps (one mesh each) on a grid over the clean model's block of keys: rows of
    equal pitch, a space bar in the front row; optionally printed legends on top of some
    keys, as meshes of their own."""
    block = next(p for p in m.parts if p.name == "keys")
    kw, kd, kh = block.dims
    cx, cy, cz = block.center
    rows = 6 if n_keys >= 80 else 5 if n_keys >= 50 else 4
    space = 6 if n_keys >= 70 else 4
    cols = max(4, math.ceil((n_keys + space - 1) / rows))
    px, py = kw / cols, kd / rows
    cap = rng.uniform(0.8, 0.88)
    cap_mat = rng.choice(("plastic_keycap_black", "plastic_keycap_white"))
    legend_mat = "print_white" if cap_mat.endswith("black") else "print_black"
    keys: list[Part] = []
    for r in range(rows):
        y = cy - kd / 2 + py * (r + 0.5)
        c = 0
        while c < cols:
            if len(keys) >= n_keys:
                break
            width = 1
            if r == 0 and c == (cols - space) // 2:
                width = space
            x = cx - kw / 2 + px * (c + width / 2)
            keys.append(box("key", (px * width - px * (1 - cap), py * cap, kh), (x, y, cz)))
            c += width
    out: list[tuple[str, list[Part]]] = [(cap_mat, [k]) for k in keys]
    idx = sorted(rng.sample(range(len(keys)), min(n_legends, len(keys))))
    for i in idx:
        k = keys[i]
        s = min(k.dims[0], k.dims[1]) * 0.4
        out.append((legend_mat, [box("legend", (s, s * rng.uniform(0.5, 1.0), 0.0012),
                                     (k.center[0], k.center[1], k.center[2] + kh / 2 + 0.0006))]))
    return out


def shelf_books(m: ObjectModel, rng: random.Random, n_books: int) -> list[Part]:
    """Books standing in rows on the levels of a shelf unit (the clean model's blocks of
    books are left out): varied thickness, height and depth, front edges near the shelf
    front, now and then a gap, a book leaning at the end of a row or a short stack lying
    flat."""
    by = {p.name: p for p in m.parts}
    if "side_l" not in by or "side_r" not in by or "bottom" not in by:
        return []
    sl, sr = by["side_l"], by["side_r"]
    x0 = sl.center[0] + sl.dims[0] / 2 + 0.004
    x1 = sr.center[0] - sr.dims[0] / 2 - 0.004
    dp = sl.dims[1]
    front = sl.center[1] - dp / 2
    back_limit = front + dp - (0.015 if "back" in by else 0.0)
    floors = [by["bottom"].center[2] + by["bottom"].dims[2] / 2]
    ceilings = []
    shelves = sorted((p for p in m.parts if p.name.startswith("shelf_")), key=lambda p: p.center[2])
    for s in shelves:
        ceilings.append(s.center[2] - s.dims[2] / 2)
        floors.append(s.center[2] + s.dims[2] / 2)
    top = by.get("top")
    ceilings.append(top.center[2] - top.dims[2] / 2 if top else floors[-1] + 0.35)
    levels = [(f, c) for f, c in zip(floors, ceilings) if c - f > 0.17]
    if not levels or x1 - x0 < 0.1:
        return []
    rng.shuffle(levels)
    per = [n_books // len(levels) + (1 if i < n_books % len(levels) else 0) for i in range(len(levels))]
    books: list[Part] = []
    for (z0, z1), want in zip(levels, per):
        if want <= 0:
            continue
        left_to_right = rng.random() < 0.6
        cursor = 0.0
        span = x1 - x0
        placed = 0
        max_h = min(0.33, z1 - z0 - 0.012)
        while placed < want:
            t = rng.uniform(0.015, 0.055)
            h = rng.uniform(min(0.15, max_h - 0.01), max_h)
            d = rng.uniform(min(0.12, dp - 0.04), max(min(0.26, back_limit - front - 0.02), 0.1))
            if cursor + t > span:
                break
            xc = cursor + t / 2
            x = x0 + xc if left_to_right else x1 - xc
            y = front + 0.008 + d / 2 + rng.uniform(0.0, 0.015)
            books.append(box("book", (t, d, h), (x, y, z0 + h / 2)))
            placed += 1
            cursor += t + (rng.uniform(0.02, 0.08) if rng.random() < 0.05 else rng.uniform(0.0, 0.003))
        rest = span - cursor
        if placed < want and rest > 0.2 and rng.random() < 0.5:  # a short stack lying flat
            k = min(want - placed, rng.randint(2, 4))
            w = rng.uniform(0.15, min(0.28, rest - 0.02))
            z = z0
            for _ in range(k):
                t = rng.uniform(0.02, 0.05)
                if z + t > z1 - 0.01:
                    break
                d = rng.uniform(min(0.12, dp - 0.04), max(min(0.22, back_limit - front - 0.02), 0.1))
                xc = cursor + 0.01 + w / 2 + rng.uniform(-0.005, 0.005)
                x = x0 + xc if left_to_right else x1 - xc
                books.append(box("book", (w, d, t), (x, front + 0.01 + d / 2, z + t / 2), yaw_deg=rng.uniform(-6, 6)))
                z += t
                placed += 1
        elif rest > 0.08 and 0 < placed < want and rng.random() < 0.3:  # one book leaning on the row
            t, h = rng.uniform(0.015, 0.04), rng.uniform(min(0.15, max_h - 0.01), max_h * 0.95)
            lean = rng.uniform(8, 20)
            a = math.radians(lean)
            d = rng.uniform(min(0.12, dp - 0.04), max(min(0.24, back_limit - front - 0.02), 0.1))
            xc = cursor + (t / 2) * math.cos(a) + (h / 2) * math.sin(a)
            if xc + (t / 2) * math.cos(a) + (h / 2) * math.sin(a) < span:
                x = x0 + xc if left_to_right else x1 - xc
                z = z0 + (h / 2) * math.cos(a) + (t / 2) * math.sin(a)
                # Rz(90) Rx(tilt): local z leans to +x for tilt > 0, so lean towards the row.
                tilt = -lean if left_to_right else lean
                books.append(Part("book", "box", (round(d, 5), round(t, 5), round(h, 5)),
                                  (round(x, 5), round(front + 0.01 + d / 2, 5), round(z, 5)), 90.0, round(tilt, 5)))
    return books


def curtain_rings(m: ObjectModel, rng: random.Random) -> list[Part]:
    """One ring per hook along the rod, over the tops of the panels."""
    rod = next((p for p in m.parts if p.name == "rod"), None)
    panels = [p for p in m.parts if p.name.startswith("panel")]
    if rod is None or not panels:
        return []
    rings = []
    for side in ("l", "r"):
        ps = [p for p in panels if p.name.startswith(f"panel_{side}")]
        if not ps:
            continue
        lo = min(p.center[0] - p.dims[0] / 2 for p in ps)
        hi = max(p.center[0] + p.dims[0] / 2 for p in ps)
        n = rng.randint(4, 8)
        for i in range(n):
            x = lo + (hi - lo) * (i + 0.5) / n
            rings.append(cyl("ring", rod.dims[0] + 0.009, 0.012, (x, rod.center[1], rod.center[2]),
                             tilt_x_deg=90, yaw_deg=90, sections=10))
    return rings


def chair_casters(m: ObjectModel) -> list[Part]:
    """A caster under the tip of each arm of an office chair's five-star base."""
    out = []
    for p in m.parts:
        if p.name.startswith("star_"):
            a = math.radians(p.yaw_deg + 90)
            ln = p.dims[1]
            r = 0.025 * m.scale
            out.append(cyl("caster", r, 0.022 * m.scale, (math.cos(a) * ln * 0.95, math.sin(a) * ln * 0.95, r),
                           tilt_x_deg=90, yaw_deg=p.yaw_deg, sections=10))
    return out


def plant_leaves(m: ObjectModel, rng: random.Random, n_leaves: int) -> list[Part]:
    """The foliage (bush blobs or crown) as separate leaves on the blobs' surfaces."""
    blobs = [p for p in m.parts if p.name.startswith("leaves") or p.name == "crown"]
    if not blobs:
        return []
    out = []
    for i in range(n_leaves):
        b = blobs[i % len(blobs)]
        u, v = rng.uniform(0, 2 * math.pi), rng.uniform(-0.6, 1.0)
        r = math.sqrt(max(0.0, 1 - v * v))
        c = (b.center[0] + b.dims[0] * 0.85 * r * math.cos(u), b.center[1] + b.dims[1] * 0.85 * r * math.sin(u),
             b.center[2] + b.dims[2] * 0.85 * v)
        size = min(max(b.dims) * rng.uniform(0.25, 0.4), min(b.dims) * 0.9)
        # Inside the blob's box, so the plant keeps the bounds the layout placed it by.
        c = tuple(min(max(c[k], b.center[k] - b.dims[k] + size), b.center[k] + b.dims[k] - size) for k in range(3))
        leaf = ellipsoid("leaf", (size, size * rng.uniform(0.3, 0.45), 0.004), c)
        out.append(Part("leaf", "ellipsoid", leaf.dims, leaf.center, round(math.degrees(u) % 360, 4),
                        round(rng.uniform(-50, 50), 4)))
    return out


# --- clutter outside the vocabulary -------------------------------------------------------

@dataclass
class Clutter:
    kind: str
    meshes: list[tuple[str, list[Part]]]  # 1-3 (material, parts), local frame: base centre, back +y
    mode: str                              # surface | floor | wall | ceiling

    @property
    def bounds(self) -> np.ndarray:
        pts, _ = P.concat([p for _, ps in self.meshes for p in ps])
        return np.array([pts.min(axis=0), pts.max(axis=0)])


def _c_vase(rng, mode):
    floor = mode == "floor"
    h = U(rng, 0.4, 0.6) if floor else U(rng, 0.15, 0.35)
    r = U(rng, 0.09, 0.16) if floor else U(rng, 0.045, 0.1)
    mat = rng.choice(("ceramic_white", "ceramic_blue", "ceramic_green", "glass_clear", "terracotta"))
    body_h = h * (U(rng, 0.5, 0.75) if floor or rng.random() < 0.5 else 1.0)
    if rng.random() < 0.5:
        body = [frustum("body", r * U(rng, 0.55, 0.8), r, body_h, (0, 0, body_h / 2), sections=14)]
    else:
        body = [ellipsoid("body", (r, r, body_h * 0.42), (0, 0, body_h * 0.42)),
                frustum("neck", r * 0.45, r * 0.6, body_h * 0.2, (0, 0, body_h * 0.9), sections=12)]
    meshes = [(mat, body)]
    if body_h < h:  # branches with leaves: plant-like
        stems, blobs = [], []
        for i in range(rng.randint(3, 7)):
            lean = U(rng, -18, 18)
            ln = (h - body_h) * U(rng, 0.8, 1.2) + body_h * 0.3
            ln = min(ln, (h - body_h * 0.7) / max(math.cos(math.radians(lean)), 0.5) - 0.01)  # within h
            yaw = U(rng, 0, 360)
            top = (math.sin(math.radians(lean)) * ln * math.cos(math.radians(yaw)),
                   math.sin(math.radians(lean)) * ln * math.sin(math.radians(yaw)), body_h * 0.7 + ln * 0.95)
            stems.append(cyl("stem", 0.004, ln, (top[0] / 2, top[1] / 2, body_h * 0.7 + ln / 2),
                             tilt_x_deg=lean, yaw_deg=yaw, sections=5))
            rr = U(rng, 0.03, 0.07) if floor else U(rng, 0.02, 0.04)
            blobs.append(ellipsoid("bloom", (rr, rr, rr * 0.8), (top[0], top[1], min(top[2], h - rr * 0.8))))
        meshes.append((rng.choice(("foliage_green", "foliage_dark", "bark")), stems + blobs))
    return meshes


def _c_clock(rng, mode):
    if mode == "wall":
        r = U(rng, 0.12, 0.2)
        rim_m = rng.choice(("plastic_black", "plastic_white", "metal_chrome", "wood_walnut"))
        return [("paper_white", [cyl("face", r, 0.025, (0, 0.0125, r), tilt_x_deg=90, sections=18)]),
                (rim_m, [cyl("rim", r * 1.07, 0.012, (0, 0.025, r), tilt_x_deg=90, sections=18)]),
                ("metal_black", [box("hand", (0.01, 0.004, r * 0.55), (0, -0.003, r * 1.27)),
                                 box("hand", (r * 0.7, 0.004, 0.008), (r * 0.35, -0.005, r))])]
    w, h, d = U(rng, 0.09, 0.16), U(rng, 0.08, 0.15), U(rng, 0.04, 0.07)
    body_m = rng.choice(("wood_walnut", "plastic_white", "metal_brass", "plastic_black"))
    return [(body_m, [box("body", (w, d, h), (0, 0, h / 2))]),
            ("paper_white", [cyl("face", min(w, h) * 0.38, 0.004, (0, -d / 2 - 0.002, h / 2), tilt_x_deg=90, sections=16)])]


def _c_book_stack(rng, mode):
    n = rng.randint(2, 6)
    covers = rng.sample(COVERS, rng.randint(1, min(3, n)))
    w0, d0 = U(rng, 0.15, 0.3), U(rng, 0.12, 0.24)
    groups: dict[str, list[Part]] = {}
    z = 0.0
    for i in range(n):
        t = U(rng, 0.015, 0.05)
        w, d = w0 * U(rng, 0.8, 1.05), d0 * U(rng, 0.8, 1.05)
        groups.setdefault(covers[i % len(covers)], []).append(
            box("book", (w, d, t), (U(rng, -0.01, 0.01), U(rng, -0.01, 0.01), z + t / 2), yaw_deg=U(rng, -8, 8)))
        z += t
    return list(groups.items())


def _c_speaker(rng, mode):
    if mode == "floor":  # a floor speaker is nightstand-sized
        w, d, h = U(rng, 0.2, 0.36), U(rng, 0.22, 0.36), U(rng, 0.42, 0.6)
    else:
        w, d, h = U(rng, 0.12, 0.22), U(rng, 0.15, 0.25), U(rng, 0.2, 0.34)
    cab = rng.choice(("wood_black", "wood_walnut", "plastic_black", "paint_white"))
    meshes = [(cab, [box_from("cabinet", (-w / 2, -d / 2 + 0.01, 0), (w / 2, d / 2, h))]),
              ("fabric_grille_black", [box_from("grille", (-w / 2 + 0.01, -d / 2, 0.01), (w / 2 - 0.01, -d / 2 + 0.01, h - 0.01))])]
    if rng.random() < 0.5:
        meshes.append(("plastic_black", [cyl("driver", w * 0.3, 0.01, (0, -d / 2 - 0.004, h * 0.35), tilt_x_deg=90, sections=14),
                                         cyl("tweeter", w * 0.12, 0.01, (0, -d / 2 - 0.004, h * 0.75), tilt_x_deg=90, sections=10)]))
    return meshes


def _c_box(rng, mode):
    if mode == "floor":  # a storage box is nightstand- or trunk-sized
        w, d, h = U(rng, 0.3, 0.58), U(rng, 0.25, 0.5), U(rng, 0.2, 0.55)
    else:
        w, d, h = U(rng, 0.12, 0.4), U(rng, 0.1, 0.32), U(rng, 0.06, 0.3)
    mat = rng.choice(("cardboard", "plastic_white", "wood_pine", "fabric_grey", "plastic_grey"))
    body = [box_from("box", (-w / 2, -d / 2, 0), (w / 2, d / 2, h * 0.92))]
    lid = box_from("lid", (-w / 2 - 0.005, -d / 2 - 0.005, h * 0.9), (w / 2 + 0.005, d / 2 + 0.005, h))
    if rng.random() < 0.5:
        return [(mat, body + [lid])]
    return [(mat, body), (rng.choice(("cardboard", "plastic_grey", "wood_oak", "plastic_black")), [lid])]


def _c_bottle(rng, mode):
    r, h = U(rng, 0.03, 0.045), U(rng, 0.2, 0.33)
    glass = rng.choice(("glass_clear", "glass_frosted", "ceramic_green"))
    body_h = h * 0.62
    return [(glass, [cyl("body", r, body_h, (0, 0, body_h / 2), sections=12),
                     frustum("shoulder", r, r * 0.35, h * 0.15, (0, 0, body_h + h * 0.075), sections=12),
                     cyl("neck", r * 0.33, h * 0.18, (0, 0, body_h + h * 0.15 + h * 0.09), sections=8)]),
            (rng.choice(("plastic_black", "metal_brushed", "wood_oak")), [cyl("cap", r * 0.36, h * 0.05, (0, 0, h - h * 0.025), sections=8)])]


def _c_bowl(rng, mode):
    r, h = U(rng, 0.08, 0.15), U(rng, 0.05, 0.1)
    meshes = [(rng.choice(("ceramic_white", "ceramic_blue", "wood_walnut", "glass_clear")),
               [frustum("bowl", r * 0.5, r, h, (0, 0, h / 2), sections=16)])]
    if rng.random() < 0.5:
        fruit = [ellipsoid("fruit", (fr, fr, fr), (U(rng, -r, r) * 0.4, U(rng, -r, r) * 0.4, h * 0.7 + fr * 0.5))
                 for fr in (U(rng, 0.03, 0.045) for _ in range(rng.randint(2, 5)))]
        meshes.append((rng.choice(("fruit_red", "fruit_yellow")), fruit))
    return meshes


def _c_photo_frame(rng, mode):
    w, h, t = U(rng, 0.13, 0.3), U(rng, 0.1, 0.25), 0.015
    lean = U(rng, 8, 15)
    a = math.radians(lean)
    c = (0, (h / 2) * math.sin(a), (h / 2) * math.cos(a) + (t / 2) * math.sin(a))  # front edge on the top
    frame = rng.choice(WOODS + ("metal_chrome", "metal_black", "gold_leaf"))
    return [(frame, [box("frame", (w, t, h), c, tilt_x_deg=-lean),
                     box("strut", (0.03, 0.005, h * 0.7), (0, h * 0.35, h * 0.33), tilt_x_deg=25)]),
            ("photo_print", [box("photo", (w * 0.8, 0.002, h * 0.8), (0, c[1] - t / 2 * math.cos(a) - 0.001, c[2] + t / 2 * math.sin(a)),
                                 tilt_x_deg=-lean)])]


def _c_waste_bin(rng, mode):
    r, h = U(rng, 0.1, 0.15), U(rng, 0.25, 0.35)
    mat = rng.choice(("plastic_grey", "metal_brushed", "plastic_white", "wood_pine"))
    meshes = [(mat, [frustum("bin", r * 0.8, r, h, (0, 0, h / 2), sections=14)])]
    if rng.random() < 0.5:
        meshes.append((rng.choice(("plastic_black", "metal_chrome")), [cyl("rim", r * 1.03, 0.012, (0, 0, h - 0.006), sections=14)]))
    return meshes


def _c_laptop(rng, mode):
    w, d, t = U(rng, 0.3, 0.38), U(rng, 0.21, 0.26), U(rng, 0.015, 0.02)
    lean = U(rng, 10, 25)
    a = math.radians(lean)
    lid_t = 0.006
    lid_c = (0, d / 2 + (d / 2) * math.sin(a) - lid_t, t + (d / 2) * math.cos(a))
    n = (0, -math.cos(a), math.sin(a))  # the lid's front normal
    scr_c = (0, lid_c[1] + n[1] * (lid_t / 2 + 0.001), lid_c[2] + n[2] * (lid_t / 2 + 0.001))
    shell = rng.choice(("aluminium", "plastic_black", "plastic_grey"))
    return [(shell, [box_from("base", (-w / 2, -d / 2, 0), (w / 2, d / 2, t)),
                     box("lid", (w, lid_t, d), lid_c, tilt_x_deg=-lean)]),
            ("glass_screen", [box("screen", (w * 0.9, 0.002, d * 0.85), scr_c, tilt_x_deg=-lean)]),
            ("plastic_black", [box("keys", (w * 0.85, d * 0.4, 0.002), (0, d * 0.12, t + 0.001))])]


def _c_globe(rng, mode):
    r = U(rng, 0.1, 0.17)
    stand = rng.choice(("wood_walnut", "metal_brass", "plastic_black"))
    return [(stand, [cyl("foot", r * 0.6, 0.02, (0, 0, 0.01), sections=14),
                     cyl("post", 0.008, 0.06, (0, 0, 0.05), sections=6)]),
            ("globe_print", [ellipsoid("globe", (r, r, r), (0, 0, 0.08 + r))])]


def _c_candle(rng, mode):
    r, h = U(rng, 0.02, 0.04), U(rng, 0.06, 0.22)
    holder = rng.choice(("metal_brass", "glass_clear", "ceramic_white"))
    return [(holder, [cyl("holder", r * 1.8, 0.02, (0, 0, 0.01), sections=12)]),
            ("wax_white", [cyl("candle", r, h, (0, 0, 0.02 + h / 2), sections=10)])]


def _c_mug(rng, mode):
    r, h = U(rng, 0.035, 0.045), U(rng, 0.08, 0.11)
    return [(rng.choice(("ceramic_white", "ceramic_blue", "ceramic_green")),
             [cyl("cup", r, h, (0, 0, h / 2), sections=12), box("handle", (0.012, 0.03, h * 0.6), (r + 0.012, 0, h * 0.5))])]


def _c_wall_mirror(rng, mode):
    frame = rng.choice(WOODS + ("gold_leaf", "metal_black", "paint_white"))
    if rng.random() < 0.4:
        r = U(rng, 0.18, 0.3)
        return [(frame, [cyl("rim", r, 0.025, (0, 0.0125, r), tilt_x_deg=90, sections=24)]),
                ("mirror", [cyl("glass", r * 0.9, 0.004, (0, -0.002, r), tilt_x_deg=90, sections=24)])]
    w, h, f = U(rng, 0.3, 0.6), U(rng, 0.4, 0.6), U(rng, 0.025, 0.05)
    return [(frame, [box_from("top", (-w / 2, 0, h - f), (w / 2, 0.03, h)), box_from("bottom", (-w / 2, 0, 0), (w / 2, 0.03, f)),
                     box_from("left", (-w / 2, 0, f), (-w / 2 + f, 0.03, h - f)), box_from("right", (w / 2 - f, 0, f), (w / 2, 0.03, h - f))]),
            ("mirror", [box_from("glass", (-w / 2 + f, 0.01, f), (w / 2 - f, 0.015, h - f))])]


def _c_chandelier(rng, mode, max_drop: float = 0.8):
    dia = U(rng, 0.4, 0.8)
    drop = min(U(rng, 0.45, 0.8), max_drop)
    metal = rng.choice(("metal_brass", "metal_chrome", "metal_black", "gold_leaf"))
    hub_z = drop * U(rng, 0.2, 0.35)
    arms, cups, bulbs, drops = [], [], [], []
    k = rng.randint(4, 8)
    arm_l = dia / 2 - 0.04
    for i in range(k):
        yaw = 360.0 * i / k
        a = math.radians(yaw)
        ex, ey = math.cos(a) * arm_l, math.sin(a) * arm_l
        arms.append(box("arm", (arm_l, 0.012, 0.012), (ex / 2, ey / 2, hub_z + 0.02), yaw_deg=yaw))
        cups.append(cyl("cup", 0.025, 0.03, (ex, ey, hub_z + 0.04), sections=10))
        bulbs.append(ellipsoid("bulb", (0.018, 0.018, 0.035), (ex, ey, hub_z + 0.09)))
        if rng.random() < 0.6:
            drops.append(ellipsoid("crystal", (0.01, 0.01, 0.025), (ex * 0.6, ey * 0.6, hub_z - 0.04)))
    stem_l = drop - hub_z - 0.03
    frame = [cyl("canopy", 0.06, 0.03, (0, 0, drop - 0.015), sections=14),
             cyl("stem", 0.008, stem_l, (0, 0, hub_z + stem_l / 2), sections=6),
             ellipsoid("hub", (0.05, 0.05, 0.06), (0, 0, hub_z))] + arms + cups
    meshes = [(metal, frame), ("glass_frosted", bulbs)]
    if drops:
        meshes.append(("crystal", drops))
    return meshes


def _c_pendant(rng, mode, max_drop: float = 0.6):
    rb, h = U(rng, 0.1, 0.25), U(rng, 0.12, 0.3)
    cord = min(U(rng, 0.2, 0.45), max_drop - h - 0.02)
    shade = rng.choice(("fabric_shade_white", "fabric_shade_beige", "metal_black", "glass_frosted", "metal_brass"))
    total = h + cord + 0.02
    meshes = [(shade, [frustum("shade", rb, rb * U(rng, 0.2, 0.5), h, (0, 0, h / 2), sections=16)]),
              (rng.choice(("plastic_black", "metal_black", "metal_chrome")),
               [cyl("cord", 0.004, cord, (0, 0, h + cord / 2), sections=5), cyl("canopy", 0.05, 0.02, (0, 0, total - 0.01), sections=12)])]
    if rng.random() < 0.5:
        meshes.append(("glass_frosted", [ellipsoid("bulb", (0.03, 0.03, 0.04), (0, 0, h * 0.35))]))
    return meshes


def _c_soap_bottle(rng, mode):
    r, h = U(rng, 0.03, 0.045), U(rng, 0.14, 0.22)
    return [(rng.choice(("plastic_white", "glass_clear", "liquid_blue", "ceramic_white")),
             [cyl("body", r, h * 0.8, (0, 0, h * 0.4), sections=12)]),
            (rng.choice(("plastic_black", "metal_chrome", "plastic_white")),
             [cyl("pump", r * 0.3, h * 0.2, (0, 0, h * 0.9), sections=8), box("nozzle", (0.01, 0.04, 0.01), (0, -0.02, h * 0.97))])]


def _c_towel(rng, mode):
    """A folded towel, or a small stack of them."""
    w, d = U(rng, 0.25, 0.4), U(rng, 0.2, 0.3)
    n = rng.randint(1, 3)
    t = U(rng, 0.03, 0.06)
    return [(rng.choice(("fabric_towel_white", "fabric_towel_blue", "fabric_towel_grey")),
             [box("towel", (w, d, t), (U(rng, -0.01, 0.01), U(rng, -0.01, 0.01), t * (i + 0.5))) for i in range(n)])]


def _c_pot(rng, mode):
    r, h = U(rng, 0.09, 0.14), U(rng, 0.08, 0.16)
    metal = rng.choice(("steel_stainless", "enamel_black", "ceramic_blue"))
    return [(metal, [cyl("pot", r, h, (0, 0, h / 2), sections=16)]),
            (rng.choice(("plastic_black", "steel_stainless")),
             [box("handle", (0.025, 0.16, 0.02), (0, -r - 0.08, h * 0.8)), cyl("knob", 0.02, 0.02, (0, 0, h + 0.02), sections=8)])]


def _c_kettle(rng, mode):
    r, h = U(rng, 0.07, 0.1), U(rng, 0.18, 0.25)
    body = rng.choice(("steel_stainless", "plastic_white", "enamel_black"))
    return [(body, [frustum("body", r, r * 0.75, h, (0, 0, h / 2), sections=14),
                    box("spout", (0.03, 0.1, 0.03), (0, -r - 0.03, h * 0.65), tilt_x_deg=-35)]),
            (rng.choice(("plastic_black", "plastic_grey")),
             [box("handle", (0.03, r * 1.2, 0.03), (0, 0.01, h + 0.03)), cyl("base", r * 1.1, 0.02, (0, 0, 0.01), sections=14)])]


def _c_cutting_board(rng, mode):
    w, d = U(rng, 0.3, 0.45), U(rng, 0.2, 0.3)
    return [(rng.choice(("wood_oak", "wood_walnut", "plastic_white")), [box("board", (w, d, U(rng, 0.015, 0.03)), (0, 0, 0.01))])]


# kind: (builder, placement modes, weight, the vocabulary labels it would be, per room max)
CLUTTER_KINDS: dict[str, tuple[Callable, tuple[str, ...], float, tuple[str, ...], int]] = {
    "vase": (_c_vase, ("surface", "surface", "floor"), 2.0, (), 4),
    "book_stack": (_c_book_stack, ("surface",), 2.0, (), 4),
    "box": (_c_box, ("floor", "surface"), 1.8, (), 3),
    "bottle": (_c_bottle, ("surface",), 1.3, (), 3),
    "bowl": (_c_bowl, ("surface",), 1.0, (), 2),
    "speaker": (_c_speaker, ("floor", "surface"), 1.2, (), 2),
    "clock": (_c_clock, ("wall", "surface"), 1.0, ("clock",), 1),
    "wall_mirror": (_c_wall_mirror, ("wall",), 0.9, ("mirror",), 1),
    "chandelier": (_c_chandelier, ("ceiling",), 0.6, (), 1),
    "pendant_light": (_c_pendant, ("ceiling",), 0.9, (), 3),
    "photo_frame": (_c_photo_frame, ("surface",), 1.3, ("picture",), 3),
    "waste_bin": (_c_waste_bin, ("floor",), 0.8, ("trash_can",), 1),
    "laptop": (_c_laptop, ("surface",), 0.7, (), 1),
    "globe": (_c_globe, ("surface",), 0.5, (), 1),
    "candle": (_c_candle, ("surface",), 0.8, (), 2),
    "mug": (_c_mug, ("surface",), 0.8, (), 2),
    "soap_bottle": (_c_soap_bottle, ("surface",), 1.5, (), 3),
    "towel": (_c_towel, ("surface", "floor"), 1.0, (), 2),
    "pot": (_c_pot, ("surface",), 1.3, (), 2),
    "kettle": (_c_kettle, ("surface",), 1.0, (), 1),
    "cutting_board": (_c_cutting_board, ("surface",), 0.8, (), 1),
}
# Kinds that belong to some scene types only (the others draw from the kinds above as
# they always have).
CLUTTER_ROOMS: dict[str, tuple[str, ...]] = {
    "soap_bottle": ("bathroom", "kitchen"), "towel": ("bathroom",), "pot": ("kitchen",), "kettle": ("kitchen",),
    "cutting_board": ("kitchen",),
}

# Furniture whose top carries clutter, with the fraction of its footprint that is usable.
SURFACES = {"desk": 0.9, "coffee_table": 0.9, "nightstand": 0.85, "dresser": 0.9, "cabinet": 0.85, "tv_stand": 0.9,
            "study_desk": 0.9, "teacher_desk": 0.9, "meeting_table": 0.9, "short_bookshelf": 0.85, "bookshelf": 0.85,
            "closet": 0.85, "locker": 0.8, "student_desk": 0.8,
            "side_table": 0.85, "dining_table": 0.9, "shelving_unit": 0.85, "counter_top": 0.85, "dishwasher": 0.85,
            "vanity": 0.85, "filing_cabinet": 0.85, "fridge": 0.8, "laundry_hamper": 0.7}


# Kinds that go on high tops (closets, lockers, bookshelves) and kinds that go on desks
# and tables only; the other surface kinds go on any surface below 1.5 m.
HIGH_SURFACE_KINDS = frozenset({"box", "vase", "book_stack", "speaker", "globe"})
TABLE_ONLY_KINDS = frozenset({"laptop", "mug"})
TABLES = frozenset({"desk", "study_desk", "teacher_desk", "meeting_table", "coffee_table", "student_desk",
                    "dining_table", "counter_top"})


def surface_allows(kind: str, supporter: "Placed") -> bool:
    top = float(supporter.world[2]) + supporter.node.obj.top_z
    if top > 1.5:
        return kind in HIGH_SURFACE_KINDS
    if kind in TABLE_ONLY_KINDS:
        return supporter.node.label in TABLES
    return True


def clutter_kinds(scene_type: str) -> list[str]:
    """The clutter kinds that are outside the vocabulary of the scene type."""
    labels = vocabulary(scene_type).objects
    return [k for k, v in CLUTTER_KINDS.items()
            if not set(v[3]) & labels and scene_type in CLUTTER_ROOMS.get(k, (scene_type,))]


# --- the scene as placed -------------------------------------------------------------------

@dataclass(eq=False)
class Placed:
    node: Node
    parent: Node | None
    world: np.ndarray      # position of the object's origin, room frame
    rot: float
    dz: float = 0.0

    @property
    def aabb(self) -> np.ndarray:
        return rotated_bounds(self.node.obj.bounds, self.world + np.array([0.0, 0.0, self.dz]), self.rot)


def placements(scene: Scene) -> list[Placed]:
    out: list[Placed] = []

    def walk(n: Node, parent: Node | None, t: np.ndarray, rot: float) -> None:
        a = math.radians(rot)
        lx, ly, lz = n.pos
        wt = t + np.array([lx * math.cos(a) - ly * math.sin(a), lx * math.sin(a) + ly * math.cos(a), lz])
        wr = rot + n.rot_deg
        if n.obj is not None:
            out.append(Placed(n, parent, wt, wr % 360.0))
        for c in n.children:
            walk(c, n, wt, wr)

    for c in scene.root.children:
        walk(c, scene.root, np.zeros(3), 0.0)
    return out


def _overlap(a: np.ndarray, b: np.ndarray, eps: float = 1e-6) -> bool:
    return bool(np.all(a[0] < b[1] - eps) and np.all(b[0] < a[1] - eps))


class Space:
    """What is already in the room (boxes with a layer; rugs only meet rugs), for placing
    openings and clutter."""

    def __init__(self, w: float, d: float, h: float) -> None:
        self.w, self.d, self.h = w, d, h
        self.boxes: list[tuple[np.ndarray, str, object]] = []

    def add(self, b: np.ndarray, layer: str = "solid", owner: object = None) -> None:
        self.boxes.append((b, layer, owner))

    def fits(self, b: np.ndarray, *, ignore: object = None, layers: tuple[str, ...] = ("solid",), wall_gap: float = 0.0) -> bool:
        if (b[0][0] < -self.w / 2 + wall_gap - 1e-6 or b[1][0] > self.w / 2 - wall_gap + 1e-6
                or b[0][1] < -self.d / 2 + wall_gap - 1e-6 or b[1][1] > self.d / 2 - wall_gap + 1e-6
                or b[1][2] > self.h - 0.01 or b[0][2] < -0.03):
            return False
        for o, layer, owner in self.boxes:
            if layer in layers and not (ignore is not None and owner is ignore) and _overlap(b, o):
                return False
        return True

    def conflict(self, b: np.ndarray, layers: tuple[str, ...] = ("solid",)) -> float:
        v = 0.0
        for o, layer, _ in self.boxes:
            if layer in layers and _overlap(b, o):
                lo, hi = np.maximum(b[0], o[0]), np.minimum(b[1], o[1])
                v += float(np.prod(np.maximum(hi - lo, 0.0)))
        return v


# --- architecture --------------------------------------------------------------------------

@dataclass
class Opening:
    kind: str   # door | window
    wall: str   # N E S W
    s0: float   # along the wall (x for N/S, y for E/W), room frame
    s1: float
    z0: float
    z1: float


def _wall_span(wall: str, w: float, d: float) -> tuple[float, float]:
    return (-w / 2, w / 2) if wall in "NS" else (-d / 2, d / 2)


def wall_box(wall: str, w: float, d: float, a: float, b: float, v0: float, v1: float, z0: float, z1: float) -> np.ndarray:
    """A box against a wall, room frame: along the wall from a to b, v0..v1 beyond the
    inner face (negative: into the room), z0..z1."""
    if wall == "N":
        lo, hi = (a, d / 2 + v0, z0), (b, d / 2 + v1, z1)
    elif wall == "S":
        lo, hi = (a, -d / 2 - v1, z0), (b, -d / 2 - v0, z1)
    elif wall == "E":
        lo, hi = (w / 2 + v0, a, z0), (w / 2 + v1, b, z1)
    else:
        lo, hi = (-w / 2 - v1, a, z0), (-w / 2 - v0, b, z1)
    return np.array([lo, hi], dtype=float)


def _box_part(name: str, b: np.ndarray) -> Part:
    return box_from(name, tuple(b[0]), tuple(b[1]))


def _wall_of(rot: float) -> str:
    r = round(rot % 360.0) % 360
    return {0: "N", 270: "E", 180: "S", 90: "W"}.get(r, "")


def place_openings(rng: random.Random, space: Space, placed: list[Placed], w: float, d: float, h: float,
                   windows: tuple[int, ...] = (1, 1, 2)) -> list[Opening]:
    """One door where nothing stands in front of it, a window behind each curtain (at
    most two), otherwise one or two windows where no tall furniture stands."""
    out: list[Opening] = []

    def clear_of_openings(o: Opening, gap: float = 0.3) -> bool:
        return all(p.wall != o.wall or o.s1 + gap <= p.s0 or p.s1 + gap <= o.s0 for p in out)

    def region(o: Opening, depth: float) -> np.ndarray:
        return wall_box(o.wall, w, d, o.s0 - 0.05, o.s1 + 0.05, -depth, 0.0, o.z0, o.z1)

    walls = ["N", "E", "S", "W"]
    lengths = [w, d, w, d]
    # The door.
    dw, dh = U(rng, 0.8, 0.95), min(U(rng, 2.0, 2.1), h - 0.25)
    best, best_v = None, float("inf")
    for _ in range(80):
        wall = rng.choices(walls, weights=lengths)[0]
        lo, hi = _wall_span(wall, w, d)
        if hi - lo < dw + 0.4:
            continue
        c = U(rng, lo + 0.15 + dw / 2, hi - 0.15 - dw / 2)
        o = Opening("door", wall, c - dw / 2, c + dw / 2, 0.0, dh)
        v = space.conflict(region(o, 0.95))
        if v < best_v:
            best, best_v = o, v
        if v == 0.0:
            break
    if best is not None:
        out.append(best)
    # Windows behind the curtains.
    for p in placed:
        if p.node.label != "curtain" or len([o for o in out if o.kind == "window"]) >= 2:
            continue
        wall = _wall_of(p.rot)
        if not wall:
            continue
        b = p.node.obj.bounds
        cw = (b[1][0] - b[0][0]) - 0.2
        c = float(p.world[0] if wall in "NS" else p.world[1])
        ww = cw * U(rng, 0.55, 0.8)
        top = min(b[1][2] - U(rng, 0.1, 0.2), h - 0.2)
        sill = min(U(rng, 0.75, 1.0), top - 0.6)
        o = Opening("window", wall, c - ww / 2, c + ww / 2, max(sill, 0.3), top)
        lo, hi = _wall_span(wall, w, d)
        if o.s0 > lo + 0.1 and o.s1 < hi - 0.1 and o.z1 > o.z0 + 0.3 and clear_of_openings(o):
            out.append(o)
    # Other windows, where nothing tall stands in front.
    want = rng.choice(windows)
    tries = 0
    while len([o for o in out if o.kind == "window"]) < want and tries < 120:
        tries += 1
        wall = rng.choices(walls, weights=lengths)[0]
        lo, hi = _wall_span(wall, w, d)
        ww = min(U(rng, 0.8, 1.6), hi - lo - 0.6)
        if ww < 0.5:
            continue
        sill = U(rng, 0.8, 1.0)
        top = min(sill + U(rng, 1.0, 1.5), h - 0.2)
        c = U(rng, lo + 0.2 + ww / 2, hi - 0.2 - ww / 2)
        o = Opening("window", wall, c - ww / 2, c + ww / 2, sill, top)
        if top - sill > 0.5 and clear_of_openings(o) and space.conflict(region(o, 0.35)) == 0.0:
            out.append(o)
    return out


@dataclass
class Architecture:
    height: float
    thickness: float
    openings: list[Opening]
    floor_mat: str
    wall_mat: str
    skirting: str | None
    ceiling_mat: str
    floor_t: float
    ceiling_t: float


def architecture_objects(rng: random.Random, arch: Architecture, w: float, d: float) -> list[tuple[str, np.ndarray, list[tuple[str, list[Part]]]]]:
    """(label, box of the object (its prim sits at the centre), [(material, parts in
    room coordinates)]) for the floor, each wall piece, the ceiling, doors and windows."""
    t, h = arch.thickness, arch.height
    out = []
    fb = np.array([[-w / 2 - t, -d / 2 - t, -arch.floor_t], [w / 2 + t, d / 2 + t, 0.0]])
    out.append(("floor", fb, [(arch.floor_mat, [_box_part("floor", fb)])]))
    for wall in "NESW":
        if wall in "NS":
            a, b = -w / 2 - t, w / 2 + t
        else:
            a, b = -d / 2, d / 2
        inner = _wall_span(wall, w, d)
        ops = sorted((o for o in arch.openings if o.wall == wall), key=lambda o: o.s0)
        pieces = []
        cur = a
        for o in ops:
            pieces.append((cur, o.s0, 0.0, h))
            if o.z0 > 0.01:
                pieces.append((o.s0, o.s1, 0.0, o.z0))
            pieces.append((o.s0, o.s1, o.z1, h))
            cur = o.s1
        pieces.append((cur, b, 0.0, h))
        for s0, s1, z0, z1 in pieces:
            if s1 - s0 < 0.01 or z1 - z0 < 0.01:
                continue
            pb = wall_box(wall, w, d, s0, s1, 0.0, t, z0, z1)
            meshes = [(arch.wall_mat, [_box_part("wall", pb)])]
            if arch.skirting and z0 == 0.0:
                k0, k1 = max(s0, inner[0]), min(s1, inner[1])
                if k1 - k0 > 0.05:
                    meshes.append((arch.skirting, [_box_part("skirting", wall_box(wall, w, d, k0, k1, -0.008, 0.0, 0.0, 0.09))]))
            out.append(("wall", pb, meshes))
    cb = np.array([[-w / 2 - t, -d / 2 - t, h], [w / 2 + t, d / 2 + t, h + arch.ceiling_t]])
    out.append(("ceiling", cb, [(arch.ceiling_mat, [_box_part("ceiling", cb)])]))
    for o in arch.openings:
        ob = wall_box(o.wall, w, d, o.s0, o.s1, 0.0, t, o.z0, o.z1)
        if o.kind == "door":
            j = U(rng, 0.02, 0.03)
            leaf_m = rng.choice(("wood_door", "paint_white", "lacquer_white", "wood_walnut"))
            jamb_m = leaf_m if rng.random() < 0.5 else rng.choice(("paint_white", "wood_oak"))
            jambs = [_box_part("jamb", wall_box(o.wall, w, d, o.s0, o.s0 + j, 0.0, t, 0.0, o.z1)),
                     _box_part("jamb", wall_box(o.wall, w, d, o.s1 - j, o.s1, 0.0, t, 0.0, o.z1)),
                     _box_part("jamb", wall_box(o.wall, w, d, o.s0 + j, o.s1 - j, 0.0, t, o.z1 - j, o.z1))]
            v = t / 2
            leaf = _box_part("leaf", wall_box(o.wall, w, d, o.s0 + j + 0.003, o.s1 - j - 0.003, v - 0.02, v + 0.02, 0.01, o.z1 - j - 0.003))
            hs = o.s1 - j - 0.08 if rng.random() < 0.5 else o.s0 + j + 0.08
            handle = [_box_part("handle", wall_box(o.wall, w, d, hs - 0.06, hs + 0.06, -0.055, v - 0.02, 0.98, 1.0)),
                      _box_part("rose", wall_box(o.wall, w, d, hs - 0.012, hs + 0.012, -0.01, v - 0.02, 0.96, 1.03))]
            meshes = [(leaf_m, [leaf] + (jambs if jamb_m == leaf_m else []))]
            if jamb_m != leaf_m:
                meshes.append((jamb_m, jambs))
            meshes.append((rng.choice(("metal_chrome", "metal_brushed", "metal_brass", "metal_black")), handle))
            out.append(("door", ob, meshes))
        else:
            f = U(rng, 0.04, 0.07)
            fd = min(U(rng, 0.06, 0.1), t)
            v0, v1 = (t - fd) / 2, (t + fd) / 2
            frame = [_box_part("frame", wall_box(o.wall, w, d, o.s0, o.s1, v0, v1, o.z0, o.z0 + f)),
                     _box_part("frame", wall_box(o.wall, w, d, o.s0, o.s1, v0, v1, o.z1 - f, o.z1)),
                     _box_part("frame", wall_box(o.wall, w, d, o.s0, o.s0 + f, v0, v1, o.z0 + f, o.z1 - f)),
                     _box_part("frame", wall_box(o.wall, w, d, o.s1 - f, o.s1, v0, v1, o.z0 + f, o.z1 - f))]
            if o.s1 - o.s0 > 1.0 and rng.random() < 0.6:
                m = (o.s0 + o.s1) / 2
                frame.append(_box_part("mullion", wall_box(o.wall, w, d, m - f / 2, m + f / 2, v0, v1, o.z0 + f, o.z1 - f)))
            glass = _box_part("glass", wall_box(o.wall, w, d, o.s0 + f, o.s1 - f, t / 2 - 0.004, t / 2 + 0.004, o.z0 + f, o.z1 - f))
            out.append(("window", ob, [(rng.choice(("window_frame_white", "window_frame_alu", "window_frame_wood")), frame + [glass])]))
    return out


# --- names and meshes -----------------------------------------------------------------------

_KIND_NAMES = {"box": ("Box", "pCube", "Cube"), "cyl": ("Cylinder", "pCylinder", "Cylinder"),
               "frustum": ("Cone", "pCone", "Cone"), "ellipsoid": ("GeoSphere", "pSphere", "Sphere")}


class MeshNamer:
    """Mesh names as exporters write them; two styles per scene, one per object."""

    STYLES = ("mesh", "maya", "max", "material", "blender")

    def __init__(self, rng: random.Random) -> None:
        self.rng = rng
        self.styles = rng.sample(self.STYLES, 2)
        self.counts: dict[str, int] = {}

    def style(self) -> str:
        return self.styles[0] if self.rng.random() < 0.65 else self.styles[1]

    def __call__(self, style: str, material: str, first: Part) -> str:
        key = {"max": _KIND_NAMES[first.kind][0], "blender": _KIND_NAMES[first.kind][2],
               "maya": "polySurface" if first.kind != "box" else self.rng.choice(("polySurface", "pCube")),
               "material": material, "mesh": "Mesh"}[style]
        n = self.counts[key] = self.counts.get(key, 0) + 1
        if style == "mesh":
            return f"Mesh_{n:03d}"
        if style == "maya":
            return f"{key}{n}"
        if style == "max":
            return f"{key}{n:03d}"
        if style == "blender":
            return f"{key}_{n:03d}"
        return f"{material}_{n:03d}"


def mesh_prim(name: str, material: str, parts: list[Part], rng: random.Random, origin=(0.0, 0.0, 0.0)) -> Prim:
    pts, tris = P.concat(parts)
    if origin != (0.0, 0.0, 0.0):
        pts = pts - np.asarray(origin)
    if rng.random() < BACKFACE_P:  # every triangle again, reversed
        if rng.random() < 0.5:
            tris = np.concatenate([tris, tris[:, ::-1]])
        else:
            tris = np.concatenate([tris, tris[:, ::-1] + len(pts)])
            pts = np.concatenate([pts, pts])
    return Prim(name, "Mesh", None, points=pts, tris=np.ascontiguousarray(tris, dtype=np.int32),
                color=material_color(material), attrs={MATERIAL_ATTR: material})


# --- the realistic stage ---------------------------------------------------------------------

def room_kind(scene: Scene) -> str:
    return "study_corner" if scene.layout == "study_corner" else scene.scene_type


def realistic_target(scene: Scene) -> tuple[int, int]:
    return LEAF_TARGETS[room_kind(scene)]


def annotated(scene: Scene, *, seed_tag: str, target: tuple[int, int] | None = None) -> Stage:
    """The realistic annotated stage of a (jittered) scene. Detail is drawn again (another
    attempt of the realistic pass, more or less detail) until the mesh count is within the
    target (default: LEAF_TARGETS for the room kind); the closest attempt otherwise."""
    lo, hi = target or realistic_target(scene)
    best, best_miss = None, None
    detail = 0
    for attempt in range(ATTEMPTS):
        tag = f"scenegen/1:variant:{VARIANT}:{seed_tag}" + (f":{attempt}" if attempt else "")
        stage, n = _Builder(scene, random.Random(tag), detail).stage()
        miss = max(lo - n, n - hi, 0)
        if best_miss is None or miss < best_miss:
            best, best_miss = stage, miss
        if miss == 0:
            break
        detail += 1 if n < lo else -1
    return best


class _Builder:
    def __init__(self, scene: Scene, rng: random.Random, detail: int) -> None:
        self.scene, self.rng, self.detail = scene, rng, detail
        self.study = scene.layout == "study_corner"
        self.namer = _Namer()
        self.meshes = MeshNamer(rng)
        self.n_meshes = 0
        self.model_roles: dict[int, Roles] = {}
        self.model_extra: dict[int, list[tuple[str, list[Part]]]] = {}
        self.model_style: dict[int, str] = {}
        self.model_rigged: dict[int, bool] = {}

    # mesh helpers
    def _meshes(self, groups: list[tuple[str, list[Part]]], style: str, origin=(0.0, 0.0, 0.0)) -> list[Prim]:
        out = []
        for mat, parts in groups:
            if not parts:
                continue
            out.append(mesh_prim(self.meshes(style, mat, parts[0]), mat, parts, self.rng, origin))
        self.n_meshes += len(out)
        return out

    def _roles(self, m: ObjectModel) -> Roles:
        if id(m) not in self.model_roles:
            self.model_roles[id(m)] = _roles(m, self.rng)
        return self.model_roles[id(m)]

    def _extra(self, m: ObjectModel) -> list[tuple[str, list[Part]]]:
        """Separate meshes that a model has in every copy (keys, curtain rings, leaves)."""
        if id(m) in self.model_extra:
            return self.model_extra[id(m)]
        rng, roles, extra = self.rng, self._roles(m), []
        if m.label == "keyboard":
            if self.study:
                n = rng.randint(100, 108)
                total = rng.randint(155, 198)
                extra = keyboard_keys(m, rng, n, max(0, min(n - 1, total - n)))
            else:
                lo, hi = (40, 75) if self.detail < 0 else (40, 110)
                extra = keyboard_keys(m, rng, rng.randint(lo, hi))
        elif m.label == "curtain":
            extra = [(roles("ring"), [r]) for r in curtain_rings(m, rng)]
        elif m.label == "plant":
            p_leaves = 1.0 if self.study else min(1.0, 0.5 + 0.2 * max(self.detail, 0)) if self.detail >= 0 else 0.2
            if rng.random() < p_leaves:
                leaf_m = roles("leaves")
                extra = [(leaf_m, [lf]) for lf in plant_leaves(m, rng, rng.randint(35, 60) if self.study else rng.randint(8, 30))]
        elif m.label == "bed_frame" and rng.random() < SLATS_P:
            extra = [(roles("slats"), [sl]) for sl in bed_slats(m, rng)]
        elif m.design in ("office", "drafting"):
            caster_m = rng.choice(("plastic_black", "plastic_grey", "metal_chrome"))
            extra = [(caster_m, chair_casters(m))]  # one mesh: the five casters
        self.model_extra[id(m)] = extra
        return extra

    def _parts(self, m: ObjectModel) -> list[Part]:
        if m.label == "plant" and self._extra(m):
            return [p for p in m.parts if not (p.name.startswith("leaves") or p.name == "crown")]
        if m.label == "bed_frame" and self._extra(m):
            return [p for p in m.parts if p.name != "slats"]
        return list(m.parts)

    def object_prim(self, node: Node, dz: float, *, model: ObjectModel | None = None, extra_parts=None,
                    pos=None, rot=None, label=None, scale=None) -> Prim:
        m = model or node.obj
        if id(m) not in self.model_style:
            self.model_style[id(m)] = self.meshes.style()
        style = self.model_style[id(m)]
        if id(m) not in self.model_rigged:  # drawers and doors as separate meshes, as in rigged assets
            p_rig = min(1.0, RIGGED_P + 0.2 * max(self.detail, 0)) if self.detail >= 0 else 0.0
            self.model_rigged[id(m)] = any(_is_front(q.name) for q in m.parts) and self.rng.random() < p_rig
        groups = by_material(self._parts(m) + list(extra_parts or ()), self._roles(m),
                             _is_front if self.model_rigged[id(m)] else (lambda n: False))
        groups += self._extra(m)
        if m.design in SHELF_DESIGNS:
            n_books = self._book_count(m)
            books = shelf_books(m, self.rng, n_books)
            covers = self.rng.sample(COVERS, self.rng.randint(4, len(COVERS)))
            groups += [(self.rng.choice(covers), [b]) for b in books]
        x, y, z = pos if pos is not None else node.pos
        lab = label or m.label
        prim = Prim(self.namer(lab), "Xform", lab, (x, y, round(z + dz, 5)), node.rot_deg if rot is None else rot,
                    self._meshes(groups, style), kind="component",
                    attrs={SCALE_ATTR: float(round(m.scale if scale is None else scale, 4))})
        return prim

    def _book_count(self, m: ObjectModel) -> int:
        rng = self.rng
        if m.label == "short_bookshelf":
            return rng.randint(25, 45) if self.study else rng.randint(5, 30)
        if self.study:
            return self.study_books_each + rng.randint(-4, 4)
        if self.detail < 0:
            return rng.randint(10, 30)
        return rng.randint(10, 60)

    # the whole stage
    def stage(self) -> tuple[Stage, int]:
        scene, rng = self.scene, self.rng
        w, d = scene.width_m, scene.depth_m
        placed = placements(scene)
        by_node = {id(p.node): p for p in placed}
        n_shelves = sum(1 for p in placed if p.node.label == "bookshelf")
        self.study_books_each = round(rng.randint(190, 235) / max(n_shelves, 1))

        # Floating or sunk floor-standing objects; what stands on them moves with them.
        floor_standing = [p for p in placed if abs(p.world[2]) < 1e-6 and p.node.label not in ("rug", "curtain")]
        for p in floor_standing:
            if rng.random() < FLOAT_P:
                p.dz = round(rng.choice((-1, 1)) * U(rng, *FLOAT_RANGE), 4)
        tops = [(float(q.world[2]) + q.node.obj.top_z, q) for q in placed if q.node.label not in WALL_MOUNTED]
        for p in sorted(placed, key=lambda q: float(q.world[2])):
            if abs(p.world[2]) < 1e-6 or p.node.label in WALL_MOUNTED:
                continue
            if p.parent is not None and p.parent.label == "bed":
                frame = next((by_node[id(c)] for c in p.parent.children if c.label == "bed_frame"), None)
                if frame is not None:
                    p.dz = frame.dz
                continue
            for top, q in tops:
                if q is not p and abs(top - float(p.world[2])) < 0.004:
                    b = rotated_bounds(q.node.obj.bounds, q.world, q.rot)
                    if b[0][0] <= p.world[0] <= b[1][0] and b[0][1] <= p.world[1] <= b[1][1]:
                        p.dz = q.dz
                        break

        top = max(float(p.aabb[1][2]) for p in placed)
        base_h = {"bedroom": (2.5, 2.9), "classroom": (2.8, 3.3), "library": (2.8, 3.6), "living_room": (2.5, 3.0),
                  "kitchen": (2.4, 2.8), "office": (2.6, 3.2), "bathroom": (2.3, 2.7)}[scene.scene_type]
        h = round(max(U(rng, *base_h), top + U(rng, 0.12, 0.3)), 3)
        space = Space(w, d, h)
        for p in placed:
            space.add(p.aabb, "rug" if p.node.label == "rug" else "solid", p)
        openings = place_openings(rng, space, placed, w, d, h, (2,) if self.detail >= 2 else (1, 1, 2))
        arch = Architecture(
            height=h, thickness=round(U(rng, 0.1, 0.25), 3), openings=openings,
            floor_mat=rng.choice(("wood_floor_oak", "wood_floor_dark", "carpet_grey", "carpet_beige", "tile_grey", "vinyl_beige")),
            wall_mat=rng.choice(("paint_wall_white", "paint_wall_beige", "paint_wall_grey", "paint_wall_green")),
            skirting=rng.choice(("paint_white", "wood_oak", "wood_walnut")) if rng.random() < 0.6 else None,
            ceiling_mat="plaster_ceiling", floor_t=round(U(rng, 0.08, 0.25), 3), ceiling_t=round(U(rng, 0.05, 0.2), 3))
        for o in openings:  # keep clutter off the openings and out of the door's way
            space.add(wall_box(o.wall, w, d, o.s0 - 0.05, o.s1 + 0.05, -(0.95 if o.kind == "door" else 0.12), 0.0, o.z0, o.z1))

        structure = Prim(self.namer(STRUCTURE), "Xform", STRUCTURE, None, 0.0, kind="group")
        style = self.meshes.style()
        for label, b, groups in architecture_objects(rng, arch, w, d):
            c = tuple(round(float(v), 5) for v in (b[0] + b[1]) / 2)
            prim = Prim(self.namer(label), "Xform", label, c, 0.0, self._meshes(groups, style, origin=c), kind="component")
            structure.children.append(prim)

        def convert(n: Node) -> Prim | None:
            if n.obj is not None:
                return self.object_prim(n, by_node[id(n)].dz)
            if n.label == "bed":
                return self.bed_prim(n, by_node)
            kids = [k for k in (convert(c) for c in n.children) if k is not None]
            return Prim(self.namer(n.label), "Xform", n.label, n.pos, n.rot_deg, kids, kind="group")

        content = [convert(c) for c in scene.root.children]
        clutter = self.clutter(space, placed)
        root = Prim(scene.scene_type, "Xform", scene.scene_type, None, 0.0, [structure, *content, *clutter], kind="assembly")
        data = {
            "scenegen:generator": "scenegen/1",
            "scenegen:scene_type": scene.scene_type,
            "scenegen:seed": scene.seed,
            "scenegen:variant": VARIANT,
            "scenegen:hard": scene.hard,
            "scenegen:room_width_m": float(w),
            "scenegen:room_depth_m": float(d),
            "scenegen:room_height_m": float(h),
        }
        if scene.layout != "standard":
            data["scenegen:layout"] = scene.layout
        return Stage(root, {}, data), self.n_meshes

    def bed_prim(self, n: Node, by_node: dict[int, Placed]) -> Prim:
        """frame, mattress, and one bedding mesh (pillows + blanket) labeled blanket."""
        kids = []
        pillows = [c for c in n.children if c.label == "pillow"]
        blanket = next((c for c in n.children if c.label == "blanket"), None)
        mattress = next((c for c in n.children if c.label == "mattress"), None)
        for c in n.children:
            if c.label in ("bed_frame", "mattress"):
                kids.append(self.object_prim(c, by_node[id(c)].dz))
        if mattress is None:
            return Prim(self.namer(n.label), "Xform", n.label, n.pos, n.rot_deg, kids, kind="group")
        dz = by_node[id(mattress)].dz
        if blanket is not None:
            bmodel, bpos, brot = blanket.obj, blanket.pos, blanket.rot_deg
        else:  # dress the bed: a blanket over the mattress as built
            mm = mattress.obj
            bmodel = build("blanket", self.rng, width=float(mm.size[0]), length=float(mm.size[1]))
            bmodel.scale = mm.scale
            top = mattress.pos[2] + mm.top_z
            drape = bmodel.bounds[1][2] - 0.05
            bpos, brot = (mattress.pos[0], mattress.pos[1], round(max(0.02, top - drape + 0.04), 5)), mattress.rot_deg
        extra = []
        for pl in pillows:  # into the blanket's frame
            a = math.radians(-brot)
            dx, dy, dzz = pl.pos[0] - bpos[0], pl.pos[1] - bpos[1], pl.pos[2] - bpos[2]
            t = (dx * math.cos(a) - dy * math.sin(a), dx * math.sin(a) + dy * math.cos(a), dzz)
            extra += [P.moved(p, t, pl.rot_deg - brot) for p in pl.obj.parts]
        node = blanket or Node("blanket", obj=bmodel, pos=bpos, rot_deg=brot)
        kids.append(self.object_prim(node, dz, model=bmodel, extra_parts=extra, pos=bpos, rot=brot, label="blanket"))
        return Prim(self.namer(n.label), "Xform", n.label, n.pos, n.rot_deg, kids, kind="group")

    # clutter
    def clutter(self, space: Space, placed: list[Placed]) -> list[Prim]:
        rng, scene = self.rng, self.scene
        kinds = clutter_kinds(scene.scene_type)
        weights = [CLUTTER_KINDS[k][2] for k in kinds]
        lo, hi = CLUTTER_COUNT
        if self.study:
            lo = 8
        elif self.detail > 0:
            lo = min(hi, lo + 3 * self.detail)
        elif self.detail < 0:
            hi = max(lo, hi + 3 * self.detail)
        n_want = rng.randint(lo, hi)
        surfaces = [p for p in placed if p.node.label in SURFACES and p.node.obj.design != "round"]
        used: dict[str, int] = {}
        out: list[Prim] = []
        style = self.meshes.style()
        for _ in range(n_want * 4):
            if len(out) >= n_want:
                break
            kind = rng.choices(kinds, weights=weights)[0]
            builder, modes, _w, _labels, cap = CLUTTER_KINDS[kind]
            if used.get(kind, 0) >= cap:
                continue
            mode = rng.choice(modes)
            fit = [q for q in surfaces if surface_allows(kind, q)] if mode == "surface" else surfaces
            if mode == "surface" and not fit:
                continue
            if mode == "ceiling":
                meshes = builder(rng, mode, max_drop=min(0.8 if kind == "chandelier" else 0.6, space.h - 2.0))
            else:
                meshes = builder(rng, mode)
            item = Clutter(kind, meshes, mode)
            spot = self._place(item, space, fit)
            if spot is None:
                continue
            (x, y, z), rot, b, on = spot
            if mode == "floor" and rng.random() < FLOAT_P:
                z = round(z + rng.choice((-1, 1)) * U(rng, *FLOAT_RANGE), 4)
            space.add(b, "solid", item)
            used[kind] = used.get(kind, 0) + 1
            out.append(Prim(self.namer(kind), "Xform", UNKNOWN, (round(x, 5), round(y, 5), round(z, 5)), round(rot % 360.0, 4),
                            self._meshes(meshes, style), kind="component", attrs={KIND_ATTR: kind}))
        return out

    def _place(self, item: Clutter, space: Space, surfaces: list[Placed]):
        rng = self.rng
        bounds = item.bounds
        for _ in range(30):
            if item.mode == "surface":
                s = rng.choice(surfaces)
                m = s.node.obj
                frac = SURFACES[m.label]
                sb = m.bounds
                hx = (sb[1][0] - sb[0][0]) * frac / 2
                hy = (sb[1][1] - sb[0][1]) * frac / 2
                cx0, cy0 = (sb[0][0] + sb[1][0]) / 2, (sb[0][1] + sb[1][1]) / 2
                ext = max(abs(bounds[0][0]), abs(bounds[1][0]), abs(bounds[0][1]), abs(bounds[1][1]))
                if hx <= ext or hy <= ext:
                    continue
                lx, ly = cx0 + U(rng, -(hx - ext), hx - ext), cy0 + U(rng, -(hy - ext), hy - ext)
                a = math.radians(s.rot)
                x = float(s.world[0]) + lx * math.cos(a) - ly * math.sin(a)
                y = float(s.world[1]) + lx * math.sin(a) + ly * math.cos(a)
                z = float(s.world[2]) + s.dz + m.top_z
                rot = s.rot + (U(rng, -25, 25) if rng.random() < 0.7 else U(rng, 0, 360))
                b = rotated_bounds(bounds, (x, y, z + 0.0005), rot)
                if space.fits(b, ignore=s):
                    return (x, y, z), rot, b, s
            elif item.mode == "floor":
                rot = U(rng, 0, 360)
                x, y = U(rng, -space.w / 2, space.w / 2), U(rng, -space.d / 2, space.d / 2)
                b = rotated_bounds(bounds, (x, y, 0.0), rot)
                if space.fits(b, wall_gap=0.02):
                    return (x, y, 0.0), rot, b, None
            elif item.mode == "wall":
                wall = rng.choice("NESW")
                rot = WALL_ROT[wall]
                z = U(rng, 1.3, 1.9)
                lb = rotated_bounds(bounds, (0, 0, z), rot)
                if wall in "NS":
                    lo, hi = -space.w / 2 - lb[0][0] + 0.05, space.w / 2 - lb[1][0] - 0.05
                    if hi < lo:
                        continue
                    x = U(rng, lo, hi)
                    y = space.d / 2 - 0.01 - lb[1][1] if wall == "N" else -space.d / 2 + 0.01 - lb[0][1]
                else:
                    lo, hi = -space.d / 2 - lb[0][1] + 0.05, space.d / 2 - lb[1][1] - 0.05
                    if hi < lo:
                        continue
                    y = U(rng, lo, hi)
                    x = space.w / 2 - 0.01 - lb[1][0] if wall == "E" else -space.w / 2 + 0.01 - lb[0][0]
                b = rotated_bounds(bounds, (x, y, z), rot)
                if space.fits(b):
                    return (x, y, z), rot, b, None
            else:  # ceiling
                drop = bounds[1][2]
                rot = U(rng, 0, 360)
                x = U(rng, -space.w / 2 + 0.5, space.w / 2 - 0.5)
                y = U(rng, -space.d / 2 + 0.5, space.d / 2 - 0.5)
                z = space.h - drop
                b = rotated_bounds(bounds, (x, y, z), rot)
                b[1][2] = space.h - 0.011  # touches the ceiling
                if z >= 1.95 and space.fits(b):
                    return (x, y, z), rot, b, None
        return None


# --- the study corner ----------------------------------------------------------------------

def study_corner(seed: int) -> Scene:
    """A library study corner: one or two study areas (desk, chair, lamp, short
    bookshelf), a row of three or four full bookshelves, a service desk with the computer
    (the library vocabulary has a computer only in the service area), a plant or two, maybe
    a rug and a bin: 12-20 vocabulary objects. Built with scale jitter."""
    rng = random.Random(f"scenegen/1:study_corner:{seed}")
    with scale_jitter(f"study_corner:{seed}"):
        for _ in range(50):
            made = _study_corner_room(rng)
            if made is not None:
                root, w, d = made
                return Scene("library", seed, False, False, root, w, d, layout="study_corner", jitter=True)
    raise RuntimeError(f"study corner seed {seed}: could not place the groups")


def _study_corner_room(rng: random.Random):
    studies = []
    for _ in range(rng.choice((1, 1, 2))):
        desk = build("study_desk", rng)
        area = L.desk_with_chair(rng, "study_area", desk, "study_chair", "desk_lamp", 1, False, hard=False)
        sb = build("short_bookshelf", rng)
        sx = rng.choice((-1, 1)) * (desk.size[0] / 2 + U(rng, 0.05, 0.3) + sb.size[0] / 2)
        area.children.append(obj(sb).at(sx, -sb.bounds[1][1]))
        studies.append(area)
    n = rng.choice((3, 4))
    base = build("bookshelf", rng)
    models = [base if rng.random() < 0.7 else build("bookshelf", rng) for _ in range(n)]
    shelves = L.row_of(rng, "bookshelf_area", models, gap=(0.0, 0.01), same_gap=True)
    sdesk = build("service_desk", rng)
    schair = build("service_chair", rng)
    serv = group("service_area", obj(sdesk).at(0, 0))
    serv.children.append(obj(schair).at(U(rng, -0.3, 0.3), sdesk.size[1] / 2 - 0.05, 0, U(rng, -15, 15)))
    comp, _ = L.computer(rng)
    serv.children.append(comp.at(U(rng, -0.3, 0.3), 0.1, sdesk.top_z, 180))
    groups = [*studies, shelves, serv]
    w, d = _room_size(rng, groups, (1.3, 1.6), 3.2)
    for _attempt in range(25):
        room = Room(w, d, rng)
        ok = room.on_wall(shelves, margin=0.3)
        ok = ok and room.on_wall(serv, margin=0.5, gap=0.6)
        for s in studies:
            ok = ok and room.on_wall(s, margin=0.3)
        if ok:
            break
        w, d = round(w * 1.06, 2), round(d * 1.06, 2)
    else:
        return None
    misc = _misc(rng, room, [("plant", 2), ("rug", rng.choice((0, 1))), ("trash_can", rng.choice((0, 1)))])
    root = group("library", *studies, shelves, serv, *_order(misc, ("plant", "rug", "trash_can")))
    return root, w, d


def stage_objects(stage: Stage) -> dict[str, int]:
    """Labeled objects of a realistic stage per label (vocabulary, architecture, unknown)."""
    out: dict[str, int] = {}

    def walk(p: Prim) -> None:
        if p.label is not None and p.kind == "component":
            out[p.label] = out.get(p.label, 0) + 1
        for c in p.children:
            walk(c)

    walk(stage.root)
    return dict(sorted(out.items()))
