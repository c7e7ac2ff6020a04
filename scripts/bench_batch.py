"""Batch conversion throughput: files per second of `scenegrammar batch`, and the share of
per-file time spent in usd-core export, the engine and usd-core authoring, for N generated
bedrooms on 1 and 2 workers (optionally also the Dask runner).

    .venv/bin/python scripts/bench_batch.py [--count 200] [--workers 1 2] [--dask] [--keep DIR]

Needs `cargo build --release`. Takes a few minutes for 200 bedrooms; not run by the tests.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
BIN = REPO / "target" / "release" / "scenegrammar"

GENERATE = """
import sys
from pathlib import Path
sys.path.insert(0, sys.argv[1])
from scenegen import datasets as D
from scenegen.rooms import generate
out, n = Path(sys.argv[2]), int(sys.argv[3])
(out / "in").mkdir(parents=True, exist_ok=True)
for i in range(n):
    D.write_scene_pair(generate("bedroom", 1000 + i), "clean", out / "twins" / f"bedroom_{i:03d}.usda",
                       out / "in" / f"bedroom_{i:03d}.usda")
"""


def run(work: Path, workers: int, dask: bool) -> dict:
    out = work / (f"out_dask_{workers}" if dask else f"out_{workers}")
    shutil.rmtree(out, ignore_errors=True)
    args = [str(BIN), "batch", str(work / "in"), "--out", str(out), "--grammar", "bedroom", "--jobs", str(workers), "--quiet"]
    if dask:
        args += ["--dask", "local"]
    env = dict(os.environ, SCENEGRAMMAR_PYTHON=sys.executable)
    t0 = time.perf_counter()
    p = subprocess.run(args, capture_output=True, text=True, env=env)
    wall = time.perf_counter() - t0
    if p.returncode != 0:
        sys.exit(f"batch failed ({p.returncode}):\n{p.stderr}")
    recs = [json.loads(line) for line in (out / "batch-report.jsonl").read_text().splitlines()]
    files = [r for r in recs if r["record"] == "file" and r["status"] == "done"]
    per = {k: sum(r["phases"][k] for r in files) for k in ("export_secs", "engine_secs", "author_secs")}
    total = sum(r["seconds"] for r in files)
    leaves = sum(r["leaves"] for r in files)
    return {"runner": "dask" if dask else "local", "workers": workers, "files": len(files), "wall_secs": wall,
            "files_per_sec": len(files) / wall, "mean_leaves": leaves / max(len(files), 1),
            "share": {k: v / total for k, v in per.items()}, "other_share": 1 - sum(per.values()) / total,
            "peak_mib": max(r["peak_memory_bytes"] for r in files) / 2**20}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--count", type=int, default=200)
    ap.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--dask", action="store_true", help="also time the Dask runner (LocalCluster)")
    ap.add_argument("--keep", type=Path, help="work in this folder and keep it (default: a temporary one)")
    a = ap.parse_args()
    if not BIN.is_file():
        sys.exit(f"{BIN} is missing: run cargo build --release")
    work = a.keep or Path(tempfile.mkdtemp(prefix="bench_batch."))
    if not (work / "in").is_dir() or len(list((work / "in").glob("*.usda"))) != a.count:
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-c", GENERATE, str(REPO / "scripts"), str(work), str(a.count)], check=True)
        print(f"generated {a.count} bedrooms in {time.perf_counter() - t0:.1f} s → {work / 'in'}")
    print(f"{'runner':<6} {'workers':>7} {'files':>5} {'wall s':>7} {'files/s':>7} {'leaves':>6} "
          f"{'export':>7} {'engine':>7} {'author':>7} {'other':>6} {'peak MiB':>8}")
    for dask in [False, True] if a.dask else [False]:
        for w in a.workers:
            r = run(work, w, dask)
            s = r["share"]
            print(f"{r['runner']:<6} {w:>7} {r['files']:>5} {r['wall_secs']:>7.1f} {r['files_per_sec']:>7.2f} "
                  f"{r['mean_leaves']:>6.1f} {s['export_secs']:>7.1%} {s['engine_secs']:>7.1%} {s['author_secs']:>7.1%} "
                  f"{r['other_share']:>6.1%} {r['peak_mib']:>8.0f}")
    if not a.keep:
        shutil.rmtree(work, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
