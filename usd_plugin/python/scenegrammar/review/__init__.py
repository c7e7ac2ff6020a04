"""The review page: one self-contained HTML file over a folder of parses, for the person
who checks what the parser was unsure of.

    python -m scenegrammar.review INPUT... -o review.html [--scenes DIR]... [--title T]
        [--max-triangles N]

An INPUT is a parsed stage (the USD output of `parse` or `batch`: labeled Xforms with
`semantic:confidence`), a hierarchy file (`parse -o h.json`), or a folder searched for
both (recursively; other files are passed over). A hierarchy file names leaf ids, not
geometry: it is drawn over the stage or leaves file it was parsed from, found by its
`scene_id` (`<scene_id>.usd*`, `<scene_id>.json`, `<scene_id>.leaves.json`) in its own
folder and then in each `--scenes` folder, the first holding every leaf it names.

The page holds everything it needs (three.js r187, MIT, inlined; `vendor/LICENSE.three`)
and opens from disk with no network: a 3D view of one scene (orbit, zoom; meshes coloured
by object label; click a mesh for its chain of labels and confidences), the hierarchy as
a collapsible tree in step with the view, and the collection's nodes least confident
first. Its root element `#review` carries `data-scenes` and `data-nodes` (the counts
loaded) and, as the user works, `data-scene`, `data-selected` and `data-highlighted`
(the meshes lit), so a test can check what it shows. Geometry over `--max-triangles` in
all is simplified for display by vertex clustering; the page says so.

Exit status: 0 success, 2 bad input (`error: <file>: <problem>` on stderr), 1 anything
unexpected. The page is written to a temporary file beside OUT and renamed.
"""

from __future__ import annotations

import base64
import json
import os
import sys
import tempfile
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..bridge.errors import BridgeError, warn
from ..bridge.export import default_mode
from ..bridge.hierarchy import leaf_ids, read_json, validate_hierarchy
from ..bridge.schema import CONFIDENCE_ATTR, PARSED_AS_ATTR
from ..render import LEAVES_FORMAT, label_color, load_scene

HIERARCHY_FORMAT = "scenegrammar.hierarchy/1"
USD_SUFFIXES = (".usd", ".usda", ".usdc", ".usdz")
DEFAULT_MAX_TRIANGLES = 500_000
"""Triangles a page carries before its geometry is simplified: at 28 bytes a triangle
inlined (base64 float32 points, uint32 indices), about 15 MB, what a browser opens in a
second or two."""
UNKNOWN_RGB = (0.62, 0.62, 0.62)
HEADLESS_CHROMIUM_FLAGS = (
    "--headless=new", "--no-sandbox", "--disable-gpu", "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
    "--disable-quic", "--no-first-run", "--disable-background-networking", "--disable-component-update",
    "--disable-sync",
)
"""How the tests and `scripts/screenshot-review` open a page in Debian's Chromium on a
machine with no GPU and no network: WebGL through SwiftShader, no background requests."""
HERE = Path(__file__).resolve().parent


class ReviewError(BridgeError):
    """Bad input: names the file and the problem."""


@dataclass
class Shape:
    """One mesh as the page draws it: points (N, 3) float32 in metres, Z up."""

    id: str
    points: np.ndarray
    triangles: np.ndarray  # (T, 3) uint32


@dataclass
class Review:
    """One scene of the page: its meshes and its labeled tree (nodes name mesh indices)."""

    name: str
    kind: str  # "stage" or "hierarchy"
    shapes: list[Shape]
    root: dict[str, Any]


# --- inputs ------------------------------------------------------------------------------


def _files(inputs: Sequence[str | os.PathLike[str]]) -> list[Path]:
    out: list[Path] = []
    for i in inputs:
        p = Path(i)
        if p.is_dir():
            found = sorted(f for f in p.rglob("*") if f.is_file() and not f.name.startswith("."))
            out.extend(f for f in found if f.suffix.lower() in USD_SUFFIXES + (".json",))
        elif p.is_file():
            out.append(p)
        else:
            raise ReviewError(p, "no such file or folder")
    return out


def _json_format(path: Path) -> str | None:
    """The `format` of a JSON file, read from its head (leaves files are large)."""
    with path.open("rb") as f:
        head = f.read(4096).decode("utf-8", errors="replace")
    key = head.find('"format"')
    if key < 0:
        return None
    rest = head[key + len('"format"'):].lstrip().lstrip(":").lstrip()
    if not rest.startswith('"'):
        return None
    end = rest.find('"', 1)
    return rest[1:end] if end > 0 else None


def _shapes(leaves: Iterable[tuple[str, np.ndarray, np.ndarray]]) -> list[Shape]:
    return [Shape(i, np.asarray(p, np.float32), np.asarray(t, np.uint32)) for i, p, t in leaves]


def _mesh_indices(node: dict[str, Any], index: dict[str, int], where: Path) -> dict[str, Any]:
    """`node` with leaf ids replaced by mesh indices, keeping what the page shows."""
    out: dict[str, Any] = {"label": node["label"]}
    for key in ("confidence", "parsed_as", "alternatives", "prim"):
        if node.get(key) is not None:
            out[key] = node[key]
    if "children" in node:
        out["children"] = [_mesh_indices(c, index, where) for c in node["children"]]
    else:
        try:
            out["meshes"] = [index[lf] for lf in node.get("leaves", ())]
        except KeyError as e:
            raise ReviewError(where, f"names leaf {e.args[0]}, which its scene does not hold") from None
    return out


def load_stage(path: Path) -> Review | None:
    """A parsed stage's meshes and labeled tree, with each node's confidence and
    `parsedAs` read from its prim; None for a stage with no labeled prims."""
    from ..bridge.export import export_stage, open_stage

    stage = open_stage(path)
    doc = export_stage(stage, truth_optional=True, lenient=True, truth_prims=True)
    if doc["truth"] is None:
        return None

    def annotate(node: dict[str, Any]) -> None:
        prim = stage.GetPrimAtPath(node["prim"].split("[", 1)[0])
        if prim:
            c = prim.GetAttribute(CONFIDENCE_ATTR)
            if c and c.HasAuthoredValue():
                node["confidence"] = float(c.Get())
            pa = prim.GetAttribute(PARSED_AS_ATTR)
            if pa and pa.HasAuthoredValue():
                node["parsed_as"] = str(pa.Get())
        for child in node.get("children", ()):
            annotate(child)

    annotate(doc["truth"])
    leaves = doc["leaves"]
    shapes = _shapes((lf["id"], lf["points"], lf["triangles"]) for lf in leaves)
    index = {s.id: i for i, s in enumerate(shapes)}
    return Review(str(path), "stage", shapes, _mesh_indices(doc["truth"], index, path))


def _scene_candidates(scene_id: str, folders: Iterable[Path]) -> Iterable[Path]:
    for folder in folders:
        for name in [scene_id + s for s in USD_SUFFIXES] + [scene_id + ".json", scene_id + ".leaves.json"]:
            p = folder / name
            if p.is_file():
                yield p


def load_hierarchy_file(path: Path, scene_dirs: Sequence[Path]) -> Review:
    """A hierarchy file drawn over the scene it was parsed from (module docstring)."""
    doc = read_json(path)
    validate_hierarchy(doc, path)
    wanted = set(leaf_ids(doc["root"]))
    tried: list[str] = []
    for candidate in _scene_candidates(doc["scene_id"], [path.parent, *scene_dirs]):
        if candidate.resolve() == path.resolve():
            continue
        if candidate.suffix == ".json" and _json_format(candidate) != LEAVES_FORMAT:
            continue
        tried.append(str(candidate))
        scene = load_scene(candidate)
        index = {lf.id: i for i, lf in enumerate(scene.leaves)}
        if wanted <= index.keys():
            shapes = _shapes((lf.id, lf.points, lf.tris) for lf in scene.leaves)
            return Review(str(path), "hierarchy", shapes, _mesh_indices(doc["root"], index, path))
    looked = ", ".join(str(d) for d in [path.parent, *scene_dirs])
    why = f"; {', '.join(tried)} do not hold its leaves" if tried else ""
    raise ReviewError(
        path, f"the scene {doc['scene_id']!r} it was parsed from is not in {looked}{why} (pass --scenes DIR)"
    )


def load_reviews(inputs: Sequence[str | os.PathLike[str]], scene_dirs: Sequence[str | os.PathLike[str]] = ()) -> list[Review]:
    """Every parsed stage and hierarchy file among `inputs`, in path order."""
    dirs = [Path(d) for d in scene_dirs]
    for d in dirs:
        if not d.is_dir():
            raise ReviewError(d, "--scenes must name a folder")
    reviews: list[Review] = []
    for f in _files(inputs):
        if f.suffix.lower() == ".json":
            if _json_format(f) == HIERARCHY_FORMAT:
                reviews.append(load_hierarchy_file(f, dirs))
            continue
        r = load_stage(f)
        if r is None:
            warn(f, "no labeled prims (not a parsed stage); left out")
        else:
            reviews.append(r)
    if not reviews:
        raise ReviewError(", ".join(str(i) for i in inputs), "holds no parsed stage or hierarchy file")
    if len(reviews) > 1:  # names below the folder the inputs share, as a curator thinks of them
        common = Path(os.path.commonpath([Path(r.name).resolve().parent for r in reviews]))
        for r in reviews:
            r.name = Path(r.name).resolve().relative_to(common).as_posix()
    return reviews


# --- geometry budget -----------------------------------------------------------------------


def cluster_vertices(points: np.ndarray, triangles: np.ndarray, cell: float) -> tuple[np.ndarray, np.ndarray]:
    """Vertex clustering (Rossignac and Borrel 1993): points merged per grid cell of side
    `cell` into their mean, triangles that collapse dropped. Display only."""
    if cell <= 0 or len(triangles) == 0:
        return points, triangles
    keys = np.floor(points / cell).astype(np.int64)
    _, inverse = np.unique(keys, axis=0, return_inverse=True)
    inverse = inverse.reshape(-1)
    n = int(inverse.max()) + 1
    sums = np.zeros((n, 3), np.float64)
    np.add.at(sums, inverse, points)
    merged = (sums / np.bincount(inverse, minlength=n)[:, None]).astype(np.float32)
    t = inverse[triangles.astype(np.int64)]
    keep = (t[:, 0] != t[:, 1]) & (t[:, 1] != t[:, 2]) & (t[:, 0] != t[:, 2])
    if not keep.any():  # a mesh smaller than a cell stays visible as its first triangle
        return points, triangles[:1]
    return merged, t[keep].astype(np.uint32)


def fit_budget(reviews: list[Review], max_triangles: int) -> tuple[int, int]:
    """Simplify every mesh with one grid, the coarsest share of each scene's size that
    brings the page under `max_triangles` (bisection). Returns (before, after)."""
    before = sum(len(s.triangles) for r in reviews for s in r.shapes)
    if before <= max_triangles:
        return before, before
    sizes = []
    for r in reviews:
        pts = np.concatenate([s.points for s in r.shapes if len(s.points)])
        sizes.append(float(np.linalg.norm(pts.max(0) - pts.min(0))) or 1.0)

    def simplified(share: float) -> list[list[tuple[np.ndarray, np.ndarray]]]:
        return [[cluster_vertices(s.points, s.triangles, share * size) for s in r.shapes] for r, size in zip(reviews, sizes)]

    lo, hi = 0.0, 0.05
    best = simplified(hi)
    while sum(len(t) for scene in best for _, t in scene) > max_triangles and hi < 1.0:
        hi *= 2
        best = simplified(hi)
    for _ in range(10):
        mid = (lo + hi) / 2
        trial = simplified(mid)
        if sum(len(t) for scene in trial for _, t in scene) <= max_triangles:
            hi, best = mid, trial
        else:
            lo = mid
    for r, scene in zip(reviews, best):
        for s, (p, t) in zip(r.shapes, scene):
            s.points, s.triangles = p, t
    return before, sum(len(s.triangles) for r in reviews for s in r.shapes)


# --- the page ------------------------------------------------------------------------------


def _b64(a: np.ndarray) -> str:
    return base64.b64encode(np.ascontiguousarray(a).astype(a.dtype.newbyteorder("<")).tobytes()).decode("ascii")


def _labels(node: dict[str, Any], out: set[str]) -> set[str]:
    out.add(node["label"])
    for c in node.get("children", ()):
        _labels(c, out)
    return out


def count_nodes(node: dict[str, Any]) -> int:
    return 1 + sum(count_nodes(c) for c in node.get("children", ()))


def _hex(rgb: tuple[float, float, float]) -> str:
    return "#" + "".join(f"{int(round(255 * min(1.0, max(0.0, c)))):02x}" for c in rgb)


def page_data(reviews: Sequence[Review], title: str, simplified: tuple[int, int]) -> dict[str, Any]:
    labels: set[str] = set()
    for r in reviews:
        _labels(r.root, labels)
    colors = {lab: _hex(UNKNOWN_RGB if lab == "unknown" else label_color(lab)) for lab in sorted(labels)}
    return {
        "title": title,
        "colors": colors,
        "triangles": {"source": simplified[0], "shown": simplified[1]},
        "scenes": [
            {
                "name": r.name,
                "kind": r.kind,
                "meshes": [{"id": s.id, "points": _b64(s.points), "triangles": _b64(s.triangles)} for s in r.shapes],
                "root": r.root,
            }
            for r in reviews
        ],
    }


def _script_safe(text: str) -> str:
    """JSON inside <script>: '<' only occurs in strings, where \\u003c means the same."""
    return text.replace("<", "\\u003c")


def build_page(reviews: Sequence[Review], title: str, simplified: tuple[int, int]) -> str:
    data = page_data(reviews, title, simplified)
    nodes = sum(count_nodes(r.root) for r in reviews)
    template = (HERE / "page.html").read_text(encoding="utf-8")
    parts = {
        "TITLE": title.replace("&", "&amp;").replace("<", "&lt;"),
        "SCENES": str(len(reviews)),
        "NODES": str(nodes),
        "STYLE": (HERE / "page.css").read_text(encoding="utf-8"),
        "THREE": (HERE / "vendor" / "three.min.js").read_text(encoding="utf-8"),
        "APP": (HERE / "page.js").read_text(encoding="utf-8"),
        "DATA": _script_safe(json.dumps(data, separators=(",", ":"), allow_nan=False)),
    }
    for key, value in parts.items():
        template = template.replace("{{" + key + "}}", value)
    return template


def review(
    inputs: Sequence[str | os.PathLike[str]],
    out: str | os.PathLike[str],
    *,
    scene_dirs: Sequence[str | os.PathLike[str]] = (),
    title: str | None = None,
    max_triangles: int = DEFAULT_MAX_TRIANGLES,
) -> dict[str, int]:
    """Write the review page of `inputs` to `out`; returns its counts."""
    out_path = Path(out)
    if out_path.suffix.lower() not in (".html", ".htm"):
        raise ReviewError(out_path, "the review page must be an .html file")
    if not out_path.parent.is_dir():
        raise ReviewError(out_path, "the folder to write it in does not exist")
    if max_triangles < 1:
        raise ReviewError(out_path, "--max-triangles must be at least 1")
    reviews = load_reviews(inputs, scene_dirs)
    simplified = fit_budget(reviews, max_triangles)
    if simplified[1] < simplified[0]:
        warn(out_path, f"{simplified[0]} triangles simplified to {simplified[1]} for display (--max-triangles)")
    text = build_page(reviews, title or f"scenegrammar review: {len(reviews)} scene{'s' * (len(reviews) != 1)}", simplified)
    tmp: str | None = None
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{out_path.name}.", suffix=".tmp", dir=out_path.parent)
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(text)
        default_mode(tmp)
        os.replace(tmp, out_path)
        tmp = None
    except OSError as e:
        raise ReviewError(out_path, f"cannot write the page: {e.strerror or e}") from None
    finally:
        if tmp is not None:
            Path(tmp).unlink(missing_ok=True)
    return {"scenes": len(reviews), "nodes": sum(count_nodes(r.root) for r in reviews), "bytes": len(text.encode())}


def main(argv: list[str] | None = None) -> int:
    import argparse

    from ..bridge.errors import report_internal

    p = argparse.ArgumentParser(prog="python -m scenegrammar.review", description=__doc__.split("\n\n")[0])
    p.add_argument("inputs", nargs="+", metavar="INPUT", help="parsed stages, hierarchy files, or folders of them")
    p.add_argument("-o", "--output", required=True, metavar="OUT.html")
    p.add_argument("--scenes", action="append", default=[], metavar="DIR",
                   help="a folder holding the stages or leaves files the hierarchy files were parsed from")
    p.add_argument("--title", default=None)
    p.add_argument("--max-triangles", type=int, default=DEFAULT_MAX_TRIANGLES,
                   help=f"simplify the geometry shown above this many triangles in all (default {DEFAULT_MAX_TRIANGLES})")
    try:
        args = p.parse_args(argv)
    except SystemExit as e:
        return 2 if e.code else 0
    try:
        counts = review(args.inputs, args.output, scene_dirs=args.scenes, title=args.title,
                        max_triangles=args.max_triangles)
    except BridgeError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    except Exception as e:
        report_internal(args.output, e)
        return 1
    print(json.dumps({"output": args.output, **counts}))
    return 0
