"""Batch conversion throughput: files per second of `scenegrammar batch`, and the share of
per-file time spent in usd-core export, the engine and usd-core authoring, for N generated
bedrooms on 1 and 2 workers (optionally also the Dask runner), beside the usd-core I/O
floor of the same files: one Python process opening each, reading every mesh and its
world transform, and writing a copy (`bench_scale.IO_FLOOR`).

    .venv/bin/python scripts/bench_batch.py [--count 40] [--workers 1 2] [--dask] [--keep DIR]
        [--engine PATH]

Needs `cargo build --release`; `--engine` times another build (an earlier commit's).
Takes a few minutes for 40 bedrooms; not run by the tests.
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

from bench_scale import IO_FLOOR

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


def io_floor(work: Path) -> float:
    """Seconds of the I/O floor over every input, in one fresh Python process."""
    copies = work / "floor"
    copies.mkdir(exist_ok=True)
    pairs = [str(a) for f in sorted((work / "in").glob("*.usda")) for a in (f, copies / f.name)]
    p = subprocess.run([sys.executable, "-c", IO_FLOOR, *pairs], capture_output=True, text=True, check=True)
    return float(p.stdout.split()[0])


def run(work: Path, workers: int, dask: bool, engine: Path) -> dict:
    out = work / (f"out_dask_{workers}" if dask else f"out_{workers}")
    shutil.rmtree(out, ignore_errors=True)
    args = [str(engine), "batch", str(work / "in"), "--out", str(out), "--grammar", "bedroom", "--jobs", str(workers), "--quiet"]
    if dask:
        args += ["--dask", "local"]
    # The package from this checkout also for an --engine built elsewhere.
    env = dict(os.environ, SCENEGRAMMAR_PYTHON=sys.executable, PYTHONPATH=str(REPO / "usd_plugin" / "python"))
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
    ap.add_argument("--count", type=int, default=40)
    ap.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--dask", action="store_true", help="also time the Dask runner (LocalCluster)")
    ap.add_argument("--keep", type=Path, help="work in this folder and keep it (default: a temporary one)")
    ap.add_argument("--engine", type=Path, default=BIN, help="the scenegrammar binary to time (default: this checkout's release build)")
    a = ap.parse_args()
    if not a.engine.is_file():
        sys.exit(f"{a.engine} is missing: run cargo build --release")
    work = a.keep or Path(tempfile.mkdtemp(prefix="bench_batch."))
    if not (work / "in").is_dir() or len(list((work / "in").glob("*.usda"))) != a.count:
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-c", GENERATE, str(REPO / "scripts"), str(work), str(a.count)], check=True)
        print(f"generated {a.count} bedrooms in {time.perf_counter() - t0:.1f} s → {work / 'in'}")
    floor = min(io_floor(work) for _ in range(3))
    print(f"I/O floor: {a.count} files in {floor:.2f} s ({a.count / floor:.1f} files/s), one Python process, best of 3")
    print(f"{'runner':<6} {'workers':>7} {'files':>5} {'wall s':>7} {'files/s':>7} {'x floor':>7} {'leaves':>6} "
          f"{'export':>7} {'engine':>7} {'author':>7} {'other':>6} {'peak MiB':>8}")
    for dask in [False, True] if a.dask else [False]:
        for w in a.workers:
            r = run(work, w, dask, a.engine)
            s = r["share"]
            print(f"{r['runner']:<6} {w:>7} {r['files']:>5} {r['wall_secs']:>7.1f} {r['files_per_sec']:>7.2f} "
                  f"{r['wall_secs'] / floor:>7.1f} {r['mean_leaves']:>6.1f} {s['export_secs']:>7.1%} "
                  f"{s['engine_secs']:>7.1%} {s['author_secs']:>7.1%} {r['other_share']:>6.1%} {r['peak_mib']:>8.0f}")
    if not a.keep:
        shutil.rmtree(work, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
