"""Hypothesis-driven odd USD stages through the bridge and the engine (run by scripts/fuzz).

Each example is a small .usda written from generated parts: stage metadata (metersPerUnit
0, -1, 1e100, NaN; upAxis X), a prim tree of Xforms, Scopes, Meshes, Cubes, PointInstancers
and unknown types, with points that are huge, NaN or infinite, face counts and indices out
of range, transforms with NaN, visibility and purpose, `semantic:label`s with control
characters, references to missing files and to the stage itself, instanceable prims. The
bridge's export runs in this process; then the engine parses what it wrote, and the
bridge authors the result. The contract checked: export and author return 0 or 2, never 1
(an internal error); a 2 comes with exactly one `error:` line naming the stage; nothing
prints a traceback; the engine refuses only with its `ValueError` (bad input).

    python scripts/fuzz_usd.py --seconds 600 [--found target/fuzz-found]
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import math
import os
import sys
import tempfile
import time
from pathlib import Path

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "usd_plugin" / "python"))

from scenegrammar.bridge.__main__ import main as bridge  # noqa: E402

NUMBERS = st.one_of(
    st.floats(-5, 5, allow_nan=False),
    st.sampled_from([0.0, -0.0, 1e7, -1e7, 3e38, -3e38, 1e-45, math.nan, math.inf, -math.inf]),
)
LABELS = st.one_of(st.sampled_from(["bed", "nightstand", "bedroom", "sleeping_area", "", "bed\u0007", "a b", "x" * 300]),
                   st.text(max_size=8))


def usd_number(x: float) -> str:
    if math.isnan(x):
        return "nan"
    if math.isinf(x):
        return "inf" if x > 0 else "-inf"
    return repr(x)


def usd_string(s: str) -> str:
    return json.dumps(s)  # a double-quoted string with escapes, which usda reads


@st.composite
def mesh_body(draw) -> str:
    """Mostly well-formed triangles (odd only in their numbers), so that examples get past
    export to the engine and author; otherwise counts and indices of any kind."""
    if draw(st.integers(0, 9)) < 6:
        numbers = st.floats(-5, 5, allow_nan=False) if draw(st.booleans()) else NUMBERS
        n = draw(st.integers(3, 8))
        triangles = draw(st.integers(1, 4))
        counts = [3] * triangles
        indices = [draw(st.integers(0, n - 1)) for _ in range(3 * triangles)]
    else:
        numbers = NUMBERS
        n = draw(st.integers(0, 8))
        counts = draw(st.lists(st.integers(-1, 5), max_size=4))
        indices = draw(st.lists(st.integers(-2, 10), max_size=14))
    points = ", ".join(f"({usd_number(draw(numbers))}, {usd_number(draw(numbers))}, {usd_number(draw(numbers))})"
                       for _ in range(n))
    kind = draw(st.sampled_from(["point3f", "point3d", "float3"]))
    lines = [f"    {kind}[] points = [{points}]",
             f"    int[] faceVertexCounts = [{', '.join(map(str, counts))}]",
             f"    int[] faceVertexIndices = [{', '.join(map(str, indices))}]"]
    if draw(st.booleans()):
        lines.append(f'    uniform token orientation = "{draw(st.sampled_from(["leftHanded", "rightHanded"]))}"')
    return "\n".join(lines)


@st.composite
def prim(draw, depth: int, index: int) -> str:
    kind = draw(st.sampled_from(["Xform", "Mesh", "Mesh", "Scope", "Cube", "Sphere", "PointInstancer", "", "Foo"]))
    name = f"p{depth}_{index}"
    metadata = []
    if draw(st.integers(0, 9)) == 0:
        metadata.append(f"references = @{draw(st.sampled_from(['./missing.usda', './stage.usda', '/nowhere/x.usda']))}@")
    if draw(st.integers(0, 9)) == 0:
        metadata.append("instanceable = true")
    head = f'def {kind} "{name}"' if kind else f'def "{name}"'
    if metadata:
        head += " (\n    " + "\n    ".join(metadata) + "\n)"
    body = []
    if kind == "Mesh":
        body.append(draw(mesh_body()))
    if kind == "Cube":
        body.append(f"    double size = {usd_number(draw(NUMBERS))}")
    if kind == "PointInstancer":
        n = draw(st.integers(0, 4))
        index = st.sampled_from([0] * 8 + [-1, 1, 2])
        body.append(f"    int[] protoIndices = [{', '.join(str(draw(index)) for _ in range(n))}]")
        m = n if draw(st.integers(0, 3)) else draw(st.integers(0, 4))
        body.append(f"    point3f[] positions = [{', '.join('(0, 0, 0)' for _ in range(m))}]")
        body.append("    rel prototypes = [</p0_0>]")
    if draw(st.integers(0, 3)) == 0:
        t = ", ".join(usd_number(draw(NUMBERS)) for _ in range(3))
        body.append(f"    double3 xformOp:translate = ({t})")
        body.append('    uniform token[] xformOpOrder = ["xformOp:translate"]')
    if draw(st.integers(0, 5)) == 0:
        body.append(f'    token visibility = "{draw(st.sampled_from(["invisible", "inherited"]))}"')
    if draw(st.integers(0, 5)) == 0:
        body.append(f'    uniform token purpose = "{draw(st.sampled_from(["proxy", "guide", "render", "default"]))}"')
    if draw(st.integers(0, 9)) == 0:
        body.append(f"    custom string semantic:label = {usd_string(draw(LABELS))}")
    if depth < 3:
        for i in range(draw(st.integers(0, 3))):
            body.append("\n".join("    " + line for line in draw(prim(depth + 1, i)).splitlines()))
    return head + "\n{\n" + "\n".join(body) + "\n}"


@st.composite
def stage_text(draw) -> str:
    meta = []
    if draw(st.booleans()):
        meta.append(f"metersPerUnit = {usd_number(draw(st.sampled_from([1.0] * 8 + [0.01] * 4 + [0.0, -1.0, 1e100, math.nan, 1e-30])))}")
    if draw(st.booleans()):
        meta.append(f'upAxis = "{draw(st.sampled_from(["Y"] * 6 + ["Z"] * 6 + ["X", ""]))}"')
    if draw(st.integers(0, 9)) == 0:
        meta.append("subLayers = [@./missing_layer.usda@]")
    prims = [draw(prim(0, i)) for i in range(draw(st.integers(1, 4)))]
    if draw(st.integers(0, 3)):  # a plain triangle, so that most stages have a mesh
        prims.append('def Mesh "plain"\n{\n    point3f[] points = [(0, 0, 0), (1, 0, 0), (0, 1, 0)]\n'
                     '    int[] faceVertexCounts = [3]\n    int[] faceVertexIndices = [0, 1, 2]\n}')
    return "#usda 1.0\n(\n    " + "\n    ".join(meta) + "\n)\n\n" + "\n\n".join(prims) + "\n"


def run_bridge(argv: list[str]) -> tuple[int, str]:
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        try:
            code = bridge(argv)
        except SystemExit as exc:  # argparse
            code = int(exc.code or 0)
    return code, err.getvalue()


COUNTS = {"refused by export": 0, "refused by the engine": 0, "authored": 0}


def check(text: str, work: Path) -> None:
    """The contract for one stage; an AssertionError is a finding."""
    from scenegrammar.bridge.packed import leaf_arrays
    from scenegrammar.engine import parse_document  # the compiled engine, in process

    stage = work / "stage.usda"
    stage.write_text(text)
    leaves = work / "stage.leaves.json"
    leaves.unlink(missing_ok=True)
    code, err = run_bridge(["export", "-o", str(leaves), "--", str(stage)])
    assert_contract("export", code, err, stage)
    if code != 0:
        assert not leaves.exists(), "a refused export left its output"
        COUNTS["refused by export"] += 1
        return
    doc = json.loads(leaves.read_text())
    for leaf in doc["leaves"]:  # as export_stage gives them
        leaf["points"], leaf["triangles"] = leaf_arrays(leaf)
    try:
        h = parse_document(doc, scene_type="bedroom")
    except ValueError:
        COUNTS["refused by the engine"] += 1
        return  # the engine's refusal of bad input
    hierarchy = work / "h.json"
    hierarchy.write_text(json.dumps(h))
    out = work / "out.usda"
    code, err = run_bridge(["author", "-o", str(out), "--leaves", str(leaves), "--", str(stage), str(hierarchy)])
    assert_contract("author", code, err, stage)
    assert code == 0, f"author refused what export and the engine accepted: {err}"
    COUNTS["authored"] += 1


def assert_contract(what: str, code: int, err: str, stage: Path) -> None:
    assert "Traceback" not in err, f"{what}: a traceback\n{err}"
    assert code in (0, 2), f"{what}: exit {code}\n{err}"
    errors = [line for line in err.splitlines() if line.startswith("error: ")]
    if code == 2:
        assert len(errors) == 1, f"{what}: {len(errors)} error lines\n{err}"
        assert str(stage) in errors[0] or "stage.usda" in errors[0], f"{what}: the error names no file: {errors[0]}"
    assert all(len(line) <= 600 for line in err.splitlines()), f"{what}: an unbounded line"


def fuzz(seconds: float, found: Path, examples_per_round: int = 100) -> int:
    from scenegrammar.bridge import schema

    schema.register()
    failures: list[str] = []
    # usd-core prints its own diagnostics on file descriptor 2; they are not the bridge's
    # lines (which the checks read from sys.stderr), so they go to a log.
    found.mkdir(parents=True, exist_ok=True)
    log = open(found / "usd-core.log", "w")  # noqa: SIM115 - open for the whole run
    saved = os.dup(2)
    os.dup2(log.fileno(), 2)
    try:
        _rounds(seconds, found, examples_per_round, failures)
    finally:
        os.dup2(saved, 2)
        log.close()
    return 1 if failures else 0


def _rounds(seconds: float, found: Path, examples_per_round: int, failures: list[str]) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)

        @settings(max_examples=examples_per_round, deadline=None, database=None,
                  suppress_health_check=list(HealthCheck))
        @given(stage_text())
        def one(text: str) -> None:
            check(text, work)

        start, rounds = time.monotonic(), 0
        while time.monotonic() - start < seconds:
            rounds += 1
            try:
                one()
            except Exception as exc:  # noqa: BLE001 - every failure is a finding, kept and shown
                failures.append(str(exc))
                found.mkdir(parents=True, exist_ok=True)
                text = (work / "stage.usda").read_text() if (work / "stage.usda").exists() else ""
                (found / f"usd-{len(failures)}.usda").write_text(text)
                (found / f"usd-{len(failures)}.txt").write_text(str(exc))
    elapsed = time.monotonic() - start
    print(f"fuzz usd: {rounds * examples_per_round} stages in {elapsed:.0f} s "
          f"({', '.join(f'{n} {k}' for k, n in COUNTS.items())}), {len(failures)} findings"
          + (f" (in {found})" if failures else ""))
    for f in failures:
        print("  " + f.splitlines()[0][:300])


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=600)
    ap.add_argument("--found", type=Path, default=REPO / "target" / "fuzz-found")
    ap.add_argument("--examples", type=int, default=100, help="stages per Hypothesis round (default 100)")
    args = ap.parse_args()
    return fuzz(args.seconds, args.found, args.examples)


if __name__ == "__main__":
    sys.exit(main())
