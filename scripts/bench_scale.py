#!/usr/bin/env python3
"""Scaling benchmark of the whole `parse` command against the I/O floor of the same stage.

    .venv/bin/python scripts/bench_scale.py [--sizes 10,30,100,300,1000] [--budget 600] [--out DIR]
        [--engine PATH] [--extra "ARGS"]

Each stage holds the first N meshes (nearest the origin first) of held-out realistic
bedrooms (`scenegen scene --variant realistic`, seeds from 2000) set side by side 12 m
apart, flattened into one usdc. For each size it measures, each in a fresh process:

- the I/O floor (`IO_FLOOR`, also `bench_batch.py`'s, over many stages in one process):
  usd-core opens the stage, reads every mesh's points, face counts and indices and its
  world transform, and writes a copy (the physical limit a converter is
  measured against, scale issue);
- `scenegrammar parse STAGE -o OUT.usdc --scene-type bedroom --timing`: wall seconds, the
  engine's own seconds (`parse_secs`) and the peak resident memory of the largest process.
  `--engine` times another build (an earlier commit's, side by side on one machine);
  `--extra` adds parse options (`--extra "--grammar auto"` in place of the scene type).

A size whose parse runs past `--budget` seconds is stopped and reported as over budget;
larger sizes are skipped. Writes `scale.json` and a log-log plot `scale.png` to `--out`.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
ENGINE = REPO / "target" / "release" / "scenegrammar"
ROOM_PITCH_M = 12.0

# Runs COMMAND... and prints the child's wall seconds and the peak RSS (MiB) of the
# largest process below it (ru_maxrss of waited-for descendants, bridge included).
MEASURE = (
    "import resource, subprocess, sys, time\n"
    "t = time.perf_counter(); r = subprocess.run(sys.argv[1:], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)\n"
    "print(r.returncode, time.perf_counter() - t, resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024)\n"
    "sys.stderr.write(r.stderr[-2000:])\n"
)

IO_FLOOR = """
import sys, time
t = time.perf_counter()
from pxr import Usd, UsdGeom
triangles = 0
for source, copy in zip(sys.argv[1::2], sys.argv[2::2]):
    stage = Usd.Stage.Open(source)
    cache = UsdGeom.XformCache()
    for prim in stage.Traverse():
        if prim.IsA(UsdGeom.Mesh):
            mesh = UsdGeom.Mesh(prim)
            points = mesh.GetPointsAttr().Get()
            counts = mesh.GetFaceVertexCountsAttr().Get()
            mesh.GetFaceVertexIndicesAttr().Get()
            cache.GetLocalToWorldTransform(prim)
            triangles += sum(c - 2 for c in counts) if counts else 0
    stage.Export(copy)
print(time.perf_counter() - t, triangles)
"""


def rooms(work: Path, count: int) -> list[Path]:
    """`count` held-out realistic bedrooms (written once)."""
    env = dict(os.environ, PYTHONPATH=str(REPO / "scripts"))
    out = []
    for i in range(count):
        path = work / f"room_{i}.usda"
        if not path.exists():
            subprocess.run([sys.executable, "-m", "scenegen", "scene", "--type", "bedroom", "--seed", str(2000 + i),
                            "--variant", "realistic", "-o", str(path)], check=True, env=env, capture_output=True)
        out.append(path)
    return out


def build(stage_path: Path, room_files: list[Path], n: int) -> int:
    """A usdc of the first `n` meshes of the rooms side by side; returns its mesh count."""
    from pxr import Gf, Usd, UsdGeom

    stage = Usd.Stage.CreateInMemory()
    UsdGeom.SetStageUpAxis(stage, "Z")
    UsdGeom.SetStageMetersPerUnit(stage, 1.0)
    world = UsdGeom.Xform.Define(stage, "/World")
    stage.SetDefaultPrim(world.GetPrim())
    meshes = 0
    for i, f in enumerate(room_files):
        if meshes >= n:
            break
        room = UsdGeom.Xform.Define(stage, f"/World/room_{i}")
        room.AddTranslateOp().Set(Gf.Vec3d(ROOM_PITCH_M * i, 0.0, 0.0))
        room.GetPrim().GetReferences().AddReference(str(f))
        meshes += sum(1 for p in Usd.PrimRange(room.GetPrim()) if p.IsA(UsdGeom.Mesh))
    flat = Usd.Stage.Open(stage.Flatten())
    found = [p for p in flat.Traverse() if p.IsA(UsdGeom.Mesh)]

    def distance(p: Usd.Prim) -> float:
        box = UsdGeom.Imageable(p).ComputeWorldBound(Usd.TimeCode.Default(), "default").ComputeAlignedRange()
        return Gf.Vec2d(box.GetMin()[0], box.GetMin()[1]).GetLength()

    for p in sorted(found, key=distance)[n:]:
        flat.RemovePrim(p.GetPath())
    layer = flat.GetRootLayer()
    layer.Export(str(stage_path))
    check = Usd.Stage.Open(str(stage_path))
    return sum(1 for p in check.Traverse() if p.IsA(UsdGeom.Mesh))


def measure(args: list[str], timeout: float) -> tuple[int, float, float, str]:
    try:
        p = subprocess.run([sys.executable, "-c", MEASURE, *args], capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        return -1, timeout, float("nan"), "over budget"
    code, secs, rss = p.stdout.split()
    return int(code), float(secs), float(rss), p.stderr


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", default="10,30,100,300,1000")
    ap.add_argument("--budget", type=float, default=600.0, help="seconds a parse may take before it is stopped")
    ap.add_argument("--out", type=Path, default=Path("."))
    ap.add_argument("--engine", type=Path, default=ENGINE, help="the scenegrammar binary to time")
    ap.add_argument("--extra", default="--scene-type bedroom", help="parse options beside the stage and limits")
    a = ap.parse_args()
    sizes = [int(s) for s in a.sizes.split(",")]
    a.out.mkdir(parents=True, exist_ok=True)
    rows = []
    with tempfile.TemporaryDirectory() as d:
        work = Path(d)
        room_files = rooms(work, max(1, -(-max(sizes) // 120)))
        print(f"{'meshes':>7} {'triangles':>10} {'I/O floor s':>12} {'parse s':>9} {'engine s':>9} {'x floor':>8} "
              f"{'peak MiB':>9}")
        for n in sizes:
            stage = work / f"scale_{n}.usdc"
            meshes = build(stage, room_files, n)
            t = subprocess.run([sys.executable, "-c", IO_FLOOR, str(stage), str(work / "copy.usdc")],
                               capture_output=True, text=True, check=True)
            floor, triangles = float(t.stdout.split()[0]), int(t.stdout.split()[1])
            hierarchy = work / "h.json"
            code, secs, rss, err = measure([str(a.engine), "parse", str(stage), "-o", str(hierarchy), *a.extra.split(),
                                            "--timing", "-q", "--max-meshes", "1000000",
                                            "--max-triangles", "1000000000", "--max-memory", "20G"], a.budget)
            engine = json.loads(hierarchy.read_text())["timing"]["parse_secs"] if code == 0 else None
            row = {"meshes": meshes, "triangles": triangles, "io_floor_secs": floor,
                   "parse_secs": secs if code == 0 else None, "engine_secs": engine,
                   "peak_rss_mib": rss if code == 0 else None, "status": "ok" if code == 0 else err.strip()[-200:]}
            rows.append(row)
            if code != 0:
                print(f"{meshes:>7} {triangles:>10} {floor:>12.2f}  {row['status']}")
                break
            print(f"{meshes:>7} {triangles:>10} {floor:>12.2f} {secs:>9.2f} {engine:>9.2f} {secs / floor:>8.0f} "
                  f"{rss:>9.0f}", flush=True)
            hierarchy.unlink()
    (a.out / "scale.json").write_text(json.dumps({"rows": rows, "budget_secs": a.budget}, indent=1) + "\n")
    plot(rows, a.out / "scale.png")


def plot(rows: list[dict], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ok = [r for r in rows if r["parse_secs"] is not None]
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.loglog([r["meshes"] for r in ok], [r["parse_secs"] for r in ok], "o-", label="parse command")
    ax.loglog([r["meshes"] for r in ok], [r["engine_secs"] for r in ok], "s--", label="engine alone")
    ax.loglog([r["meshes"] for r in rows], [r["io_floor_secs"] for r in rows], "^-", label="I/O floor (usd-core)")
    ax.set_xlabel("meshes")
    ax.set_ylabel("seconds")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=110)


if __name__ == "__main__":
    main()
