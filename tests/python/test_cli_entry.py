"""The wheel's `scenegrammar` entry point (`scenegrammar._cli`). The installed wheel itself
is tested by scripts/test-wheel; here, a package without the binary (a checkout's) says so
and exits non-zero, and one with it runs it with this interpreter as its bridge."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

from conftest import PY_SRC, REPO


def run_entry(package_root: Path, *args: str) -> subprocess.CompletedProcess[str]:
    env = {k: v for k, v in os.environ.items() if k != "SCENEGRAMMAR_PYTHON"}
    env["PYTHONPATH"] = str(package_root)
    code = "from scenegrammar import _cli; _cli.main()"
    return subprocess.run([sys.executable, "-c", code, *args], env=env, capture_output=True, text=True,
                          cwd=package_root)


def test_a_package_without_the_binary_says_so():
    assert not (PY_SRC / "scenegrammar" / "_bin").exists(), "scripts/build-wheel leaves no binary in the checkout"
    p = run_entry(PY_SRC, "--version")
    assert p.returncode == 1
    assert "carries no engine binary" in p.stderr and "_bin/scenegrammar" in p.stderr, p.stderr


def test_the_packaged_binary_runs_with_this_interpreter_as_its_bridge(tmp_path):
    package = tmp_path / "site" / "scenegrammar"
    shutil.copytree(PY_SRC / "scenegrammar", package, ignore=shutil.ignore_patterns("__pycache__", "_engine*"))
    (package / "_bin").mkdir()
    shutil.copy2(REPO / "target" / "release" / "scenegrammar", package / "_bin" / "scenegrammar")
    p = run_entry(tmp_path / "site", "--version")
    assert p.returncode == 0, p.stderr
    assert "usd-core" in p.stdout and sys.executable in p.stdout, p.stdout
