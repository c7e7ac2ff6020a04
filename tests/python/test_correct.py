"""`scenegrammar correct`: label corrections over a real parse, read back by usd-core and
by `train`, with the input left as it was and bad corrections refused."""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import pytest
from conftest import REPO, needs_engine, sg
from pxr import Usd

from scenegrammar.bridge.export import export_stage

pytestmark = needs_engine
SCENES = REPO / "tests" / "fixtures" / "scenes"


@pytest.fixture(scope="module")
def parsed(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("correct") / "parsed.usda"
    sg("parse", SCENES / "small_bedroom_clean.usda", "--scene-type", "bedroom", "-o", out)
    return out


_OPEN: list[Usd.Stage] = []  # the stages whose prims the tests hold


def _labeled(stage_path: Path) -> dict[str, Usd.Prim]:
    stage = Usd.Stage.Open(str(stage_path))
    _OPEN.append(stage)
    return {str(p.GetPath()): p for p in stage.Traverse() if p.GetAttribute("semantic:label").HasAuthoredValue()}


def _digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def test_a_correction_changes_every_convention_and_train_learns_it(parsed, tmp_path):
    prims = _labeled(parsed)
    obj = next(p for p in prims.values() if p.HasAttribute("semantics:labels:class"))
    group = next(p for p in prims.values() if p.HasAttribute("semantics:labels:scenegrammar_group")
                 and p.GetParent().GetAttribute("semantic:label").Get() is not None)
    fixes = {str(obj.GetPath()): "armchair", str(group.GetPath()): "study_area"}
    corrections = tmp_path / "fix.json"
    corrections.write_text(json.dumps(fixes))
    before = _digest(parsed)
    out = tmp_path / "corrected.usda"
    r = json.loads(sg("--json", "correct", parsed, corrections, "-o", out).stdout)
    assert (r["corrected"], r["changed"]) == (2, 2)
    assert _digest(parsed) == before, "the input is never modified"

    stage = Usd.Stage.Open(str(out))
    (sub,) = list(stage.GetRootLayer().subLayerPaths)
    assert (out.parent / sub).resolve() == parsed.resolve(), "it sublayers the parsed stage"
    o, g = stage.GetPrimAtPath(obj.GetPath()), stage.GetPrimAtPath(group.GetPath())
    assert o.GetAttribute("semantic:label").Get() == "armchair"
    assert list(o.GetAttribute("semantics:labels:class").Get()) == ["armchair"]
    assert g.GetAttribute("semantic:label").Get() == "study_area"
    assert list(g.GetAttribute("semantics:labels:scenegrammar_group").Get()) == ["study_area"]
    assert o.GetAttribute("semantic:confidence").Get() == 1.0
    assert stage.GetRootLayer().customLayerData["scenegrammar"]["corrections"] == 2

    # the corrected stage reads back, in the annotation convention, with the new labels
    truth = export_stage(out)["truth"]
    labels = []
    stack = [truth]
    while stack:
        n = stack.pop()
        labels.append(n["label"])
        stack.extend(n.get("children", ()))
    assert "armchair" in labels and "study_area" in labels
    grammar = tmp_path / "g.json"
    sg("train", out, SCENES / "small_bedroom_clean.usda", "-o", grammar, "--no-calibrate")
    learned = {lab["name"]: lab["kind"] for lab in json.loads(grammar.read_text())["labels"]}
    assert learned.get("armchair") == "object" and learned.get("study_area") == "group"


def test_a_corrected_unknown_loses_its_parsed_as(tmp_path):
    parsed = tmp_path / "parsed.usda"
    sg("parse", REPO / "examples" / "raw_bedroom.usda", "-o", parsed)
    unknown = next(p for p in _labeled(parsed).values() if p.GetAttribute("semantic:label").Get() == "unknown")
    was = unknown.GetAttribute("semantic:parsedAs").Get()
    corrections = tmp_path / "fix.json"
    corrections.write_text(json.dumps({str(unknown.GetPath()): was}))
    out = tmp_path / "corrected.usdc"
    sg("correct", parsed, corrections, "-o", out)
    corrected = Usd.Stage.Open(str(out))
    prim = corrected.GetPrimAtPath(unknown.GetPath())
    assert prim.GetAttribute("semantic:label").Get() == was
    assert prim.GetAttribute("semantic:parsedAs").Get() is None


@pytest.mark.parametrize("doc,problem", [
    ({"/no/such/prim": "chair"}, "is not a prim of"),
    ([["/a", "b"]], "must be a JSON object"),
    ({}, "must be a JSON object"),
    ({"relative/path": "chair"}, "not an absolute prim path"),
    ({"/PLACEHOLDER": "two words"}, "without spaces"),
])
def test_bad_corrections_are_refused_naming_the_file(parsed, tmp_path, doc, problem):
    if isinstance(doc, dict) and "/PLACEHOLDER" in doc:
        doc = {next(iter(_labeled(parsed))): doc["/PLACEHOLDER"]}
    corrections = tmp_path / "fix.json"
    corrections.write_text(json.dumps(doc))
    out = tmp_path / "out.usda"
    r = sg("correct", parsed, corrections, "-o", out, check=False)
    assert r.returncode == 2, r.stderr
    assert problem in r.stderr and str(corrections) in r.stderr
    assert not out.exists() and sorted(p.name for p in tmp_path.iterdir()) == ["fix.json"]


def test_an_unlabeled_prim_cannot_be_corrected(parsed, tmp_path):
    stage = Usd.Stage.Open(str(parsed))
    plain = next(p for p in stage.Traverse() if p.GetAttribute("semantic:label").Get() is None)
    corrections = tmp_path / "fix.json"
    corrections.write_text(json.dumps({str(plain.GetPath()): "chair"}))
    r = sg("correct", parsed, corrections, "-o", tmp_path / "out.usda", check=False)
    assert r.returncode == 2 and "carries no label" in r.stderr


def test_the_output_is_never_the_input(parsed, tmp_path):
    corrections = tmp_path / "fix.json"
    corrections.write_text(json.dumps({next(iter(_labeled(parsed))): "bedroom"}))
    before = _digest(parsed)
    r = sg("correct", parsed, corrections, "-o", parsed, check=False)
    assert r.returncode == 2 and _digest(parsed) == before
