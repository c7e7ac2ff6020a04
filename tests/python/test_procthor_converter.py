"""scripts/procthor_to_usd.py on a hand-made house in ProcTHOR-1k's format (no fetched
data): labels, groups, the frame change, architecture cut around openings, and that the
bridge reads the result as an annotated scene."""

from __future__ import annotations

import gzip
import json
import subprocess
import sys

import numpy as np
from conftest import REPO, run_bridge
from pxr import Usd, UsdGeom

SCRIPT = REPO / "scripts" / "procthor_to_usd.py"

ASSETS = {
    "TVStand": [{"assetId": "TV_Stand_1", "objectType": "TVStand", "boundingBox": {"x": 1.2, "y": 0.4, "z": 0.5}}],
    "Television": [{"assetId": "Television_1", "objectType": "Television", "boundingBox": {"x": 1.0, "y": 0.6, "z": 0.1}}],
    "Sofa": [{"assetId": "Sofa_1", "objectType": "Sofa", "boundingBox": {"x": 2.0, "y": 0.9, "z": 1.0}}],
    "HousePlant": [{"assetId": "Houseplant_1", "objectType": "HousePlant", "boundingBox": {"x": 0.4, "y": 0.8, "z": 0.4}}],
    "CellPhone": [{"assetId": "Cellphone_1", "objectType": "CellPhone", "boundingBox": {"x": 0.07, "y": 0.01, "z": 0.15}}],
}


def pos(x, y, z):
    return {"x": x, "y": y, "z": z}


HOUSE = {
    "rooms": [{"id": "room|2", "roomType": "LivingRoom",
               "floorPolygon": [pos(4, 0, 0), pos(0, 0, 0), pos(0, 0, 4), pos(4, 0, 4)]}],
    "objects": [
        {"id": "2|0|0", "assetId": "TV_Stand_1", "position": pos(2, 0.2, 0.3), "rotation": pos(0, 0, 0),
         "children": [{"id": "2|0|2", "assetId": "Television_1", "position": pos(2, 0.7, 0.3), "rotation": pos(0, 0, 0)},
                      {"id": "small|2|0", "assetId": "Cellphone_1", "position": pos(2.4, 0.41, 0.3), "rotation": pos(0, 0, 0)}]},
        {"id": "2|0|1", "assetId": "Sofa_1", "position": pos(2, 0.45, 3), "rotation": pos(0, 90, 0)},
        {"id": "2|1|0", "assetId": "Houseplant_1", "position": pos(0.3, 0.4, 3.7), "rotation": pos(0, 0, 0)},
    ],
    "walls": [
        {"id": "wall|2|0.00|0.00|4.00|0.00", "roomId": "room|2", "polygon": [pos(0, 0, 0), pos(4, 0, 0), pos(0, 3, 0), pos(4, 3, 0)]},
        {"id": "wall|exterior|0.00|0.00|4.00|0.00", "roomId": "exterior", "polygon": [pos(0, 0, 0), pos(4, 3, 0)]},
    ],
    "doors": [{"id": "door|1", "room0": "room|2", "room1": "room|2", "wall0": "wall|2|0.00|0.00|4.00|0.00",
               "wall1": "wall|exterior|0.00|0.00|4.00|0.00", "holePolygon": [pos(1, 0, 0), pos(2, 2, 0)]}],
    "windows": [],
}


def convert(tmp_path, *flags):
    src, db = tmp_path / "procthor", tmp_path / "databases"
    src.mkdir()
    db.mkdir()
    with gzip.open(src / "train.jsonl.gz", "wt") as f:
        f.write(json.dumps(HOUSE) + "\n")
    (db / "asset-database.json").write_text(json.dumps(ASSETS))
    out = tmp_path / "out"
    p = subprocess.run([sys.executable, str(SCRIPT), "--procthor", str(src), "--databases", str(db), "--out", str(out), *flags],
                       capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    assert json.loads(p.stdout)["scenes"] == {"living_room": 1}
    return out / "living_room" / "train_0000.usda"


def labels(stage):
    out = {}
    for prim in stage.Traverse():
        a = prim.GetAttribute("semantic:label")
        if a and a.Get():
            out[str(prim.GetPath())] = a.Get()
    return out


def test_groups_objects_and_structure(tmp_path):
    stage = Usd.Stage.Open(str(convert(tmp_path)))
    assert UsdGeom.GetStageUpAxis(stage) == "Y" and UsdGeom.GetStageMetersPerUnit(stage) == 1.0
    got = labels(stage)
    assert got["/room"] == "living_room"
    assert got["/room/leisure_area"] == "leisure_area"
    assert got["/room/leisure_area/tv_unit"] == "tv_unit"
    assert {got["/room/leisure_area/tv_unit/tv_stand"], got["/room/leisure_area/tv_unit/tv"]} == {"tv_stand", "tv"}
    assert got["/room/leisure_area/sofa"] == "sofa"
    assert got["/room/plant"] == "plant", "a group of one is just the object"
    assert got["/room/cell_phone"] == "cell_phone", "small objects sit below the room"
    structure = sorted(v for k, v in got.items() if k.startswith("/room/structure/"))
    # The wall cut around the door: left, above and right pieces (nothing below a door).
    assert structure == ["door", "floor", "wall", "wall", "wall"]
    # Frame: Unity z becomes -z; the sofa turned 90° spans 1.0 m along x, 2.0 m along z.
    sofa = UsdGeom.Mesh(stage.GetPrimAtPath("/room/leisure_area/sofa"))
    pts = np.asarray(sofa.GetPointsAttr().Get())
    assert np.allclose(pts.min(0), [1.5, 0.0, -4.0], atol=1e-4) and np.allclose(pts.max(0), [2.5, 0.9, -2.0], atol=1e-4)


def test_optional_parts_can_be_dropped(tmp_path):
    got = labels(Usd.Stage.Open(str(convert(tmp_path, "--no-small", "--no-structure"))))
    assert "cell_phone" not in got.values() and "structure" not in got.values()


def test_the_bridge_reads_it_as_an_annotated_scene(tmp_path):
    stage = convert(tmp_path)
    out = tmp_path / "leaves.json"
    p = run_bridge("export", str(stage), "-o", str(out))
    assert p.returncode == 0, p.stderr
    doc = json.loads(out.read_text())
    assert len(doc["leaves"]) == 10
    assert doc["truth"]["label"] == "living_room"
    assert {c["label"] for c in doc["truth"]["children"]} == {"leisure_area", "plant", "cell_phone", "structure"}
