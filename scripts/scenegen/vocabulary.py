"""The label vocabulary and group structure of docs/vocabulary.md (the shared
annotation guide's bedroom, classroom and library, and the project's living room,
kitchen, office and bathroom), as data.

The generator builds scenes only from these trees, and the tests check every generated
scene against them (only these labels, only these parent-child pairs, counts within the
brackets). `parse_guide` reads the markdown guide so a test can check that this copy has
not drifted from it.
"""

from __future__ import annotations

import colorsys
import hashlib
import re
from dataclasses import dataclass, field


@dataclass(frozen=True)
class Rule:
    """One line of a guide tree: a label, its usual count under its parent, its children
    (None for an object), and the labels the guide marks as its look-alikes (⚠)."""

    label: str
    lo: int
    hi: int
    children: tuple["Rule", ...] | None = None
    lookalikes: tuple[str, ...] = field(default=())

    @property
    def is_group(self) -> bool:
        return self.children is not None


def g(label: str, lo: int, hi: int, *children: Rule) -> Rule:
    return Rule(label, lo, hi, tuple(children))


def o(label: str, lo: int, hi: int, *lookalikes: str) -> Rule:
    return Rule(label, lo, hi, None, tuple(lookalikes))


SCENE_TYPES = ("bedroom", "classroom", "library", "living_room", "kitchen", "office", "bathroom")

TREES: dict[str, Rule] = {
    "bedroom": g(
        "bedroom", 1, 1,
        g("sleeping_area", 1, 1,
          g("bed", 1, 1,
            o("bed_frame", 1, 1, "sofa", "mattress"),
            o("mattress", 1, 1),
            o("pillow", 0, 4),
            o("blanket", 0, 1)),
          g("bedside", 0, 2,
            o("nightstand", 1, 1, "cabinet", "dresser"),
            o("table_lamp", 0, 1, "desk_lamp"))),
        g("storage_area", 0, 2,
          o("closet", 0, 2),
          o("cabinet", 0, 2, "nightstand"),
          o("dresser", 0, 1),
          o("trunk", 0, 1)),
        g("study_area", 0, 1,
          o("desk", 1, 1, "coffee_table", "dresser"),
          o("desk_chair", 1, 1, "armchair"),
          o("desk_lamp", 0, 1, "table_lamp"),
          g("computer", 0, 1,
            o("monitor", 1, 1),
            o("keyboard", 1, 1))),
        g("leisure_area", 0, 1,
          o("sofa", 0, 1),
          o("armchair", 0, 2),
          o("coffee_table", 0, 1),
          g("tv_unit", 0, 1,
            o("tv_stand", 1, 1),
            o("tv", 1, 1))),
        o("rug", 0, 2),
        o("plant", 0, 3),
        o("curtain", 0, 2),
        o("floor_lamp", 0, 1),
        o("picture", 0, 3)),
    "classroom": g(
        "classroom", 1, 1,
        g("teacher_area", 1, 1,
          o("teacher_desk", 1, 1, "student_desk"),
          o("teacher_chair", 1, 1, "student_chair"),
          o("podium", 0, 1),
          g("computer", 0, 1,
            o("monitor", 1, 1),
            o("keyboard", 1, 1))),
        g("student_area", 1, 1,
          g("student_desk_group", 6, 30,
            o("student_desk", 1, 1),
            o("student_chair", 1, 2))),
        g("board_area", 0, 1,
          o("whiteboard", 1, 2),
          o("projector_screen", 0, 1)),
        g("storage_area", 0, 1,
          o("cabinet", 0, 3),
          o("bookshelf", 0, 3),
          o("locker", 0, 6)),
        o("plant", 0, 3),
        o("clock", 0, 1),
        o("trash_can", 0, 2)),
    "library": g(
        "library", 1, 1,
        g("study_area", 1, 8,
          o("study_desk", 1, 1, "meeting_table", "short_bookshelf"),
          o("study_chair", 1, 2, "meeting_chair"),
          o("desk_lamp", 0, 1),
          o("short_bookshelf", 0, 1, "study_desk")),
        g("meeting_area", 0, 3,
          o("meeting_table", 1, 1),
          o("meeting_chair", 3, 8)),
        g("bookshelf_area", 1, 4,
          o("bookshelf", 2, 8)),
        g("reading_area", 0, 2,
          o("sofa", 0, 1),
          o("armchair", 0, 3),
          o("coffee_table", 0, 1),
          o("floor_lamp", 0, 1)),
        g("service_area", 0, 1,
          o("service_desk", 1, 1),
          o("service_chair", 1, 1),
          g("computer", 0, 1,
            o("monitor", 1, 1),
            o("keyboard", 1, 1))),
        o("plant", 0, 4),
        o("rug", 0, 2),
        o("trash_can", 0, 2)),
    # The four types below are the project's (docs/vocabulary.md), not the shared guide's.
    # Their labels are the guide's where the object is the same and ProcTHOR's objectType
    # (in snake_case, as scripts/procthor_to_usd.py writes it) where ProcTHOR names it.
    "living_room": g(
        "living_room", 1, 1,
        g("leisure_area", 1, 1,
          o("sofa", 0, 2),
          o("armchair", 0, 2, "chair"),
          o("coffee_table", 0, 1, "side_table"),
          o("side_table", 0, 2, "coffee_table", "cabinet"),
          g("tv_unit", 0, 1,
            o("tv_stand", 1, 1, "cabinet"),
            o("tv", 1, 1))),
        g("dining_area", 0, 1,
          o("dining_table", 1, 1, "coffee_table"),
          o("chair", 2, 6, "armchair")),
        g("reading_area", 0, 1,
          o("armchair", 1, 2),
          o("floor_lamp", 0, 1),
          o("side_table", 0, 1)),
        g("storage_area", 0, 2,
          o("bookshelf", 0, 3),
          o("shelving_unit", 0, 2, "bookshelf"),
          o("cabinet", 0, 2, "side_table", "tv_stand")),
        o("rug", 0, 2),
        o("plant", 0, 4),
        o("picture", 0, 4),
        o("curtain", 0, 2),
        o("floor_lamp", 0, 2)),
    "kitchen": g(
        "kitchen", 1, 1,
        g("cooking_area", 1, 1,
          o("stove", 1, 1, "dishwasher"),
          o("counter_top", 1, 4, "dishwasher", "sink"),
          o("range_hood", 0, 1, "wall_cabinet"),
          o("wall_cabinet", 0, 4),
          o("microwave", 0, 1)),
        g("sink_area", 1, 1,
          o("sink", 1, 1),
          o("counter_top", 1, 3),
          o("dishwasher", 0, 1, "counter_top"),
          o("wall_cabinet", 0, 3)),
        g("dining_area", 0, 1,
          o("dining_table", 1, 1),
          o("chair", 2, 6, "stool")),
        g("breakfast_bar", 0, 1,
          o("counter_top", 1, 2),
          o("stool", 2, 4, "chair")),
        o("fridge", 1, 1),
        o("shelving_unit", 0, 1),
        o("trash_can", 0, 2),
        o("plant", 0, 2)),
    "office": g(
        "office", 1, 1,
        g("workstation", 2, 8,
          o("desk", 1, 1, "meeting_table"),
          o("desk_chair", 1, 1, "meeting_chair"),
          o("desk_lamp", 0, 1),
          g("computer", 0, 1,
            o("monitor", 1, 1),
            o("keyboard", 1, 1))),
        g("meeting_area", 0, 1,
          o("meeting_table", 1, 1, "desk"),
          o("meeting_chair", 3, 8, "desk_chair")),
        g("storage_area", 1, 2,
          o("filing_cabinet", 0, 4, "cabinet", "printer"),
          o("bookshelf", 0, 3),
          o("cabinet", 0, 2, "filing_cabinet")),
        o("printer", 0, 1, "filing_cabinet"),
        o("whiteboard", 0, 1),
        o("plant", 0, 4),
        o("trash_can", 0, 3),
        o("clock", 0, 1)),
    "bathroom": g(
        "bathroom", 1, 1,
        g("vanity_area", 1, 1,
          o("vanity", 1, 1, "cabinet"),
          o("sink", 1, 2),
          o("mirror", 0, 1)),
        g("bathing_area", 1, 1,
          o("bathtub", 0, 1),
          o("shower", 0, 1),
          o("shower_curtain", 0, 1)),
        g("toilet_area", 1, 1,
          o("toilet", 1, 1),
          o("toilet_paper_hanger", 0, 1)),
        o("cabinet", 0, 2, "vanity"),
        o("towel_holder", 0, 3),
        o("laundry_hamper", 0, 1, "trash_can"),
        o("trash_can", 0, 1),
        o("rug", 0, 2),
        o("plant", 0, 1)),
}

# The look-alike pairs that the `hard` option draws from one and the same distribution
# of designs and sizes, per scene type. The first four are the issue's; the classroom
# pairs are the guide's ⚠ pairs that exist in classrooms. The project's four types have
# no `hard` option: their ⚠ pairs share design families and overlap in size.
HARD_PAIRS: dict[str, tuple[tuple[str, str], ...]] = {
    "bedroom": (("table_lamp", "desk_lamp"), ("nightstand", "cabinet")),
    "classroom": (("teacher_desk", "student_desk"), ("teacher_chair", "student_chair")),
    "library": (("study_chair", "meeting_chair"), ("short_bookshelf", "study_desk")),
}


def walk(rule: Rule, parent: Rule | None = None):
    """Yields (parent, rule) for every rule of a tree, depth first, in guide order."""
    yield parent, rule
    for child in rule.children or ():
        yield from walk(child, rule)


@dataclass(frozen=True)
class Vocabulary:
    """What a scene of one type may contain: per parent label, the allowed child labels
    with their count brackets; and which labels are groups and which are objects."""

    scene_type: str
    children: dict[str, dict[str, tuple[int, int]]]
    groups: frozenset[str]
    objects: frozenset[str]

    @property
    def labels(self) -> frozenset[str]:
        return self.groups | self.objects


def vocabulary(scene_type: str) -> Vocabulary:
    tree = TREES[scene_type]
    children: dict[str, dict[str, tuple[int, int]]] = {}
    groups, objects = set(), set()
    for _parent, rule in walk(tree):
        if rule.is_group:
            groups.add(rule.label)
            # `computer` appears under several parents with the same children: merge.
            kids = children.setdefault(rule.label, {})
            for c in rule.children:
                kids[c.label] = (c.lo, c.hi)
        else:
            objects.add(rule.label)
    return Vocabulary(scene_type, children, frozenset(groups), frozenset(objects))


def all_labels() -> list[str]:
    out = set()
    for t in SCENE_TYPES:
        out |= vocabulary(t).labels
    return sorted(out)


def label_color(label: str) -> tuple[float, float, float]:
    """A stable, well-spread display colour per label (linear RGB in [0, 1])."""
    h = int(hashlib.md5(label.encode()).hexdigest()[:8], 16)
    hue = (h % 360) / 360.0
    sat = 0.45 + ((h >> 9) % 40) / 100.0
    val = 0.70 + ((h >> 17) % 25) / 100.0
    return colorsys.hsv_to_rgb(hue, sat, val)


# --- reading the markdown guide ------------------------------------------------------

_LINE = re.compile(r"^(?P<indent> *)(?P<label>[a-z_]+)(?P<slash>/?)\s*(?:\[(?P<count>[0-9-]+)\])?\s*(?P<rest>.*)$")


def parse_guide(markdown: str) -> dict[str, Rule]:
    """Reads the ```-fenced trees of annotation-guide.md into Rules (one per scene type),
    so tests can compare them with TREES."""
    trees: dict[str, Rule] = {}
    for block in re.findall(r"```\n(.*?)```", markdown, flags=re.S):
        lines = [ln for ln in block.splitlines() if ln.strip()]
        stack: list[tuple[int, dict]] = []
        root = None
        for ln in lines:
            m = _LINE.match(ln)
            if not m:
                raise ValueError(f"annotation guide: cannot read tree line {ln!r}")
            depth = len(m["indent"]) // 2
            lo, hi = 1, 1
            if m["count"]:
                a, _, b = m["count"].partition("-")
                lo, hi = int(a), int(b or a)
            looks = ()
            if "⚠" in m["rest"]:
                tail = m["rest"].split("⚠", 1)[1]
                tail = re.sub(r"\(.*?\)", "", tail)
                looks = tuple(x.strip() for x in tail.split(",") if x.strip())
            node = {"label": m["label"], "group": bool(m["slash"]), "lo": lo, "hi": hi,
                    "looks": looks, "kids": []}
            while stack and stack[-1][0] >= depth:
                stack.pop()
            if stack:
                stack[-1][1]["kids"].append(node)
            else:
                root = node
            stack.append((depth, node))

        def to_rule(n: dict) -> Rule:
            if n["group"]:
                return Rule(n["label"], n["lo"], n["hi"], tuple(to_rule(k) for k in n["kids"]))
            return Rule(n["label"], n["lo"], n["hi"], None, n["looks"])

        if root is not None:
            trees[root["label"]] = to_rule(root)
    return trees
