"""The long-lived bridge (`python -m scenegrammar.bridge serve`): each command's reply is
what a process of its own would have exited with and printed, usd-core's own diagnostics
included, and a bad request is answered without ending the server."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

from conftest import PY_SRC, REPO

EXAMPLE = REPO / "examples" / "raw_bedroom.usda"


def env() -> dict[str, str]:
    return dict(os.environ, PYTHONPATH=os.pathsep.join([str(PY_SRC), os.environ.get("PYTHONPATH", "")]))


def alone(argv: list[str]) -> dict:
    p = subprocess.run([sys.executable, "-m", "scenegrammar.bridge", *argv], capture_output=True, text=True, env=env())
    return {"code": p.returncode, "stdout": p.stdout, "stderr": p.stderr}


def served(requests: list[str]) -> tuple[list[dict], subprocess.CompletedProcess]:
    p = subprocess.run([sys.executable, "-m", "scenegrammar.bridge", "serve"], input="".join(r + "\n" for r in requests),
                       capture_output=True, text=True, env=env(), timeout=300)
    return [json.loads(line) for line in p.stdout.splitlines()], p


def test_each_reply_is_what_a_process_of_its_own_gives(tmp_path):
    (tmp_path / "not_usd.usda").write_text("this is not a USD file\n")
    (tmp_path / "cut.usda").write_text('#usda 1.0\ndef Xform "World" {\n')
    def commands(out: Path) -> list[list[str]]:
        return [
            ["check"],
            ["export", f"--output={out / 'room.leaves.json'}", "--", str(EXAMPLE)],
            ["export", f"--output={out / 'bad.leaves.json'}", "--", str(tmp_path / "not_usd.usda")],
            ["export", f"--output={out / 'cut.leaves.json'}", "--", str(tmp_path / "cut.usda")],
            ["export", f"--output={out / 'none.leaves.json'}", "--", str(tmp_path / "missing.usda")],
            ["deps", "--", str(EXAMPLE)],
            ["author", "--", str(EXAMPLE)],  # a usage error: exit 2 from argparse
        ]
    (tmp_path / "a").mkdir()
    (tmp_path / "s").mkdir()
    expected = [alone(argv) for argv in commands(tmp_path / "a")]
    replies, p = served([json.dumps({"argv": argv}) for argv in commands(tmp_path / "s")])
    assert p.returncode == 0, p.stderr
    assert [r["code"] for r in expected] == [0, 0, 2, 2, 2, 0, 2], expected
    for want, got in zip(expected, replies, strict=True):
        assert got == json.loads(json.dumps(want).replace(str(tmp_path / "a"), str(tmp_path / "s")))
    assert (tmp_path / "s" / "room.leaves.json").read_bytes() == (tmp_path / "a" / "room.leaves.json").read_bytes()


def test_a_bad_request_gets_an_error_reply_and_the_server_goes_on():
    replies, p = served(["not json", json.dumps({"argv": "check"}), json.dumps({"argv": ["serve"]}),
                         json.dumps({"argv": ["check"]})])
    assert p.returncode == 0, p.stderr
    assert [r["code"] for r in replies] == [1, 1, 1, 0]
    assert all("bad request" in r["stderr"] for r in replies[:3])
    assert json.loads(replies[3]["stdout"])["bridge"]


def test_a_stage_changed_on_disk_between_commands_is_read_again(tmp_path):
    """A layer the server kept loaded would be reused, not read: each command's stages
    are released when it returns."""
    stage = tmp_path / "room.usda"
    stage.write_text(EXAMPLE.read_text())
    p = subprocess.Popen([sys.executable, "-m", "scenegrammar.bridge", "serve"], stdin=subprocess.PIPE,
                         stdout=subprocess.PIPE, text=True, env=env())
    assert p.stdin and p.stdout

    def export(name: str) -> int:
        out = tmp_path / name
        assert p.stdin and p.stdout
        p.stdin.write(json.dumps({"argv": ["export", f"--output={out}", "--", str(stage)]}) + "\n")
        p.stdin.flush()
        assert json.loads(p.stdout.readline())["code"] == 0
        return len(json.loads(out.read_text())["leaves"])

    try:
        first = export("first.leaves.json")
        # The same file, one mesh fewer: the first Mesh prim made a plain Xform.
        text = stage.read_text()
        stage.write_text(text.replace('def Mesh "', 'def Xform "', 1))
        assert export("second.leaves.json") == first - 1
    finally:
        p.stdin.close()
        p.wait(timeout=60)
