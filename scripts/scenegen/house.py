"""A floor of a house: several generated rooms side by side in one stage (scale issue,
item 2), annotated `house → room → groups → objects`, each room labeled with its scene
type (the convention of docs/formats.md).

Rooms are laid out in rows, each beside the last with `GAP_M` of clearance between their
walls' outer faces, so every room keeps its own floor and walls, as a house's rooms do.
"""

from __future__ import annotations

import math
from dataclasses import replace

from . import datasets as D
from .variants import Prim, Stage

HOUSE = "house"
GAP_M = 0.3
# A room's walls stand outside its floor by at most this much (realistic rooms: 0.1-0.25 m).
WALL_MARGIN_M = 0.3


def house_stage(types: list[str], seed: int, variant: str) -> Stage:
    """The rooms of `types` (room i drawn with seed `seed + i`) side by side, in rows of
    about the square root of their count."""
    rooms = []
    for i, t in enumerate(types):
        scene = D.make_scene(t, seed + i, variant)
        stage = D.build_stage(scene, variant)
        if stage.prototypes:
            raise ValueError("a house's rooms are not instanced")
        rooms.append((scene, stage))
    columns = max(1, math.ceil(math.sqrt(len(rooms))))
    children = []
    y = 0.0
    for row in range(0, len(rooms), columns):
        x, depth = 0.0, 0.0
        for i in range(row, min(row + columns, len(rooms))):
            _, stage = rooms[i]
            root = stage.root
            width, room_depth = (float(stage.layer_data[f"scenegen:room_{k}_m"]) for k in ("width", "depth"))
            # A room's floor is centred on its origin.
            at = (x + WALL_MARGIN_M + width / 2, y + WALL_MARGIN_M + room_depth / 2, 0.0)
            children.append(replace(root, name=f"{root.name}_{i}", translate=at))
            x += width + 2 * WALL_MARGIN_M + GAP_M
            depth = max(depth, room_depth)
        y += depth + 2 * WALL_MARGIN_M + GAP_M
    data = {
        "scenegen:generator": "scenegen/1",
        "scenegen:scene_type": HOUSE,
        "scenegen:seed": seed,
        "scenegen:variant": variant,
        "scenegen:rooms": ",".join(types),
    }
    return Stage(Prim(HOUSE, "Xform", HOUSE, None, 0.0, children, kind="assembly"), {}, data)
