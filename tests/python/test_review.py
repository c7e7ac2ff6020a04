"""`scenegrammar review`: the self-contained review page over real parses of the bundled
raw bedroom, checked as a file and, in a real headless Chromium driven by Playwright, as
a page (loads without console errors, counts match, clicks select and highlight)."""

from __future__ import annotations

import json
import os
import re
import shutil
from pathlib import Path

import numpy as np
import pytest
from conftest import REPO, add_box, needs_engine, new_stage, set_label, sg
from pxr import UsdGeom

from scenegrammar import review

pytestmark = needs_engine
CHROMIUM = Path("/usr/bin/chromium")


@pytest.fixture(scope="module")
def parsed(tmp_path_factory) -> dict[str, Path]:
    """The raw bedroom parsed with the embedded grammar, once as a labeled stage and once
    as a hierarchy file; the raw stage itself lives in `examples/`."""
    d = tmp_path_factory.mktemp("review")
    (d / "stages").mkdir()
    (d / "hierarchies").mkdir()
    stage = d / "stages" / "raw_bedroom.labeled.usda"
    hierarchy = d / "hierarchies" / "raw_bedroom.json"
    sg("parse", REPO / "examples" / "raw_bedroom.usda", "--self-contained", "-o", stage)
    sg("parse", REPO / "examples" / "raw_bedroom.usda", "-o", hierarchy)
    return {"dir": d, "stage": stage, "hierarchy": hierarchy}


def _nodes(node: dict) -> list[dict]:
    return [node] + [n for c in node.get("children", ()) for n in _nodes(c)]


def _attrs(html: str) -> dict[str, str]:
    tag = re.search(r'<div id="review"([^>]*)>', html)
    assert tag, "no #review root element"
    return dict(re.findall(r'data-([a-z-]+)="([^"]*)"', tag.group(1)))


def test_page_counts_and_self_contained(parsed, tmp_path):
    out = tmp_path / "review.html"
    r = sg("--json", "review", parsed["stage"], parsed["hierarchy"], "--scenes", REPO / "examples", "-o", out)
    printed = json.loads(r.stdout)
    html = out.read_text(encoding="utf-8")
    tree = json.loads(parsed["hierarchy"].read_text())
    nodes = len(_nodes(tree["root"]))
    assert _attrs(html)["scenes"] == "2"
    assert _attrs(html)["nodes"] == str(2 * nodes)  # the stage reads back the hierarchy it was authored from
    assert printed["scenes"] == 2 and printed["nodes"] == 2 * nodes and printed["bytes"] == out.stat().st_size
    # self-contained: nothing is fetched, everything is inlined
    assert not re.search(r"<(script|link|img)[^>]+(src|href)=", html)
    assert "three.js r187" in html and "MIT" in html
    data = json.loads(re.search(r'<script type="application/json" id="review-data">(.*?)</script>', html, re.S).group(1))
    by_kind = {s["kind"]: s for s in data["scenes"]}
    # a hierarchy file keeps its alternatives; a stage its confidence and parsedAs, read from the prims
    confs = [n["confidence"] for n in _nodes(by_kind["hierarchy"]["root"])]
    assert confs == [n["confidence"] for n in _nodes(tree["root"])]
    assert [round(n["confidence"], 5) for n in _nodes(by_kind["stage"]["root"])] == [round(c, 5) for c in confs]
    assert sum(len(n.get("meshes", ())) for n in _nodes(by_kind["stage"]["root"])) == len(by_kind["stage"]["meshes"]) == 28


def test_ten_scenes_stay_under_five_megabytes(parsed, tmp_path):
    """The issue's size bar: 10 scenes of about 30 meshes (here the 28-mesh bedroom)."""
    folder = tmp_path / "many"
    folder.mkdir()
    for i in range(10):
        shutil.copy(parsed["hierarchy"], folder / f"raw_bedroom_{i}.json")
    out = tmp_path / "review.html"
    sg("review", folder, "--scenes", REPO / "examples", "-o", out)
    assert _attrs(out.read_text(encoding="utf-8"))["scenes"] == "10"
    assert out.stat().st_size < 5_000_000


def test_hierarchy_without_its_scene_is_refused(parsed, tmp_path):
    out = tmp_path / "review.html"
    r = sg("review", parsed["hierarchy"], "-o", out, check=False)
    assert r.returncode == 2
    assert str(parsed["hierarchy"]) in r.stderr and "raw_bedroom" in r.stderr and "--scenes" in r.stderr
    assert not out.exists() and not list(tmp_path.iterdir())


def test_unlabeled_stages_are_left_out(parsed, tmp_path):
    raw = tmp_path / "raw"
    raw.mkdir()
    shutil.copy(REPO / "examples" / "raw_bedroom.usda", raw)
    out = tmp_path / "review.html"
    r = sg("review", raw, "-o", out, check=False)
    assert r.returncode == 2 and "no parsed stage or hierarchy file" in r.stderr
    assert not out.exists()
    r = sg("review", raw, parsed["stage"], "-o", out)
    assert "no labeled prims" in r.stderr and _attrs(out.read_text(encoding="utf-8"))["scenes"] == "1"


def test_output_must_be_html(parsed, tmp_path):
    r = sg("review", parsed["stage"], "-o", tmp_path / "review.png", check=False)
    assert r.returncode == 2 and ".html" in r.stderr


def test_vertex_clustering_merges_a_cell_and_drops_collapsed_triangles():
    # two triangles: one spans three cells, one lies inside a single cell of side 1
    points = np.array([[0.1, 0.1, 0], [2.5, 0.1, 0], [0.1, 2.5, 0], [0.2, 0.2, 0], [0.3, 0.2, 0], [0.2, 0.3, 0]])
    tris = np.array([[0, 1, 2], [3, 4, 5]], np.uint32)
    merged, kept = review.cluster_vertices(points, tris, 1.0)
    assert len(kept) == 1 and len(set(kept[0].tolist())) == 3
    # cell (0,0,0) holds points 0, 3, 4, 5: their mean
    cell0 = merged[kept[0][0]]
    assert np.allclose(cell0, points[[0, 3, 4, 5]].mean(0), atol=1e-6)
    assert review.cluster_vertices(points, tris, 0.0)[1] is tris


def test_budget_simplifies_geometry_below_it(parsed, tmp_path):
    reviews = review.load_reviews([parsed["stage"]])
    before = sum(len(s.triangles) for s in reviews[0].shapes)
    was, now = review.fit_budget(reviews, before // 4)
    assert was == before and now <= before // 4 and now > 0
    assert all(len(s.triangles) >= 1 for s in reviews[0].shapes)  # every mesh stays visible
    out = tmp_path / "review.html"
    r = sg("review", parsed["stage"], "--max-triangles", str(before // 4), "-o", out)
    assert "simplified" in r.stderr


# --- in a real browser ---------------------------------------------------------------------


@pytest.fixture(scope="module")
def browser():
    playwright = pytest.importorskip("playwright.sync_api", reason="playwright is not installed (scripts/setup)")
    if not CHROMIUM.exists():
        pytest.skip(f"no headless Chromium at {CHROMIUM}: scripts/setup installs Debian's chromium where it can")
    with playwright.sync_playwright() as p:
        b = p.chromium.launch(executable_path=str(CHROMIUM), args=list(review.HEADLESS_CHROMIUM_FLAGS))
        yield b
        b.close()


def test_page_works_in_headless_chromium(parsed, tmp_path, browser):
    out = tmp_path / "review.html"
    sg("review", parsed["stage"], parsed["hierarchy"], "--scenes", REPO / "examples", "-o", out)
    page = browser.new_page(viewport={"width": 1400, "height": 900})
    errors: list[str] = []
    page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.goto(out.as_uri())
    root = page.locator("#review")
    assert root.get_attribute("data-scenes") == "2"
    nodes = page.evaluate("window.scenegrammarReview.nodes()")
    assert root.get_attribute("data-nodes") == str(len(nodes))
    assert page.locator("#notice").inner_text() == ""  # WebGL is on: the 3D view works

    # clicking a tree node lights exactly its meshes
    group = next(n for n in nodes if n["scene"] == int(root.get_attribute("data-scene")) and n["meshes"] > 1
                 and n["label"] != nodes[0]["label"])
    page.locator(f'#tree .row[data-node="{group["id"]}"]').click()
    assert root.get_attribute("data-selected") == str(group["id"])
    assert root.get_attribute("data-highlighted") == str(group["meshes"])
    assert page.locator("#tree .row.selected").count() == 1

    # clicking a mesh in the 3D view selects its object and shows its chain of labels
    page.locator("#tree .row").first.click()  # the root: every mesh lit and pickable
    hit = page.evaluate("""(() => { const r = window.scenegrammarReview;
        for (let i = 0; i < 200; i++) { const p = r.pointOn(i); if (p) return {mesh: i, owner: r.ownerOf(i), ...p}; }
        return null; })()""")
    assert hit is not None, "no mesh is visible in the 3D view"
    page.mouse.click(hit["x"], hit["y"])
    assert root.get_attribute("data-selected") == str(hit["owner"])
    info = page.locator("#info").inner_text()
    owner = nodes[hit["owner"]]
    assert owner["label"] in info and nodes[0]["label"] in info and "mesh " in info

    # the queue: most likely wrong first (a node left unknown by its parsed-as label's
    # confidence, any other by one minus its own); clicking an entry selects it
    first = page.locator("#queue li").first
    least = int(first.get_attribute("data-node"))
    first.click()
    assert root.get_attribute("data-selected") == str(least)
    order = [int(i) for i in page.eval_on_selector_all("#queue li", "els => els.map(e => e.dataset.node)")]
    doubts = [nodes[i]["doubt"] for i in order]
    assert doubts == sorted(doubts, reverse=True) and len(order) == len(nodes)
    assert nodes[least]["doubt"] == max(n["doubt"] for n in nodes)

    # another scene from the picker
    page.select_option("#scene-select", "1")
    assert root.get_attribute("data-scene") == "1" and root.get_attribute("data-selected") == ""
    assert errors == [], errors


def test_walls_and_ceiling_do_not_hide_the_room(tmp_path, browser):
    """A room seen from outside: the ceiling hidden, walls faint and passed through by a
    click, both drawn in full on request; an annotated stage reviews like a parsed one."""
    stage = new_stage(tmp_path / "room.usda", root="bedroom")
    set_label(stage.GetPrimAtPath("/bedroom"), "bedroom")
    set_label(UsdGeom.Xform.Define(stage, "/bedroom/structure").GetPrim(), "structure")
    add_box(stage, "/bedroom/structure/ceiling", size=(4, 4, 0.1), offset=(0, 0, 2.5), label="ceiling")
    for i, (size, offset) in enumerate([((4, 0.1, 2.5), (0, -0.1, 0)), ((0.1, 4, 2.5), (-0.1, 0, 0)),
                                        ((4, 0.1, 2.5), (0, 4, 0)), ((0.1, 4, 2.5), (4, 0, 0))]):
        add_box(stage, f"/bedroom/structure/wall_{i}", size=size, offset=offset, label="wall")
    add_box(stage, "/bedroom/bed", size=(2, 1.6, 0.5), offset=(1, 1, 0), label="bed")
    stage.Save()
    out = tmp_path / "review.html"
    sg("review", tmp_path / "room.usda", "-o", out)
    page = browser.new_page(viewport={"width": 1400, "height": 900})
    errors: list[str] = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.goto(out.as_uri())
    api = "window.scenegrammarReview"
    labels = [page.evaluate(f"{api}.nodes()[{api}.ownerOf({i})].label") for i in range(6)]
    state = [page.evaluate(f"{api}.meshState({i})") for i in range(6)]
    for label, s in zip(labels, state):
        if label == "ceiling":
            assert not s["visible"]
        elif label == "wall":
            assert s["visible"] and s["opacity"] < 0.1
        else:
            assert s["visible"] and s["opacity"] == 1
    bed = labels.index("bed")
    hit = page.evaluate(f"{api}.pointOn({bed})")
    assert hit is not None, "the bed is hidden behind the walls"
    page.mouse.click(hit["x"], hit["y"])
    assert page.evaluate(f"{api}.nodes()[Number(document.getElementById('review').dataset.selected)].label") == "bed"
    page.check("#show-architecture")
    assert all(page.evaluate(f"{api}.meshState({i})")["visible"] for i in range(6))
    assert errors == [], errors


def test_the_page_has_the_mode_a_plain_file_would_have(parsed, tmp_path):
    """Written through mkstemp (0600) and renamed: the umask's mode, as for any output."""
    out = tmp_path / "review.html"
    sg("review", parsed["stage"], "-o", out)
    umask = os.umask(0)
    os.umask(umask)
    assert out.stat().st_mode & 0o777 == 0o666 & ~umask
