"""Annotations in every convention (semantic:label, UsdSemantics' SemanticsLabelsAPI, Isaac's
legacy SemanticsAPI) and libraries of `<asset>/room.usda` folders, through the real bridge
and the real engine."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import REPO, add_box, needs_engine, new_stage, set_label, sg
from pxr import Sdf, Usd, UsdSemantics

from scenegrammar.bridge import BridgeError, export_stage
from scenegrammar.bridge.hierarchy import label_of


def _labels_api(prim: Usd.Prim, label: str, taxonomy: str = "class") -> None:
    UsdSemantics.LabelsAPI.Apply(prim, taxonomy).CreateLabelsAttr([label])


def _legacy(prim: Usd.Prim, label: str, semantic_type: str = "class", instance: str = "Semantics") -> None:
    """Isaac Sim's older SemanticsAPI, as its semantics utilities write it."""
    prim.AddAppliedSchema(f"SemanticsAPI:{instance}")
    prim.CreateAttribute(f"semantic:{instance}:params:semanticType", Sdf.ValueTypeNames.String).Set(semantic_type)
    prim.CreateAttribute(f"semantic:{instance}:params:semanticData", Sdf.ValueTypeNames.String).Set(label)


_STAGES: list[Usd.Stage] = []  # a prim is valid only while its stage lives


def _prim(tmp_path: Path) -> Usd.Prim:
    s = new_stage(tmp_path / "s.usda")
    _STAGES.append(s)
    return add_box(s, "/World/chair").GetPrim()


def test_each_convention_alone_gives_the_label(tmp_path):
    prim = _prim(tmp_path)
    assert label_of(prim) is None
    set_label(prim, "chair")
    assert label_of(prim) == "chair"
    prim.RemoveProperty("semantic:label")
    _labels_api(prim, "chair")
    assert label_of(prim) == "chair"
    prim.RemoveProperty("semantics:labels:class")
    _legacy(prim, "chair")
    assert label_of(prim) == "chair"


def test_the_taxonomy_chooses_which_semantics_labels_count(tmp_path):
    prim = _prim(tmp_path)
    _labels_api(prim, "furniture", taxonomy="category")
    _legacy(prim, "seating", semantic_type="supercategory")
    assert label_of(prim) is None, "neither is in the class taxonomy"
    assert label_of(prim, "category") == "furniture"
    assert label_of(prim, "supercategory") == "seating"


def test_conventions_that_agree_are_one_label_and_disagreeing_ones_an_error_naming_the_prim(tmp_path):
    prim = _prim(tmp_path)
    set_label(prim, "chair")
    _labels_api(prim, "chair")
    _legacy(prim, "chair")
    assert label_of(prim) == "chair"
    prim.GetAttribute("semantics:labels:class").Set(["armchair"])
    with pytest.raises(BridgeError) as err:
        label_of(prim)
    text = str(err.value)
    assert "/World/chair: its labels disagree" in text
    assert "semantic:label 'chair'" in text and "semantics:labels:class 'armchair'" in text
    # a blocked label no longer speaks
    prim.GetAttribute("semantic:label").Block()
    prim.GetAttribute("semantic:Semantics:params:semanticData").Block()
    assert label_of(prim) == "armchair"


def test_several_labels_in_one_taxonomy_are_refused(tmp_path):
    prim = _prim(tmp_path)
    _labels_api(prim, "chair")
    prim.GetAttribute("semantics:labels:class").Set(["chair", "stool"])
    with pytest.raises(BridgeError, match="semantics:labels:class must hold one label, found 2 different labels"):
        label_of(prim)


def _relabel(stage_path: Path, convention: str) -> None:
    """Rewrite every `semantic:label` of a stage in another convention (in place: the
    stage is a test's own copy)."""
    stage = Usd.Stage.Open(str(stage_path))
    for prim in stage.Traverse():
        attr = prim.GetAttribute("semantic:label")
        if not attr or not attr.HasAuthoredValue():
            continue
        label = attr.Get()
        prim.RemoveProperty("semantic:label")
        if convention == "labels_api":
            # groups in the taxonomy author writes them in, objects in `class`
            taxonomy = "class" if not prim.GetChildren() or prim.IsA("Mesh") else "scenegrammar_group"
            _labels_api(prim, label, taxonomy)
        elif convention == "legacy":
            _legacy(prim, label)
    stage.GetRootLayer().Save()


def test_a_stage_labeled_with_usd_semantics_only_has_the_same_truth(tmp_path):
    src = REPO / "tests" / "fixtures" / "scenes" / "library_small_annotated.usda"
    want = export_stage(src)["truth"]
    for convention in ("labels_api", "legacy"):
        copy = tmp_path / f"{convention}.usda"
        copy.write_text(src.read_text())
        _relabel(copy, convention)
        assert "semantic:label" not in copy.read_text()
        assert export_stage(copy)["truth"] == want, convention


@pytest.mark.parametrize("convention", ["labels_api", "legacy"])
def test_old_labels_of_any_convention_do_not_leak_into_an_output(tmp_path, convention):
    """Regrouped by author, a stage labeled in another convention reads back as the new
    hierarchy: the input's labels on moved leaves and kept prims are blocked in every one."""
    from conftest import hierarchy_doc

    from scenegrammar.bridge import author_stage

    src = tmp_path / "in.usda"
    src.write_text((REPO / "tests" / "fixtures" / "scenes" / "library_small_annotated.usda").read_text())
    _relabel(src, convention)
    leaves = [leaf["id"] for leaf in export_stage(src)["leaves"]]
    h = hierarchy_doc({"label": "library", "children": [{"label": "thing", "leaves": leaves[:2]},
                                                        {"label": "other", "leaves": leaves[2:]}]})
    out = tmp_path / "out.usda"
    author_stage(src, h, out)
    truth = export_stage(out)["truth"]
    assert [c["label"] for c in truth["children"]] == ["thing", "other"]
    assert truth["label"] == "library"


def _scenegen(*args) -> None:
    env = dict(os.environ, PYTHONPATH=str(REPO / "scripts"))
    p = subprocess.run([sys.executable, "-m", "scenegen", "scene", *map(str, args)], capture_output=True, text=True,
                       env=env)
    assert p.returncode == 0, p.stderr


@pytest.fixture(scope="module")
def library(tmp_path_factory) -> Path:
    """A library of `<asset>/room.usda` at two depths: two rooms labeled with
    semantic:label, one with SemanticsLabelsAPI only, one with the legacy SemanticsAPI
    only, and an unannotated one."""
    lib = tmp_path_factory.mktemp("library")
    rooms = {"a": "semantic_label", "b": "semantic_label", "c/deep": "labels_api", "d": "legacy", "e": "raw"}
    for i, (folder, convention) in enumerate(rooms.items()):
        (lib / folder).mkdir(parents=True)
        variant = ["--variant", "raw"] if convention == "raw" else []
        _scenegen("--type", "bedroom", "--seed", 40 + i, "--small", *variant, "-o", lib / folder / "room.usda")
        if convention in ("labels_api", "legacy"):
            _relabel(lib / folder / "room.usda", convention)
    (lib / "e" / "room_annotated.usda").unlink()  # the raw variant's annotated twin
    return lib


@needs_engine
def test_train_on_a_library_of_repeated_names_in_every_convention(library, tmp_path):
    out = tmp_path / "g.json"
    p = sg("train", library, "-o", out)
    assert f"{library / 'e' / 'room.usda'}: skipped: not annotated" in p.stderr
    assert "train: 1 of 5 scenes skipped" in p.stderr
    scenes = json.loads(out.read_text())["provenance"]["scenes"]
    assert sorted(scenes) == ["a/room", "b/room", "c/deep/room", "d/room"]
    strict = sg("--strict", "train", library, "-o", tmp_path / "strict.json", check=False)
    assert strict.returncode == 2
    assert f"{library / 'e' / 'room.usda'}: not annotated" in strict.stderr
    assert not (tmp_path / "strict.json").exists()


@needs_engine
def test_eval_reports_a_broken_stage_and_goes_on(library, tmp_path):
    lib = tmp_path / "lib"
    for room in library.rglob("room.usda"):
        dest = lib / room.relative_to(library)
        dest.parent.mkdir(parents=True, exist_ok=True)
        dest.write_text(room.read_text())
    (lib / "f").mkdir()
    (lib / "f" / "room.usda").write_text("#usda 1.0\ndef Xform \"World\" {\n")  # cut short
    p = sg("eval", lib, "--grammar", "bedroom", "--methods", "hierarchical", "--json")
    assert f"{lib / 'f' / 'room.usda'}: skipped:" in p.stderr
    assert "eval: 2 of 6 scenes skipped" in p.stderr
    scored = [r["scene"] for r in json.loads(p.stdout)["results"][0]["per_scene"]]
    assert sorted(scored) == ["a/room", "b/room", "c/deep/room", "d/room"]


@needs_engine
def test_a_correction_in_one_convention_only_is_an_error_naming_the_prim(tmp_path):
    raw = tmp_path / "raw.usda"
    _scenegen("--type", "bedroom", "--seed", 21, "--variant", "raw", "-o", raw)
    out = tmp_path / "out.usda"
    sg("parse", raw, "--scene-type", "bedroom", "-o", out)
    stage = Usd.Stage.Open(str(out))
    obj = next(p for p in stage.Traverse() if p.HasAttribute("semantics:labels:class"))
    label = obj.GetAttribute("semantic:label").Get()
    obj.GetAttribute("semantics:labels:class").Set(["not_" + label])
    stage.GetRootLayer().Save()
    p = sg("train", out, "-o", tmp_path / "g.json", check=False)
    assert p.returncode == 2
    assert f"{obj.GetPath()}: its labels disagree" in p.stderr
    # corrected in both, it trains
    obj.GetAttribute("semantic:label").Set("not_" + label)
    stage.GetRootLayer().Save()
    sg("train", out, "-o", tmp_path / "g.json")


@needs_engine
@pytest.mark.parametrize("fixture, fragment", [
    ("usd_label_not_a_string.usda", "/room/box: semantic:label must be a string, found int"),
    ("usd_label_control_character.usda", "/room/box: semantic:label 'bed\\nroom' holds a control character"),
])
def test_a_bad_label_is_ignored_by_a_parse_and_refused_by_train(tmp_path, fixture, fragment):
    stage = REPO / "tests" / "fixtures" / "bad" / "usd" / fixture
    parsed = sg("parse", stage, "--scene-type", "bedroom", "-o", tmp_path / "out.json")
    assert f"annotation ignored: {fragment}" in parsed.stderr
    p = sg("train", stage, "-o", tmp_path / "g.json", check=False)
    assert p.returncode == 2 and fragment in p.stderr, p.stderr
    assert not (tmp_path / "g.json").exists()
