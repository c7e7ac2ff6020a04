"""Tests of the scene-dataset generator (scripts/scenegen, issue 4): every generated scene
follows the annotation guide; generation is deterministic to the byte; leaf counts meet
the targets; the `hard` look-alike pairs defeat a bounding-box classifier; raw twins
carry the same world-space leaves; Y-up centimetre and instanced stages hold the same
geometry; the checked-in fixtures are what the documented command writes; the realistic
variant (issue "Real scenes", item 6) keeps the convention with clutter as `unknown`,
architecture under `structure`, objects of many meshes, back-faces and jitter.
"""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from pxr import Usd, UsdGeom

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO / "scripts"))

from scenegen import datasets as D  # noqa: E402
from scenegen import lookalike, realistic, variants  # noqa: E402
from scenegen.__main__ import FIXTURES, main  # noqa: E402
from scenegen.layouts import count_leaves  # noqa: E402
from scenegen.rooms import LEAF_TARGETS, SMALL_LEAF_TARGET, generate  # noqa: E402
from scenegen.usdwrite import Y_UP_CM, Z_UP_M, write_stage  # noqa: E402
from scenegen.vocabulary import SCENE_TYPES, TREES, all_labels, parse_guide, vocabulary, walk  # noqa: E402

FIXTURE_DIR = REPO / "tests" / "fixtures" / "scenes"
VOCABULARY_DOC = REPO / "docs" / "vocabulary.md"
SHARED_GUIDE = REPO.parent / "shared" / "annotation-guide.md"
NEW_TYPES = ("living_room", "kitchen", "office", "bathroom")


# --- reading stages back ----------------------------------------------------------------

def _prims(stage: Usd.Stage):
    return Usd.PrimRange(stage.GetPseudoRoot(), Usd.TraverseInstanceProxies(Usd.PrimDefaultPredicate))


def _label(prim: Usd.Prim) -> str | None:
    a = prim.GetAttribute("semantic:label")
    return a.Get() if a and a.HasAuthoredValue() else None


def semantic_tree(path: Path) -> dict:
    """The true hierarchy of an annotated stage, by the rules of docs/formats.md."""
    stage = Usd.Stage.Open(str(path))
    nodes: dict[str, dict] = {}
    root = None
    unlabeled_leaves = []
    for prim in _prims(stage):
        label = _label(prim)
        parent = prim.GetParent()
        while parent and not parent.IsPseudoRoot() and str(parent.GetPath()) not in nodes:
            parent = parent.GetParent()
        owner = nodes.get(str(parent.GetPath())) if parent and not parent.IsPseudoRoot() else None
        if label is not None:
            node = {"label": label, "path": str(prim.GetPath()), "children": [], "meshes": 0,
                    "is_mesh": prim.IsA(UsdGeom.Mesh)}
            nodes[str(prim.GetPath())] = node
            if owner is None:
                assert root is None, f"{path}: two topmost labeled prims"
                root = node
            else:
                owner["children"].append(node)
            if prim.IsA(UsdGeom.Mesh):
                node["meshes"] += 1
        elif prim.IsA(UsdGeom.Mesh):
            if owner is None:
                unlabeled_leaves.append(str(prim.GetPath()))
            else:
                owner["meshes"] += 1
    assert root is not None, f"{path}: no labeled prim"
    assert not unlabeled_leaves, f"{path}: meshes outside any labeled node: {unlabeled_leaves[:3]}"
    return root


def is_object(node: dict) -> bool:
    return node["is_mesh"] or (not node["children"] and node["meshes"] > 0)


def check_against_guide(path: Path, scene_type: str, *, realistic_variant: bool = False) -> int:
    """Only the guide's labels, only its parent-child pairs, objects as objects and
    groups as groups, counts within the brackets. Returns the number of objects. A
    realistic stage may also have one `structure` group of architecture objects and any
    number of `unknown` objects, both directly below the root."""
    voc = vocabulary(scene_type)
    root = semantic_tree(path)
    assert root["label"] == scene_type, f"{path}: root label {root['label']!r}"
    extra_groups = {realistic.STRUCTURE: set(realistic.ARCHITECTURE)} if realistic_variant else {}
    extra_objects = set(realistic.ARCHITECTURE) | {realistic.UNKNOWN} if realistic_variant else set()
    n_objects = 0
    stack = [root]
    while stack:
        node = stack.pop()
        lab = node["label"]
        assert lab in voc.labels | set(extra_groups) | extra_objects, \
            f"{path}: label {lab!r} is not in the {scene_type} vocabulary"
        if is_object(node):
            assert lab in voc.objects | extra_objects, f"{path}: {node['path']} is an object but {lab!r} is a group label"
            assert not node["children"]
            n_objects += 1
            continue
        assert lab in voc.groups | set(extra_groups), f"{path}: {node['path']} is a group but {lab!r} is an object label"
        assert node["meshes"] == 0, f"{path}: group {node['path']} holds meshes directly"
        if lab in extra_groups:
            assert all(c["label"] in extra_groups[lab] and is_object(c) for c in node["children"]), node["path"]
            stack += node["children"]
            continue
        allowed = dict(voc.children[lab])
        if realistic_variant and lab == scene_type:
            allowed[realistic.STRUCTURE] = (1, 1)
            allowed[realistic.UNKNOWN] = (0, 10 ** 6)
        counts: dict[str, int] = {}
        for c in node["children"]:
            assert c["label"] in allowed, f"{path}: {c['label']!r} under {lab!r} is not in the guide"
            counts[c["label"]] = counts.get(c["label"], 0) + 1
        for child_label, (lo, hi) in allowed.items():
            n = counts.get(child_label, 0)
            assert lo <= n <= hi, f"{path}: {n} x {child_label} under {node['path']}, guide says [{lo}-{hi}]"
        stack += node["children"]
    return n_objects


def world_points(stage: Usd.Stage, prim: Usd.Prim) -> np.ndarray:
    """World-space points of a mesh in the canonical frame (metres, Z up)."""
    cache = UsdGeom.XformCache()
    pts = np.asarray(UsdGeom.Mesh(prim).GetPointsAttr().Get(), dtype=np.float64)
    m = np.asarray(cache.GetLocalToWorldTransform(prim))
    w = (pts @ m[:3, :3] + m[3, :3]) * UsdGeom.GetStageMetersPerUnit(stage)
    if UsdGeom.GetStageUpAxis(stage) == UsdGeom.Tokens.y:
        w = np.column_stack([w[:, 0], -w[:, 2], w[:, 1]])
    return w


def meshes(stage: Usd.Stage) -> list[Usd.Prim]:
    return [p for p in _prims(stage) if p.IsA(UsdGeom.Mesh)]


# --- fixtures ---------------------------------------------------------------------------

@pytest.fixture(scope="session")
def quick_datasets(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("datasets")
    D.build_datasets(out, seed=0, quick=True, log=lambda *_: None)
    return out


# --- the vocabulary ---------------------------------------------------------------------

def test_vocabulary_is_read_from_docs_vocabulary():
    """The generator's trees are docs/vocabulary.md's, every one a well-formed tree: a
    root group of its scene type, groups with children, objects without, counts in order,
    look-alikes that are labels of the vocabulary."""
    assert set(parse_guide(VOCABULARY_DOC.read_text(encoding="utf-8"))) == set(SCENE_TYPES)
    assert SCENE_TYPES == ("bedroom", "classroom", "library", "living_room", "kitchen", "office", "bathroom")
    everything = set(all_labels())
    for scene_type, tree in TREES.items():
        assert tree.label == scene_type and tree.is_group
        for _parent, rule in walk(tree):
            assert 0 <= rule.lo <= rule.hi, (scene_type, rule.label)
            assert rule.children is None or rule.children, f"{scene_type}: group {rule.label} has no children"
            assert set(rule.lookalikes) <= everything, (scene_type, rule.label, rule.lookalikes)


def test_vocabulary_keeps_the_shared_guides_trees():
    """docs/vocabulary.md extends the shared guide: its trees are there unchanged."""
    if not SHARED_GUIDE.is_file():
        pytest.skip("shared/annotation-guide.md not found beside the repository")
    parsed = parse_guide(SHARED_GUIDE.read_text(encoding="utf-8"))
    assert {"bedroom", "classroom", "library"} <= set(parsed)
    for scene_type, tree in parsed.items():
        assert tree == TREES[scene_type], f"vocabulary.py differs from the shared guide for {scene_type}"


# --- conformance ------------------------------------------------------------------------

@pytest.mark.parametrize("spec", D.DATASETS, ids=lambda s: s.name)
def test_every_generated_scene_follows_the_guide(quick_datasets, spec):
    manifest = json.loads((quick_datasets / spec.name / "manifest.json").read_text())
    assert len(manifest["scenes"]) == spec.quick_scenes
    for entry in manifest["scenes"]:
        n_objects = check_against_guide(quick_datasets / spec.name / entry["path"], spec.scene_type,
                                        realistic_variant=spec.variant == "realistic")
        assert n_objects == entry["objects"]
        stage = Usd.Stage.Open(str(quick_datasets / spec.name / entry["path"]))
        assert len(meshes(stage)) == entry["leaves"]
        assert UsdGeom.StageHasAuthoredMetersPerUnit(stage)
        assert stage.GetDefaultPrim().GetName() == spec.scene_type
        if spec.small:
            assert entry["leaves"] <= 10


def test_manifests_match_their_schemas(quick_datasets):
    jsonschema = pytest.importorskip("jsonschema")
    schema = json.loads((REPO / "schemas" / "manifest.schema.json").read_text())
    index_schema = json.loads((REPO / "schemas" / "datasets.schema.json").read_text())
    jsonschema.Draft202012Validator.check_schema(schema)
    index = json.loads((quick_datasets / "manifest.json").read_text())
    jsonschema.validate(index, index_schema, cls=jsonschema.Draft202012Validator)
    assert [d["name"] for d in index["datasets"]] == [s.name for s in D.DATASETS]
    for d in index["datasets"]:
        m = json.loads((quick_datasets / d["manifest"]).read_text())
        jsonschema.validate(m, schema, cls=jsonschema.Draft202012Validator)
        for e in m["scenes"]:
            assert (quick_datasets / d["name"] / e["path"]).is_file()
            assert (quick_datasets / d["name"] / e["raw"]).is_file()


def test_dataset_sizes_are_the_papers():
    sizes = {s.name: s.scenes for s in D.DATASETS}
    assert sizes == {"bedroom": 77, "classroom": 30, "library": 8, "small-bedroom": 17, "small-library": 8,
                     "bedroom-overseg": 77, "bedroom-hard": 77, "classroom-hard": 30, "library-hard": 8,
                     "bedroom-realistic": 77, "classroom-realistic": 30, "library-realistic": 24, "study-corner": 4,
                     **{f"{t}{suffix}": 30 for t in NEW_TYPES for suffix in ("", "-overseg", "-realistic")},
                     "living_room-realistic": 49}


# --- determinism ------------------------------------------------------------------------

def _all_files(d: Path) -> dict[str, bytes]:
    return {str(p.relative_to(d)): p.read_bytes() for p in sorted(d.rglob("*")) if p.is_file()}


def test_same_seed_gives_identical_bytes_across_processes(tmp_path, quick_datasets):
    """A second run in a fresh interpreter (other hash seed) writes the same bytes."""
    only = ["bedroom", "bedroom-overseg", "small-library", "classroom-hard", "bedroom-realistic", "kitchen-overseg",
            "bathroom-realistic"]
    env = dict(os.environ, PYTHONPATH=str(REPO / "scripts"), PYTHONHASHSEED="12345")
    subprocess.run([sys.executable, "-m", "scenegen", "datasets", "--out", str(tmp_path / "b"), "--quick",
                    "--only", *only], check=True, env=env, capture_output=True)
    second = _all_files(tmp_path / "b")
    first = {k: v for k, v in _all_files(quick_datasets).items() if k.split("/")[0] in only}
    assert set(first) == {k for k in second if k != "manifest.json"}
    for k, v in first.items():
        assert v == second[k], f"{k} differs between runs"


def test_other_seed_gives_other_scenes():
    a = generate("bedroom", 1)
    b = generate("bedroom", 2)
    assert [n.obj.size.tolist() for n in a.root.objects()] != [n.obj.size.tolist() for n in b.root.objects()]


# --- leaf-count targets -----------------------------------------------------------------

@pytest.mark.parametrize("scene_type", SCENE_TYPES)
def test_clean_leaf_counts_meet_targets(scene_type):
    lo, hi = LEAF_TARGETS[scene_type]
    for seed in range(6):
        n = count_leaves(generate(scene_type, seed).root)
        assert lo <= n <= hi, f"{scene_type} seed {seed}: {n} leaves"


@pytest.mark.parametrize("scene_type", ["bedroom", "library"])
def test_small_scenes_have_at_most_ten_leaves(scene_type):
    for seed in range(8):
        n = count_leaves(generate(scene_type, seed, small=True).root)
        assert SMALL_LEAF_TARGET[0] <= n <= 10


@pytest.mark.parametrize("scene_type", list(variants.OVERSEG_LEAF_TARGETS))
def test_overseg_rooms_meet_target_and_keep_the_layout(scene_type):
    lo, hi = variants.OVERSEG_LEAF_TARGETS[scene_type]
    for seed in range(6):
        scene = generate(scene_type, seed)
        clean = variants.annotated(scene, "clean", seed_tag=str(seed))
        over = variants.annotated(scene, "overseg", seed_tag=str(seed))
        n = len(variants.leaves(over))
        assert lo <= n <= hi, f"seed {seed}: {n} over-segmented leaves"
        # Same objects in the same places: the over-segmented scene covers the clean one.
        assert sorted(lv.object_path for lv in variants.leaves(clean)) == sorted(
            {lv.object_path for lv in variants.leaves(over)})


# --- the hard option --------------------------------------------------------------------

@pytest.mark.parametrize("scene_type", list(lookalike.CHECK_SCENES))
def test_hard_pairs_defeat_a_bbox_size_classifier(scene_type):
    for c in lookalike.check(scene_type, lookalike.CHECK_SCENES[scene_type], hard=True):
        assert c.n_per_label >= 60, c
        assert abs(c.one_nn - 0.5) <= 0.1, f"{c.pair}: 1-NN {c.one_nn:.2f} on bbox sizes, chance is 0.5"
        assert abs(c.centroid - 0.5) <= 0.1, f"{c.pair}: nearest centroid {c.centroid:.2f}"


def test_standard_pairs_share_designs():
    """Without `hard` the pairs still come from shared design families (the same part
    structures), only their size distributions differ."""
    bed = lookalike.bbox_features("bedroom", 20, hard=False)
    assert {"table_lamp", "desk_lamp", "nightstand", "cabinet"} <= set(bed)
    designs: dict[str, set[str]] = {}
    for seed in range(20):
        for n in generate("bedroom", seed).root.objects():
            designs.setdefault(n.label, set()).add(n.obj.design)
    assert designs["table_lamp"] & designs["desk_lamp"]
    assert designs["nightstand"] & designs["cabinet"]


# --- raw twins, units, instancing -------------------------------------------------------

@pytest.mark.parametrize("variant,instanced", [("clean", False), ("overseg", False), ("clean", True), ("realistic", False)])
def test_raw_twin_has_the_same_world_leaves(tmp_path, variant, instanced):
    scene = D.make_scene("bedroom", 5, variant)
    ann_path, raw_path = tmp_path / "scene.usda", tmp_path / "raw" / "scene.usda"
    D.write_scene_pair(scene, variant, ann_path, raw_path, instanced=instanced)
    ann, raw = Usd.Stage.Open(str(ann_path)), Usd.Stage.Open(str(raw_path))
    name_re = re.compile(r"^(mesh|group|model)_\d+$")
    twins = []
    for prim in _prims(raw):
        assert not prim.HasAttribute("semantic:label"), f"raw prim {prim.GetPath()} carries a label"
        if prim.IsPseudoRoot():
            continue
        assert name_re.match(prim.GetName()), prim.GetName()
        if prim.IsA(UsdGeom.Mesh):
            twin = prim.GetAttribute("semantic:twinPath").Get()
            twins.append(twin)
            target = ann.GetPrimAtPath(twin)
            assert target and target.IsA(UsdGeom.Mesh), f"twin {twin} missing"
            np.testing.assert_allclose(world_points(raw, prim), world_points(ann, target), atol=1e-5)
    assert sorted(twins) == sorted(str(p.GetPath()) for p in meshes(ann))
    assert len(set(twins)) == len(twins)


def test_y_up_centimetre_stage_holds_the_same_geometry(tmp_path):
    stage = D.build_stage(generate("library", 2), "overseg", instanced=True)
    write_stage(stage, tmp_path / "m.usda", Z_UP_M)
    write_stage(stage, tmp_path / "cm.usda", Y_UP_CM)
    m, cm = Usd.Stage.Open(str(tmp_path / "m.usda")), Usd.Stage.Open(str(tmp_path / "cm.usda"))
    assert UsdGeom.GetStageUpAxis(cm) == UsdGeom.Tokens.y and UsdGeom.GetStageMetersPerUnit(cm) == 0.01
    assert UsdGeom.GetStageUpAxis(m) == UsdGeom.Tokens.z and UsdGeom.GetStageMetersPerUnit(m) == 1.0
    pm, pcm = meshes(m), meshes(cm)
    assert [p.GetPath() for p in pm] == [p.GetPath() for p in pcm]
    for a, b in zip(pm, pcm):
        np.testing.assert_allclose(world_points(m, a), world_points(cm, b), atol=2e-5)
    # A bed-height object is ~0.5-1 m above the floor: in the cm file that is its y, in hundreds.
    raw_cm = np.asarray(UsdGeom.Mesh(pcm[0]).GetPointsAttr().Get())
    raw_m = np.asarray(UsdGeom.Mesh(pm[0]).GetPointsAttr().Get())
    np.testing.assert_allclose(raw_cm[:, 1], raw_m[:, 2] * 100, atol=1e-3)


def test_instanced_stage_has_instances_and_the_same_geometry(tmp_path):
    scene = generate("classroom", 1)
    write_stage(D.build_stage(scene, "clean"), tmp_path / "a.usda")
    write_stage(D.build_stage(scene, "clean", instanced=True), tmp_path / "b.usda")
    a, b = Usd.Stage.Open(str(tmp_path / "a.usda")), Usd.Stage.Open(str(tmp_path / "b.usda"))
    assert sum(1 for p in b.Traverse() if p.IsInstance()) > 10
    assert len(b.GetPrototypes()) >= 2

    def signature(st):
        return sorted((_label(p) or "", *np.round(world_points(st, p).mean(axis=0), 4)) for p in meshes(st))

    assert signature(a) == signature(b)
    check_against_guide(tmp_path / "b.usda", "classroom")


def test_group_transforms_are_real(tmp_path):
    """Groups and objects are placed by xformOps (translate + rotate), not baked points."""
    write_stage(D.build_stage(generate("bedroom", 0), "clean"), tmp_path / "s.usda")
    st = Usd.Stage.Open(str(tmp_path / "s.usda"))
    rotated = [p for p in st.Traverse() if p.IsA(UsdGeom.Xform) and _label(p)
               and abs(UsdGeom.Xformable(p).GetLocalTransformation().ExtractRotation().GetAngle()) > 1]
    assert rotated, "no rotated group"
    for p in meshes(st):
        assert UsdGeom.Mesh(p).GetDisplayColorPrimvar().HasAuthoredValue()


# --- fixtures and CLI -------------------------------------------------------------------

def test_checked_in_fixtures_are_what_the_command_writes(tmp_path):
    if not FIXTURE_DIR.is_dir():
        pytest.skip("no fixtures checked in")
    assert main(["fixtures", "--out", str(tmp_path)]) == 0
    fresh = _all_files(tmp_path)
    assert fresh == {k: v for k, v in _all_files(FIXTURE_DIR).items() if k.endswith(".usda")}, \
        "fixtures are stale: regenerate them with the command in docs/datasets.md"
    for name, scene_type, *_rest in FIXTURES:
        if not name.endswith("_raw.usda"):
            check_against_guide(FIXTURE_DIR / name, scene_type)


def test_cli_scene_and_plan(tmp_path):
    out = tmp_path / "s.usda"
    assert main(["scene", "--type", "library", "--seed", "3", "--variant", "raw", "--hard", "-o", str(out)]) == 0
    assert out.is_file() and (tmp_path / "s_annotated.usda").is_file()
    check_against_guide(tmp_path / "s_annotated.usda", "library")
    assert main(["plan", str(tmp_path / "s_annotated.usda"), "-o", str(tmp_path / "p.png")]) == 0
    from PIL import Image

    img = Image.open(tmp_path / "p.png")
    assert img.size[0] > 300 and len(img.getcolors(1 << 20) or ()) > 10
    with pytest.raises(SystemExit):
        main(["scene", "--type", "nursery", "-o", str(out)])


def test_house_holds_its_rooms_side_by_side_each_labeled_with_its_type(tmp_path):
    out = tmp_path / "floor.usda"
    assert main(["house", "--rooms", "bathroom,kitchen,bathroom", "--seed", "5", "-o", str(out)]) == 0
    stage = Usd.Stage.Open(str(out))
    house = stage.GetDefaultPrim()
    assert house.GetAttribute("semantic:label").Get() == "house"
    rooms = house.GetChildren()
    assert [r.GetAttribute("semantic:label").Get() for r in rooms] == ["bathroom", "kitchen", "bathroom"]
    assert [r.GetName() for r in rooms] == ["bathroom_0", "kitchen_1", "bathroom_2"]
    boxes = [UsdGeom.Imageable(r).ComputeWorldBound(Usd.TimeCode.Default(), "default").ComputeAlignedRange()
             for r in rooms]
    for i, a in enumerate(boxes):
        for b in boxes[i + 1:]:
            apart = any(a.GetMin()[k] >= b.GetMax()[k] or b.GetMin()[k] >= a.GetMax()[k] for k in (0, 1))
            assert apart, "rooms do not overlap on the ground"
    # Each room is the room the scene command writes (seed 5 + i), moved.
    one = tmp_path / "kitchen.usda"
    assert main(["scene", "--type", "kitchen", "--seed", "6", "--variant", "realistic", "-o", str(one)]) == 0
    meshes = lambda p: sum(1 for d in Usd.PrimRange(p) if d.IsA(UsdGeom.Mesh))  # noqa: E731
    assert meshes(rooms[1]) == meshes(Usd.Stage.Open(str(one)).GetDefaultPrim())
    with pytest.raises(SystemExit):
        main(["house", "--rooms", "bedroom,nursery", "-o", str(out)])


def test_fixtures_pass_usd_validation():
    UsdValidation = pytest.importorskip("pxr.UsdValidation")
    ctx = UsdValidation.ValidationContext(UsdValidation.ValidationRegistry().GetOrLoadAllValidators())
    for f in sorted(FIXTURE_DIR.glob("*.usda")):
        errors = ctx.Validate(Usd.Stage.Open(str(f)))
        assert not errors, f"{f.name}: {[e.GetMessage() for e in errors][:3]}"


def test_wrapper_script_builds_a_dataset(tmp_path):
    out = tmp_path / "ds"
    r = subprocess.run([str(REPO / "scripts" / "generate-datasets"), "--out", str(out), "--quick", "--only", "small-bedroom"],
                       check=True, capture_output=True, text=True)
    assert "small-bedroom: 3 scenes" in r.stdout
    assert (out / "small-bedroom" / "manifest.json").is_file()
    assert sorted(p.name for p in (out / "small-bedroom" / "raw").iterdir()) == [f"scene_00{i}.usda" for i in range(3)]


# --- the realistic variant --------------------------------------------------------------

REALISTIC_SPECS = [s for s in D.DATASETS if s.variant == "realistic"]
MESH_NAME = re.compile(r"^(Mesh_\d{3}|polySurface\d+|pCube\d+|(Box|Cylinder|Cone|GeoSphere)\d{3}"
                       r"|(Cube|Cylinder|Cone|Sphere)_\d{3}|[a-z0-9_]+_\d{3})$")


def _realistic_stages(quick_datasets):
    for spec in REALISTIC_SPECS:
        manifest = json.loads((quick_datasets / spec.name / "manifest.json").read_text())
        assert manifest["variant"] == "realistic"
        for e in manifest["scenes"]:
            yield spec, quick_datasets / spec.name / e["path"], Usd.Stage.Open(str(quick_datasets / spec.name / e["path"]))


def _object_of(prim: Usd.Prim) -> list[Usd.Prim]:
    """The labeled object prims (kind component) among a mesh's ancestors."""
    out, p = [], prim.GetParent()
    while p and not p.IsPseudoRoot():
        if _label(p) is not None and Usd.ModelAPI(p).GetKind() == "component":
            out.append(p)
        p = p.GetParent()
    return out


def test_realistic_stages_keep_the_annotation_convention(quick_datasets):
    kinds = set(realistic.CLUTTER_KINDS)
    for spec, path, st in _realistic_stages(quick_datasets):
        voc = vocabulary(spec.scene_type)
        root = st.GetDefaultPrim()
        n_unknown = n_arch = 0
        for prim in _prims(st):
            if prim.IsPseudoRoot():
                continue
            label = _label(prim)
            if prim.IsA(UsdGeom.Mesh):
                assert label is None, f"{path}: labeled mesh {prim.GetPath()}"
                objs = _object_of(prim)
                assert len(objs) == 1, f"{path}: mesh {prim.GetPath()} under {len(objs)} labeled objects"
                assert MESH_NAME.match(prim.GetName()), f"{path}: mesh name {prim.GetName()}"
                assert prim.GetAttribute("scenegen:material").Get()
                assert UsdGeom.Mesh(prim).GetDisplayColorPrimvar().HasAuthoredValue()
                continue
            if label is None or Usd.ModelAPI(prim).GetKind() != "component":
                continue
            parent = prim.GetParent()
            assert label in voc.objects | set(realistic.ARCHITECTURE) | {realistic.UNKNOWN}, f"{path}: {label!r}"
            if label == realistic.UNKNOWN:
                n_unknown += 1
                assert parent == root, f"{path}: unknown {prim.GetPath()} is not a child of the root"
                assert prim.GetAttribute("scenegen:kind").Get() in kinds
                assert not prim.HasAttribute("scenegen:scale")
            elif label in realistic.ARCHITECTURE:
                n_arch += 1
                assert _label(parent) == realistic.STRUCTURE and parent.GetParent() == root, f"{path}: {prim.GetPath()}"
            else:
                assert label != "pillow", "pillows are merged into the bedding (blanket)"
                s = prim.GetAttribute("scenegen:scale").Get()
                assert 0.85 <= s <= 1.25, f"{path}: {prim.GetPath()} scale {s}"
        assert 3 <= n_unknown <= 12, f"{path}: {n_unknown} clutter objects"
        assert n_arch >= 8, f"{path}: {n_arch} architecture objects"
        check_against_guide(path, spec.scene_type, realistic_variant=True)


def test_realistic_meshes_per_object(quick_datasets):
    per_object: dict[str, list[int]] = {}
    for spec, path, st in _realistic_stages(quick_datasets):
        counts: dict[str, tuple[str, int]] = {}
        for prim in meshes(st):
            obj = _object_of(prim)[0]
            lab, n = counts.get(str(obj.GetPath()), (_label(obj), 0))
            counts[str(obj.GetPath())] = (lab, n + 1)
        for lab, n in counts.values():
            per_object.setdefault(lab, []).append(n)
        beds = [p for p in _prims(st) if _label(p) == "bed"]
        for bed in beds:  # frame, mattress and one bedding mesh
            kids = sorted(_label(c) for c in bed.GetChildren())
            assert kids == ["bed_frame", "blanket", "mattress"], kids
            assert counts[str(next(c for c in bed.GetChildren() if _label(c) == "blanket").GetPath())][1] == 1
        total = len(meshes(st))
        lo, hi = spec.leaf_target
        assert lo <= total <= hi, f"{path}: {total} meshes"
        if spec.layout == "study_corner":
            n_vocab = sum(1 for lab, _n in counts.values() if lab not in realistic.ARCHITECTURE + (realistic.UNKNOWN,))
            assert 12 <= n_vocab <= 20, n_vocab
            keys = [n for lab, n in counts.values() if lab == "keyboard"]
            assert len(keys) == 1 and 150 <= keys[0] - 1 <= 200, keys
            books = sum(1 for p in meshes(st) if p.GetAttribute("scenegen:material").Get().startswith("book_cover")
                        and _label(_object_of(p)[0]) == "bookshelf")
            assert 170 <= books <= 250, books
    assert all(40 <= n - 1 <= 110 or n > 150 for n in per_object["keyboard"]), per_object["keyboard"]
    assert all(n >= 11 for n in per_object["bookshelf"]), "every bookshelf holds at least 10 books"
    vocab = [n for lab, ns in per_object.items() if lab not in realistic.ARCHITECTURE + (realistic.UNKNOWN,) for n in ns]
    assert sum(1 <= n <= 4 for n in vocab) / len(vocab) > 0.7, "most objects are 1-4 meshes (one per material)"
    assert all(1 <= n <= 3 for n in per_object[realistic.UNKNOWN]), "clutter is 1-3 meshes"
    assert max(max(ns) for ns in per_object.values()) >= 40


def _has_back_faces(prim: Usd.Prim) -> bool:
    m = UsdGeom.Mesh(prim)
    tris = np.asarray(m.GetFaceVertexIndicesAttr().Get()).reshape(-1, 3)
    if len(tris) % 2:
        return False
    a, b = tris[: len(tris) // 2], tris[len(tris) // 2:]
    pts = np.asarray(m.GetPointsAttr().Get())
    return bool(np.allclose(pts[a[:, ::-1]], pts[b]))


def test_realistic_back_faces_and_floating_objects(quick_datasets):
    n = dup = 0
    for _spec, _path, st in _realistic_stages(quick_datasets):
        for prim in meshes(st):
            n += 1
            dup += _has_back_faces(prim)
    assert 0.08 <= dup / n <= 0.25, f"{dup} of {n} meshes have duplicated back-faces"
    floor_labels = {"bed_frame", "closet", "dresser", "cabinet", "trunk", "plant", "floor_lamp", "sofa", "armchair",
                    "coffee_table", "tv_stand", "desk", "desk_chair", "nightstand"}
    offsets = []

    def walk(p, z):
        z += p.translate[2] if p.translate else 0.0
        if p.kind == "component":
            if p.label in floor_labels:
                offsets.append(z)
            return
        for c in p.children:
            walk(c, z)

    for seed in range(6):
        walk(D.build_stage(D.make_scene("bedroom", seed, "realistic"), "realistic").root, 0.0)
    off = np.abs(np.asarray(offsets))
    moved = off > 1e-6
    assert 0.08 <= moved.mean() <= 0.35, f"{moved.sum()} of {len(off)} floor objects offset"
    assert np.all((off[moved] >= 0.005 - 1e-6) & (off[moved] <= 0.025 + 1e-6))


def test_realistic_is_deterministic_and_the_cli_writes_it(tmp_path):
    from scenegen.usdwrite import stage_text

    a = stage_text(D.build_stage(D.make_scene("bedroom", 7, "realistic"), "realistic"))
    b = stage_text(D.build_stage(D.make_scene("bedroom", 7, "realistic"), "realistic"))
    assert a == b
    assert main(["scene", "--type", "bedroom", "--seed", "7", "--variant", "realistic", "-o", str(tmp_path / "r.usda")]) == 0
    assert (tmp_path / "r.usda").read_text() == a
    assert main(["scene", "--type", "bedroom", "--seed", "7", "--variant", "raw", "--raw-of", "realistic",
                 "-o", str(tmp_path / "raw.usda")]) == 0
    assert (tmp_path / "raw_annotated.usda").read_text() == a
    assert main(["scene", "--type", "bedroom", "--seed", "7", "--variant", "realistic", "--instanced",
                 "-o", str(tmp_path / "x.usda")]) == 1


def test_clutter_is_outside_the_vocabulary():
    for t in SCENE_TYPES:
        kinds = realistic.clutter_kinds(t)
        assert not set(kinds) & vocabulary(t).labels
        assert ("photo_frame" in kinds) == ("picture" not in vocabulary(t).objects)
        assert ("clock" in kinds) == ("clock" not in vocabulary(t).objects)
        assert ("wall_mirror" in kinds) == ("mirror" not in vocabulary(t).objects)
        for kind, rooms in realistic.CLUTTER_ROOMS.items():
            assert (kind in kinds) == (t in rooms), (t, kind)


def _world_objects(scene) -> list[tuple[str, np.ndarray, object]]:
    """(label, world bounds, model) of every object of a generated scene."""
    return [(p.node.label, p.aabb, p.node.obj) for p in realistic.placements(scene)]


@pytest.mark.parametrize("jitter", [False, True])
def test_fitted_units_stand_where_they_belong(jitter):
    """Sinks stand in the tops of counters and vanities, hoods hang over stoves, wall
    cabinets over counters, shower curtains along bathtubs; with author scale jitter a
    kitchen's fitted units share one factor."""
    for seed in range(3):
        for scene_type in ("kitchen", "bathroom"):
            objs = _world_objects(generate(scene_type, seed, jitter=jitter))

            def below(b, labels):
                """Objects of `labels` under the middle of box b, starting lower than b."""
                cx, cy = (b[0][0] + b[1][0]) / 2, (b[0][1] + b[1][1]) / 2
                return [o for lab, o, _m in objs if lab in labels and o[0][0] <= cx <= o[1][0]
                        and o[0][1] <= cy <= o[1][1] and o[0][2] < b[0][2]]

            for lab, b, m in objs:
                if lab == "sink":
                    origin_z = b[0][2] - m.bounds[0][2]
                    assert any(abs(o[1][2] - origin_z) < 1e-3 for o in below(b, {"counter_top", "vanity"})), (scene_type, seed)
                elif lab in ("range_hood", "wall_cabinet"):
                    assert below(b, {"stove"} if lab == "range_hood" else {"counter_top"}), (scene_type, seed, lab)
                elif lab == "shower_curtain":
                    assert below(b, {"bathtub"}), (scene_type, seed)
            if jitter and scene_type == "kitchen":
                scales = {m.scale for lab, _b, m in objs if lab in ("counter_top", "stove", "dishwasher", "sink", "wall_cabinet")}
                assert len(scales) == 1 and 0.85 <= scales.pop() <= 1.25


def test_realistic_stage_exports_through_the_bridge(tmp_path, quick_datasets):
    spec = next(s for s in REALISTIC_SPECS if s.name == "bedroom-realistic")
    stage = quick_datasets / spec.name / "scene_000.usda"
    env = dict(os.environ, PYTHONPATH=str(REPO / "usd_plugin" / "python"))
    r = subprocess.run([sys.executable, "-m", "scenegrammar.bridge", "export", str(stage), "-o", str(tmp_path / "a.json"),
                        "--strict"], capture_output=True, text=True, env=env)
    assert r.returncode == 0, r.stderr
    doc = json.loads((tmp_path / "a.json").read_text())
    truth = doc["truth"]
    assert truth["label"] == "bedroom"
    kids = [c["label"] for c in truth["children"]]
    assert kids.count("structure") == 1 and kids.count("unknown") >= 3
    structure = next(c for c in truth["children"] if c["label"] == "structure")
    assert {c["label"] for c in structure["children"]} <= set(realistic.ARCHITECTURE)
    assert {"floor", "wall", "ceiling", "door", "window"} <= {c["label"] for c in structure["children"]}

    def leaf_ids(node):
        if "leaves" in node:
            return list(node["leaves"])
        return [x for c in node["children"] for x in leaf_ids(c)]

    assert sorted(leaf_ids(truth)) == sorted(lf["id"] for lf in doc["leaves"])
    assert len(doc["leaves"]) == len(meshes(Usd.Stage.Open(str(stage))))
