"""The label vocabulary and group structure of docs/vocabulary.md (the shared
annotation guide's bedroom, classroom and library, and the project's living room,
kitchen, office and bathroom), read from that file: the one vocabulary the generator and
the engine (its look-alikes, `crates/core/src/eval.rs`) both read.

The generator builds scenes only from these trees, and the tests check every generated
scene against them (only these labels, only these parent-child pairs, counts within the
brackets).
"""

from __future__ import annotations

import colorsys
import hashlib
import re
from dataclasses import dataclass, field
from pathlib import Path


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


GUIDE = Path(__file__).resolve().parents[2] / "docs" / "vocabulary.md"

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
    """Reads the ```-fenced trees of a guide (docs/vocabulary.md, the shared
    annotation-guide.md) into Rules, one per scene type, in the guide's order."""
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


TREES: dict[str, Rule] = parse_guide(GUIDE.read_text(encoding="utf-8"))
SCENE_TYPES: tuple[str, ...] = tuple(TREES)
