"""Draw a parse as a picture, like the paper's Figure 10: a plan view of the leaves
coloured by object label, with the objects' labels and outlines around the groups, and
the hierarchy as a tree beside it (a node with a single child is merged with it, the
labels joined by '/'; identical sibling subtrees are drawn once with 'xn').

    python -m scenegrammar.render SCENE HIERARCHY.json -o OUT.png [--width PX] [--title T]
        [--no-truth]

SCENE is the leaves file (.json) or the USD stage the hierarchy was parsed from (the
hierarchy file names leaf ids; geometry comes from SCENE). When SCENE carries a true
hierarchy (an annotated stage, a leaves file with `truth`), wrong labels are drawn red,
as in the paper: an object whose label differs from the truth's label of most of its
surface, a group with no true group of its label overlapping it by IoU ≥ 0.5.

Exit status: 0 success, 2 bad input (`error: <file>: <problem>` on stderr), 1 anything
unexpected. The PNG is written to a temporary file beside OUT and renamed: it appears
complete or not at all.
"""

from __future__ import annotations

import argparse
import colorsys
import hashlib
import os
import sys
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from PIL import Image, ImageDraw, ImageFont

from .bridge.errors import BridgeError, report_internal
from .bridge.export import default_mode
from .bridge.hierarchy import read_json, validate_hierarchy
from .bridge.packed import leaf_arrays

LEAVES_FORMAT = "scenegrammar.leaves/1"
WIDTH_RANGE_PX = (200, 10_000)
"""Widths drawn: below 200 the plan has no room inside its margins; at 100,000 the
picture is 2 gigapixels, minutes of work and a file no viewer opens."""

BG = (250, 250, 247)
INK = (25, 25, 25)
WRONG = (205, 20, 20)
FLOOR = (236, 232, 222)


class RenderError(BridgeError):
    """Bad input: names the file and the problem. A BridgeError, so that `main` reports
    the bridge's own refusals (of a stage, of a JSON file) the same way."""


def label_color(label: str) -> tuple[float, float, float]:
    """The dataset generator's colour of a label (`scenegen.vocabulary.label_color`), so
    parses and the generated plan views agree. Subpart labels take their object's."""
    label = label.split("#", 1)[0]
    h = int(hashlib.md5(label.encode()).hexdigest()[:8], 16)
    hue = (h % 360) / 360.0
    sat = 0.45 + ((h >> 9) % 40) / 100.0
    val = 0.70 + ((h >> 17) % 25) / 100.0
    return colorsys.hsv_to_rgb(hue, sat, val)


def _rgb(c: tuple[float, float, float], k: float = 1.0) -> tuple[int, int, int]:
    r, g, b = (int(255 * min(1.0, max(0.0, ch * k))) for ch in c)
    return (r, g, b)


def _font(size: int) -> ImageFont.ImageFont | ImageFont.FreeTypeFont:
    try:
        return ImageFont.load_default(size=size)
    except TypeError:  # Pillow without FreeType
        return ImageFont.load_default()


# --- inputs ------------------------------------------------------------------------------


@dataclass
class Leaf:
    id: str
    points: np.ndarray  # (N, 3) metres, Z up
    tris: np.ndarray  # (T, 3)
    area: float


@dataclass
class Scene:
    id: str
    leaves: list[Leaf]
    truth: dict[str, Any] | None


def load_scene(path: str | os.PathLike[str]) -> Scene:
    """Leaves and truth from a leaves file or, through the bridge's export, a USD stage."""
    p = Path(path)
    if p.suffix.lower() == ".json":
        doc = read_json(p)
        if not isinstance(doc, dict) or doc.get("format") != LEAVES_FORMAT:
            raise RenderError(p, f"not a leaves file (format is not {LEAVES_FORMAT!r})")
    else:
        from .bridge.export import export_stage

        doc = export_stage(p)
    leaves = []
    try:
        for leaf in doc["leaves"]:
            pts, tris = leaf_arrays(leaf)
            tris = tris.astype(np.int64)
            if len(tris) and (tris.max() >= len(pts) or tris.min() < 0):
                raise RenderError(p, f"leaf {leaf['id']}: triangle index out of range")
            leaves.append(Leaf(str(leaf["id"]), pts, tris, float(leaf.get("area_m2", 0.0))))
    except (KeyError, TypeError, ValueError) as e:
        raise RenderError(p, f"malformed leaves: {e}") from None
    if not leaves:
        raise RenderError(p, "no leaves")
    return Scene(str(doc.get("scene_id", p.stem)), leaves, doc.get("truth"))


def load_hierarchy(path: str | os.PathLike[str]) -> dict[str, Any]:
    doc = read_json(path)
    validate_hierarchy(doc, path)
    return doc


# --- trees -------------------------------------------------------------------------------


@dataclass
class Node:
    label: str
    leaves: list[int]  # every leaf below, as indices into Scene.leaves
    children: list[Node] = field(default_factory=list)
    is_object: bool = False
    wrong: bool = False


def _build(raw: Any, index: dict[str, int], where: Path) -> Node:
    if not isinstance(raw, dict) or not isinstance(raw.get("label"), str):
        raise RenderError(where, "a node without a label")
    if "leaves" in raw:
        ids = raw["leaves"]
        missing = [i for i in ids if i not in index]
        if missing:
            raise RenderError(where, f"leaf {missing[0]!r} is not in the scene (is this the scene it was parsed from?)")
        return Node(raw["label"], [index[i] for i in ids], is_object=True)
    kids = [_build(c, index, where) for c in raw.get("children", [])]
    if not kids:
        raise RenderError(where, f"node {raw['label']!r} has neither children nor leaves")
    return Node(raw["label"], [lf for k in kids for lf in k.leaves], kids)


def walk(n: Node, depth: int = 0):
    yield n, depth
    for c in n.children:
        yield from walk(c, depth + 1)


def mark_wrong(pred: Node, truth: Node, areas: np.ndarray) -> None:
    """Red labels of Figure 10: objects by the truth's object label of most of their
    surface, groups by a true group of the same label with IoU ≥ 0.5 (by area)."""
    true_object = {}
    true_groups: list[tuple[str, set[int]]] = []
    for n, d in walk(truth):
        if n.is_object:
            for lf in n.leaves:
                true_object[lf] = n.label
        elif d > 0:
            true_groups.append((n.label, set(n.leaves)))

    def area(s) -> float:
        return float(sum(areas[i] for i in s))

    for n, d in walk(pred):
        if d == 0:
            continue
        if n.is_object:
            votes: dict[str, float] = {}
            for lf in n.leaves:
                lab = true_object.get(lf, "")
                votes[lab] = votes.get(lab, 0.0) + areas[lf]
            n.wrong = max(votes, key=votes.get) != n.label
        else:
            mine = set(n.leaves)
            n.wrong = not any(
                lab == n.label and area(mine & s) >= 0.5 * max(area(mine | s), 1e-12) for lab, s in true_groups
            )


@dataclass
class Row:
    text: str
    wrong: bool
    color: tuple[float, float, float]
    children: list[Row]


def tree_rows(n: Node) -> Row:
    """Merge single-child chains ('a/b'), then collapse identical siblings ('xn')."""
    labels, wrong, cur = [n.label], n.wrong, n
    while len(cur.children) == 1:
        cur = cur.children[0]
        labels.append(cur.label)
        wrong = wrong or cur.wrong
    kids = [tree_rows(c) for c in cur.children]
    merged: list[tuple[Row, int]] = []
    for k in kids:
        key = _key(k)
        for i, (m, count) in enumerate(merged):
            if _key(m) == key:
                merged[i] = (m, count + 1)
                break
        else:
            merged.append((k, 1))
    children = [Row(f"{m.text} x{c}" if c > 1 else m.text, m.wrong, m.color, m.children) for m, c in merged]
    return Row("/".join(labels), wrong, label_color(cur.label), children)


def _key(r: Row) -> tuple:
    return (r.text, r.wrong, tuple(_key(c) for c in r.children))


# --- drawing -----------------------------------------------------------------------------


def _cross2(a: np.ndarray, b: np.ndarray) -> float:
    return float(a[0] * b[1] - a[1] * b[0])


def _hull(pts: np.ndarray) -> np.ndarray:
    """Convex hull of 2-d points (monotone chain), counter-clockwise."""
    pts = np.unique(np.round(pts, 4), axis=0)
    if len(pts) < 3:
        return pts
    pts = pts[np.lexsort((pts[:, 1], pts[:, 0]))]

    def half(seq):
        out: list[np.ndarray] = []
        for p in seq:
            while len(out) >= 2 and _cross2(out[-1] - out[-2], p - out[-2]) <= 0:
                out.pop()
            out.append(p)
        return out

    lower, upper = half(pts), half(pts[::-1])
    return np.array(lower[:-1] + upper[:-1])


def _dashed(dr: ImageDraw.ImageDraw, poly: list[tuple[float, float]], fill, width: int, dash: float = 9.0) -> None:
    for a, b in zip(poly, poly[1:] + poly[:1]):
        a, b = np.asarray(a), np.asarray(b)
        length = float(np.linalg.norm(b - a))
        steps = max(1, int(length // dash))
        for s in range(0, steps, 2):
            p = a + (b - a) * (s / steps)
            q = a + (b - a) * (min(s + 1, steps) / steps)
            dr.line([tuple(p), tuple(q)], fill=fill, width=width)


def _text_halo(dr: ImageDraw.ImageDraw, xy, text: str, font, fill, anchor: str = "mm") -> None:
    dr.text(xy, text, font=font, fill=fill, anchor=anchor, stroke_width=3, stroke_fill=(255, 255, 255))


def draw_plan(scene: Scene, pred: Node, size_px: int, label_objects: bool | None = None) -> Image.Image:
    leaves = scene.leaves
    allp = np.concatenate([lf.points for lf in leaves])
    x0, y0 = allp[:, 0].min(), allp[:, 1].min()
    x1, y1 = allp[:, 0].max(), allp[:, 1].max()
    pad = 40
    scale = (size_px - 2 * pad) / max(x1 - x0, y1 - y0, 1e-6)
    W, H = int((x1 - x0) * scale) + 2 * pad, int((y1 - y0) * scale) + 2 * pad + 20
    img = Image.new("RGB", (W, H), BG)
    dr = ImageDraw.Draw(img)

    def px(x, y):
        return (pad + (x - x0) * scale, pad + (y1 - y) * scale)

    dr.rectangle([px(x0 - 0.05, y1 + 0.05), px(x1 + 0.05, y0 - 0.05)], fill=FLOOR, outline=(90, 90, 90), width=2)
    objects = [n for n, _ in walk(pred) if n.is_object]

    def areas_of(n: Node) -> float:
        return sum(leaves[lf].area for lf in n.leaves)

    color_of = {}
    for n in objects:
        for lf in n.leaves:
            color_of[lf] = label_color(n.label)
    zmin, zmax = float(allp[:, 2].min()), float(allp[:, 2].max())
    span = max(zmax - zmin, 1e-6)
    faces = []
    for i, lf in enumerate(leaves):
        if not len(lf.tris):
            continue
        t = lf.points[lf.tris]  # (T, 3, 3)
        nrm = np.cross(t[:, 1] - t[:, 0], t[:, 2] - t[:, 0])
        nz = np.abs(nrm[:, 2]) / (np.linalg.norm(nrm, axis=1) + 1e-12)
        zc = t[:, :, 2].mean(axis=1)
        for k in np.nonzero(nz >= 0.2)[0]:
            faces.append((zc[k], i, t[k]))
    faces.sort(key=lambda f: f[0])
    for zc, i, tri in faces:
        shade = 0.55 + 0.45 * ((zc - zmin) / span) ** 0.5
        dr.polygon([px(v[0], v[1]) for v in tri], fill=_rgb(color_of.get(i, (0.6, 0.6, 0.6)), shade))
    small, mid = _font(12), _font(13)
    # Group outlines: the convex hull of the group's leaves, grown a little per depth.
    for n, d in walk(pred):
        if d == 0 or n.is_object:
            continue
        pts = np.concatenate([leaves[lf].points[:, :2] for lf in n.leaves])
        hull = _hull(pts)
        if len(hull) < 3:
            continue
        c = hull.mean(axis=0)
        grow = 0.06 + 0.04 / d
        hull = c + (hull - c) * (1 + grow / max(float(np.linalg.norm(hull - c, axis=1).max()), 1e-6))
        poly = [px(x, y) for x, y in hull]
        col = WRONG if n.wrong else _rgb(label_color(n.label), 0.65)
        _dashed(dr, poly, col, 2)
        top = max(poly, key=lambda p: -p[1])
        _text_halo(dr, (top[0], top[1] - 8), n.label, small, col)
    if label_objects is None:
        label_objects = len(objects) <= 60
    placed: list[tuple[float, float, float, float]] = []
    for n in sorted(objects, key=lambda o: -float(areas_of(o))):
        if not (label_objects or n.wrong):
            continue
        pts = np.concatenate([leaves[lf].points for lf in n.leaves])
        x, y = px((pts[:, 0].min() + pts[:, 0].max()) / 2, (pts[:, 1].min() + pts[:, 1].max()) / 2)
        w = dr.textlength(n.label, font=mid) + 6
        for dy in (0, 15, -15, 30, -30, 45, -45):
            box = (x - w / 2, y + dy - 8, x + w / 2, y + dy + 8)
            if not any(box[0] < b[2] and b[0] < box[2] and box[1] < b[3] and b[1] < box[3] for b in placed):
                break
        placed.append(box)
        _text_halo(dr, (x, y + dy), n.label, mid, WRONG if n.wrong else INK)
    sx, sy = pad, H - 18
    dr.line([(sx, sy), (sx + scale, sy)], fill=INK, width=3)
    dr.text((sx + scale + 6, sy), "1 m", fill=INK, font=small, anchor="lm")
    return img


def draw_tree(root: Row, height_hint: int) -> Image.Image:
    font = _font(13)
    rows: list[tuple[Row, int, float]] = []  # (row, depth, y in leaf rows)
    n_leaf_rows = 0

    def place(r: Row, depth: int) -> float:
        nonlocal n_leaf_rows
        if not r.children:
            rows.append((r, depth, float(n_leaf_rows)))
            n_leaf_rows += 1
            return rows[-1][2]
        ys = [place(c, depth + 1) for c in r.children]
        y = (ys[0] + ys[-1]) / 2
        rows.append((r, depth, y))
        return y

    place(root, 0)
    probe = ImageDraw.Draw(Image.new("RGB", (1, 1)))
    widths: dict[int, float] = {}
    for r, d, _ in rows:
        widths[d] = max(widths.get(d, 0.0), probe.textlength(r.text, font=font) + 22)
    xs, x = {}, 16.0
    for d in sorted(widths):
        xs[d] = x
        x += widths[d] + 26
    pitch = max(20.0, min(30.0, (height_hint - 40) / max(n_leaf_rows, 1)))
    W, H = int(x) + 10, int(n_leaf_rows * pitch + 40)
    img = Image.new("RGB", (W, H), (255, 255, 255))
    dr = ImageDraw.Draw(img)
    pos = {id(r): (xs[d], 20 + y * pitch + pitch / 2) for r, d, y in rows}
    for r, d, _ in rows:
        x0, y0 = pos[id(r)]
        for c in r.children:
            cx, cy = pos[id(c)]
            mid = x0 + widths[d] + 13
            dr.line([(x0 + widths[d] - 4, y0), (mid, y0), (mid, cy), (cx, cy)], fill=(150, 150, 150), width=1)
    for r, d, _ in rows:
        x0, y0 = pos[id(r)]
        w = probe.textlength(r.text, font=font) + 16
        dr.rounded_rectangle([x0, y0 - 10, x0 + w, y0 + 10], radius=5, fill=_rgb(r.color, 1.0), outline=_rgb(r.color, 0.6))
        dr.text((x0 + 8, y0), r.text, font=font, fill=WRONG if r.wrong else INK, anchor="lm")
    return img


def render(scene_path: str | os.PathLike[str], hierarchy_path: str | os.PathLike[str], out: str | os.PathLike[str], *,
           width: int = 1600, title: str | None = None, use_truth: bool = True) -> tuple[int, int]:
    """Draw the parse in `hierarchy_path` of the scene at `scene_path` to the PNG `out`.
    Returns the picture's size."""
    out_path = Path(out)
    if out_path.suffix.lower() != ".png":
        raise RenderError(out, "output must be a .png file")
    if not WIDTH_RANGE_PX[0] <= width <= WIDTH_RANGE_PX[1]:
        raise RenderError(out, f"width must be {WIDTH_RANGE_PX[0]} to {WIDTH_RANGE_PX[1]} pixels, found {width}")
    directory = out_path.parent if str(out_path.parent) else Path(".")
    if not directory.is_dir():
        raise RenderError(out, "output directory does not exist")
    doc = load_hierarchy(hierarchy_path)
    scene = load_scene(scene_path)
    index = {lf.id: i for i, lf in enumerate(scene.leaves)}
    pred = _build(doc["root"], index, Path(hierarchy_path))
    areas = np.array([lf.area for lf in scene.leaves])
    f1 = None
    if use_truth and scene.truth:
        truth = _build(scene.truth, index, Path(scene_path))
        mark_wrong(pred, truth, areas)
        objs = [n for n, _ in walk(pred) if n.is_object]
        f1 = sum(areas[lf] for n in objs if not n.wrong for lf in n.leaves) / max(areas.sum(), 1e-12)
    plan = draw_plan(scene, pred, size_px=int(width * 0.55))
    tree = draw_tree(tree_rows(pred), plan.height)
    head = 34
    W, H = plan.width + tree.width + 10, max(plan.height, tree.height) + head
    img = Image.new("RGB", (W, H), (255, 255, 255))
    img.paste(plan, (0, head))
    img.paste(tree, (plan.width + 10, head))
    dr = ImageDraw.Draw(img)
    if title is None:
        e = doc.get("energy", {}).get("total")
        bits = [scene.id, str(doc.get("method", "")), f"{len(scene.leaves)} leaves"]
        if e is not None:
            bits.append(f"energy {e:.1f}")
        if f1 is not None:
            bits.append(f"leaf area labeled right {100 * f1:.1f}% (red: wrong)")
        title = "   ".join(b for b in bits if b)
    dr.text((12, head / 2), title, font=_font(16), fill=INK, anchor="lm")
    tmp: str | None = None
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{out_path.name}.", suffix=".tmp", dir=directory)
        os.close(fd)
        img.save(tmp, format="PNG", optimize=True)
        default_mode(tmp)
        os.replace(tmp, out_path)
        tmp = None
    except OSError as e:  # a read-only or full folder: the user's to fix, so bad input
        raise RenderError(out, f"cannot write the picture: {e.strerror or e}") from None
    finally:
        if tmp is not None:
            Path(tmp).unlink(missing_ok=True)
    return img.size


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m scenegrammar.render", description=__doc__.split("\n\n")[0])
    p.add_argument("scene", metavar="SCENE", help="leaves file or USD stage the hierarchy was parsed from")
    p.add_argument("hierarchy", metavar="HIERARCHY.json")
    p.add_argument("-o", "--output", required=True, metavar="OUT.png")
    p.add_argument("--width", type=int, default=1600,
                   help=f"approximate picture width in pixels, {WIDTH_RANGE_PX[0]} to {WIDTH_RANGE_PX[1]}")
    p.add_argument("--title", default=None)
    p.add_argument("--no-truth", action="store_true", help="do not mark wrong labels even if the scene is annotated")
    try:
        args = p.parse_args(argv)
    except SystemExit as e:  # usage errors are bad input
        return 2 if e.code else 0
    try:
        size = render(args.scene, args.hierarchy, args.output, width=args.width, title=args.title,
                      use_truth=not args.no_truth)
    except BridgeError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    except Exception as e:
        report_internal(args.scene, e)
        return 1
    print(f"{args.output}: {size[0]}x{size[1]}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
