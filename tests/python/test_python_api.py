"""The Python API as a DCC script uses it: live stages, numpy arrays of either precision
or plain lists, one error hierarchy, the version, the schema warning."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
from conftest import PY_SRC, REPO, needs_engine, sg
from pxr import Usd, UsdGeom

import scenegrammar
from scenegrammar.bridge import BridgeError, export_stage

RAW = REPO / "examples" / "raw_bedroom.usda"


def _labels(h: dict) -> list:
    def walk(n):
        return (n["label"], sorted((walk(c) for c in n.get("children", [])), key=str), sorted(n.get("leaves", [])))
    return walk(h["root"])


@needs_engine
def test_version_is_the_engines():
    assert scenegrammar.__version__ == sg("-V").stdout.split()[-1]


def test_every_error_is_a_scenegrammar_error(tmp_path):
    with pytest.raises(scenegrammar.InputError) as err:
        export_stage(tmp_path / "missing.usda")
    assert isinstance(err.value, BridgeError) and isinstance(err.value, scenegrammar.Error)
    assert "missing.usda: no such file" in str(err.value)
    assert issubclass(scenegrammar.InternalError, scenegrammar.Error)


@needs_engine
def test_a_bad_argument_to_the_engine_is_an_input_error():
    from scenegrammar import engine

    doc = export_stage(RAW, truth_optional=True)
    with pytest.raises(scenegrammar.InputError, match="unknown method"):
        engine.parse_document(doc, scene_type="bedroom", method="guess")
    bad = dict(doc, leaves=[dict(doc["leaves"][0], triangles=[[0, 1, 10**6]])])
    with pytest.raises(scenegrammar.InputError, match="triangle vertex out of range"):
        engine.parse_document(bad, scene_type="bedroom")


@needs_engine
def test_float32_arrays_and_plain_lists_parse_as_float64_arrays_do(tmp_path):
    from scenegrammar import engine

    doc = export_stage(RAW, truth_optional=True)
    want = engine.parse_document(doc, scene_type="bedroom")
    as32 = dict(doc, leaves=[dict(leaf, points=leaf["points"].astype(np.float32)) for leaf in doc["leaves"]])
    lists = dict(doc, leaves=[dict(leaf, points=leaf["points"].tolist(), triangles=leaf["triangles"].tolist())
                              for leaf in doc["leaves"]])
    assert _labels(engine.parse_document(lists, scene_type="bedroom")) == _labels(want)
    # A leaves file as json.load gives it: arrays packed, or flat lists.
    from scenegrammar.bridge.export import export_to_file

    export_to_file(RAW, tmp_path / "raw.leaves.json", truth_optional=True)
    packed = json.loads((tmp_path / "raw.leaves.json").read_text())
    assert _labels(engine.parse_document(packed, scene_type="bedroom")) == _labels(want)
    flat = dict(doc, leaves=[dict(leaf, points=leaf["points"].ravel().tolist()) for leaf in doc["leaves"]])
    assert _labels(engine.parse_document(flat, scene_type="bedroom")) == _labels(want)
    # float32 rounds the points (about 1e-7 relative): the same objects, to the leaf
    assert _labels(engine.parse_document(as32, scene_type="bedroom")) == _labels(want)


@needs_engine
def test_a_live_stage_parses_as_its_file_does(tmp_path):
    from scenegrammar import engine

    want = engine.parse_stage(RAW, tmp_path / "from_path.usda", scene_type="bedroom")
    stage = Usd.Stage.Open(str(RAW))
    got = engine.parse_stage(stage, tmp_path / "from_stage.usda", scene_type="bedroom")
    assert _labels(got) == _labels(want)
    assert (tmp_path / "from_stage.usda").read_text() == (tmp_path / "from_path.usda").read_text()


@needs_engine
def test_convert_is_the_batch_workers_pipeline_and_keeps_the_bridges_exceptions(tmp_path):
    from scenegrammar import engine

    got = engine.convert(RAW, tmp_path / "api.usda", scene_type="bedroom")
    sg("parse", RAW, "-o", tmp_path / "cli.usda", "--scene-type", "bedroom")
    assert (tmp_path / "api.usda").read_bytes() == (tmp_path / "cli.usda").read_bytes()
    assert got["depends_on"] == [str(RAW.resolve())] and got["hierarchy"]["root"]["label"] == "bedroom"
    assert set(got["phases"]) == {"export_secs", "engine_secs", "author_secs"}
    # What the bridge raised comes back as it was raised, through the engine.
    with pytest.raises(BridgeError, match="missing.usda: no such file"):
        engine.convert(tmp_path / "missing.usda", tmp_path / "out.usda", scene_type="bedroom")
    with pytest.raises(scenegrammar.InputError, match="refusing to write the output over the input"):
        engine.convert(RAW, RAW, scene_type="bedroom")
    assert not (tmp_path / "out.usda").exists()


@needs_engine
def test_a_live_stage_with_unsaved_edits_parses_them_but_is_not_sublayered(tmp_path):
    from scenegrammar import engine

    copy = tmp_path / "scene.usda"
    copy.write_text(RAW.read_text())
    stage = Usd.Stage.Open(str(copy))
    n = len(export_stage(stage)["leaves"])
    extra = UsdGeom.Cube.Define(stage, stage.GetDefaultPrim().GetPath().AppendChild("added_in_the_dcc"))
    extra.CreateSizeAttr(0.3)
    h = engine.parse_stage(stage, None, scene_type="bedroom")  # the hierarchy alone
    assert h["stats"]["leaves"] == n + 1, "the edit is parsed"
    with pytest.raises(scenegrammar.InputError, match="unsaved edits; save it first"):
        engine.parse_stage(stage, tmp_path / "out.usda", scene_type="bedroom")
    assert not (tmp_path / "out.usda").exists()
    memory = Usd.Stage.CreateInMemory()
    with pytest.raises(scenegrammar.InputError, match="no renderable meshes"):
        engine.parse_stage(memory, None, scene_type="bedroom")


def test_importing_pxr_first_warns_that_the_schema_is_not_registered():
    code = ("import sys; sys.path.insert(0, %r)\n"
            "from pxr import Usd\nUsd.SchemaRegistry().FindAppliedAPIPrimDefinition('x')\n"
            "import scenegrammar.bridge\n") % str(PY_SRC)
    p = subprocess.run([sys.executable, "-W", "always", "-c", code], capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    assert "USD schema (ScenegrammarNodeAPI) is not registered" in p.stderr
    assert "PXR_PLUGINPATH_NAME=" in p.stderr


@needs_engine
def test_the_labeled_result_can_go_into_a_layer_the_caller_gives(tmp_path):
    from pxr import Sdf

    from scenegrammar import engine

    want = engine.parse_stage(RAW, tmp_path / "labeled.usda", scene_type="bedroom")
    layer = Sdf.Layer.CreateAnonymous(".usda")
    got = engine.parse_stage(Usd.Stage.Open(str(RAW)), None, scene_type="bedroom", layer=layer)
    assert _labels(got) == _labels(want)
    assert list(layer.subLayerPaths) == [RAW.resolve().as_posix()], "named by absolute path: the layer has no place"
    assert layer.customLayerData["scenegrammar"]["scene_type"] == "bedroom"
    shown = Usd.Stage.Open(layer)
    from_file = Usd.Stage.Open(str(tmp_path / "labeled.usda"))
    labeled = [str(p.GetPath()) for p in shown.Traverse() if p.HasAttribute("semantic:label")]
    assert labeled == [str(p.GetPath()) for p in from_file.Traverse() if p.HasAttribute("semantic:label")]
    own = Usd.Stage.Open(str(RAW))
    with pytest.raises(scenegrammar.InputError, match="is a layer of the input's own stage"):
        engine.parse_stage(own, None, scene_type="bedroom", layer=own.GetRootLayer())
    with pytest.raises(scenegrammar.InputError, match="give out_path or layer, not both"):
        engine.parse_stage(RAW, tmp_path / "x.usda", layer=layer)


ANNOTATED = REPO / "examples" / "raw_bedroom_annotated.usda"


@needs_engine
def test_train_from_python_learns_the_grammar_the_command_line_learns(tmp_path):
    from scenegrammar import engine

    second = tmp_path / "second_bedroom.usda"
    second.write_text(ANNOTATED.read_text())
    sg("train", ANNOTATED, second, "-o", tmp_path / "cli.json")
    # One scene by path, one live, as a DCC holds it.
    g = engine.train([ANNOTATED, Usd.Stage.Open(str(second))], tmp_path / "py.json")
    assert (tmp_path / "py.json").read_bytes() == (tmp_path / "cli.json").read_bytes()
    assert g["id"] == json.loads((tmp_path / "cli.json").read_text())["id"]
    assert g["provenance"]["scenes"] == ["raw_bedroom_annotated", "second_bedroom"]
    with pytest.raises(scenegrammar.InputError, match="raw_bedroom: not annotated"):
        engine.train([ANNOTATED, RAW])
    with pytest.raises(scenegrammar.InputError, match="no scenes given"):
        engine.train([])


@needs_engine
def test_a_grammar_file_changed_on_disk_is_loaded_again(tmp_path):
    from scenegrammar import engine

    doc = export_stage(RAW, truth_optional=True)
    path = tmp_path / "g.json"
    second = tmp_path / "second_bedroom.usda"
    second.write_text(ANNOTATED.read_text())
    first = engine.train([ANNOTATED, second], path, calibrate=False)
    assert engine.parse_document(doc, grammar=path)["grammar_id"] == first["id"]
    # The engine keeps loaded grammars for the next file; a new one under the same name is read.
    other = engine.train([ANNOTATED, second], path, flat=True, calibrate=False)
    assert other["id"] != first["id"]
    assert engine.parse_document(doc, grammar=path)["grammar_id"] == other["id"]


@needs_engine
def test_energy_from_python_scores_as_the_command_line_does(tmp_path):
    from scenegrammar import engine

    want = json.loads(sg("energy", "--grammar", "bedroom", "--json", ANNOTATED).stdout)
    assert engine.energy(ANNOTATED, scene_type="bedroom") == want
    # A parse scored again: its energy is the parse's own.
    parsed = engine.parse_stage(RAW, None, scene_type="bedroom")
    scored = engine.energy(Usd.Stage.Open(str(RAW)), parsed, scene_type="bedroom")
    assert scored["method"] == "truth" and scored["grammar_id"] == parsed["grammar_id"]
    assert scored["energy"]["total"] == pytest.approx(parsed["energy"]["total"], rel=1e-9)
    with pytest.raises(scenegrammar.InputError, match="give grammar or scene_type"):
        engine.energy(ANNOTATED)
    with pytest.raises(scenegrammar.InputError, match="has no annotated hierarchy"):
        engine.energy(RAW, scene_type="bedroom")


@needs_engine
def test_min_confidence_from_python_leaves_the_unsure_nodes_unknown_as_the_command_line_does(tmp_path):
    from scenegrammar import engine
    from scenegrammar.errors import InputError

    def nodes(n):
        yield n
        for c in n.get("children", []):
            yield from nodes(c)

    sure = engine.parse_stage(RAW, None, scene_type="bedroom")
    bar = sorted(n["confidence"] for n in nodes(sure["root"]))[len(list(nodes(sure["root"]))) // 3]
    unsure = engine.parse_stage(RAW, None, scene_type="bedroom", min_confidence=bar)
    sg("parse", RAW, "--scene-type", "bedroom", "--min-confidence", str(bar), "-o", tmp_path / "cli.json")
    assert _labels(unsure) == _labels(json.loads((tmp_path / "cli.json").read_text()))
    assert all(n["label"] == "unknown" for n in nodes(unsure["root"]) if n["confidence"] < bar)
    with pytest.raises(InputError, match="not a probability"):
        engine.parse_stage(RAW, None, scene_type="bedroom", min_confidence=2.0)
