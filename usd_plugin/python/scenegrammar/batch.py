"""Batch conversion on Dask distributed: the same per-file job as `scenegrammar batch`,
run as Dask tasks with the engine in-process (the pyo3 module), writing the same report.

    python -m scenegrammar.batch --dask (ADDRESS | local) [--scenegrammar BIN]
        [--jobs N] [--timeout SECS] [--quiet] [--] INPUTS... --out DIR [planning flags]

The plan (files, mirrored outputs, job keys, what is already done) comes from the Rust
binary (`scenegrammar batch --dry-run --json`), so there is one implementation of it;
tasks receive file paths, never geometry, and write their outputs on shared storage
(the bridge authors to a temporary file and renames). `scenegrammar batch --dask ...`
runs this module. Exit status: 0 every file done, 1 some failed or quarantined, 2 bad usage.
See docs/batch.md.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

from . import _cli

REPORT_FORMAT = "scenegrammar.batch-report/1"
PLAN_FORMAT = "scenegrammar.batch-plan/1"


# --- the task: runs on a Dask worker ------------------------------------------------------


def convert_task(item: dict[str, Any], plan: dict[str, Any], timeout_secs: float) -> dict[str, Any]:
    """Converts one planned file in this process through the pipeline a local worker runs
    (`crates/core/src/pipeline.rs`, usd-core in-process); returns its report record, built by the
    engine as the local runner's are. Never raises for a bad file: the error is in the
    record."""
    from . import _engine
    from .bridge.errors import collecting_warnings

    kind, value = plan["grammar"]["kind"], plan["grammar"].get("value")
    limits = plan.get("limits")
    with collecting_warnings() as warnings:
        text = _engine.convert_planned(json.dumps(item), grammar=value if kind == "file" else None,
                                       scene_type=value if kind == "scene_type" else None, method=plan["method"],
                                       timeout_secs=timeout_secs, warnings=warnings,
                                       self_contained=plan.get("self_contained", False),
                                       min_confidence=plan.get("min_confidence"),
                                       limits_json=json.dumps(limits) if limits is not None else None)
    return json.loads(text)


def _failed(item: dict[str, Any], error: str) -> dict[str, Any]:
    """The record of a file that failed without a task's own record."""
    from . import _engine

    return json.loads(_engine.failed_record(json.dumps(item), error))


# --- the client ---------------------------------------------------------------------------


class Report:
    """Appends records, one whole line each, synced (the resume logic trusts them)."""

    def __init__(self, path: str | os.PathLike[str]):
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.fd = os.open(self.path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
        size = os.fstat(self.fd).st_size
        if size:
            with open(self.path, "rb") as f:
                f.seek(size - 1)
                if f.read(1) != b"\n":
                    os.write(self.fd, b"\n")  # end a torn last line

    def append(self, record: dict[str, Any]) -> None:
        os.write(self.fd, (json.dumps(record) + "\n").encode())
        os.fsync(self.fd)

    def close(self) -> None:
        os.close(self.fd)


def _find_binary(explicit: str | None) -> str:
    if explicit:
        return explicit
    if os.environ.get("SCENEGRAMMAR_BIN"):
        return os.environ["SCENEGRAMMAR_BIN"]
    checkout = Path(__file__).resolve().parents[3] / "target" / "release" / "scenegrammar"
    if checkout.is_file():
        return str(checkout)
    packaged = _cli.binary()  # an installed wheel's, whose bridge is this interpreter
    if packaged is not None:
        os.environ.setdefault("SCENEGRAMMAR_PYTHON", sys.executable)
        return str(packaged)
    found = shutil.which("scenegrammar")
    if not found:
        raise SystemExit("error: cannot find the scenegrammar binary: pass --scenegrammar or set $SCENEGRAMMAR_BIN")
    return found


def get_plan(binary: str, plan_args: list[str]) -> dict[str, Any]:
    """The batch plan from the Rust binary; exits 2 with its message on bad usage."""
    p = subprocess.run([binary, "batch", "--dry-run", "--json", *plan_args], capture_output=True, text=True)
    if p.returncode != 0:
        sys.stderr.write(p.stderr)
        raise SystemExit(p.returncode)
    plan = json.loads(p.stdout)
    if plan.get("format") != PLAN_FORMAT:
        raise SystemExit(f"error: {binary}: plan format {plan.get('format')!r}, expected {PLAN_FORMAT!r}")
    return plan


class _Progress:
    def __init__(self, total: int, skipped: int, quiet: bool):
        self.total, self.skipped, self.done, self.failed = total, skipped, 0, 0
        self.quiet, self.tty, self.started = quiet, sys.stderr.isatty(), time.perf_counter()

    def file(self, r: dict[str, Any]) -> None:
        if r["status"] == "done":
            self.done += 1
        else:
            self.failed += 1
        finished = self.done + self.failed + self.skipped
        secs = time.perf_counter() - self.started
        rate = (self.done + self.failed) / secs if secs > 0 else 0.0
        eta = f"{(self.total - finished) / rate:.0f} s" if rate > 0 else "?"
        if self.quiet:
            return
        if not self.tty:
            what = f"done {r['output']} ({r['seconds']:.2f} s)" if r["status"] == "done" else f"FAILED {r['error']}"
            print(f"[{finished}/{self.total}] {what}", file=sys.stderr)
            return
        if r["status"] != "done":
            print(f"\r\x1b[2KFAILED {r['error']}", file=sys.stderr)
        filled = finished * 30 // max(self.total, 1)
        print(f"\r\x1b[2K[{'#' * filled}{'-' * (30 - filled)}] {finished}/{self.total} done {self.done} skipped "
              f"{self.skipped} failed {self.failed}  {rate:.2f} files/s  ETA {eta}", end="", file=sys.stderr, flush=True)

    def finish(self) -> None:
        if self.tty and not self.quiet:
            print(file=sys.stderr)


def run(plan: dict[str, Any], *, dask: str, jobs: int | None = None, timeout_secs: float = 600.0,
        quiet: bool = False) -> dict[str, Any]:
    """Runs a plan's conversions on Dask (`dask` is a scheduler address or "local") and
    appends their records and a summary to the plan's report; returns the summary."""
    from distributed import Client, LocalCluster, as_completed

    items = plan["items"]
    todo = [i for i in items if i["action"] == "convert"]
    skipped = sum(1 for i in items if i["action"] == "skip")
    report = Report(plan["report"])
    progress = _Progress(len(items), skipped, quiet)
    started = time.perf_counter()
    quarantined = 0
    for it in items:
        if it["action"] == "reject":
            r = _failed(it, f"{it['input']}: {it['reason']}")
            report.append(r)
            progress.file(r)
        elif it["action"] == "quarantine":  # failed too often with this key: left, unrecorded
            print(f"quarantined {it['input']}: {it['reason']}", file=sys.stderr)
            quarantined += 1
    cores = os.cpu_count() or 1
    cluster = None
    if dask == "local":
        n = max(1, jobs or cores)
        threads = max(1, cores // n)
        # One thread per worker process; the engine's own threads sized so that
        # workers × threads ≈ cores.
        cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=None,
                               env={"RAYON_NUM_THREADS": str(threads),
                                    # usd-core's and numpy's threads too, as the local
                                    # runner's (their idle threads spin).
                                    "PXR_WORK_THREAD_LIMIT": os.environ.get("PXR_WORK_THREAD_LIMIT", str(threads)),
                                    "OPENBLAS_NUM_THREADS": os.environ.get("OPENBLAS_NUM_THREADS", "1")})
        client = Client(cluster)
    else:
        client = Client(dask)
    try:
        workers = sum(client.nthreads().values())
        job = {k: plan.get(k) for k in ("grammar", "method", "self_contained", "min_confidence", "limits")}
        futures = [client.submit(convert_task, it, job, timeout_secs,
                                 key=f"scenegrammar-batch-{it['key']}", pure=False) for it in todo]
        for fut in as_completed(futures):
            try:
                r = fut.result()
            except Exception as exc:  # the worker died (memory, signal): the file fails alone
                it = todo[futures.index(fut)]
                r = _failed(it, f"{it['input']}: the Dask task failed: {exc}")
            report.append(r)
            progress.file(r)
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
    progress.finish()
    seconds = time.perf_counter() - started
    summary = {
        "format": REPORT_FORMAT, "record": "summary", "total": len(items), "done": progress.done,
        "skipped": skipped, "failed": progress.failed, "quarantined": quarantined, "seconds": seconds,
        "files_per_sec": progress.done / seconds if seconds > 0 else 0.0, "runner": "dask",
        "workers": workers, "finished_unix": time.time(),
    }
    report.append(summary)
    report.close()
    return summary


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m scenegrammar.batch", description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--dask", required=True, metavar="ADDRESS", help="scheduler address (tcp://host:8786) or 'local'")
    p.add_argument("--scenegrammar", metavar="BIN", help="the scenegrammar binary that plans the batch")
    p.add_argument("--jobs", type=int, default=None, help="with --dask local: worker processes (default: cores)")
    p.add_argument("--timeout", type=float, default=600.0, help="per-file limit in seconds")
    p.add_argument("--quiet", action="store_true")
    p.add_argument("--json", action="store_true", help="print the run's summary record on stdout")
    args, plan_args = p.parse_known_args(argv)
    plan_args = [a for a in plan_args if a != "--"]
    if not plan_args:
        p.error("no inputs: pass INPUTS... --out DIR as to `scenegrammar batch`")
    plan = get_plan(_find_binary(args.scenegrammar), plan_args)
    n = len(plan["items"])
    if not args.quiet:
        todo = sum(1 for i in plan["items"] if i["action"] == "convert")
        print(f"batch (dask {args.dask}): {n} files ({todo} to convert) → {plan['out_dir']}", file=sys.stderr)
    s = run(plan, dask=args.dask, jobs=args.jobs, timeout_secs=args.timeout, quiet=args.quiet)
    print(f"batch: {s['done']} done, {s['skipped']} skipped, {s['failed']} failed, {s['quarantined']} quarantined "
          f"of {s['total']} in {s['seconds']:.1f} s ({s['files_per_sec']:.2f} files/s); report {plan['report']}",
          file=sys.stderr)
    if args.json:
        print(json.dumps(s))
    return 1 if s["failed"] or s["quarantined"] else 0


if __name__ == "__main__":
    sys.exit(main())
