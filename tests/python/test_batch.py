"""`scenegrammar batch` end to end (issue 8): 40 generated stages with 4 broken ones,
kill -9 halfway and resume, the Dask runner's outputs against the local runner's byte for
byte, and the Open Job Description template validated and run with openjd-cli.

Runs the release binary (`cargo build --release`) and, for Dask, the compiled extension
built from the same sources (`scripts/build-python-extension`).
"""

from __future__ import annotations

import hashlib
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import jsonschema
import pytest
from conftest import PY_SRC, REPO
from pxr import Usd, UsdGeom

BIN = REPO / "target" / "release" / "scenegrammar"
TEMPLATE = REPO / "jobs" / "openjd" / "scenegrammar-batch.yaml"
GOOD = 36

pytestmark = pytest.mark.skipif(
    not BIN.is_file(), reason=f"{BIN.relative_to(REPO)} is missing: run `cargo build --release` first"
)


def env() -> dict[str, str]:
    return dict(os.environ, SCENEGRAMMAR_PYTHON=sys.executable,
                PYTHONPATH=os.pathsep.join([str(PY_SRC), os.environ.get("PYTHONPATH", "")]))


def batch(*args, check_rc: int | None = 0) -> subprocess.CompletedProcess:
    p = subprocess.run([str(BIN), "batch", *map(str, args)], capture_output=True, text=True, env=env())
    if check_rc is not None:
        assert p.returncode == check_rc, f"batch {args}: exit {p.returncode}\n{p.stderr}"
    return p


def records(out: Path) -> list[dict]:
    lines = []
    for f in sorted(out.glob("batch-report*.jsonl")):
        lines += [json.loads(line) for line in f.read_text().splitlines() if line.strip()]
    return lines


def sha256(p: Path) -> str:
    return hashlib.sha256(p.read_bytes()).hexdigest()


# --- the inputs: 36 generated bedrooms and 4 broken files --------------------------------

GENERATE = """
import sys
from pathlib import Path
sys.path.insert(0, sys.argv[1])
from scenegen import datasets as D
from scenegen.rooms import generate
out, twins, n = Path(sys.argv[2]), Path(sys.argv[3]), int(sys.argv[4])
for i in range(n):
    sub = out / ("a" if i % 2 else "b")
    sub.mkdir(parents=True, exist_ok=True)
    D.write_scene_pair(generate("bedroom", 100 + i, small=True), "clean", twins / f"room_{i:02d}.usda",
                       sub / f"room_{i:02d}.usda")
"""


def write_broken(d: Path, good_example: Path) -> dict[str, str]:
    """The four broken files, each with a word its error message must contain."""
    (d / "not_usd.usda").write_text("this is not a USD file\n")
    usdc = d / "truncated.usdc"
    stage = Usd.Stage.Open(str(good_example))
    stage.GetRootLayer().Export(str(usdc))
    data = usdc.read_bytes()
    usdc.write_bytes(data[: len(data) // 2])
    s = Usd.Stage.CreateNew(str(d / "no_meshes.usda"))
    s.SetDefaultPrim(UsdGeom.Xform.Define(s, "/room").GetPrim())
    s.GetRootLayer().Save()
    s = Usd.Stage.CreateNew(str(d / "nan_points.usda"))
    s.SetDefaultPrim(UsdGeom.Xform.Define(s, "/room").GetPrim())
    m = UsdGeom.Mesh.Define(s, "/room/m")
    m.CreatePointsAttr([(0, 0, 0), (1, 0, 0), (float("nan"), 1, 0)])
    m.CreateFaceVertexCountsAttr([3])
    m.CreateFaceVertexIndicesAttr([0, 1, 2])
    s.GetRootLayer().Save()
    return {"not_usd.usda": "usd", "truncated.usdc": "usd", "no_meshes.usda": "mesh", "nan_points.usda": "nan"}


@pytest.fixture(scope="module")
def scenes(tmp_path_factory) -> dict:
    root = tmp_path_factory.mktemp("batch")
    inp, twins = root / "scenes", root / "twins"
    p = subprocess.run([sys.executable, "-c", GENERATE, str(REPO / "scripts"), str(inp), str(twins), str(GOOD)],
                       capture_output=True, text=True, env=env())
    assert p.returncode == 0, p.stderr
    broken = write_broken(inp / "b", inp / "b" / "room_00.usda")
    return {"root": root, "in": inp, "broken": broken, "hashes": tree_hashes(inp)}


def tree_hashes(d: Path) -> dict[str, str]:
    return {str(p.relative_to(d)): sha256(p) for p in sorted(d.rglob("*")) if p.is_file()}


@pytest.fixture(scope="module")
def local_run(scenes) -> dict:
    out = scenes["root"] / "out_local"
    p = batch(scenes["in"], "--out", out, "--jobs", 2, "--grammar", "bedroom", check_rc=1)
    return {"out": out, "proc": p, "records": records(out)}


def test_batch_converts_the_good_files_and_reports_the_broken_ones(scenes, local_run):
    files = [r for r in local_run["records"] if r["record"] == "file"]
    done = [r for r in files if r["status"] == "done"]
    failed = {Path(r["input"]).name: r for r in files if r["status"] == "failed"}
    assert len(done) == GOOD and len(failed) == 4, local_run["proc"].stderr
    for name, word in scenes["broken"].items():
        msg = failed[name]["error"]
        assert name in msg and word in msg.lower(), f"{name}: unclear message {msg!r}"
        assert not Path(failed[name]["output"]).exists(), "a failed file leaves no output"
    for r in done:
        out = Path(r["output"])
        rel = Path(r["input"]).relative_to(scenes["in"])
        assert out == local_run["out"] / rel, "outputs mirror the inputs' relative paths"
        assert r["scene_type"] == "bedroom" and r["leaves"] > 0 and r["labels"] and r["peak_memory_bytes"] > 0
        assert sha256(out) == r["output_sha256"]
    summary = [r for r in local_run["records"] if r["record"] == "summary"][-1]
    assert (summary["done"], summary["failed"], summary["total"]) == (GOOD, 4, GOOD + 4)
    assert "36 done, 0 skipped, 4 failed" in local_run["proc"].stderr


def test_report_records_match_the_schema(local_run):
    schema = json.loads((REPO / "schemas" / "batch-report.schema.json").read_text())
    jsonschema.Draft202012Validator.check_schema(schema)
    v = jsonschema.Draft202012Validator(schema)
    for r in local_run["records"]:
        errors = list(v.iter_errors(r))
        assert not errors, f"{r.get('input')}: {errors[0].message}"


def test_outputs_are_valid_labeled_stages(local_run):
    done = [r for r in local_run["records"] if r.get("status") == "done"]
    for r in done[:6]:
        stage = Usd.Stage.Open(r["output"])
        labels = {p.GetAttribute("semantic:label").Get() for p in stage.Traverse() if p.HasAttribute("semantic:label")}
        assert "bedroom" in labels and set(r["labels"]) <= labels


def test_rerun_skips_everything_done_and_retries_the_failures(scenes, local_run):
    before = {p: p.stat().st_mtime_ns for p in local_run["out"].rglob("*.usda")}
    p = batch(scenes["in"], "--out", local_run["out"], "--jobs", 2, "--grammar", "bedroom", check_rc=1)
    assert f"{GOOD} skipped, 4 failed" in p.stderr
    assert {q: q.stat().st_mtime_ns for q in local_run["out"].rglob("*.usda")} == before, "nothing rewritten"


def test_a_file_that_keeps_failing_is_quarantined_and_no_longer_tried(tmp_path):
    """A permanently broken file must not cost every farm retry its whole timeout."""
    (tmp_path / "in").mkdir()
    broken = tmp_path / "in" / "broken.usda"
    broken.write_text("#usda 1.0\ndef Xform \"World\" {\n")  # cut short
    out = tmp_path / "out"
    for attempt in (1, 2):
        p = batch(tmp_path / "in", "--out", out, "--grammar", "bedroom", "--max-attempts", 2, check_rc=1)
        assert "1 failed, 0 quarantined" in p.stderr, p.stderr
    assert [r["status"] for r in records(out) if r["record"] == "file"] == ["failed", "failed"]
    p = batch(tmp_path / "in", "--out", out, "--grammar", "bedroom", "--max-attempts", 2, check_rc=1)
    assert f"quarantined {broken}: failed 2 times in a row" in p.stderr, p.stderr
    assert "0 failed, 1 quarantined" in p.stderr
    summary = records(out)[-1]
    jsonschema.Draft202012Validator(json.loads((REPO / "schemas" / "batch-report.schema.json").read_text())).validate(summary)
    assert summary["quarantined"] == 1 and len([r for r in records(out) if r["record"] == "file"]) == 2, "not tried"
    dry = batch(tmp_path / "in", "--out", out, "--grammar", "bedroom", "--max-attempts", 2, "--dry-run")
    assert f"leave   {broken}: quarantined" in dry.stdout
    # Raising the limit, or fixing the file, tries it again.
    batch(tmp_path / "in", "--out", out, "--grammar", "bedroom", "--max-attempts", 3, check_rc=1)
    assert len([r for r in records(out) if r["record"] == "file"]) == 3


def test_dry_run_lists_the_plan_and_converts_nothing(scenes, tmp_path):
    p = batch(scenes["in"], "--out", tmp_path / "o", "--dry-run", "--include", "a/*", "--max-size", "1K")
    assert "over a limit" in p.stdout and not (tmp_path / "o").exists()
    plan = json.loads(batch(scenes["in"], "--out", tmp_path / "o", "--dry-run", "--json", "--exclude", "b/**").stdout)
    assert plan["format"] == "scenegrammar.batch-plan/1"
    assert len(plan["items"]) == GOOD // 2 and all(i["action"] == "convert" for i in plan["items"])


def test_min_confidence_writes_unsure_nodes_unknown_and_is_part_of_the_job(scenes, tmp_path):
    room = scenes["in"] / "a" / "room_01.usda"
    out = tmp_path / "o"
    batch(room, "--out", out, "--grammar", "bedroom", "--min-confidence", "0.999")
    stage = Usd.Stage.Open(str(out / "room_01.usda"))
    unsure = [p for p in stage.Traverse() if p.GetAttribute("semantic:label").Get() == "unknown"]
    assert unsure and all(p.GetAttribute("semantic:parsedAs").Get() for p in unsure)
    again = batch(room, "--out", out, "--grammar", "bedroom", "--min-confidence", "0.5")
    assert "1 to convert" in again.stderr, "another P is another job"
    p = batch(room, "--out", tmp_path / "d", "--dask", "local", "--strict", check_rc=2)
    assert "--strict" in p.stderr


def test_a_file_over_the_time_limit_is_killed_with_its_bridge_and_the_next_gets_a_new_worker(scenes, tmp_path):
    """A worker's long-lived bridge that never answers (an interpreter that sleeps) holds
    each file past --timeout: the worker is killed with its whole process group, the
    bridge included, and the next file is tried on a new worker."""
    marker = f"sg-hang-{os.getpid()}-{tmp_path.name}"
    python = tmp_path / "python"
    python.write_text(f'#!/bin/sh\ncase "$*" in *" serve"*) exec {sys.executable} -c "import time; time.sleep(600)" {marker};; esac\n'
                      f'exec {sys.executable} "$@"\n')
    python.chmod(0o755)
    rooms = [scenes["in"] / "a" / "room_01.usda", scenes["in"] / "b" / "room_00.usda"]
    out = tmp_path / "out"
    started = time.perf_counter()
    p = subprocess.run([str(BIN), "--python", str(python), "batch", *map(str, rooms), "--out", str(out),
                        "--timeout", "1", "--jobs", "1"], capture_output=True, text=True, env=env(), timeout=120)
    assert p.returncode == 1, p.stderr
    assert time.perf_counter() - started < 60
    failed = [r for r in records(out) if r["record"] == "file"]
    assert len(failed) == 2 and all("timed out after 1 s" in r["error"] for r in failed), failed
    assert not list(out.glob("room_*.usda"))
    time.sleep(0.5)
    left = subprocess.run(["pgrep", "-f", marker], capture_output=True, text=True)
    assert left.stdout == "", f"bridges left running: {left.stdout}"


def test_size_limit_fails_a_file_without_opening_it(scenes, tmp_path):
    p = batch(scenes["in"] / "b" / "room_00.usda", "--out", tmp_path, "--max-size", "100", check_rc=1)
    r = records(tmp_path)[0]
    assert r["status"] == "failed" and "size limit" in r["error"] and "room_00.usda" in r["error"], p.stderr


def test_kill_9_halfway_then_resume_finishes_without_redoing_work(scenes):
    out = scenes["root"] / "out_killed"
    args = [str(BIN), "batch", str(scenes["in"] / "a"), "--out", str(out), "--jobs", "2", "--grammar", "bedroom"]
    proc = subprocess.Popen(args, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env())
    deadline = time.monotonic() + 90
    while time.monotonic() < deadline:
        done = [r for r in records(out) if r.get("status") == "done"] if out.exists() else []
        if len(done) >= 6:
            break
        time.sleep(0.05)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    first = [r for r in records(out) if r.get("status") == "done"]
    assert 6 <= len(first) < GOOD // 2, "killed halfway"
    p = batch(scenes["in"] / "a", "--out", out, "--jobs", 2, "--grammar", "bedroom")
    assert f"{len(first)} skipped" in p.stderr
    done = [r for r in records(out) if r.get("status") == "done"]
    by_input: dict[str, int] = {}
    for r in done:
        by_input[r["input"]] = by_input.get(r["input"], 0) + 1
    assert len(by_input) == GOOD // 2 and set(by_input.values()) == {1}, "every file converted exactly once"
    for r in done:
        assert sha256(Path(r["output"])) == r["output_sha256"]
        assert Usd.Stage.Open(r["output"]) is not None
    assert not [q for q in out.rglob(".*")], "no temporary files left behind"


# --- Dask -----------------------------------------------------------------------------


def test_dask_local_cluster_outputs_are_byte_identical_to_the_local_runner(scenes, local_run):
    pytest.importorskip("distributed", reason="dask[distributed] is not installed (usd_plugin/requirements.txt)")
    pytest.importorskip("scenegrammar._engine", reason="the extension is not built (scripts/build-python-extension)")
    out = scenes["root"] / "out_dask"
    p = batch(scenes["in"], "--out", out, "--grammar", "bedroom", "--include", "room_0?.usda", "--include", "*.usdc",
              "--include", "not_usd.usda", "--dask", "local", "--jobs", 2, check_rc=1)
    rs = [r for r in records(out) if r["record"] == "file"]
    done = [r for r in rs if r["status"] == "done"]
    assert len(done) >= 6 and all(r["runner"] == "dask" for r in rs), p.stderr
    assert {Path(r["input"]).name for r in rs if r["status"] == "failed"} == {"truncated.usdc", "not_usd.usda"}
    local = {r["input"]: r for r in local_run["records"] if r.get("status") == "done"}
    for r in done:
        twin = local[r["input"]]
        assert Path(r["output"]).read_bytes() == Path(twin["output"]).read_bytes(), r["input"]
    # One pipeline behind both runners: a bad file fails with the same message.
    local_errors = {r["input"]: r["error"] for r in local_run["records"] if r.get("status") == "failed"}
    for r in rs:
        if r["status"] == "failed":
            assert r["error"] == local_errors[r["input"]], r["input"]
    again = batch(scenes["in"], "--out", out, "--grammar", "bedroom", "--include", "room_0?.usda", "--dask", "local")
    assert f"{len(done)} skipped" in again.stderr, "the Dask runner resumes from the same plan"


def test_dask_runs_the_local_runners_options_with_the_same_outputs_and_messages(scenes, tmp_path):
    """One pipeline: --self-contained, --min-confidence and the per-file limits mean the
    same in both runners."""
    pytest.importorskip("distributed", reason="dask[distributed] is not installed (usd_plugin/requirements.txt)")
    pytest.importorskip("scenegrammar._engine", reason="the extension is not built (scripts/build-python-extension)")
    opts = ["--grammar", "bedroom", "--include", "room_0?.usda", "--self-contained", "--min-confidence", "0.9"]
    batch(scenes["in"], "--out", tmp_path / "local", *opts, "--jobs", 2)
    batch(scenes["in"], "--out", tmp_path / "dask", *opts, "--dask", "local", "--jobs", 2)
    local = {Path(r["input"]).name: r for r in records(tmp_path / "local") if r["record"] == "file"}
    dask = {Path(r["input"]).name: r for r in records(tmp_path / "dask") if r["record"] == "file"}
    assert set(dask) == set(local) and len(dask) >= 3
    for name, r in dask.items():
        assert r["status"] == "done" and r["output_depends_on"] == [], r
        assert Path(r["output"]).read_bytes() == Path(local[name]["output"]).read_bytes(), name
    # Over a limit: the same refusal from either runner.
    few = ["--grammar", "bedroom", "--include", "room_00.usda", "--max-meshes", "3"]
    batch(scenes["in"], "--out", tmp_path / "local_few", *few, check_rc=1)
    batch(scenes["in"], "--out", tmp_path / "dask_few", *few, "--dask", "local", "--jobs", 1, check_rc=1)
    (lr,) = [r for r in records(tmp_path / "local_few") if r["record"] == "file"]
    (dr,) = [r for r in records(tmp_path / "dask_few") if r["record"] == "file"]
    assert "--max-meshes" in lr["error"] and dr["error"] == lr["error"], (lr["error"], dr["error"])


def test_a_dask_task_over_the_time_limit_fails_and_leaves_no_output(scenes, tmp_path):
    pytest.importorskip("distributed", reason="dask[distributed] is not installed (usd_plugin/requirements.txt)")
    pytest.importorskip("scenegrammar._engine", reason="the extension is not built (scripts/build-python-extension)")
    out = tmp_path / "late"
    batch(scenes["in"], "--out", out, "--grammar", "bedroom", "--include", "room_00.usda", "--dask", "local",
          "--jobs", 1, "--timeout", "0.001", check_rc=1)
    (r,) = [r for r in records(out) if r["record"] == "file"]
    assert r["status"] == "failed" and "over the per-file limit" in r["error"] and r["runner"] == "dask", r
    assert not Path(r["output"]).exists(), "a failed file leaves no output"


# --- Open Job Description ---------------------------------------------------------------


def test_openjd_template_validates():
    yaml = pytest.importorskip("yaml")
    model = pytest.importorskip("openjd.model", reason="openjd-model is not installed")
    template = model.decode_job_template(template=yaml.safe_load(TEMPLATE.read_text()),
                                         supported_extensions=["TASK_CHUNKING"])
    job = model.create_job(job_template=template, job_parameter_values={
        "ManifestPath": model.ParameterValue(type=model.ParameterValueType.PATH, value="/data/m.txt"),
        "OutDir": model.ParameterValue(type=model.ParameterValueType.PATH, value="/data/out"),
        "FileCount": model.ParameterValue(type=model.ParameterValueType.INT, value="100"),
    })
    assert job.steps[0].name == "Convert"


def test_openjd_template_runs_locally_on_a_small_manifest(scenes, tmp_path):
    openjd = Path(sys.executable).with_name("openjd")
    if not openjd.is_file():
        pytest.skip("openjd-cli is not installed (usd_plugin/requirements.txt)")
    names = ["a/room_01.usda", "a/room_03.usda", "b/room_00.usda", "b/room_02.usda", "b/not_usd.usda"]
    manifest = scenes["in"] / "small.txt"
    manifest.write_text("".join(f"{n}\n" for n in names))
    out = tmp_path / "out"
    p = subprocess.run([str(openjd), "run", str(TEMPLATE), "-p", f"ManifestPath={manifest}", "-p", f"OutDir={out}",
                        "-p", f"FileCount={len(names)}", "-p", "ChunkSize=2", "-p", "Grammar=bedroom",
                        "-p", f"ScenegrammarExe={BIN}"], capture_output=True, text=True, env=env())
    # Chunks 1-2, 3-4, 5-5: the last (not_usd.usda) fails with exit 1, the others succeed.
    rs = [r for r in records(out) if r["record"] == "file"]
    assert len(list(out.glob("batch-report.items-*.jsonl"))) == 3, p.stdout[-2000:]
    assert sorted(Path(r["input"]).name for r in rs if r["status"] == "done") == [
        "room_00.usda", "room_01.usda", "room_02.usda", "room_03.usda"]
    assert [Path(r["input"]).name for r in rs if r["status"] == "failed"] == ["not_usd.usda"]
    for r in rs:
        if r["status"] == "done":
            assert out / Path(r["input"]).relative_to(scenes["in"]) == Path(r["output"]), "mirrored under OutDir"
            assert Usd.Stage.Open(r["output"]) is not None


def test_no_batch_changed_or_removed_an_input(scenes, local_run):
    """Last in this file: every run above (local, killed and resumed, Dask, Open Job
    Description) read these inputs; each must be byte for byte as it was made (a test
    above adds a manifest beside them, which is no input of a batch)."""
    now = tree_hashes(scenes["in"])
    assert {name: now.get(name) for name in scenes["hashes"]} == scenes["hashes"]
