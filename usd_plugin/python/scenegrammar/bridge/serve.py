"""The bridge as a long-lived process: one interpreter start and one usd-core import for
many commands (`python -m scenegrammar.bridge serve`).

Each request is one JSON line on stdin, ``{"argv": ["export", "--manifest=...", ...]}``,
the command line the engine would otherwise start a process with; each reply is one JSON
line on the process's original stdout, ``{"code": 0, "stdout": "...", "stderr": "..."}``:
what that process would have exited with and printed. File descriptors 1 and 2 point at
temporary files while a command runs, so usd-core's own diagnostics (written by C++ to
fd 2, not through `sys.stderr`) are captured too, and a reply is the same bytes a
separate process would have given. Between commands fd 1 is /dev/null, so no stray print
can corrupt the reply channel. The process ends at the end of its input.
"""

from __future__ import annotations

import contextlib
import gc
import json
import os
import sys
import tempfile
import traceback
from collections.abc import Callable, Iterator
from typing import IO


@contextlib.contextmanager
def _captured(out: IO[bytes], err: IO[bytes]) -> Iterator[None]:
    """fd 1 and fd 2 redirected to `out` and `err` for the block."""
    sys.stdout.flush()
    sys.stderr.flush()
    saved = os.dup(1), os.dup(2)
    os.dup2(out.fileno(), 1)
    os.dup2(err.fileno(), 2)
    try:
        yield
    finally:
        sys.stdout.flush()
        sys.stderr.flush()
        os.dup2(saved[0], 1)
        os.dup2(saved[1], 2)
        os.close(saved[0])
        os.close(saved[1])


def _read(f: IO[bytes]) -> str:
    f.seek(0)
    return f.read().decode("utf-8", errors="replace")


def _exit_code(exc: SystemExit) -> int:
    if exc.code is None:
        return 0
    if isinstance(exc.code, int):
        return exc.code
    print(exc.code, file=sys.stderr)
    return 1


def _loaded_layers() -> set[str]:
    from pxr import Sdf

    return {layer.identifier for layer in Sdf.Layer.GetLoadedLayers()}


def run_captured(command: Callable[[list[str]], int], argv: list[str]) -> dict[str, object]:
    """`command(argv)` with everything it writes to fd 1 and 2 captured: the reply."""
    before = _loaded_layers()
    with tempfile.TemporaryFile() as out, tempfile.TemporaryFile() as err:
        with _captured(out, err):
            try:
                code = command(argv)
            except SystemExit as exc:
                code = _exit_code(exc)
            except BaseException:  # a bug: as an uncaught exception would end a process
                traceback.print_exc()
                code = 1
        reply = {"code": code, "stdout": _read(out), "stderr": _read(err)}
    # A command's stages and layers are released before the next command opens them (a
    # layer still loaded would be reused, not read again). Reference counting frees them
    # at once; the cycle collector, a sixth of the bridge's time on small files when run
    # after every command, runs only when a layer this command loaded is still loaded.
    if _loaded_layers() - before:
        gc.collect()
    return reply


def serve(command: Callable[[list[str]], int]) -> int:
    """Answers requests on stdin until it ends."""
    replies = os.fdopen(os.dup(1), "w", encoding="utf-8")
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, 1)
    os.close(devnull)
    for line in sys.stdin:
        if not line.strip():
            continue
        try:
            argv = json.loads(line)["argv"]
            if not isinstance(argv, list) or not all(isinstance(a, str) for a in argv):
                raise TypeError("argv is not a list of strings")
            if argv[:1] == ["serve"]:
                raise ValueError("serve does not nest")
        except (ValueError, KeyError, TypeError) as exc:
            reply: dict[str, object] = {"code": 1, "stdout": "", "stderr": f"error: bridge serve: bad request ({exc})\n"}
        else:
            reply = run_captured(command, argv)
        replies.write(json.dumps(reply) + "\n")
        replies.flush()
    return 0
