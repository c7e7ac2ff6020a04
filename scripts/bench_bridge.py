#!/usr/bin/env python3
"""Benchmark of the usd-core bridge: export and author of a 500-leaf, 1M-triangle stage.

    .venv/bin/python scripts/bench_bridge.py [--leaves 500] [--triangles 1000000] [--format usdc]

Builds the stage in a temporary directory (grid meshes in a few nested groups, one
material), then times export to a leaves file (the streaming CLI path) and author of a
hierarchy that groups the leaves by row. Prints seconds and peak RSS per step, each
step in a fresh interpreter so that the peaks are not mixed up.
"""

from __future__ import annotations

import argparse
import json
import math
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "usd_plugin" / "python"))


def build(path: Path, leaves: int, triangles: int) -> int:
    import numpy as np
    from pxr import Usd, UsdGeom, UsdShade, Vt

    per_leaf = max(2, triangles // leaves)
    n = max(1, math.ceil((per_leaf / 2) ** 0.5))  # n x n quads -> 2 n^2 triangles
    xs = np.linspace(0.0, 1.0, n + 1, dtype=np.float32)
    gx, gy = np.meshgrid(xs, xs)
    pts = np.stack([gx.ravel(), gy.ravel(), 0.1 * np.sin(6 * gx.ravel()) * np.cos(6 * gy.ravel())], axis=1)
    i = np.arange(n)
    a = (i[None, :] + (n + 1) * i[:, None]).ravel()
    quads = np.stack([a, a + 1, a + n + 2, a + n + 1], axis=1).ravel().astype(np.int32)
    counts = np.full(n * n, 4, dtype=np.int32)
    s = Usd.Stage.CreateNew(str(path))
    UsdGeom.SetStageUpAxis(s, "Z")
    UsdGeom.SetStageMetersPerUnit(s, 1.0)
    s.SetDefaultPrim(UsdGeom.Xform.Define(s, "/World").GetPrim())
    mat = UsdShade.Material.Define(s, "/World/Looks/M")
    side = int(np.ceil(leaves ** 0.5))
    vcounts, vquads = Vt.IntArray.FromNumpy(counts), Vt.IntArray.FromNumpy(quads)
    rng = np.random.default_rng(7)
    for k in range(leaves):
        row, col = divmod(k, side)
        g = f"/World/row_{row}"
        if col == 0:
            UsdGeom.Xform.Define(s, g).AddTranslateOp().Set((0.0, 1.5 * row, 0.0))
        m = UsdGeom.Mesh.Define(s, f"{g}/m_{col}")
        # distinct points per leaf, so that usdc cannot share one array among all leaves
        jitter = rng.normal(0.0, 1e-3, pts.shape).astype(np.float32)
        m.CreatePointsAttr(Vt.Vec3fArray.FromNumpy(pts + jitter))
        m.CreateFaceVertexCountsAttr(vcounts)
        m.CreateFaceVertexIndicesAttr(vquads)
        m.AddTranslateOp().Set((1.5 * col, 0.0, 0.0))
        m.AddRotateZOp().Set(float(k % 7))
        UsdShade.MaterialBindingAPI.Apply(m.GetPrim()).Bind(mat)
    s.Save()
    return 2 * n * n * leaves


def hierarchy(leaves_json: Path) -> dict:
    ids = [leaf["id"] for leaf in json.loads(leaves_json.read_text())["leaves"]]
    rows: dict[str, list[str]] = {}
    for i in ids:
        rows.setdefault(i.rsplit("/", 1)[0], []).append(i)
    children = []
    for r, members in rows.items():
        objs = [{"label": "part", "leaves": members[j:j + 3]} for j in range(0, len(members), 3)]
        children.append({"label": "row", "children": objs})
    return {"format": "scenegrammar.hierarchy/1", "scene_id": "bench", "grammar_id": "truth", "method": "truth",
            "root": {"label": "bench_scene", "children": children},
            "energy": {"total": 0, "production": 0, "geometry": 0, "spatial": 0},
            "stats": {"leaves": len(ids), "candidates": 0}}


def timed(args: list[str]) -> tuple[float, float]:
    """Run the bridge CLI; wall seconds and the child's peak RSS in MiB."""
    code = (
        "import resource, runpy, sys, time; sys.argv = ['bridge'] + sys.argv[1:]; t = time.perf_counter()\n"
        "try:\n    runpy.run_module('scenegrammar.bridge', run_name='__main__')\n"
        "except SystemExit as e:\n    rc = e.code\n"
        # VmHWM, not ru_maxrss: Linux carries ru_maxrss over exec from the forking parent.
        "hwm = [l for l in open('/proc/self/status') if l.startswith('VmHWM')][0].split()[1]\n"
        "print('BENCH', time.perf_counter() - t, int(hwm) / 1024, file=sys.stderr)\n"
        "sys.exit(rc)\n"
    )
    env = {"PYTHONPATH": str(REPO / "usd_plugin" / "python"), "PATH": "/usr/bin:/bin"}
    r = subprocess.run([sys.executable, "-c", code, *args], capture_output=True, text=True, env=env)
    if r.returncode != 0:
        sys.exit(f"bridge failed: {r.stderr}")
    line = [ln for ln in r.stderr.splitlines() if ln.startswith("BENCH")][-1].split()
    return float(line[1]), float(line[2])


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--leaves", type=int, default=500)
    p.add_argument("--triangles", type=int, default=1_000_000)
    p.add_argument("--format", choices=["usda", "usdc"], default="usdc", help="input and output format")
    a = p.parse_args()
    with tempfile.TemporaryDirectory() as d:
        d = Path(d)
        stage = d / f"bench.{a.format}"
        t0 = time.perf_counter()
        tris = build(stage, a.leaves, a.triangles)
        print(f"build: {a.leaves} leaves, {tris} triangles, {stage.stat().st_size / 2**20:.1f} MiB {a.format} "
              f"in {time.perf_counter() - t0:.2f} s")
        leaves = d / "bench.leaves.json"
        sec, rss = timed(["export", str(stage), "-o", str(leaves)])
        print(f"export: {sec:.2f} s, peak RSS {rss:.0f} MiB, leaves file {leaves.stat().st_size / 2**20:.1f} MiB "
              f"({tris / sec / 1e6:.2f} M triangles/s)")
        h = d / "bench.hierarchy.json"
        h.write_text(json.dumps(hierarchy(leaves)))
        out = d / f"labeled.{a.format}"
        sec, rss = timed(["author", str(stage), str(h), "-o", str(out), "--leaves", str(leaves)])
        print(f"author: {sec:.2f} s, peak RSS {rss:.0f} MiB, output {out.stat().st_size / 2**10:.0f} KiB")
    print(f"(python {sys.version.split()[0]}, bench process peak RSS "
          f"{resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024:.0f} MiB)")


if __name__ == "__main__":
    main()
