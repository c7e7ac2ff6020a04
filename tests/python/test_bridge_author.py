"""Author: stage + hierarchy -> new labeled stage (scenegrammar.bridge.author)."""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import numpy as np
import pytest
from conftest import (REPO, SHOWCASE_LEAVES, as_json, build_showcase, hierarchy_doc, leaf_map,
                      run_bridge, showcase_hierarchy, validate_usd)
from pxr import Sdf, Usd, UsdGeom, UsdSemantics, UsdShade

from scenegrammar.bridge import author_stage, export_stage, write_json_atomic
from scenegrammar.bridge.hierarchy import leaf_ids


def _source_paths(stage: Usd.Stage) -> dict[str, str]:
    """New leaf path -> the leaf id it came from (semantic:sourcePath: on a leaf, or on a
    kept native instance, whose leaves lie at the same paths below it as below the
    input's instance)."""
    out = {}
    for prim in Usd.PrimRange(stage.GetPseudoRoot(), Usd.TraverseInstanceProxies()):
        attr = prim.GetAttribute("semantic:sourcePath")
        if not attr or not attr.HasAuthoredValue() or prim.IsInstanceProxy():
            continue
        if prim.IsInstance():
            for leaf in Usd.PrimRange(prim, Usd.TraverseInstanceProxies()):
                if leaf.IsA(UsdGeom.Gprim):
                    out[str(leaf.GetPath())] = attr.Get() + str(leaf.GetPath())[len(str(prim.GetPath())):]
        else:
            out[str(prim.GetPath())] = attr.Get()
    return out


def _rename(node: dict, names: dict[str, str]) -> dict:
    out = {"label": node["label"]}
    if "children" in node:
        out["children"] = [_rename(c, names) for c in node["children"]]
    else:
        out["leaves"] = [names[i] for i in node["leaves"]]
    return out


def _strip(node: dict) -> dict:
    """A hierarchy node without its extras, as the truth convention carries it."""
    return _rename(node, {i: i for i in leaf_ids(node)})


def _digest(directory) -> dict:
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in sorted(directory.iterdir()) if p.is_file()}


@pytest.fixture(params=[("Z", 1.0), ("Y", 0.01)], ids=["z_up_m", "y_up_cm"])
def showcase(request, tmp_path):
    up, mpu = request.param
    return build_showcase(tmp_path / "in", up=up, mpu=mpu)


@pytest.mark.parametrize("ext", [".usda", ".usdc", ".usdz"])
def test_round_trip_preserves_every_leaf_world_geometry(showcase, tmp_path, ext):
    before = export_stage(showcase)
    out = tmp_path / f"labeled{ext}"
    author_stage(showcase, showcase_hierarchy(), out)
    after = export_stage(out)
    stage = Usd.Stage.Open(str(out))
    names = _source_paths(stage)
    src = leaf_map(before)
    assert sorted(names.values()) == sorted(SHOWCASE_LEAVES)
    for leaf in after["leaves"]:
        orig = src[names[leaf["id"]]]
        scale = np.abs(orig["points"]).max()
        np.testing.assert_allclose(leaf["points"], orig["points"], rtol=0, atol=1e-6 * scale)
        np.testing.assert_array_equal(leaf["triangles"], orig["triangles"])
        assert leaf["area_m2"] == pytest.approx(orig["area_m2"], rel=1e-9)
    assert after["source"]["up_axis"] == before["source"]["up_axis"]
    assert after["source"]["meters_per_unit"] == before["source"]["meters_per_unit"]


def test_world_bounding_boxes_match_usd_bbox_cache(showcase, tmp_path):
    out = tmp_path / "labeled.usda"
    author_stage(showcase, showcase_hierarchy(), out)
    src_stage, new_stage = Usd.Stage.Open(str(showcase)), Usd.Stage.Open(str(out))
    cache_a = UsdGeom.BBoxCache(Usd.TimeCode.Default(), ["default", "render"])
    cache_b = UsdGeom.BBoxCache(Usd.TimeCode.Default(), ["default", "render"])
    checked = 0
    for new_path, leaf_id in _source_paths(new_stage).items():
        if "[" in leaf_id:
            continue  # point instances: compared through export above
        a = cache_a.ComputeWorldBound(src_stage.GetPrimAtPath(leaf_id)).ComputeAlignedRange()
        b = cache_b.ComputeWorldBound(new_stage.GetPrimAtPath(new_path)).ComputeAlignedRange()
        lo_a, hi_a, lo_b, hi_b = (np.array(v) for v in (a.GetMin(), a.GetMax(), b.GetMin(), b.GetMax()))
        tol = 1e-6 * max(np.abs(lo_a).max(), np.abs(hi_a).max())
        np.testing.assert_allclose(lo_b, lo_a, atol=tol)
        np.testing.assert_allclose(hi_b, hi_a, atol=tol)
        checked += 1
    assert checked == 8


def test_exporting_the_authored_stage_gives_back_the_hierarchy(showcase, tmp_path):
    h = showcase_hierarchy()
    out = tmp_path / "labeled.usda"
    author_stage(showcase, h, out)
    names = _source_paths(Usd.Stage.Open(str(out)))
    truth = export_stage(out)["truth"]
    assert _rename(truth, names) == _strip(h["root"])


def test_an_object_left_unknown_is_written_with_the_grammars_label_beside_it(tmp_path, showcase):
    h = showcase_hierarchy()
    ball = h["root"]["children"][1]["children"][1]
    ball.update(label="unknown", parsed_as="ball")
    out = tmp_path / "unknown.usda"
    author_stage(showcase, h, out)
    stage = Usd.Stage.Open(str(out))
    prims = [p for p in stage.Traverse() if p.GetAttribute("semantic:label").Get() == "unknown"]
    assert len(prims) == 1
    prim = prims[0]
    assert prim.GetAttribute("semantic:parsedAs").Get() == "ball"
    assert UsdSemantics.LabelsAPI(prim, "class").GetLabelsAttr().Get() == ["unknown"]
    others = [p for p in stage.Traverse() if p.GetAttribute("semantic:parsedAs").HasAuthoredValue() and p != prim]
    assert not others, "only the unknown object names the grammar's label"
    # Read back as an annotation, it is an object outside the vocabulary, meshes under it.
    names = _source_paths(stage)
    truth = export_stage(out)["truth"]
    del ball["parsed_as"]
    assert _rename(truth, names) == _strip(h["root"])


def test_truth_of_an_annotated_stage_round_trips_through_author(tmp_path):
    from conftest import add_box, new_stage, set_label

    s = new_stage(tmp_path / "ann.usda")
    set_label(s.GetPrimAtPath("/World"), "bedroom")
    g = UsdGeom.Xform.Define(s, "/World/g").GetPrim()
    set_label(g, "bedside")
    add_box(s, "/World/g/n1", label="nightstand")
    lamp = UsdGeom.Xform.Define(s, "/World/g/l1").GetPrim()
    set_label(lamp, "table_lamp")
    add_box(s, "/World/g/l1/shade", label=None)
    add_box(s, "/World/g/l1/stem")
    s.Save()
    doc = export_stage(tmp_path / "ann.usda")
    # Regroup: the lamp's parts become separate objects -- old labels must not leak back.
    h = hierarchy_doc({"label": "bedroom", "children": [
        {"label": "nightstand", "leaves": ["/World/g/n1", "/World/g/l1/stem"]},
        {"label": "shade", "leaves": ["/World/g/l1/shade"]},
    ]})
    author_stage(tmp_path / "ann.usda", h, tmp_path / "out.usda", leaves_doc=doc)
    names = _source_paths(Usd.Stage.Open(str(tmp_path / "out.usda")))
    assert _rename(export_stage(tmp_path / "out.usda")["truth"], names) == h["root"]


def test_output_validates_clean(showcase, tmp_path):
    for ext in (".usda", ".usdz"):
        out = tmp_path / f"labeled{ext}"
        author_stage(showcase, showcase_hierarchy(), out)
        assert validate_usd(Usd.Stage.Open(str(out))) == []


def test_materials_primvars_lights_and_cameras_are_kept(tmp_path):
    src = build_showcase(tmp_path / "in")
    out = tmp_path / "labeled.usdc"
    author_stage(src, showcase_hierarchy(), out)
    a, b = Usd.Stage.Open(str(src)), Usd.Stage.Open(str(out))
    names = {v: k for k, v in _source_paths(b).items()}
    for leaf_id in ("/World/room/table/top", "/World/room/ball", "/World/room/lamp/shade"):
        want, _ = UsdShade.MaterialBindingAPI(a.GetPrimAtPath(leaf_id)).ComputeBoundMaterial()
        got, _ = UsdShade.MaterialBindingAPI(b.GetPrimAtPath(names[leaf_id])).ComputeBoundMaterial()
        assert want and got.GetPath() == want.GetPath()
    top_a = UsdGeom.Mesh(a.GetPrimAtPath("/World/room/table/top"))
    top_b = UsdGeom.Mesh(b.GetPrimAtPath(names["/World/room/table/top"]))
    for pv in ("displayColor", "st"):
        pa, pb = UsdGeom.PrimvarsAPI(top_a).GetPrimvar(pv), UsdGeom.PrimvarsAPI(top_b).GetPrimvar(pv)
        assert list(pb.Get()) == list(pa.Get()) and pb.GetInterpolation() == pa.GetInterpolation()
    assert list(top_b.GetNormalsAttr().Get()) == list(top_a.GetNormalsAttr().Get())
    assert b.GetPrimAtPath("/World/Light").IsA(UsdGeom.Xformable)
    assert b.GetPrimAtPath("/World/Camera").IsA(UsdGeom.Camera)
    assert UsdGeom.GetStageUpAxis(b) == "Z" and UsdGeom.GetStageMetersPerUnit(b) == 1.0


def test_nodes_carry_labels_semantics_and_extras(tmp_path):
    src = build_showcase(tmp_path / "in")
    out = tmp_path / "labeled.usda"
    author_stage(src, showcase_hierarchy(), out)
    s = Usd.Stage.Open(str(out))
    root = s.GetPrimAtPath("/World/living_room")
    assert root and Usd.ModelAPI(root).GetKind() == "assembly"
    area = s.GetPrimAtPath("/World/living_room/reading_area")
    assert area.GetAttribute("semantic:label").Get() == "reading area"  # verbatim label
    assert list(UsdSemantics.LabelsAPI(area, "scenegrammar_group").GetLabelsAttr().Get()) == ["reading area"]
    dining = s.GetPrimAtPath("/World/living_room/dining_area")
    assert dining.GetAttribute("semantic:energy").Get() == 1.5
    assert dining.GetAttribute("semantic:areaShare").Get() == 0.4
    assert "ScenegrammarNodeAPI" in dining.GetAppliedSchemas()
    assert s.GetPrimAtPath("/World/living_room/dining_area/chair_1")
    assert s.GetPrimAtPath("/World/living_room/dining_area/chair_2")
    chair = s.GetPrimAtPath("/World/living_room/dining_area/chair_1")
    assert chair.IsInstance() and chair.GetChild("seat").IsA(UsdGeom.Mesh)  # the input's instance, kept
    assert list(UsdSemantics.LabelsAPI(chair, "class").GetLabelsAttr().Get()) == ["chair"]
    assert chair.GetAttribute("semantic:sourcePath").Get() == "/World/room/chair_1"
    pillar = s.GetPrimAtPath("/World/living_room/pillar")
    assert pillar.IsA(UsdGeom.Cylinder) and pillar.GetAttribute("semantic:sourcePath").Get() == "/World/room/pillar"
    q = UsdSemantics.LabelsQuery("class", Usd.TimeCode.Default())
    stem = s.GetPrimAtPath("/World/living_room/reading_area/table_lamp/stem")
    assert list(q.ComputeUniqueInheritedLabels(stem)) == ["table_lamp"]


def _labeled(stage: Usd.Stage, predicate) -> set[str]:
    return {str(p.GetPath()) for p in Usd.PrimRange(stage.GetPseudoRoot(), predicate)
            if p.HasAttribute("semantic:label") and p.GetAttribute("semantic:label").Get()}


@pytest.fixture(params=[False, True], ids=["sublayered", "self_contained"])
def authored(request, tmp_path) -> tuple[Path, Usd.Stage, bool]:
    """The showcase authored with its hand-made parse, sublayered or self-contained."""
    out = tmp_path / "labeled.usda"
    author_stage(build_showcase(tmp_path / "in"), showcase_hierarchy(), out, self_contained=request.param)
    return out, Usd.Stage.Open(str(out)), request.param


def test_a_model_traversal_reaches_every_labeled_node(authored):
    _, s, _ = authored
    every = _labeled(s, Usd.PrimDefaultPredicate)
    assert len(every) == 11  # the root, 2 groups, 8 objects
    assert _labeled(s, Usd.PrimIsModel) == every
    kinds = {p: Usd.ModelAPI(s.GetPrimAtPath(p)).GetKind() for p in every}
    assert kinds["/World/living_room"] == "assembly"
    assert kinds["/World/living_room/dining_area"] == "group"
    assert kinds["/World/living_room/dining_area/table"] == "component"  # an Xform over two parts
    assert kinds["/World/living_room/pillar"] == "component"  # a labeled mesh
    assert Usd.ModelAPI(s.GetPrimAtPath("/World")).GetKind() == "assembly"
    # the parts of an object are subcomponents, not models of their own
    top = s.GetPrimAtPath("/World/living_room/dining_area/table/top")
    assert Usd.ModelAPI(top).GetKind() == "subcomponent" and not top.IsModel()


def test_the_input_grouping_the_move_empties_is_retired_whole(authored):
    out, s, self_contained = authored
    # What held only moved leaves is gone, at its top: the table's Xform, the instances,
    # the point instancer. What still holds something stays: the room its guide mesh,
    # the referenced lamp the material its shade was bound to.
    for gone in ("table", "ball", "pillar", "chair_1", "chair_2", "books", "lamp/shade", "lamp/stem"):
        prim = s.GetPrimAtPath(f"/World/room/{gone}")
        assert (not prim) if self_contained else not prim.IsActive(), gone
    for kept in ("/World/room/guide_box", "/World/room/hidden/box", "/World/room/lamp/Looks/Shade", "/World/Looks/Red",
                 "/World/Light", "/World/Camera"):
        assert s.GetPrimAtPath(kept).IsActive(), kept
    # No empty container is left active beside the new hierarchy.
    for p in Usd.PrimRange(s.GetPrimAtPath("/World/room")):
        if p.GetTypeName() in ("", "Xform", "Scope"):
            assert any(d.GetTypeName() not in ("", "Xform", "Scope") for d in Usd.PrimRange(p)), p.GetPath()
    layer = s.GetRootLayer()
    inactive = []
    layer.Traverse("/", lambda path: inactive.append(path) if path.IsPrimPath() and layer.GetPrimAtPath(path)
                   .HasInfo("active") and not layer.GetPrimAtPath(path).GetInfo("active") else None)
    # sublayered: one `over` per retired prim, none inside them; self-contained: none at all
    assert len(inactive) == (0 if self_contained else 8), inactive
    # the leaves still read back, the materials still bind
    assert len(export_stage(out)["leaves"]) == len(SHOWCASE_LEAVES)
    table_top = s.GetPrimAtPath("/World/living_room/dining_area/table/top")
    assert UsdShade.MaterialBindingAPI(table_top).ComputeBoundMaterial()[0].GetPath() == Sdf.Path("/World/Looks/Red")


def test_provenance_says_how_the_output_was_made(tmp_path):
    src = build_showcase(tmp_path / "in")
    out = tmp_path / "labeled.usdc"
    doc = showcase_hierarchy()
    doc["tool"] = "scenegrammar 9.9.9"
    author_stage(src, doc, out)
    made = Sdf.Layer.FindOrOpen(str(out)).customLayerData["scenegrammar"]
    v = Usd.GetVersion()
    assert made == {"tool": "scenegrammar 9.9.9", "grammar_id": doc["grammar_id"], "method": doc["method"],
                    "scene_type": "living_room", "input": "./in/showcase.usda", "usd_core": f"{v[1]}.{v[2]:02d}"}
    # A hand-written hierarchy names no tool; nothing is made up for it.
    del doc["tool"]
    author_stage(src, doc, tmp_path / "flat.usda", self_contained=True)
    assert "tool" not in Sdf.Layer.FindOrOpen(str(tmp_path / "flat.usda")).customLayerData["scenegrammar"]


def _instancing(stage: Usd.Stage) -> tuple[int, int, int]:
    every = list(Usd.PrimRange(stage.GetPseudoRoot()))
    return sum(p.IsInstance() for p in every), len(stage.GetPrototypes()), len(every)


def test_an_object_that_is_a_native_instance_stays_one(tmp_path):
    src = build_showcase(tmp_path / "in")
    out = tmp_path / "labeled.usda"
    author_stage(src, showcase_hierarchy(), out)
    s = Usd.Stage.Open(str(out))
    assert _instancing(s)[:2] == _instancing(Usd.Stage.Open(str(src)))[:2] == (2, 1)
    a, b = (s.GetPrimAtPath(f"/World/living_room/dining_area/chair_{i}") for i in (1, 2))
    assert a.IsInstance() and b.IsInstance() and a.GetPrototype() == b.GetPrototype()


def test_an_instanced_stage_keeps_its_instances_and_prototypes(tmp_path):
    """The instanced classroom labels its objects inside the prototypes: parsed as its
    own truth, every instance stays one, sharing the input's prototypes."""
    src = REPO / "tests" / "fixtures" / "scenes" / "classroom_yup_cm_instanced.usda"
    doc = export_stage(src)
    out = tmp_path / "labeled.usdc"
    author_stage(src, hierarchy_doc(doc["truth"]), out)
    before, after = _instancing(Usd.Stage.Open(str(src))), _instancing(Usd.Stage.Open(str(out)))
    assert after[:2] == before[:2] and before[0] >= 60, (before, after)
    assert after[2] <= before[2] + 1, "one prim more: the new root; no copy of any prototype"
    names = _source_paths(Usd.Stage.Open(str(out)))
    assert _rename(export_stage(out)["truth"], names) == doc["truth"]


def test_an_instance_whose_prototype_says_otherwise_is_made_editable(tmp_path):
    """A prototype's labels are shared by all its instances: where the parse labels one
    instance differently, that one is de-instanced so that its new label can be written."""
    src = REPO / "tests" / "fixtures" / "scenes" / "classroom_yup_cm_instanced.usda"
    doc = export_stage(src)
    truth = json.loads(json.dumps(doc["truth"]))
    changed = []

    def relabel(node):
        for c in node.get("children", []):
            if "leaves" in c and c["label"] == "student_chair" and not changed:
                c["label"] = "teacher_chair"
                changed.append(c["leaves"])
            relabel(c)

    relabel(truth)
    out = tmp_path / "labeled.usda"
    author_stage(src, hierarchy_doc(truth), out)
    before, after = _instancing(Usd.Stage.Open(str(src))), _instancing(Usd.Stage.Open(str(out)))
    assert after[0] == before[0] - 1 and after[1] == before[1]
    names = _source_paths(Usd.Stage.Open(str(out)))
    assert _rename(export_stage(out)["truth"], names) == truth


def test_input_is_never_modified(tmp_path):
    src = build_showcase(tmp_path / "in")
    before = _digest(tmp_path / "in")
    author_stage(src, showcase_hierarchy(), tmp_path / "labeled.usda")
    assert _digest(tmp_path / "in") == before


def test_cli_author_with_leaves_file(tmp_path, hierarchy_schema):
    src = build_showcase(tmp_path / "in")
    h = showcase_hierarchy()
    hierarchy_schema.validate(h)
    (tmp_path / "h.json").write_text(json.dumps(h))
    write_json_atomic(export_stage(src), tmp_path / "leaves.json")
    r = run_bridge("author", src, tmp_path / "h.json", "-o", tmp_path / "out.usdz", "--leaves", tmp_path / "leaves.json")
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "out.usdz").is_file()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["h.json", "in", "leaves.json", "out.usdz"]
    # the package is self-contained: it still opens with the input gone
    import shutil

    shutil.rmtree(tmp_path / "in")
    doc = export_stage(tmp_path / "out.usdz")
    assert len(doc["leaves"]) == len(SHOWCASE_LEAVES)
    assert json.dumps(as_json(doc)["truth"])


def test_animated_leaf_transform_is_baked_per_sample(tmp_path):
    from conftest import add_box, new_stage

    s = new_stage(tmp_path / "anim.usda")
    x = UsdGeom.Xform.Define(s, "/World/x")
    op = x.AddTranslateOp()
    op.Set((0.0, 0.0, 0.0), 1.0)
    op.Set((10.0, 0.0, 0.0), 11.0)
    add_box(s, "/World/x/box")
    s.Save()
    author_stage(tmp_path / "anim.usda", hierarchy_doc({"label": "room", "children": [
        {"label": "box", "leaves": ["/World/x/box"]}]}), tmp_path / "out.usda")
    for t in (1.0, 11.0):
        a = export_stage(tmp_path / "anim.usda", time_code=t)["leaves"][0]
        b = export_stage(tmp_path / "out.usda", time_code=t)["leaves"][0]
        np.testing.assert_allclose(b["points"], a["points"], atol=1e-9)
