"""The engine's real outputs against the contracts in schemas/, and USD in, labeled USD out.

Runs the release binary (`cargo build --release`) on scenes generated in a temporary
folder by scripts/scenegen: a trained grammar, a hierarchy file and the bridge's leaves
files are validated with their JSON Schemas; a raw stage is parsed to a labeled stage and
read back with usd-core; the in-process engine (`scenegrammar.engine`) must agree with
the command line.
"""

from __future__ import annotations

import hashlib
import json
import os
import subprocess
import sys
from decimal import Decimal
from pathlib import Path

import jsonschema
import numpy as np
import pytest
import referencing
from conftest import REPO, needs_engine, sg
from pxr import Usd, UsdGeom, UsdSemantics

from scenegrammar.bridge import export_stage

SCHEMAS = REPO / "schemas"

pytestmark = needs_engine


def scenegen(*args) -> None:
    env = dict(os.environ, PYTHONPATH=str(REPO / "scripts"))
    p = subprocess.run([sys.executable, "-m", "scenegen", "scene", *map(str, args)], capture_output=True, text=True,
                       env=env)
    assert p.returncode == 0, p.stderr


def validator(name: str, definition: str | None = None) -> jsonschema.Draft202012Validator:
    """The schema `name` (or one of its `$defs`), its `$ref`s to the other schemas resolved."""
    schemas = {p.name: json.loads(p.read_text()) for p in SCHEMAS.glob("*.schema.json")}
    for schema in schemas.values():
        jsonschema.Draft202012Validator.check_schema(schema)
    registry = referencing.Registry().with_resources(
        (s["$id"], referencing.Resource.from_contents(s)) for s in schemas.values())
    schema = schemas[name]
    if definition:
        schema = {"$ref": f"{schema['$id']}#/$defs/{definition}"}
    return jsonschema.Draft202012Validator(schema, registry=registry)


def assert_valid(v: jsonschema.Draft202012Validator, doc: dict, what: str) -> None:
    errors = sorted(v.iter_errors(doc), key=lambda e: list(e.absolute_path))
    assert not errors, f"{what}: " + "; ".join(
        f"at {'/'.join(map(str, e.absolute_path)) or '$'}: {e.message[:200]}" for e in errors[:5])


def canonical(node: dict):
    """A tree as (label, sorted leaf ids) or (label, sorted children): equal for two trees
    with the same labels and leaf sets, whatever their order."""
    if "leaves" in node:
        return (node["label"], tuple(sorted(node["leaves"])))
    return (node["label"], tuple(sorted(canonical(c) for c in node["children"])))


def rename_leaves(node: dict, names: dict[str, str]) -> dict:
    if "leaves" in node:
        return {"label": node["label"], "leaves": [names[i] for i in node["leaves"]]}
    return {"label": node["label"], "children": [rename_leaves(c, names) for c in node["children"]]}


def all_leaf_ids(node: dict) -> list[str]:
    if "leaves" in node:
        return list(node["leaves"])
    return [i for c in node["children"] for i in all_leaf_ids(c)]


def sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


# serde_json's compact form (floats as ryu writes them), to recompute a grammar's id.
def _ryu(x: float) -> str:
    if x == 0:
        return "-0.0" if str(x).startswith("-") else "0.0"
    t = Decimal(repr(abs(x))).normalize().as_tuple()
    d, k = "".join(map(str, t.digits)), t.exponent
    n = len(d)
    kk = n + k
    if 0 <= k and kk <= 16:
        s = d + "0" * k + ".0"
    elif 0 < kk <= 16:
        s = d[:kk] + "." + d[kk:]
    elif -5 < kk <= 0:
        s = "0." + "0" * (-kk) + d
    else:
        s = f"{d[0]}{'.' + d[1:] if n > 1 else ''}e{kk - 1}"
    return ("-" if x < 0 else "") + s


def serde_compact(v) -> str:
    if v is None or isinstance(v, bool):
        return json.dumps(v)
    if isinstance(v, float):
        return _ryu(v)
    if isinstance(v, (int, str)):
        return json.dumps(v, ensure_ascii=False)
    if isinstance(v, list):
        return "[" + ",".join(serde_compact(x) for x in v) + "]"
    return "{" + ",".join(json.dumps(k, ensure_ascii=False) + ":" + serde_compact(x) for k, x in v.items()) + "}"


# --- scenes, generated once per module -------------------------------------------------


@pytest.fixture(scope="module")
def work(tmp_path_factory) -> Path:
    """Three annotated bedrooms (two clean, one over-segmented, so the grammar has part
    labels and object rules) and a raw bedroom with its annotated twin."""
    d = tmp_path_factory.mktemp("engine_outputs")
    train = d / "train"
    train.mkdir()
    scenegen("--type", "bedroom", "--seed", 3, "--small", "-o", train / "a.usda")
    scenegen("--type", "bedroom", "--seed", 4, "-o", train / "b.usda")
    scenegen("--type", "bedroom", "--seed", 5, "--variant", "overseg", "-o", train / "c.usda")
    scenegen("--type", "bedroom", "--seed", 21, "--variant", "raw", "-o", d / "raw.usda")
    return d


@pytest.fixture(scope="module")
def grammar_file(work) -> Path:
    out = work / "g.json"
    sg("train", *sorted((work / "train").glob("*.usda")), "-o", out)
    return out


@pytest.fixture(scope="module")
def parsed(work) -> dict:
    """`scenegrammar parse raw.usda -o out.usda` with the embedded bedroom grammar, and
    the same parse to a hierarchy file; the input's hash before and after."""
    raw = work / "raw.usda"
    before = sha256(raw)
    out = work / "out.usda"
    sg("parse", raw, "--scene-type", "bedroom", "-o", out)
    hjson = work / "out.json"
    sg("parse", raw, "--scene-type", "bedroom", "-o", hjson)
    return {"raw": raw, "out": out, "hierarchy": json.loads(hjson.read_text()), "before": before}


# --- the files against their schemas ---------------------------------------------------


def test_trained_grammar_matches_grammar_schema(grammar_file):
    g = json.loads(grammar_file.read_text())
    assert_valid(validator("grammar.schema.json"), g, "trained grammar")
    kinds = {label["kind"] for label in g["labels"]}
    assert kinds == {"axiom", "group", "object", "part"}, "the over-segmented scene gives part labels"
    assert any(r["p_nt"] < 1 for r in g["rules"]), "and object rules"
    assert g["provenance"]["scenes"] == ["a", "b", "c"]


def test_grammar_id_is_the_hash_of_its_content(grammar_file):
    text = grammar_file.read_text().strip()
    g = json.loads(text)
    assert serde_compact(g) == text, "the compact re-serialisation reproduces the file"
    g["id"] = ""
    assert hashlib.sha256(serde_compact(g).encode()).hexdigest()[:16] == json.loads(text)["id"]


@pytest.mark.parametrize("name", ["bedroom", "classroom", "library", "living_room", "kitchen", "office", "bathroom"])
def test_embedded_grammars_match_grammar_schema(name):
    g = json.loads((REPO / "grammars" / f"{name}.json").read_text())
    assert_valid(validator("grammar.schema.json"), g, f"grammars/{name}.json")
    assert g["axiom"] == name


def test_grammar_fixtures_against_grammar_schema():
    v = validator("grammar.schema.json")
    assert_valid(v, json.loads((REPO / "tests/fixtures/grammars/minimal_bedroom.grammar.json").read_text()),
                 "minimal grammar")
    # Defects a schema can see are refused by it too (the others need the loader).
    for name in ["grammar_probability_out_of_range", "grammar_wrong_version", "grammar_wrong_descriptor_length",
                 "grammar_unknown_option", "grammar_zero_bandwidth", "grammar_exemplar_wrong_length",
                 "grammar_cardinality_zero", "grammar_leaves_file_instead", "grammar_format_1"]:
        doc = json.loads((REPO / "tests/fixtures/bad" / f"{name}.json").read_text())
        assert not v.is_valid(doc), name


def test_parse_output_matches_hierarchy_schema(parsed, grammar_file, work):
    v = validator("hierarchy.schema.json")
    assert_valid(v, parsed["hierarchy"], "parse with the embedded grammar")
    out = work / "trained.json"
    sg("parse", work / "train" / "a.usda", "--grammar", grammar_file, "-o", out, "--timing")
    h = json.loads(out.read_text())
    assert_valid(v, h, "parse with a trained grammar, with timing")
    assert h["grammar_id"] == json.loads(grammar_file.read_text())["id"]
    assert h["stats"]["missing_true_internal"] is not None, "an annotated input is scored against its truth"


# --- confidence -----------------------------------------------------------------------


def _nodes(node: dict):
    yield node
    for c in node.get("children", []):
        yield from _nodes(c)


def _leaf_ids(node: dict) -> list[str]:
    return sorted(leaf for n in _nodes(node) for leaf in n.get("leaves", []))


def test_every_labeled_node_of_a_parse_carries_its_confidence_in_the_file_and_in_usd(parsed):
    nodes = list(_nodes(parsed["hierarchy"]["root"]))
    assert all(0 <= n["confidence"] <= 1 for n in nodes), "every node, in the hierarchy file"
    assert all(len(n["alternatives"]) <= 3 and all(a["label"] != n["label"] for a in n["alternatives"])
               for n in nodes)
    stage = Usd.Stage.Open(str(parsed["out"]))
    labeled = [p for p in stage.Traverse() if p.GetAttribute("semantic:label").HasAuthoredValue()
               and p.GetAttribute("semantic:energy").HasAuthoredValue()]
    assert len(labeled) == len(nodes), "one labeled prim per node"
    from_usd = sorted((p.GetAttribute("semantic:label").Get(), round(p.GetAttribute("semantic:confidence").Get(), 5))
                      for p in labeled)
    from_file = sorted((n["label"], round(float(np.float32(n["confidence"])), 5)) for n in nodes)
    assert from_usd == from_file
    assert labeled[0].GetAttribute("semantic:confidence").GetTypeName() == "float"


def test_min_confidence_writes_unsure_nodes_unknown_and_keeps_their_meshes(parsed, work):
    before = parsed["hierarchy"]["root"]
    bar = sorted(n["confidence"] for n in _nodes(before))[len(list(_nodes(before))) // 3]
    out = work / "unsure.json"
    sg("parse", parsed["raw"], "--scene-type", "bedroom", "--min-confidence", str(bar), "-o", out)
    h = json.loads(out.read_text())
    assert_valid(validator("hierarchy.schema.json"), h, "parse with --min-confidence")
    assert _leaf_ids(h["root"]) == _leaf_ids(before), "every mesh kept, where it was"
    unsure = [n for n in _nodes(h["root"]) if n["confidence"] < bar]
    assert unsure, f"some node below {bar}"
    assert all(n["label"] == "unknown" and n["parsed_as"] for n in unsure)
    assert all(n["label"] != "unknown" or "parsed_as" in n for n in _nodes(h["root"]))
    bad = sg("parse", parsed["raw"], "--min-confidence", "1.5", "-o", work / "x.json", check=False)
    assert bad.returncode == 2 and "not a probability" in bad.stderr


def test_train_calibrates_confidence_on_held_out_scenes_unless_told_not_to(work, grammar_file, tmp_path):
    g = json.loads(grammar_file.read_text())
    c = g["calibration"]
    assert c["objects"] > 0 and c["object_temperature"] > 0 and c["group_temperature"] > 0
    plain = tmp_path / "plain.json"
    sg("train", *sorted((work / "train").glob("*.usda")), "-o", plain, "--no-calibrate")
    p = json.loads(plain.read_text())
    assert "calibration" not in p
    assert_valid(validator("grammar.schema.json"), p, "uncalibrated grammar")
    one = sg("train", work / "train" / "a.usda", "-o", tmp_path / "one.json")
    assert "not calibrated" in one.stderr and "calibration" not in json.loads((tmp_path / "one.json").read_text())


def test_exported_leaves_match_leaves_schema(work, tmp_path):
    v = validator("leaves.schema.json")
    stages = [*sorted((work / "train").glob("*.usda")), work / "raw.usda", work / "raw_annotated.usda"]
    p = subprocess.run([sys.executable, "-m", "scenegrammar.bridge", "export", *map(str, stages), "--out-dir",
                        str(tmp_path)], capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    for s in stages:
        doc = json.loads((tmp_path / f"{s.stem}.leaves.json").read_text())
        assert_valid(v, doc, s.name)
        assert (doc.get("truth") is None) == (s.name == "raw.usda")
    for f in sorted((REPO / "tests/fixtures/leaves").glob("*.leaves.json")):
        assert_valid(v, json.loads(f.read_text()), f.name)


def json_result(*args, command: str, exit_code: int = 0) -> dict:
    """`scenegrammar --json ARGS`: exactly one JSON document on stdout, valid as the
    result of `command` (or as an error) and as a CLI result at all."""
    p = sg("--json", *args, check=False)
    assert p.returncode == exit_code, f"{args}: exit {p.returncode}\n{p.stderr}"
    doc = json.loads(p.stdout)
    assert_valid(validator("cli-result.schema.json", command), doc, f"--json {command}")
    assert_valid(validator("cli-result.schema.json"), doc, f"--json {command} as any result")
    return doc


def test_every_subcommand_prints_its_result_as_json(work, grammar_file, tmp_path):
    a = work / "train" / "a.usda"
    described = json_result("describe", a, command="describe")
    assert described["leaves"] and described["scene_id"] == "a"

    trained = json_result("train", work / "train", work / "raw.usda", "-o", tmp_path / "g.json", command="train")
    assert (trained["given"], trained["scenes"], trained["skipped"]) == (4, 3, 1), "raw.usda is not annotated"
    assert trained["grammar_id"] == json.loads((tmp_path / "g.json").read_text())["id"]

    shown = json_result("grammar", "show", grammar_file, command="grammar_show")
    assert shown == json.loads(grammar_file.read_text()), "the grammar file itself"

    json_result("energy", "--grammar", grammar_file, a, command="energy")
    parsed = json_result("parse", a, "--grammar", grammar_file, "-o", tmp_path / "a.usda", command="parse")
    assert parsed["grammar_id"] == shown["id"] and parsed["output"] == str(tmp_path / "a.usda")
    hierarchy = tmp_path / "a.json"
    sg("parse", a, "--grammar", grammar_file, "-o", hierarchy)
    labels = [o["label"] for o in iter_objects(json.loads(hierarchy.read_text())["root"])]
    assert parsed["objects"] == {label: labels.count(label) for label in labels}, "the objects the parse wrote"

    rendered = json_result("render", a, hierarchy, "-o", tmp_path / "a.png", command="render")
    assert Path(rendered["output"]).is_file()
    labeled = Usd.Stage.Open(str(tmp_path / "a.usda"))
    root = next(p for p in labeled.Traverse() if p.GetAttribute("semantic:label").Get() == parsed["scene_type"])
    (tmp_path / "fix.json").write_text(json.dumps({str(root.GetPath()): parsed["scene_type"]}))
    fixed = json_result("correct", tmp_path / "a.usda", tmp_path / "fix.json", "-o", tmp_path / "fixed.usda",
                        command="correct")
    assert (fixed["corrected"], fixed["changed"]) == (1, 0)
    reviewed = json_result("review", tmp_path / "a.usda", "-o", tmp_path / "a.html", command="review")
    assert reviewed["scenes"] == 1 and reviewed["bytes"] == (tmp_path / "a.html").stat().st_size

    evaluated = json_result("eval", work / "train", "--methods", "shape-only", command="eval")
    assert evaluated["scenes"] == 3 and evaluated["summaries"][0]["method"] == "shape-only"

    bench = json_result("bench", "--quick", "--clean", tmp_path / "none", "--overseg", tmp_path / "none",
                        command="bench")
    assert len(bench["skipped"]) == 2 and bench["descriptors"]["leaves_per_sec"] > 0

    plan = json_result("batch", work / "train", "-o", tmp_path / "batch", "--dry-run", command="batch_plan")
    assert len(plan["items"]) == 3
    summary = json_result("batch", work / "train", "-o", tmp_path / "batch", "--grammar", grammar_file,
                          command="batch_summary")
    assert (summary["done"], summary["failed"]) == (3, 0)


def test_eval_pools_scores_over_sampling_seeds(work, grammar_file):
    """`eval --sample-seeds`: every scene parsed once per seed, scenes tagged with their
    seed, scores pooled; the grammar's own seed (0) gives the run without the option."""
    args = ("eval", work / "train", "--grammar", grammar_file, "--methods", "hierarchical")
    one = json_result(*args, command="eval")["results"][0]
    two = json_result(*args, "--sample-seeds", "0,7", command="eval")["results"][0]
    assert json.loads(grammar_file.read_text())["options"]["sample_seed"] == 0
    names = [r["scene"] for r in one["per_scene"]]
    assert [r["scene"] for r in two["per_scene"]] == [f"{n}@0" for n in names] + [f"{n}@7" for n in names]
    at_0, at_7 = two["per_scene"][:len(names)], two["per_scene"][len(names):]
    assert [r["energy"] for r in at_0] == [r["energy"] for r in one["per_scene"]], "seed 0 is the grammar's own"
    assert [r["energy"] for r in at_7] != [r["energy"] for r in at_0], "another seed draws other samples"
    for label, counts in one["score"]["all"].items():
        assert two["score"]["all"][label]["truth"] == pytest.approx(2 * counts["truth"]), label


def iter_objects(node: dict):
    if "leaves" in node:
        yield node
    for c in node.get("children", []):
        yield from iter_objects(c)


@pytest.mark.parametrize("args,exit_code", [
    (["parse", "no-such.usda", "-o", "x.usda"], 2),
    (["parse", "--no-such-flag"], 2),
    (["grammar", "show", "auto"], 2),
])
def test_errors_under_json_are_json_on_stdout(args, exit_code, tmp_path):
    error = json_result(*args, command="error", exit_code=exit_code)["error"]
    assert error["exit_code"] == exit_code and error["kind"] == "bad_input"
    assert "\n" not in error["message"] and not error["message"].startswith("error:")


# --- USD in, labeled USD out -----------------------------------------------------------


def _labeled_prims(stage: Usd.Stage) -> list[Usd.Prim]:
    return [p for p in Usd.PrimRange.Stage(stage, Usd.TraverseInstanceProxies())
            if p.GetAttribute("semantic:label") and p.GetAttribute("semantic:label").HasAuthoredValue()]


def test_parse_usd_writes_a_labeled_stage_and_leaves_the_input_alone(parsed):
    import scenegrammar.bridge  # noqa: F401  (registers the node schema)

    assert sha256(parsed["raw"]) == parsed["before"], "the input stage is byte-identical afterwards"
    raw_ids = sorted(leaf["id"] for leaf in export_stage(parsed["raw"])["leaves"])
    stage = Usd.Stage.Open(str(parsed["out"]))
    labeled = _labeled_prims(stage)
    assert labeled, "the output has labeled prims"
    for prim in labeled:
        label = prim.GetAttribute("semantic:label").Get()
        applied = [s for s in prim.GetAppliedSchemas() if s.startswith("SemanticsLabelsAPI:")]
        assert len(applied) == 1, f"{prim.GetPath()}: SemanticsLabelsAPI applied once, found {applied}"
        taxonomy = applied[0].split(":", 1)[1]
        assert UsdSemantics.LabelsAPI(prim, taxonomy).GetLabelsAttr().Get() == [label], prim.GetPath()
    root = min(labeled, key=lambda p: p.GetPath().pathElementCount)
    assert root.GetAttribute("semantic:label").Get() == "bedroom"
    meshes = [p for p in Usd.PrimRange.Stage(stage, Usd.TraverseInstanceProxies()) if p.IsA(UsdGeom.Mesh)]
    sources = [p.GetAttribute("semantic:sourcePath").Get() for p in meshes]
    assert sorted(sources) == raw_ids, "every original mesh exactly once, and nothing else"
    assert all(p.GetPath().HasPrefix(root.GetPath()) for p in meshes), "every mesh is under the new hierarchy"


def test_exporting_the_labeled_stage_gives_back_the_parse(parsed):
    stage = Usd.Stage.Open(str(parsed["out"]))
    doc = export_stage(parsed["out"])
    assert doc["truth"] is not None, "the output reads as an annotated stage"
    new_to_source = {leaf["id"]: stage.GetPrimAtPath(leaf["id"]).GetAttribute("semantic:sourcePath").Get()
                     for leaf in doc["leaves"]}
    truth = rename_leaves(doc["truth"], new_to_source)
    assert canonical(truth) == canonical(parsed["hierarchy"]["root"])


def test_in_process_engine_agrees_with_the_cli(parsed, tmp_path):
    from scenegrammar import engine

    before = sha256(parsed["raw"])
    h = engine.parse_stage(parsed["raw"], tmp_path / "inproc.usda", scene_type="bedroom")
    assert sha256(parsed["raw"]) == before
    assert_valid(validator("hierarchy.schema.json"), h, "engine.parse_stage")
    cli = parsed["hierarchy"]
    assert canonical(h["root"]) == canonical(cli["root"]), "same labels over the same leaf sets"
    assert sorted(all_leaf_ids(h["root"])) == sorted(all_leaf_ids(cli["root"]))
    assert h["grammar_id"] == cli["grammar_id"]
    assert h["energy"]["total"] == pytest.approx(cli["energy"]["total"], rel=1e-9, abs=1e-9)
    assert (tmp_path / "inproc.usda").is_file()
