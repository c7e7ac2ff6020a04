"""Bad input: a clear one-line error naming the file, exit status 2, no output file."""

from __future__ import annotations

import json

import pytest
from conftest import add_box, build_showcase, hierarchy_doc, new_stage, run_bridge
from pxr import Gf, UsdGeom


def _assert_refused(r, path_fragment: str, problem: str) -> None:
    assert r.returncode == 2, (r.returncode, r.stderr)
    lines = [ln for ln in r.stderr.splitlines() if ln.startswith("error:")]
    assert len(lines) == 1, r.stderr
    assert path_fragment in lines[0] and problem in lines[0], lines[0]
    assert "Traceback" not in r.stderr


def _only(directory, *names) -> None:
    assert sorted(p.name for p in directory.iterdir()) == sorted(names)


def test_missing_file(tmp_path):
    r = run_bridge("export", tmp_path / "nope.usda", "-o", tmp_path / "out.json")
    _assert_refused(r, "nope.usda", "no such file")
    _only(tmp_path)


@pytest.mark.parametrize("name,content", [("notes.txt", b"hello"), ("fake.usda", b"hello world\n"),
                                          ("fake.usdc", b"\x00\x01\x02garbage"), ("fake.usdz", b"PK\x03\x04junk")])
def test_not_a_usd_file(tmp_path, name, content):
    (tmp_path / name).write_bytes(content)
    r = run_bridge("export", tmp_path / name, "-o", tmp_path / "out.json")
    _assert_refused(r, name, "not a ")
    _only(tmp_path, name)


def test_stage_with_no_meshes(tmp_path):
    s = new_stage(tmp_path / "empty.usda")
    UsdGeom.Xform.Define(s, "/World/nothing")
    s.Save()
    r = run_bridge("export", tmp_path / "empty.usda", "-o", tmp_path / "out.json")
    _assert_refused(r, "empty.usda", "no renderable meshes")
    _only(tmp_path, "empty.usda")


@pytest.mark.parametrize("indices,counts,problem", [
    ([0, 1, 99], [3], "out of range"),
    ([0, 1, -1], [3], "out of range"),
    ([0, 1, 2, 0], [3], "faceVertexCounts sum to 3"),
])
def test_mesh_with_bad_indices(tmp_path, indices, counts, problem):
    s = new_stage(tmp_path / "bad.usda")
    add_box(s, "/World/ok")
    m = UsdGeom.Mesh.Define(s, "/World/broken")
    m.CreatePointsAttr([(0, 0, 0), (1, 0, 0), (0, 1, 0)])
    m.CreateFaceVertexCountsAttr(counts)
    m.CreateFaceVertexIndicesAttr(indices)
    s.Save()
    r = run_bridge("export", tmp_path / "bad.usda", "-o", tmp_path / "out.json")
    _assert_refused(r, "bad.usda", problem)
    assert "/World/broken" in r.stderr
    _only(tmp_path, "bad.usda")


def test_mesh_with_nan_points(tmp_path):
    s = new_stage(tmp_path / "nan.usda")
    m = UsdGeom.Mesh.Define(s, "/World/m")
    m.CreatePointsAttr([Gf.Vec3f(0, 0, 0), Gf.Vec3f(float("nan"), 0, 0), Gf.Vec3f(0, 1, 0)])
    m.CreateFaceVertexCountsAttr([3])
    m.CreateFaceVertexIndicesAttr([0, 1, 2])
    s.Save()
    r = run_bridge("export", tmp_path / "nan.usda", "-o", tmp_path / "out.json")
    _assert_refused(r, "nan.usda", "not finite")
    _only(tmp_path, "nan.usda")


def test_point_instancer_with_bad_proto_indices(tmp_path):
    s = new_stage(tmp_path / "pi.usda")
    pi = UsdGeom.PointInstancer.Define(s, "/World/pi")
    add_box(s, "/World/pi/protos/p")
    pi.CreatePrototypesRel().SetTargets(["/World/pi/protos/p"])
    pi.CreateProtoIndicesAttr([0, 3])
    pi.CreatePositionsAttr([(0, 0, 0), (1, 0, 0)])
    s.Save()
    r = run_bridge("export", tmp_path / "pi.usda", "-o", tmp_path / "out.json")
    _assert_refused(r, "pi.usda", "protoIndices")


def test_batch_export_carries_on_past_a_bad_file(tmp_path):
    good = build_showcase(tmp_path / "in")
    out = tmp_path / "out"
    out.mkdir()
    r = run_bridge("export", tmp_path / "missing.usda", good, "--out-dir", out)
    _assert_refused(r, "missing.usda", "no such file")
    _only(out, "showcase.leaves.json")


@pytest.fixture
def stage(tmp_path):
    return build_showcase(tmp_path / "in")


@pytest.mark.parametrize("content,problem", [
    ("{not json", "not valid JSON"),
    (json.dumps({"format": "scenegrammar.leaves/1"}), "format must be"),
    (json.dumps(hierarchy_doc({"label": "x"})), "root: a node has either children"),
    (json.dumps(hierarchy_doc({"label": "x", "children": [{"label": "", "leaves": ["/a"]}]})), "root.children[0].label"),
    (json.dumps(hierarchy_doc({"label": "x", "children": [{"label": "y", "leaves": ["/World/nope"]}]})), "/World/nope is not a leaf"),
    (json.dumps(hierarchy_doc({"label": "x", "children": [{"label": "y", "leaves": ["/World/room/ball", "/World/room/ball"]}]})), "more than once"),
])
def test_author_refuses_bad_hierarchy(tmp_path, stage, content, problem):
    (tmp_path / "h.json").write_text(content)
    r = run_bridge("author", stage, tmp_path / "h.json", "-o", tmp_path / "out.usda")
    _assert_refused(r, "h.json", problem)
    _only(tmp_path, "h.json", "in")


def test_author_refuses_bad_output_extension_and_missing_stage(tmp_path, stage):
    h = hierarchy_doc({"label": "x", "children": [{"label": "y", "leaves": ["/World/room/ball"]}]})
    (tmp_path / "h.json").write_text(json.dumps(h))
    r = run_bridge("author", stage, tmp_path / "h.json", "-o", tmp_path / "out.obj")
    _assert_refused(r, "out.obj", "output must end in")
    r = run_bridge("author", tmp_path / "gone.usda", tmp_path / "h.json", "-o", tmp_path / "out.usda")
    _assert_refused(r, "gone.usda", "no such file")
    r = run_bridge("author", stage, tmp_path / "h.json", "-o", stage)
    _assert_refused(r, "showcase.usda", "overwrite an input")
    _only(tmp_path, "h.json", "in")


def test_usage_errors_exit_2():
    r = run_bridge("export")
    assert r.returncode == 2 and "Traceback" not in r.stderr
