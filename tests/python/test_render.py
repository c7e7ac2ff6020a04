"""`scenegrammar render` / `python -m scenegrammar.render`: a real parse of generated
scenes drawn as a picture (plan view and tree, the paper's Figure 10)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from conftest import PY_SRC, REPO, needs_engine, sg
from PIL import Image

from scenegrammar import render

SCENES = REPO / "tests" / "fixtures" / "scenes"

pytestmark = needs_engine


def module(*args) -> subprocess.CompletedProcess:
    env = dict(os.environ, PYTHONPATH=str(PY_SRC))
    return subprocess.run([sys.executable, "-m", "scenegrammar.render", *map(str, args)], capture_output=True,
                          text=True, env=env)


@pytest.fixture(scope="module")
def parsed(tmp_path_factory) -> dict:
    """A generated small bedroom parsed with the embedded bedroom grammar, as a leaves
    file and a hierarchy file."""
    d = tmp_path_factory.mktemp("render")
    stage = SCENES / "small_bedroom_clean.usda"
    hier = d / "h.json"
    sg("parse", stage, "--scene-type", "bedroom", "-o", hier)
    leaves = d / "scene.leaves.json"
    env = dict(os.environ, PYTHONPATH=str(PY_SRC))
    subprocess.run([sys.executable, "-m", "scenegrammar.bridge", "export", str(stage), "-o", str(leaves)], check=True,
                   env=env)
    return {"dir": d, "stage": stage, "leaves": leaves, "hierarchy": hier}


def _not_blank(png: Path) -> np.ndarray:
    a = np.asarray(Image.open(png).convert("RGB"), dtype=np.int16)
    colours = np.unique(a.reshape(-1, 3)[::7], axis=0)
    assert len(colours) > 50, f"{png.name}: only {len(colours)} colours, looks blank"
    return a


def test_cli_renders_a_parse_of_a_generated_scene(parsed):
    out = parsed["dir"] / "cli.png"
    sg("render", parsed["stage"], parsed["hierarchy"], "-o", out, "--width", "1200")
    img = Image.open(out)
    img.verify()
    img = Image.open(out)
    assert img.format == "PNG"
    w, h = img.size
    assert 900 <= w <= 2400 and 400 <= h <= 3000, img.size
    _not_blank(out)
    assert [p.name for p in parsed["dir"].iterdir() if p.name.startswith(".")] == [], "no temporary file left"


def test_module_size_follows_width_and_leaves_file_equals_stage(parsed):
    """The leaves file and the stage it came from draw the same picture."""
    a, b = parsed["dir"] / "from_leaves.png", parsed["dir"] / "from_stage.png"
    sizes = [render.render(src, parsed["hierarchy"], out, width=800)
             for src, out in [(parsed["leaves"], a), (parsed["stage"], b)]]
    assert sizes[0] == sizes[1] == Image.open(a).size
    assert np.array_equal(_not_blank(a), _not_blank(b))
    big = parsed["dir"] / "big.png"
    assert render.render(parsed["leaves"], parsed["hierarchy"], big, width=1600)[0] > sizes[0][0]


def test_wrong_labels_are_red_against_the_truth(parsed, tmp_path):
    """Relabel one object of the parse: its label and tree row turn red."""
    h = json.loads(Path(parsed["hierarchy"]).read_text())

    def first_object(n):
        return n if "leaves" in n else next(o for c in n["children"] if (o := first_object(c)))

    first_object(h["root"])["label"] = "tv"
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(h))
    ok_png, bad_png = tmp_path / "ok.png", tmp_path / "bad.png"
    render.render(parsed["leaves"], parsed["hierarchy"], ok_png, title="t")
    render.render(parsed["leaves"], bad, bad_png, title="t")

    def red(png):
        a = np.asarray(Image.open(png).convert("RGB"), dtype=np.int16)
        return int(((abs(a[..., 0] - render.WRONG[0]) < 30) & (a[..., 1] < 60) & (a[..., 2] < 60)).sum())

    assert red(bad_png) > red(ok_png) + 20


def test_tree_merges_chains_and_collapses_identical_siblings():
    n = render.Node("bedroom", [0, 1, 2], [
        render.Node("sleeping_area", [0, 1], [render.Node("bed", [0, 1], [
            render.Node("pillow", [0], is_object=True), render.Node("pillow", [1], is_object=True)])]),
        render.Node("rug", [2], is_object=True),
    ])
    rows = render.tree_rows(n)
    assert [c.text for c in rows.children] == ["sleeping_area/bed", "rug"]
    assert [c.text for c in rows.children[0].children] == ["pillow x2"]


@pytest.mark.parametrize("case", ["missing", "not_json", "not_hierarchy", "other_scene", "bad_ext"])
def test_bad_input_exits_2_naming_the_file(parsed, tmp_path, case):
    leaves, hier, out = parsed["leaves"], parsed["hierarchy"], tmp_path / "o.png"
    if case == "missing":
        hier = tmp_path / "nope.json"
    elif case == "not_json":
        hier = tmp_path / "junk.json"
        hier.write_text("{not json")
    elif case == "not_hierarchy":
        hier = leaves
    elif case == "other_scene":
        leaves = REPO / "tests" / "fixtures" / "leaves" / "two_boxes.leaves.json"
    elif case == "bad_ext":
        out = tmp_path / "o.jpg"
    p = module(leaves, hier, "-o", out)
    assert p.returncode == 2, p.stderr
    assert p.stderr.startswith("error: ") and "Traceback" not in p.stderr, p.stderr
    named = {"bad_ext": "o.jpg", "other_scene": Path(hier).name}.get(case, Path(hier).name)
    assert named in p.stderr, p.stderr
    assert not out.exists()
    assert [x.name for x in tmp_path.iterdir() if x.suffix == ".png" or x.name.startswith(".")] == []
