"""Shared helpers for the bridge tests: stages built with real usd-core."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[2]
PY_SRC = REPO / "usd_plugin" / "python"
if str(PY_SRC) not in sys.path:
    sys.path.insert(0, str(PY_SRC))

# Registers the schema before any test touches usd-core's schema registry.
import scenegrammar.bridge  # noqa: E402,F401
from pxr import Gf, Sdf, Usd, UsdGeom  # noqa: E402

FIXTURES = REPO / "tests" / "fixtures" / "usd"


ENGINE = REPO / "target" / "release" / "scenegrammar"
#: For test modules that run the built engine: skip them, saying why, when it is missing.
needs_engine = pytest.mark.skipif(
    not ENGINE.is_file(), reason=f"{ENGINE.relative_to(REPO)} is missing: run `cargo build --release` first"
)


def sg(*args, check: bool = True) -> subprocess.CompletedProcess:
    """Runs the engine with this interpreter as its usd-core bridge."""
    env = dict(os.environ, SCENEGRAMMAR_PYTHON=sys.executable)
    p = subprocess.run([str(ENGINE), *map(str, args)], capture_output=True, text=True, env=env)
    if check:
        assert p.returncode == 0, f"scenegrammar {' '.join(map(str, args))}: exit {p.returncode}\n{p.stderr}"
    return p


def new_stage(path: Path, *, up: str = "Z", mpu: float = 1.0, root: str = "World") -> Usd.Stage:
    stage = Usd.Stage.CreateNew(str(path))
    UsdGeom.SetStageUpAxis(stage, up)
    UsdGeom.SetStageMetersPerUnit(stage, mpu)
    w = UsdGeom.Xform.Define(stage, f"/{root}")
    stage.SetDefaultPrim(w.GetPrim())
    return stage


CUBE_POINTS = [(x, y, z) for z in (0.0, 1.0) for y in (0.0, 1.0) for x in (0.0, 1.0)]
CUBE_QUADS = [0, 2, 3, 1, 4, 5, 7, 6, 0, 1, 5, 4, 2, 6, 7, 3, 0, 4, 6, 2, 1, 3, 7, 5]


def add_box(stage: Usd.Stage, path: str, *, size=(1.0, 1.0, 1.0), offset=(0.0, 0.0, 0.0),
            label: str | None = None) -> UsdGeom.Mesh:
    """A unit cube of quads (area 6 for size 1), scaled and offset in its points."""
    m = UsdGeom.Mesh.Define(stage, path)
    pts = np.array(CUBE_POINTS) * np.array(size) + np.array(offset)
    m.CreatePointsAttr([Gf.Vec3f(*p) for p in pts.tolist()])
    m.CreateFaceVertexCountsAttr([4] * 6)
    m.CreateFaceVertexIndicesAttr(CUBE_QUADS)
    m.CreateExtentAttr([Gf.Vec3f(*pts.min(0).tolist()), Gf.Vec3f(*pts.max(0).tolist())])
    if label:
        set_label(m.GetPrim(), label)
    return m


def set_label(prim: Usd.Prim, label: str) -> None:
    prim.CreateAttribute("semantic:label", Sdf.ValueTypeNames.String).Set(label)


def run_bridge(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess:
    env = {"PYTHONPATH": str(PY_SRC), "PATH": "/usr/bin:/bin"}
    return subprocess.run([sys.executable, "-m", "scenegrammar.bridge", *map(str, args)],
                          capture_output=True, text=True, cwd=cwd, env=env)


@pytest.fixture(scope="session")
def leaves_schema():
    import jsonschema

    schema = json.loads((REPO / "schemas" / "leaves.schema.json").read_text())
    return jsonschema.Draft202012Validator(schema)


@pytest.fixture(scope="session")
def hierarchy_schema():
    import jsonschema

    schema = json.loads((REPO / "schemas" / "hierarchy.schema.json").read_text())
    return jsonschema.Draft202012Validator(schema)


def as_json(doc: dict) -> dict:
    """A document as a JSON reader sees it (numpy arrays flattened)."""
    from scenegrammar.bridge.export import _dumps

    return json.loads(_dumps(doc))


def leaf_map(doc: dict) -> dict:
    return {leaf["id"]: leaf for leaf in doc["leaves"]}


def world_bounds(leaf: dict) -> np.ndarray:
    from scenegrammar.bridge.packed import leaf_arrays

    pts, _ = leaf_arrays(leaf)
    return np.stack([pts.min(0), pts.max(0)])


def hierarchy_doc(root: dict, scene_id: str = "scene") -> dict:
    """A hierarchy file around a hand-made tree."""
    return {
        "format": "scenegrammar.hierarchy/1",
        "scene_id": scene_id,
        "grammar_id": "truth",
        "method": "truth",
        "root": root,
        "energy": {"total": 0.0, "production": 0.0, "geometry": 0.0, "spatial": 0.0},
        "stats": {"leaves": 0, "candidates": 0},
    }


def validate_usd(stage: Usd.Stage) -> list[str]:
    """Errors (not warnings) from usd-core's UsdValidation."""
    from pxr import UsdValidation

    ctx = UsdValidation.ValidationContext(UsdValidation.ValidationRegistry().GetOrLoadAllValidators())
    return [f"{e.GetName()}: {e.GetMessage()}" for e in ctx.Validate(stage)
            if e.GetType() == UsdValidation.ValidationErrorType.Error]


# --- the showcase stage: every feature the bridge handles, in one scene ------------------


def _lamp_asset(path: Path, *, up: str, mpu: float) -> None:
    from pxr import UsdShade

    s = Usd.Stage.CreateNew(str(path))
    UsdGeom.SetStageUpAxis(s, up)
    UsdGeom.SetStageMetersPerUnit(s, mpu)
    lamp = UsdGeom.Xform.Define(s, "/Lamp")
    s.SetDefaultPrim(lamp.GetPrim())
    add_box(s, "/Lamp/shade", size=(0.4, 0.4, 0.3), offset=(-0.2, -0.2, 1.0))
    add_box(s, "/Lamp/stem", size=(0.05, 0.05, 1.0), offset=(-0.025, -0.025, 0.0))
    mat = UsdShade.Material.Define(s, "/Lamp/Looks/Shade")
    UsdShade.MaterialBindingAPI.Apply(s.GetPrimAtPath("/Lamp/shade")).Bind(mat)
    s.Save()


def build_showcase(directory: Path, *, up: str = "Z", mpu: float = 1.0, name: str = "showcase") -> Path:
    """A scene with nested scaled and rotated transforms, a material bound on an
    ancestor and one bound directly, primvars, two native instances, a PointInstancer
    with a mask, gprims, a guide mesh, an invisible subtree, an inactive prim, a
    reference to a second file, a light and a camera. Leaves (12):
    table/top, table/leg, ball, pillar, chair_1/seat, chair_2/seat, lamp/shade,
    lamp/stem, books/protos/book/cover[0], [2], [3]."""
    from pxr import UsdLux, UsdShade

    directory.mkdir(parents=True, exist_ok=True)
    _lamp_asset(directory / "lamp.usda", up=up, mpu=mpu)
    path = directory / f"{name}.usda"
    s = new_stage(path, up=up, mpu=mpu)
    world = UsdGeom.Xform(s.GetPrimAtPath("/World"))
    world.AddTranslateOp().Set((0.5, 0.0, 0.25))

    red = UsdShade.Material.Define(s, "/World/Looks/Red")
    shader = UsdShade.Shader.Define(s, "/World/Looks/Red/surface")
    shader.CreateIdAttr("UsdPreviewSurface")
    shader.CreateInput("diffuseColor", Sdf.ValueTypeNames.Color3f).Set((0.8, 0.1, 0.1))
    red.CreateSurfaceOutput().ConnectToSource(shader.ConnectableAPI(), "surface")
    blue = UsdShade.Material.Define(s, "/World/Looks/Blue")
    UsdLux.SphereLight.Define(s, "/World/Light").AddTranslateOp().Set((0, 0, 3))
    UsdGeom.Camera.Define(s, "/World/Camera").AddTranslateOp().Set((0, -5, 1.5))

    room = UsdGeom.Xform.Define(s, "/World/room")
    room.AddRotateXYZOp().Set((10.0, 20.0, 30.0))
    room.AddScaleOp().Set((1.5, 1.5, 1.5))
    table = UsdGeom.Xform.Define(s, "/World/room/table")
    table.AddTranslateOp().Set((1.0, 2.0, 0.0))
    table.AddRotateZOp().Set(45.0)
    table.AddScaleOp().Set((1.0, 2.0, 0.5))
    UsdShade.MaterialBindingAPI.Apply(table.GetPrim()).Bind(red)
    top = add_box(s, "/World/room/table/top", size=(1.2, 0.8, 0.05), offset=(-0.6, -0.4, 0.7))
    pv = UsdGeom.PrimvarsAPI(top)
    pv.CreatePrimvar("displayColor", Sdf.ValueTypeNames.Color3fArray, UsdGeom.Tokens.constant).Set([(0.5, 0.3, 0.1)])
    pv.CreatePrimvar("st", Sdf.ValueTypeNames.TexCoord2fArray, UsdGeom.Tokens.faceVarying).Set(
        [(float(i % 2), float((i // 2) % 2)) for i in range(24)])
    top.CreateNormalsAttr([(0.0, 0.0, 1.0)] * 24)
    top.SetNormalsInterpolation(UsdGeom.Tokens.faceVarying)
    add_box(s, "/World/room/table/leg", size=(0.05, 0.05, 0.7), offset=(-0.025, -0.025, 0.0))

    ball = UsdGeom.Sphere.Define(s, "/World/room/ball")
    ball.CreateRadiusAttr(0.3)
    ball.AddTranslateOp().Set((-1.0, 0.5, 0.3))
    UsdShade.MaterialBindingAPI.Apply(ball.GetPrim()).Bind(blue)
    pillar = UsdGeom.Cylinder.Define(s, "/World/room/pillar")
    pillar.CreateRadiusAttr(0.1)
    pillar.CreateHeightAttr(2.0)
    pillar.CreateAxisAttr("X")
    pillar.AddTranslateOp().Set((2.0, -1.0, 1.0))

    # Native instancing: an abstract asset referenced by two instanceable prims.
    s.CreateClassPrim("/_assets")
    UsdGeom.Xform.Define(s, "/_assets/chair")
    add_box(s, "/_assets/chair/seat", size=(0.5, 0.5, 0.45))
    for i, x in ((1, 0.0), (2, 0.8)):
        c = UsdGeom.Xform.Define(s, f"/World/room/chair_{i}")
        c.GetPrim().GetReferences().AddInternalReference("/_assets/chair")
        c.GetPrim().SetInstanceable(True)
        c.AddTranslateOp().Set((x, -1.0, 0.0))
        c.AddRotateZOp().Set(15.0 * i)

    # PointInstancer: the prototype root's own transform counts; instance 1 is hidden.
    pi = UsdGeom.PointInstancer.Define(s, "/World/room/books")
    pi.AddTranslateOp().Set((0.0, 0.0, 0.75))
    book = UsdGeom.Xform.Define(s, "/World/room/books/protos/book")
    book.AddTranslateOp().Set((0.0, 0.0, 0.01))
    add_box(s, "/World/room/books/protos/book/cover", size=(0.2, 0.15, 0.03))
    pi.CreatePrototypesRel().SetTargets([book.GetPath()])
    pi.CreateProtoIndicesAttr([0, 0, 0, 0])
    pi.CreatePositionsAttr([(0.0, 0.0, 0.0), (0.3, 0.0, 0.0), (0.0, 0.0, 0.03), (0.6, 0.1, 0.0)])
    pi.CreateOrientationsAttr([Gf.Quath(1, 0, 0, 0), Gf.Quath(0.9238795, 0, 0, 0.3826834),
                               Gf.Quath(1, 0, 0, 0), Gf.Quath(0.7071068, 0, 0, 0.7071068)])
    pi.CreateScalesAttr([(1, 1, 1), (1, 1, 1), (1.2, 1.2, 1.0), (1, 1, 1)])
    pi.InvisId(1, Usd.TimeCode.Default())

    # Not leaves: a guide, an invisible subtree, an inactive mesh.
    g = add_box(s, "/World/room/guide_box")
    g.CreatePurposeAttr(UsdGeom.Tokens.guide)
    hidden = UsdGeom.Xform.Define(s, "/World/room/hidden")
    hidden.CreateVisibilityAttr(UsdGeom.Tokens.invisible)
    add_box(s, "/World/room/hidden/box")
    add_box(s, "/World/room/off").GetPrim().SetActive(False)

    lamp = UsdGeom.Xform.Define(s, "/World/room/lamp")
    lamp.GetPrim().GetReferences().AddReference("./lamp.usda")
    lamp.AddTranslateOp().Set((-1.5, 1.5, 0.0))
    s.Save()
    return path


SHOWCASE_LEAVES = [
    "/World/room/table/top",
    "/World/room/table/leg",
    "/World/room/ball",
    "/World/room/pillar",
    "/World/room/chair_1/seat",
    "/World/room/chair_2/seat",
    "/World/room/books/protos/book/cover[0]",
    "/World/room/books/protos/book/cover[2]",
    "/World/room/books/protos/book/cover[3]",
    "/World/room/lamp/shade",
    "/World/room/lamp/stem",
]


def showcase_hierarchy() -> dict:
    """A hand-made parse of the showcase stage."""
    b = "/World/room/books/protos/book/cover"
    root = {
        "label": "living_room",
        "children": [
            {"label": "dining_area", "energy": {"total": 1.5, "production": 0.5, "geometry": 0.5, "spatial": 0.5},
             "area_share": 0.4, "children": [
                {"label": "table", "leaves": ["/World/room/table/top", "/World/room/table/leg"]},
                {"label": "chair", "leaves": ["/World/room/chair_1/seat"]},
                {"label": "chair", "leaves": ["/World/room/chair_2/seat"]},
            ]},
            {"label": "reading area", "children": [
                {"label": "table_lamp", "leaves": ["/World/room/lamp/shade", "/World/room/lamp/stem"]},
                {"label": "ball", "leaves": ["/World/room/ball"]},
                {"label": "book", "leaves": [f"{b}[0]"]},
                {"label": "book", "leaves": [f"{b}[2]", f"{b}[3]"]},
            ]},
            {"label": "pillar", "leaves": ["/World/room/pillar"]},
        ],
    }
    return hierarchy_doc(root, "showcase")


def pytest_configure(config):
    config.addinivalue_line("markers", "slow: runs for minutes (the quick reproduction); deselect with -m 'not slow'")
