"""Regression tests of the hardening issue's defects, through the real CLI and the real
usd-core bridge. The data-loss tests hash every file of their folder before and after:
no command writes over, or removes, a file it did not create.

1. `batch DIR --out DIR` deleted its inputs (the failure path removed "the stale output",
   which was the input); a referenced layer in the output folder went the same way.
2. `parse l.json -o l.json` and `train l.json -o l.json` overwrote a leaves-file input.
7. A dangling `.usda` link stopped the whole batch; a folder loop converted a file 41 times.
11. One usd-core error line of 456,729 characters went whole to stderr and the report.
12. A file name starting with `-` reached the bridge as an option.

And of the bridge's own defects, each named by its test: a usdz output packed any file
an asset path named (`@/etc/passwd@`); a reference cycle lost a mesh from the labeled
output; `render` printed tracebacks for a bad width, a read-only folder and NaN in a
hierarchy; a USD syntax error did not say on which line.
"""

from __future__ import annotations

import ctypes
import hashlib
import json
import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest
from conftest import PY_SRC, REPO

BIN = REPO / "target" / "release" / "scenegrammar"
EXAMPLE = REPO / "examples" / "raw_bedroom.usda"
ANNOTATED = REPO / "examples" / "raw_bedroom_annotated.usda"

pytestmark = pytest.mark.skipif(
    not BIN.is_file(), reason=f"{BIN.relative_to(REPO)} is missing: run `cargo build --release` first"
)


def run(*args, cwd: Path, module: str | None = None,
        read_only_for_root: bool = False) -> subprocess.CompletedProcess:
    """The CLI (or, with `module`, `python -m module`, which the CLI runs) in `cwd`.
    `read_only_for_root`: drop CAP_DAC_OVERRIDE, so that root, too, meets a folder's
    permissions."""
    env = dict(os.environ, SCENEGRAMMAR_PYTHON=sys.executable,
               PYTHONPATH=os.pathsep.join([str(PY_SRC), os.environ.get("PYTHONPATH", "")]))
    command = [sys.executable, "-m", module] if module else [str(BIN)]
    preexec = _drop_dac_override if read_only_for_root and os.geteuid() == 0 else None
    return subprocess.run([*command, *map(str, args)], capture_output=True, text=True, env=env, cwd=cwd,
                          preexec_fn=preexec)


def _drop_dac_override() -> None:
    pr_capbset_drop, cap_dac_override = 24, 1  # linux/prctl.h, linux/capability.h
    if ctypes.CDLL(None, use_errno=True).prctl(pr_capbset_drop, cap_dac_override, 0, 0, 0) != 0:
        raise OSError(ctypes.get_errno(), "prctl(PR_CAPBSET_DROP, CAP_DAC_OVERRIDE)")


def hashes(d: Path) -> dict[str, str]:
    return {str(p.relative_to(d)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(d.rglob("*")) if p.is_file() and not p.is_symlink()}


def one_error(p: subprocess.CompletedProcess, *fragments: str) -> str:
    """Exit 2, one `error:` line holding every fragment, no traceback; returns the line."""
    assert p.returncode == 2, f"exit {p.returncode}\n{p.stderr}"
    assert "Traceback" not in p.stderr, p.stderr
    lines = [line for line in p.stderr.splitlines() if line.startswith("error: ")]
    assert len(lines) == 1, p.stderr
    for f in fragments:
        assert f in lines[0], lines[0]
    return lines[0]


def refused(p: subprocess.CompletedProcess, *fragments: str) -> None:
    assert p.returncode == 2, f"exit {p.returncode}\n{p.stderr}"
    lines = [line for line in p.stderr.splitlines() if line.startswith("error: ")]
    assert len(lines) == 1, p.stderr
    for f in ("refusing to write the output over", *fragments):
        assert f in lines[0], lines[0]


def export_leaves(stage: Path, out: Path) -> None:
    subprocess.run([sys.executable, "-m", "scenegrammar.bridge", "export", str(stage), "-o", str(out)],
                   check=True, capture_output=True, env=dict(os.environ, PYTHONPATH=str(PY_SRC)))


@pytest.mark.parametrize("fmt", ["usda", "usdc"])
def test_batch_into_its_own_input_folder_is_refused_and_deletes_nothing(tmp_path, fmt):
    from pxr import Sdf

    Sdf.Layer.FindOrOpen(str(EXAMPLE)).Export(str(tmp_path / f"room.{fmt}"))
    before = hashes(tmp_path)
    for dry in ([], ["--dry-run"]):
        p = run("batch", ".", "--out", ".", "--format", fmt, *dry, cwd=tmp_path)
        refused(p, "the input")
        assert hashes(tmp_path) == before
    assert not list(tmp_path.glob("batch-report*")), "refused before writing a report"


def test_batch_never_overwrites_a_layer_its_input_references(tmp_path):
    (tmp_path / "in").mkdir()
    (tmp_path / "out").mkdir()
    shutil.copy(EXAMPLE, tmp_path / "out" / "geom.usda")
    (tmp_path / "in" / "geom.usda").write_text(
        '#usda 1.0\n(\n    defaultPrim = "room"\n    metersPerUnit = 1\n    upAxis = "Z"\n)\n'
        'def Xform "room" (\n    references = @../out/geom.usda@\n)\n{\n}\n')
    before = hashes(tmp_path)
    p = run("batch", "in", "--out", "out", cwd=tmp_path)
    refused(p, "which in/geom.usda depends on")
    assert hashes(tmp_path) == before


def test_a_failing_file_leaves_an_output_it_did_not_write(tmp_path):
    (tmp_path / "in").mkdir()
    (tmp_path / "out").mkdir()
    (tmp_path / "in" / "room.usda").write_text("this is not USD\n")
    (tmp_path / "out" / "room.usda").write_text("the user's own file\n")
    before = hashes(tmp_path)
    p = run("batch", "in", "--out", "out", "--quiet", cwd=tmp_path)
    assert p.returncode == 1, p.stderr
    after = hashes(tmp_path)
    assert after["out/room.usda"] == before["out/room.usda"], "a failure removed a file the batch did not write"
    assert after["in/room.usda"] == before["in/room.usda"]


def test_a_failing_file_removes_the_output_an_earlier_run_wrote(tmp_path):
    (tmp_path / "in").mkdir()
    shutil.copy(EXAMPLE, tmp_path / "in" / "room.usda")
    assert run("batch", "in", "--out", "out", "--quiet", cwd=tmp_path).returncode == 0
    assert (tmp_path / "out" / "room.usda").is_file()
    (tmp_path / "in" / "room.usda").write_text("broken since\n")
    p = run("batch", "in", "--out", "out", "--quiet", cwd=tmp_path)
    assert p.returncode == 1, p.stderr
    assert not (tmp_path / "out" / "room.usda").exists(), "the stale output of this batch stays removed"


@pytest.mark.parametrize("command", ["parse", "train"])
def test_a_leaves_file_input_is_never_its_own_output(tmp_path, command):
    leaves = tmp_path / "scene.leaves.json"
    export_leaves(ANNOTATED if command == "train" else EXAMPLE, leaves)
    before = hashes(tmp_path)
    refused(run(command, leaves.name, "-o", leaves.name, cwd=tmp_path), "the input scene.leaves.json")
    os.symlink(leaves.name, tmp_path / "alias.json")
    refused(run(command, leaves.name, "-o", "alias.json", cwd=tmp_path), "symbolic link")
    assert hashes(tmp_path) == before


def test_parse_refuses_to_author_over_the_stage_a_leaves_file_came_from(tmp_path):
    shutil.copy(EXAMPLE, tmp_path / "room.usda")
    export_leaves(tmp_path / "room.usda", tmp_path / "room.leaves.json")
    before = hashes(tmp_path)
    refused(run("parse", "room.leaves.json", "-o", "room.usda", cwd=tmp_path), "room.usda")
    refused(run("parse", "room.usda", "-o", "ROOM.usda", cwd=tmp_path), "differ only in case")
    assert hashes(tmp_path) == before


def test_render_refuses_to_write_over_its_inputs(tmp_path):
    shutil.copy(EXAMPLE, tmp_path / "room.usda")
    assert run("parse", "room.usda", "-o", "h.json", cwd=tmp_path).returncode == 0
    before = hashes(tmp_path)
    os.symlink("h.json", tmp_path / "h.png")
    refused(run("render", "room.usda", "h.json", "-o", "h.png", cwd=tmp_path), "symbolic link")
    assert hashes(tmp_path) == before


def test_a_file_named_like_an_option_stays_a_file(tmp_path):
    shutil.copy(EXAMPLE, tmp_path / "-o.usda")
    p = run("parse", "--output=-labeled.usda", "--", "-o.usda", cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    assert (tmp_path / "-labeled.usda").is_file()
    p = run("batch", "--out=-out", "--quiet", "--", "-o.usda", cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    assert (tmp_path / "-out" / "-o.usda").is_file()


def test_dangling_links_fail_alone_and_folder_loops_are_walked_once(tmp_path):
    (tmp_path / "in" / "sub").mkdir(parents=True)
    shutil.copy(EXAMPLE, tmp_path / "in" / "sub" / "room.usda")
    os.symlink("../nowhere.usda", tmp_path / "in" / "dangling.usda")
    os.symlink("..", tmp_path / "in" / "sub" / "loop")
    p = run("batch", "in", "--out", "out", "--dry-run", cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    assert p.stdout.count("convert ") == 1, p.stdout
    assert "in/dangling.usda: a symbolic link to a file that does not exist" in p.stdout
    p = run("batch", "in", "--out", "out", cwd=tmp_path)
    assert p.returncode == 1, p.stderr
    failed = [line for line in p.stderr.splitlines() if "FAILED" in line]
    assert len(failed) == 1 and failed[0].count("dangling.usda") == 1, p.stderr
    assert (tmp_path / "out" / "sub" / "room.usda").is_file()


def test_a_huge_error_is_one_bounded_line_in_stderr_and_in_the_report(tmp_path):
    from pxr import Sdf

    # A stage whose one mesh has a 100,000-character name in an error message.
    name = "m" * 100_000
    layer = Sdf.Layer.CreateAnonymous(".usda")
    layer.ImportFromString(f'#usda 1.0\ndef Mesh "{name}" {{\n    point3f[] points = [(0, 0, 0), (1, nan, 0), (0, 1, 0)]\n'
                           '    int[] faceVertexCounts = [3]\n    int[] faceVertexIndices = [0, 1, 2]\n}\n')
    layer.Export(str(tmp_path / "huge.usda"))
    p = run("parse", "huge.usda", "-o", "h.json", cwd=tmp_path)
    assert p.returncode == 2, p.stderr
    errors = [line for line in p.stderr.splitlines() if line.startswith("error: ")]
    assert len(errors) == 1 and len(errors[0]) < 700, [len(e) for e in errors]
    assert "SCENEGRAMMAR_DEBUG=1 shows them" in errors[0]
    (tmp_path / "in").mkdir()
    shutil.move(tmp_path / "huge.usda", tmp_path / "in" / "huge.usda")
    assert run("batch", "in", "--out", "out", "--quiet", cwd=tmp_path).returncode == 1
    report = (tmp_path / "out" / "batch-report.jsonl").read_text()
    assert len(report) < 3000, len(report)


def test_a_usdz_packs_only_files_under_the_input_folder(tmp_path):
    from pxr import Usd

    (tmp_path / "secret.txt").write_text("not for the package\n")
    (tmp_path / "scene").mkdir()
    (tmp_path / "scene" / "wood.png").write_bytes(b"\x89PNG\r\n\x1a\n")
    outside = [str(tmp_path / "secret.txt"), "../secret.txt"]
    (tmp_path / "scene" / "room.usda").write_text(
        EXAMPLE.read_text() + 'def Shader "textures"\n{\n'
        f'    asset inputs:absolute = @{outside[0]}@\n    asset inputs:relative = @{outside[1]}@\n'
        '    asset inputs:inside = @./wood.png@\n}\n')
    before = hashes(tmp_path)
    p = run("parse", "scene/room.usda", "-o", "room.usdz", cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    names = zipfile.ZipFile(tmp_path / "room.usdz").namelist()
    assert [n for n in names if "secret" in n] == [] and any(n.endswith("wood.png") for n in names), names
    package = Usd.Stage.Open(str(tmp_path / "room.usdz"))
    shader = package.GetPrimAtPath("/textures")
    assert shader.GetAttribute("inputs:inside").Get().resolvedPath.endswith("room.usdz[wood.png]")
    assert [shader.GetAttribute(f"inputs:{a}").Get() for a in ("absolute", "relative")] == [None, None]
    folder = os.path.realpath(tmp_path / "scene")
    warned = sorted(line for line in p.stderr.splitlines() if "not packaged" in line)
    assert warned == sorted(f"warning: scene/room.usda: asset {a} is outside {folder}, not packaged" for a in outside)
    after = hashes(tmp_path)
    assert after.pop("room.usdz") and after == before


def test_a_reference_cycle_keeps_every_mesh_and_says_so(tmp_path):
    from conftest import add_box, new_stage
    from pxr import Usd, UsdGeom

    # a.usda's /A/b references b.usda, whose /B/a references a.usda: /A/b/a/b is the cycle.
    for name, other, x in (("a", "b", 0.0), ("b", "a", 2.0)):
        stage = new_stage(tmp_path / f"{name}.usda", root=name.upper())
        add_box(stage, f"/{name.upper()}/box_{name}", offset=(x, 0.0, 0.0))
        stage.DefinePrim(f"/{name.upper()}/{other}").GetReferences().AddReference(f"./{other}.usda")
        stage.Save()
    meshes_in = {"/A/box_a", "/A/b/box_b", "/A/b/a/box_a"}
    before = hashes(tmp_path)
    p = run("parse", "a.usda", "-o", "out.usda", cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    out = Usd.Stage.Open(str(tmp_path / "out.usda"))
    kept = {prim.GetAttribute("semantic:sourcePath").Get() for prim in out.Traverse()
            if prim.HasAttribute("semantic:sourcePath") and prim.IsA(UsdGeom.Mesh)
            and UsdGeom.Mesh(prim).GetPointsAttr().Get()}
    assert kept == meshes_in
    cycle = [line for line in p.stderr.splitlines() if line.startswith("warning: a.usda: composition: Cycle detected:")]
    assert cycle and "CANNOT reference" in cycle[0], p.stderr
    after = hashes(tmp_path)
    assert after.pop("out.usda") and after == before


@pytest.mark.parametrize("case", ["width_0", "width_negative", "width_absurd", "read_only_folder", "nan_in_hierarchy"])
def test_render_refuses_in_one_line_naming_the_file_and_writes_nothing(tmp_path, case):
    shutil.copy(EXAMPLE, tmp_path / "room.usda")
    assert run("parse", "room.usda", "-o", "h.json", cwd=tmp_path).returncode == 0
    (tmp_path / "pics").mkdir()
    hierarchy, width, named, module = "h.json", "1600", "pics/p.png", None
    if case == "width_0":
        width = "0"
    elif case == "width_negative":  # the CLI's own flag parser refuses it; the module it runs did not
        width, module = "-5", "scenegrammar.render"
    elif case == "width_absurd":
        width = "1000000000"
    elif case == "read_only_folder":
        (tmp_path / "pics").chmod(0o555)
    else:
        h = json.loads((tmp_path / "h.json").read_text())
        h["energy"] = float("nan")
        (tmp_path / "nan.json").write_text(json.dumps(h))
        hierarchy = named = "nan.json"
    before = hashes(tmp_path)
    try:
        p = run(*([] if module else ["render"]), "room.usda", hierarchy, "-o", "pics/p.png", f"--width={width}",
                cwd=tmp_path, module=module, read_only_for_root=True)
    finally:
        (tmp_path / "pics").chmod(0o755)
    one_error(p, f"error: {named}: ")
    assert hashes(tmp_path) == before
    assert list((tmp_path / "pics").iterdir()) == [], "no picture, whole or partial"


def test_a_usd_syntax_error_names_its_line(tmp_path):
    (tmp_path / "room.usda").write_text(
        '#usda 1.0\n(\n    metersPerUnit = 1\n)\ndef Mesh "box"\n{\n'
        '    int[] faceVertexCounts = [3, 3}\n}\n')  # line 7: the list is closed by '}'
    before = hashes(tmp_path)
    line = one_error(run("parse", "room.usda", "-o", "h.json", cwd=tmp_path),
                     "error: room.usda: not a valid USD file: line 7, column ")
    assert len(line) <= 500, len(line)
    assert hashes(tmp_path) == before


# --- 3. limits --------------------------------------------------------------------------


def write_boxes(path: Path, count: int, *, depth: int = 0, instances: int = 0) -> None:
    """A stage of `count` small triangles side by side, under `depth` nested Xforms, plus a
    PointInstancer of `instances` triangles."""
    from pxr import Gf, Usd, UsdGeom, Vt

    stage = Usd.Stage.CreateNew(str(path))
    UsdGeom.SetStageMetersPerUnit(stage, 1.0)
    UsdGeom.SetStageUpAxis(stage, "Z")
    parent = "/room"
    UsdGeom.Xform.Define(stage, parent)
    for i in range(depth):
        parent += f"/level{i}"
        UsdGeom.Xform.Define(stage, parent)

    def triangle(at: str, x: float) -> None:
        m = UsdGeom.Mesh.Define(stage, at)
        m.CreatePointsAttr([Gf.Vec3f(x, 0, 0), Gf.Vec3f(x + 0.2, 0, 0), Gf.Vec3f(x, 0.2, 0)])
        m.CreateFaceVertexCountsAttr([3])
        m.CreateFaceVertexIndicesAttr([0, 1, 2])

    for i in range(count):
        triangle(f"{parent}/m{i}", i * 0.3)
    if instances:
        pi = UsdGeom.PointInstancer.Define(stage, "/room/scatter")
        triangle("/room/scatter/proto", 0.0)
        pi.CreatePrototypesRel().SetTargets(["/room/scatter/proto"])
        pi.CreateProtoIndicesAttr(Vt.IntArray([0] * instances))
        pi.CreatePositionsAttr([Gf.Vec3f(i * 0.3, 5, 0) for i in range(instances)])
    stage.Save()


@pytest.mark.parametrize("case, flags, fragment", [
    ("meshes", ["--max-meshes", "20"], "more than 20 meshes, the limit (raise it with --max-meshes)"),
    ("triangles", ["--max-triangles", "10"], "more than 10 triangles, the limit (raise it with --max-triangles)"),
    ("instances", ["--max-instances", "5"], "more than 5 point instances, the limit (raise it with --max-instances)"),
    ("depth", ["--max-depth", "8"], "more than 8 levels of prims, the limit (raise it with --max-depth)"),
    ("memory", ["--max-memory", "64K"], "the parse needs more than the memory limit of 64 KiB"),
])
def test_a_file_over_a_limit_stops_early_naming_the_limit(tmp_path, case, flags, fragment):
    write_boxes(tmp_path / "room.usda", 30, depth=10, instances=8)
    before = hashes(tmp_path)
    one_error(run("parse", "room.usda", "--scene-type", "bedroom", "-o", "out.usda", *flags, cwd=tmp_path),
              "error: room.usda: ", fragment)
    assert hashes(tmp_path) == before, "nothing written"
    # Raised, the same file parses.
    raised = {"meshes": "100", "triangles": "100", "instances": "100", "depth": "100", "memory": "1G"}[case]
    ok = run("parse", "room.usda", "--scene-type", "bedroom", "-o", "out.json", flags[0], raised, cwd=tmp_path)
    assert ok.returncode == 0, ok.stderr


def test_the_2000_mesh_stage_is_refused_at_once_by_default(tmp_path):
    """The issue's stage: 2,000 small meshes reached 14.4 GB after 13.7 min."""
    write_boxes(tmp_path / "many.usda", 2000)
    p = run("parse", "many.usda", "--scene-type", "bedroom", "-o", "out.usda", cwd=tmp_path)
    one_error(p, "error: many.usda: more than 1,000 meshes, the limit (raise it with --max-meshes)")


def test_a_prim_hierarchy_deeper_than_python_recursion_parses_when_allowed(tmp_path):
    """2,000 levels: the ancestor walks were recursive and exited 1 (RecursionError)."""
    write_boxes(tmp_path / "deep.usda", 2, depth=2000)
    one_error(run("parse", "deep.usda", "--scene-type", "bedroom", "-o", "out.usda", cwd=tmp_path),
              "more than 256 levels of prims")
    p = run("parse", "deep.usda", "--scene-type", "bedroom", "-o", "out.usda", "--max-depth", "3000", cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    assert "Traceback" not in p.stderr


def test_batch_records_the_limit_and_goes_on(tmp_path):
    inputs = tmp_path / "in"
    inputs.mkdir()
    write_boxes(inputs / "many.usda", 40)
    shutil.copy(EXAMPLE, inputs / "bedroom.usda")
    before = hashes(inputs)
    p = run("batch", "in", "--out", "out", "--grammar", "bedroom", "--quiet", "--max-meshes", "30", cwd=tmp_path)
    assert p.returncode == 1, p.stderr
    records = {Path(r["input"]).name: r for r in map(json.loads, (tmp_path / "out/batch-report.jsonl").open())
               if r["record"] == "file"}
    assert records["bedroom.usda"]["status"] == "done"
    assert records["many.usda"]["status"] == "failed"
    assert "more than 30 meshes, the limit (raise it with --max-meshes)" in records["many.usda"]["error"]
    assert hashes(inputs) == before


# --- 5. warnings ------------------------------------------------------------------------


def missing_reference_stage(folder: Path) -> Path:
    text = EXAMPLE.read_text()
    stage = folder / "room.usda"
    stage.write_text(text + '\ndef Xform "extra" (\n    references = @./gone.usda@\n)\n{\n}\n')
    return stage


def test_warnings_reach_stderr_and_the_batch_report_and_strict_makes_them_errors(tmp_path):
    inputs = tmp_path / "in"
    inputs.mkdir()
    missing_reference_stage(inputs)
    before = hashes(inputs)
    p = run("parse", "in/room.usda", "--scene-type", "bedroom", "-o", "out.usda", cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    assert any(line.startswith("warning: in/room.usda: ") and "gone.usda" in line for line in p.stderr.splitlines()), p.stderr

    p = run("batch", "in", "--out", "out", "--grammar", "bedroom", "--quiet", cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    (record,) = [r for r in map(json.loads, (tmp_path / "out/batch-report.jsonl").open()) if r["record"] == "file"]
    assert record["status"] == "done"
    assert any("gone.usda" in w for w in record["warnings"]), record["warnings"]

    strict = run("--strict", "parse", "in/room.usda", "--scene-type", "bedroom", "-o", "strict.usda", cwd=tmp_path)
    one_error(strict, "error: in/room.usda: ", "gone.usda", "--strict makes it an error")
    assert not (tmp_path / "strict.usda").exists()
    p = run("--strict", "batch", "in", "--out", "out-strict", "--grammar", "bedroom", "--quiet", cwd=tmp_path)
    assert p.returncode == 1, p.stderr
    (record,) = [r for r in map(json.loads, (tmp_path / "out-strict/batch-report.jsonl").open()) if r["record"] == "file"]
    assert record["status"] == "failed" and "--strict" in record["error"], record
    assert hashes(inputs) == before


# --- 8, 10. values past what a scene can hold; unwritable outputs -------------------------


@pytest.mark.parametrize("case", ["huge_coordinates", "huge_meters_per_unit"])
def test_coordinates_past_10000_km_are_refused(tmp_path, case):
    text = EXAMPLE.read_text()
    if case == "huge_meters_per_unit":
        text = text.replace("metersPerUnit = 1", "metersPerUnit = 1e100", 1)
        assert "1e100" in text
    else:
        text += ('\ndef Mesh "far"\n{\n    point3f[] points = [(3e38, 0, 0), (-3e38, 1, 0), (0, 3e38, 0)]\n'
                 '    int[] faceVertexCounts = [3]\n    int[] faceVertexIndices = [0, 1, 2]\n}\n')
    (tmp_path / "room.usda").write_text(text)
    one_error(run("parse", "room.usda", "--scene-type", "bedroom", "-o", "h.json", cwd=tmp_path),
              "error: room.usda: ", "beyond ±1e+07 m in the world")
    assert not (tmp_path / "h.json").exists()


@pytest.mark.parametrize("ext", ["usda", "json"])
def test_a_read_only_output_folder_is_bad_input(tmp_path, ext):
    (tmp_path / "ro").mkdir()
    (tmp_path / "ro").chmod(0o555)
    try:
        p = run("parse", EXAMPLE, "--scene-type", "bedroom", "-o", f"ro/out.{ext}", cwd=tmp_path, read_only_for_root=True)
        one_error(p, "ro/", "ermission denied")
        assert list((tmp_path / "ro").iterdir()) == []
    finally:
        (tmp_path / "ro").chmod(0o755)


# --- outputs that travel ------------------------------------------------------------------


def test_a_self_contained_output_moves_without_its_input(tmp_path):
    """By default the output sublayers its input by relative path; moved, it lost its
    geometry without a word. `--self-contained` writes the composed result flattened."""
    from pxr import Usd, UsdGeom

    (tmp_path / "in").mkdir()
    shutil.copy(EXAMPLE, tmp_path / "in/room.usda")
    runs = [run("parse", "in/room.usda", "--scene-type", "bedroom", "-o", name, "--self-contained", cwd=tmp_path)
            for name in ("a.usda", "b.usda")]
    assert all(p.returncode == 0 for p in runs), runs[0].stderr
    assert (tmp_path / "a.usda").read_bytes() == (tmp_path / "b.usda").read_bytes(), "identical run to run"
    moved = tmp_path / "elsewhere"
    moved.mkdir()
    shutil.move(tmp_path / "a.usda", moved / "a.usda")
    shutil.rmtree(tmp_path / "in")
    stage = Usd.Stage.Open(str(moved / "a.usda"))
    assert stage.GetRootLayer().subLayerPaths == []
    assert sum(1 for p in stage.Traverse() if p.IsA(UsdGeom.Mesh)) == 28
    assert any(p.HasAttribute("semantic:label") for p in stage.Traverse())


def test_a_newline_in_a_file_name_is_bad_input_only_where_usd_cannot_hold_it(tmp_path):
    """It exited 1 (internal error). The bridge gets its paths after `--`, so the file is
    read and parsed; but no USD asset path may hold a control character, so a USD output,
    which sublayers its input, is refused in one line."""
    shutil.copy(EXAMPLE, tmp_path / "new\nline.usda")
    p = run("parse", "new\nline.usda", "--scene-type", "bedroom", "-o", "out.json", cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    p = run("parse", "new\nline.usda", "--scene-type", "bedroom", "-o", "out.usda", cwd=tmp_path)
    one_error(p, "holds a control character", "rename the file")
    assert not (tmp_path / "out.usda").exists()


def test_an_instanceable_leaf_whose_insides_point_outside_it_is_authored(tmp_path):
    """Found by scripts/fuzz_usd.py: author exited 1 ("authoring to an instance proxy is
    not allowed") re-targeting a relationship inside an instanceable leaf."""
    (tmp_path / "room.usda").write_text("""#usda 1.0
(
    metersPerUnit = 1
)

def Xform "proto"
{
}

def Sphere "ball" (
    instanceable = true
)
{
    def PointInstancer "scatter"
    {
        int[] protoIndices = []
        point3f[] positions = []
        rel prototypes = [</proto>]
    }
}
""")
    p = run("parse", "room.usda", "--scene-type", "bedroom", "-o", "out.usda", cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    from pxr import Usd

    stage = Usd.Stage.Open(str(tmp_path / "out.usda"))
    (ball,) = [prim for prim in stage.Traverse() if prim.GetTypeName() == "Sphere" and prim.HasAttribute("semantic:sourcePath")]
    assert ball.GetChild("scatter").GetRelationship("prototypes").GetTargets() == ["/proto"]


def test_a_parse_ignores_a_broken_annotation_so_a_stray_mesh_cannot_stop_it(tmp_path):
    """An annotated stage with one unlabeled mesh outside the labeled root was refused by
    `parse` ("use --lenient", a flag parse does not have); training still refuses it."""
    stage = REPO / "tests" / "fixtures" / "bad" / "usd" / "usd_unlabeled_mesh_outside_root.usda"
    before = hashes(stage.parent)
    p = run("parse", stage, "--scene-type", "bedroom", "-o", "out.usda", cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    assert "annotation ignored: unlabeled mesh /room/stray is not under the labeled root" in p.stderr
    one_error(run("train", stage, "-o", "g.json", cwd=tmp_path), "unlabeled mesh /room/stray is not under the labeled root")
    assert hashes(stage.parent) == before
