"""`scripts/reproduce --quick` end to end: tiny datasets, split protocols, every figure's
table and plot, the example parses and results.md. Checks the pipeline, not the numbers
(about 2 minutes on 2 cores; deselect with `-m "not slow"`)."""

from __future__ import annotations

import json
import re
import subprocess
import sys

import numpy as np
import pytest
from conftest import REPO
from PIL import Image

BIN = REPO / "target" / "release" / "scenegrammar"

pytestmark = [
    pytest.mark.slow,
    pytest.mark.skipif(not BIN.is_file(), reason="target/release/scenegrammar is missing: run `cargo build --release`"),
]

FIGURES = ["Figure 6", "Figure 7", "Figure 8", "Figure 9", "Figure 10", "Figure 11", "Figure 12", "Figure 13",
           "Figure 14"]


def test_quick_reproduction_writes_every_figure(tmp_path):
    out, data = tmp_path / "docs", tmp_path / "datasets"
    p = subprocess.run([sys.executable, str(REPO / "scripts" / "reproduce.py"), "--quick", "--out", str(out),
                        "--datasets", str(data)], capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, p.stderr[-4000:]
    md = (out / "results.md").read_text()
    for fig in FIGURES:
        assert f"## {fig} " in md, f"{fig} missing from results.md"
    assert md.count("**Paper:**") >= 8, "every measured figure quotes the paper"
    assert "scenegrammar eval datasets/" in md, "commands are listed"
    images = re.findall(r"!\[[^\]]*\]\((img/results/[^)]+\.png)\)", md)
    assert len(images) >= 11, images
    for rel in images:
        img = Image.open(out / rel)
        img.verify()
        img = Image.open(out / rel)
        assert img.width > 300 and img.height > 200, (rel, img.size)
        assert len({tuple(p) for p in np.asarray(img.convert("RGB").resize((64, 64))).reshape(-1, 3)}) > 5, f"{rel} looks blank"
    summaries = json.loads((out / "img" / "results" / "summaries.json").read_text())
    assert {"bedroom", "bedroom-overseg", "small-bedroom"} <= set(summaries)
    # A second run reuses every cached eval and gives the same tables.
    p2 = subprocess.run([sys.executable, str(REPO / "scripts" / "reproduce.py"), "--quick", "--out", str(out),
                         "--datasets", str(data)], capture_output=True, text=True, timeout=600)
    assert p2.returncode == 0, p2.stderr[-4000:]
    md2 = (out / "results.md").read_text()
    strip = lambda t: re.sub(r"took [0-9.]+ min|\([0-9]+ of [0-9]+ reused|assembled in [0-9.]+ min|# [0-9.]+ s", "", t)  # noqa: E731
    assert strip(md2) == strip(md)
