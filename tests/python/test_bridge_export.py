"""Export: stage -> leaves document (scenegrammar.bridge.export)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from conftest import (ENGINE, SHOWCASE_LEAVES, add_box, as_json, build_showcase, leaf_map, new_stage,
                      run_bridge, set_label, sg, world_bounds)
from pxr import Sdf, Usd, UsdGeom, UsdUtils

from scenegrammar.bridge import export_stage, write_json_atomic
from scenegrammar.bridge.export import export_to_file


def _rot_z(deg: float) -> np.ndarray:
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    return np.array([[c, s, 0], [-s, c, 0], [0, 0, 1.0]])  # row-vector convention


def test_nested_transforms_with_scale_and_rotation(tmp_path):
    s = new_stage(tmp_path / "nested.usda")
    a = UsdGeom.Xform.Define(s, "/World/a")
    a.AddTranslateOp().Set((1.0, 0.0, 0.0))
    a.AddRotateZOp().Set(90.0)
    b = UsdGeom.Xform.Define(s, "/World/a/b")
    b.AddScaleOp().Set((2.0, 3.0, 4.0))
    add_box(s, "/World/a/b/box")
    s.Save()
    doc = export_stage(tmp_path / "nested.usda")
    (leaf,) = doc["leaves"]
    local = np.array([(x, y, z) for z in (0, 1) for y in (0, 1) for x in (0, 1)], dtype=float)
    expected = (local * [2, 3, 4]) @ _rot_z(90) + [1, 0, 0]
    got = leaf["points"]
    assert sorted(map(tuple, np.round(got, 9))) == sorted(map(tuple, np.round(expected, 9)))
    assert leaf["area_m2"] == pytest.approx(2 * (6 + 8 + 12))
    assert leaf["triangles"].shape == (12, 3)


def test_y_up_centimetre_stage_is_converted_to_metres_z_up(tmp_path, leaves_schema):
    s = new_stage(tmp_path / "yup.usda", up="Y", mpu=0.01)
    add_box(s, "/World/box", size=(100, 200, 50), offset=(0, 0, 0))
    s.Save()
    doc = export_stage(tmp_path / "yup.usda")
    assert doc["source"]["up_axis"] == "Y"
    assert doc["source"]["meters_per_unit"] == 0.01
    lo, hi = world_bounds(doc["leaves"][0])
    # (x, y, z) -> (x, -z, y) in metres: x in [0, 1], y in [-0.5, 0], z in [0, 2]
    np.testing.assert_allclose(lo, [0, -0.5, 0], atol=1e-9)
    np.testing.assert_allclose(hi, [1, 0, 2], atol=1e-9)
    assert doc["leaves"][0]["area_m2"] == pytest.approx(2 * (1 * 2 + 1 * 0.5 + 2 * 0.5))
    leaves_schema.validate(as_json(doc))


def test_showcase_leaves_are_the_renderable_meshes(tmp_path, leaves_schema):
    doc = export_stage(build_showcase(tmp_path))
    ids = [leaf["id"] for leaf in doc["leaves"]]
    # guide, invisible, inactive and the abstract asset are not leaves; instance 1 is hidden
    assert sorted(ids) == sorted(SHOWCASE_LEAVES)
    assert doc["truth"] is None
    assert doc["scene_id"] == "showcase"
    assert doc["source"]["time_code"] is None
    leaves_schema.validate(as_json(doc))


def test_native_instances_are_separate_leaves_at_their_instance_paths(tmp_path):
    doc = export_stage(build_showcase(tmp_path))
    leaves = leaf_map(doc)
    a, b = leaves["/World/room/chair_1/seat"], leaves["/World/room/chair_2/seat"]
    assert a["instance_index"] is None and a["prim_path"] == "/World/room/chair_1/seat"
    assert a["area_m2"] == pytest.approx(b["area_m2"])
    assert not np.allclose(world_bounds(a), world_bounds(b))


def test_point_instancer_instances_carry_index_and_prototype_transform(tmp_path):
    s = new_stage(tmp_path / "pi.usda")
    pi = UsdGeom.PointInstancer.Define(s, "/World/pi")
    pi.AddTranslateOp().Set((0.0, 0.0, 10.0))
    proto = UsdGeom.Xform.Define(s, "/World/pi/protos/p")
    proto.AddTranslateOp().Set((0.0, 0.0, 1.0))
    add_box(s, "/World/pi/protos/p/m")
    pi.CreatePrototypesRel().SetTargets([proto.GetPath()])
    pi.CreateProtoIndicesAttr([0, 0, 0])
    pi.CreatePositionsAttr([(0, 0, 0), (5, 0, 0), (10, 0, 0)])
    pi.InvisId(1, Usd.TimeCode.Default())
    s.Save()
    doc = export_stage(tmp_path / "pi.usda")
    leaves = leaf_map(doc)
    assert list(leaves) == ["/World/pi/protos/p/m[0]", "/World/pi/protos/p/m[2]"]
    leaf = leaves["/World/pi/protos/p/m[2]"]
    assert leaf["instance_index"] == 2 and leaf["prim_path"] == "/World/pi/protos/p/m"
    np.testing.assert_allclose(world_bounds(leaf), [[10, 0, 11], [11, 1, 12]], atol=1e-9)


def test_gprims_are_tessellated_to_their_size(tmp_path):
    s = new_stage(tmp_path / "gprims.usda")
    UsdGeom.Cube.Define(s, "/World/cube").CreateSizeAttr(2.0)
    UsdGeom.Sphere.Define(s, "/World/sphere").CreateRadiusAttr(0.5)
    cyl = UsdGeom.Cylinder.Define(s, "/World/cyl")
    cyl.CreateRadiusAttr(0.5), cyl.CreateHeightAttr(2.0), cyl.CreateAxisAttr("Y")
    cone = UsdGeom.Cone.Define(s, "/World/cone")
    cone.CreateRadiusAttr(1.0), cone.CreateHeightAttr(1.0)
    cap = UsdGeom.Capsule.Define(s, "/World/capsule")
    cap.CreateRadiusAttr(0.25), cap.CreateHeightAttr(1.0), cap.CreateAxisAttr("X")
    s.Save()
    leaves = leaf_map(export_stage(tmp_path / "gprims.usda"))
    assert leaves["/World/cube"]["area_m2"] == pytest.approx(24.0)
    assert leaves["/World/sphere"]["area_m2"] == pytest.approx(4 * math.pi * 0.25, rel=0.02)
    assert leaves["/World/cyl"]["area_m2"] == pytest.approx(2 * math.pi * 0.5 * 2 + 2 * math.pi * 0.25, rel=0.02)
    assert leaves["/World/cone"]["area_m2"] == pytest.approx(math.pi * (1 + math.sqrt(2)), rel=0.02)
    assert leaves["/World/capsule"]["area_m2"] == pytest.approx(2 * math.pi * 0.25 * 1 + 4 * math.pi * 0.0625, rel=0.02)
    np.testing.assert_allclose(world_bounds(leaves["/World/cyl"]), [[-0.5, -1, -0.5], [0.5, 1, 0.5]], atol=1e-9)
    np.testing.assert_allclose(world_bounds(leaves["/World/capsule"]), [[-0.75, -0.25, -0.25], [0.75, 0.25, 0.25]], atol=1e-9)
    # usd-core's own extent agrees with the tessellation's bounds
    cache = UsdGeom.BBoxCache(Usd.TimeCode.Default(), ["default"])
    stage = Usd.Stage.Open(str(tmp_path / "gprims.usda"))
    for path in ("/World/cube", "/World/cyl", "/World/cone", "/World/capsule"):
        r = cache.ComputeWorldBound(stage.GetPrimAtPath(path)).ComputeAlignedRange()
        np.testing.assert_allclose(world_bounds(leaves[path]), [list(r.GetMin()), list(r.GetMax())], atol=1e-6)


def test_polygons_are_triangulated_with_holes_and_left_handed_winding(tmp_path):
    s = new_stage(tmp_path / "poly.usda")
    m = UsdGeom.Mesh.Define(s, "/World/m")
    m.CreatePointsAttr([(0, 0, 0), (1, 0, 0), (2, 1, 0), (1, 2, 0), (0, 1, 0), (5, 5, 5), (6, 5, 5), (5, 6, 5)])
    m.CreateFaceVertexCountsAttr([5, 3])
    m.CreateFaceVertexIndicesAttr([0, 1, 2, 3, 4, 5, 6, 7])
    m.CreateHoleIndicesAttr([1])
    m.CreateOrientationAttr(UsdGeom.Tokens.leftHanded)
    s.Save()
    (leaf,) = export_stage(tmp_path / "poly.usda")["leaves"]
    assert leaf["triangles"].shape == (3, 3)
    assert leaf["points"].shape == (5, 3)  # the hole's points are unused and dropped
    assert leaf["area_m2"] == pytest.approx(2.5)
    tri = leaf["points"][leaf["triangles"][0]]
    normal = np.cross(tri[1] - tri[0], tri[2] - tri[0])
    assert normal[2] < 0  # left-handed: clockwise seen from +Z becomes the front


def test_time_samples_default_to_first_frame_and_follow_time(tmp_path):
    s = new_stage(tmp_path / "anim.usda")
    x = UsdGeom.Xform.Define(s, "/World/x")
    op = x.AddTranslateOp()
    op.Set((0.0, 0.0, 0.0), 1.0)
    op.Set((10.0, 0.0, 0.0), 11.0)
    add_box(s, "/World/x/box")
    s.Save()
    first = export_stage(tmp_path / "anim.usda")
    assert first["source"]["time_code"] == 1.0
    np.testing.assert_allclose(world_bounds(first["leaves"][0])[0], [0, 0, 0], atol=1e-9)
    mid = export_stage(tmp_path / "anim.usda", time_code=6.0)
    assert mid["source"]["time_code"] == 6.0
    np.testing.assert_allclose(world_bounds(mid["leaves"][0])[0], [5, 0, 0], atol=1e-9)


def test_purposes_render_and_default_kept_guide_and_proxy_skipped(tmp_path):
    s = new_stage(tmp_path / "purpose.usda")
    for name, purpose in (("plain", None), ("render", "render"), ("proxy", "proxy"), ("guide", "guide")):
        m = add_box(s, f"/World/{name}")
        if purpose:
            m.CreatePurposeAttr(purpose)
    g = UsdGeom.Xform.Define(s, "/World/guides")
    g.CreatePurposeAttr("guide")
    add_box(s, "/World/guides/inherits_guide")
    s.Save()
    ids = [leaf["id"] for leaf in export_stage(tmp_path / "purpose.usda")["leaves"]]
    assert ids == ["/World/plain", "/World/render"]
    ids = [leaf["id"] for leaf in export_stage(tmp_path / "purpose.usda", purposes=("default", "proxy"))["leaves"]]
    assert ids == ["/World/plain", "/World/proxy"]


def test_invisible_and_inactive_prims_are_skipped(tmp_path):
    s = new_stage(tmp_path / "vis.usda")
    add_box(s, "/World/seen")
    h = UsdGeom.Xform.Define(s, "/World/hidden")
    h.CreateVisibilityAttr("invisible")
    add_box(s, "/World/hidden/child")
    add_box(s, "/World/off").GetPrim().SetActive(False)
    s.Save()
    assert [leaf["id"] for leaf in export_stage(tmp_path / "vis.usda")["leaves"]] == ["/World/seen"]


def test_references_payloads_and_variants_are_composed(tmp_path):
    asset = new_stage(tmp_path / "asset.usda", root="Asset")
    vs = asset.GetPrimAtPath("/Asset").GetVariantSets().AddVariantSet("size")
    for v, size in (("small", 1.0), ("big", 3.0)):
        vs.AddVariant(v)
        vs.SetVariantSelection(v)
        with vs.GetVariantEditContext():
            add_box(asset, "/Asset/body", size=(size, size, size))
    vs.SetVariantSelection("small")
    asset.Save()
    s = new_stage(tmp_path / "scene.usda")
    r = UsdGeom.Xform.Define(s, "/World/by_ref").GetPrim()
    r.GetReferences().AddReference("./asset.usda")
    r.GetVariantSet("size").SetVariantSelection("big")
    p = UsdGeom.Xform.Define(s, "/World/by_payload")
    p.GetPrim().GetPayloads().AddPayload("./asset.usda")
    p.AddTranslateOp().Set((10.0, 0.0, 0.0))
    sub = Sdf.Layer.CreateNew(str(tmp_path / "sub.usda"))
    s.GetRootLayer().subLayerPaths.append("./sub.usda")
    s.Save()
    sub_stage = Usd.Stage.Open(sub)
    add_box(sub_stage, "/World/from_sublayer")
    sub.Save()
    leaves = leaf_map(export_stage(tmp_path / "scene.usda"))
    assert set(leaves) == {"/World/by_ref/body", "/World/by_payload/body", "/World/from_sublayer"}
    assert leaves["/World/by_ref/body"]["area_m2"] == pytest.approx(54.0)  # variant "big"
    assert leaves["/World/by_payload/body"]["area_m2"] == pytest.approx(6.0)
    assert world_bounds(leaves["/World/by_payload/body"])[0][0] == pytest.approx(10.0)


def test_usdz_package_exports(tmp_path):
    build_showcase(tmp_path / "src")
    assert UsdUtils.CreateNewUsdzPackage(Sdf.AssetPath(str(tmp_path / "src" / "showcase.usda")), str(tmp_path / "showcase.usdz"))
    doc = export_stage(tmp_path / "showcase.usdz")
    assert sorted(leaf["id"] for leaf in doc["leaves"]) == sorted(SHOWCASE_LEAVES)


def _annotated(tmp_path, *, stray: bool = False):
    s = new_stage(tmp_path / "annotated.usda")
    set_label(s.GetPrimAtPath("/World"), "bedroom")
    area = UsdGeom.Xform.Define(s, "/World/area_a").GetPrim()
    set_label(area, "bedside")
    add_box(s, "/World/area_a/n1", label="nightstand")
    lamp = UsdGeom.Xform.Define(s, "/World/area_a/l1").GetPrim()
    set_label(lamp, "table_lamp")
    add_box(s, "/World/area_a/l1/shade")
    add_box(s, "/World/area_a/l1/stem")
    add_box(s, "/World/bed", label="bed")
    if stray:
        add_box(s, "/World/area_a/stray")
    s.Save()
    return tmp_path / "annotated.usda"


def test_annotated_stage_writes_the_true_hierarchy(tmp_path, leaves_schema):
    doc = export_stage(_annotated(tmp_path))
    assert doc["truth"] == {
        "label": "bedroom",
        "children": [
            {"label": "bedside", "children": [
                {"label": "nightstand", "leaves": ["/World/area_a/n1"]},
                {"label": "table_lamp", "leaves": ["/World/area_a/l1/shade", "/World/area_a/l1/stem"]},
            ]},
            {"label": "bed", "leaves": ["/World/bed"]},
        ],
    }
    leaves_schema.validate(as_json(doc))


def test_labels_inside_point_instancer_prototypes_label_each_instance(tmp_path):
    s = new_stage(tmp_path / "pilabel.usda")
    set_label(s.GetPrimAtPath("/World"), "library")
    pi = UsdGeom.PointInstancer.Define(s, "/World/shelf")
    set_label(pi.GetPrim(), "shelf_area")
    proto = UsdGeom.Xform.Define(s, "/World/shelf/protos/book")
    set_label(proto.GetPrim(), "book")
    add_box(s, "/World/shelf/protos/book/cover")
    add_box(s, "/World/shelf/protos/book/pages")
    pi.CreatePrototypesRel().SetTargets([proto.GetPath()])
    pi.CreateProtoIndicesAttr([0, 0])
    pi.CreatePositionsAttr([(0, 0, 0), (2, 0, 0)])
    s.Save()
    truth = export_stage(tmp_path / "pilabel.usda")["truth"]
    c = "/World/shelf/protos/book/"
    assert truth == {"label": "library", "children": [{"label": "shelf_area", "children": [
        {"label": "book", "leaves": [f"{c}cover[0]", f"{c}pages[0]"]},
        {"label": "book", "leaves": [f"{c}cover[1]", f"{c}pages[1]"]},
    ]}]}


def test_unlabeled_mesh_under_a_group_is_refused_unless_lenient(tmp_path, capsys):
    from scenegrammar.bridge import BridgeError

    path = _annotated(tmp_path, stray=True)
    with pytest.raises(BridgeError, match="/World/area_a/stray"):
        export_stage(path)
    doc = export_stage(path, lenient=True)
    assert "/World/area_a/stray" not in leaf_map(doc)
    assert "warning:" in capsys.readouterr().err


def test_streamed_file_equals_in_memory_document_and_is_deterministic(tmp_path, leaves_schema):
    path = build_showcase(tmp_path)
    export_to_file(path, tmp_path / "a.json")
    export_to_file(path, tmp_path / "b.json")
    write_json_atomic(export_stage(path), tmp_path / "c.json")
    a = (tmp_path / "a.json").read_bytes()
    assert a == (tmp_path / "b.json").read_bytes() == (tmp_path / "c.json").read_bytes()
    leaves_schema.validate(json.loads(a))


def test_cli_export_out_dir_writes_one_file_per_stage(tmp_path, leaves_schema):
    one = build_showcase(tmp_path / "one")
    two = _annotated(tmp_path)
    out = tmp_path / "out"
    out.mkdir()
    r = run_bridge("export", one, two, "--out-dir", out, "--purpose", "default,render")
    assert r.returncode == 0, r.stderr
    assert sorted(p.name for p in out.iterdir()) == ["annotated.leaves.json", "showcase.leaves.json"]
    for p in out.iterdir():
        leaves_schema.validate(json.loads(p.read_text()))
    r = run_bridge("export", two, "-o", tmp_path / "x.json", "--scene-id", "room_7", "--time", "3")
    assert r.returncode == 0, r.stderr
    doc = json.loads((tmp_path / "x.json").read_text())
    assert doc["scene_id"] == "room_7" and doc["source"]["time_code"] == 3.0


def test_cli_check_prints_versions():
    r = run_bridge("check")
    assert r.returncode == 0
    assert json.loads(r.stdout) == {"usd_core": "26.11", "bridge": "1"}


def test_schema_registry_knows_the_api_and_its_attributes():
    from pxr import Usd as U

    d = U.SchemaRegistry().FindAppliedAPIPrimDefinition("ScenegrammarNodeAPI")
    assert d is not None
    assert set(d.GetPropertyNames()) == {"semantic:label", "semantic:energy", "semantic:areaShare", "semantic:parsedAs",
                                         "semantic:confidence", "semantic:sourcePath"}
    assert str(d.GetAttributeDefinition("semantic:confidence").GetTypeName()) == "float"
    assert "unknown" in d.GetAttributeDefinition("semantic:parsedAs").GetDocumentation()
    assert str(d.GetAttributeDefinition("semantic:energy").GetTypeName()) == "double"
    assert str(d.GetAttributeDefinition("semantic:label").GetTypeName()) == "string"
    assert "Eq. 9" in d.GetAttributeDefinition("semantic:energy").GetDocumentation()


@pytest.mark.skipif(not ENGINE.is_file(), reason="needs the built engine")
def test_a_leaves_file_packs_its_arrays_exactly_and_the_engine_reads_either_form(tmp_path, leaves_schema):
    from scenegrammar.bridge.packed import unpack

    stage = build_showcase(tmp_path)
    doc = export_stage(stage)
    export_to_file(stage, tmp_path / "packed.leaves.json")
    packed = json.loads((tmp_path / "packed.leaves.json").read_text())
    leaves_schema.validate(packed)
    for want, got in zip(doc["leaves"], packed["leaves"]):
        assert set(got["points"]) == {"dtype", "base64"} and got["triangles"]["dtype"] == "uint32"
        np.testing.assert_array_equal(unpack(got["points"], "float64"), want["points"].ravel())  # bit for bit
        np.testing.assert_array_equal(unpack(got["triangles"], "uint32"), want["triangles"].ravel())
    (tmp_path / "lists.leaves.json").write_text(json.dumps(as_json(doc)))
    described = [json.loads(sg("--json", "describe", tmp_path / f"{form}.leaves.json").stdout)
                 for form in ("packed", "lists")]
    assert described[0] == described[1]
