"""The one exception type of the bridge (bad input, named by file and problem), and how
the bridge's command lines print what went wrong: one bounded line each."""

from __future__ import annotations

import contextlib
import contextvars
import os
import sys
import traceback
from collections.abc import Iterator

from ..errors import InputError

MAX_CHARS = 500
"""The longest message printed, as the engine's `message::MAX_CHARS`. The engine reads
the bridge's stderr line by line and passes on only lines that start with `warning: ` or
`error: `, so a message must be one line; one usd-core diagnostic can span many lines
and hundreds of kilobytes."""


class BridgeError(InputError):
    """Raised for input the bridge refuses: a missing or non-USD file, a stage with no
    meshes, a mesh with bad indices or non-finite points, a malformed hierarchy, a leaf
    id that is not in the stage. The CLI prints it as ``error: <path>: <problem>`` and
    exits with status 2; anything else is a bug (status 1). A `scenegrammar.InputError`."""

    def __init__(self, path: str | os.PathLike[str] | None, problem: str) -> None:
        self.path = None if path is None else os.fspath(path)
        self.problem = problem
        super().__init__(f"{self.path}: {problem}" if self.path else problem)


_strict = False
_collected: contextvars.ContextVar[list[str] | None] = contextvars.ContextVar("warnings", default=None)


def set_strict(on: bool) -> None:
    """With `--strict`, every warning about the input is an error: `warn` raises, before
    any output is written (outputs are renamed into place only at the end)."""
    global _strict
    _strict = on


def warn(path: str | os.PathLike[str], message: str) -> None:
    """One `warning:` line; usd-core diagnostics in `message` span lines (a cycle's arcs),
    and the engine passes on only the first line of each."""
    if _strict:  # the message cut to leave room for the note (and `error: PATH: `, a cut's note)
        note = " (a warning; --strict makes it an error)"
        budget = max(100, MAX_CHARS - len(note) - len(os.fspath(path)) - 70)
        raise BridgeError(path, one_line(message, budget) + note)
    line = one_line(f"warning: {os.fspath(path)}: {message}")
    collected = _collected.get()
    if collected is None:
        print(line, file=sys.stderr)
    elif line not in collected:
        collected.append(line)


@contextlib.contextmanager
def collecting_warnings() -> Iterator[list[str]]:
    """Warnings inside the block go to the yielded list (each once) instead of stderr:
    for a batch task's report record. Per thread and task, as Dask runs several."""
    collected: list[str] = []
    token = _collected.set(collected)
    try:
        yield collected
    finally:
        _collected.reset(token)


def one_line(text: str, max_chars: int = MAX_CHARS) -> str:
    """`text` with every run of white space (newlines included) made one space, cut to
    `max_chars` with a note of how much was cut, unless SCENEGRAMMAR_DEBUG is set."""
    joined = " ".join(text.split())
    if len(joined) <= max_chars or debug():
        return joined
    return f"{joined[:max_chars]}… ({len(joined) - max_chars} more characters; SCENEGRAMMAR_DEBUG=1 shows them)"


def debug() -> bool:
    """SCENEGRAMMAR_DEBUG set to anything but empty or 0, as the engine reads it."""
    return os.environ.get("SCENEGRAMMAR_DEBUG", "0") not in ("", "0")


def report_bad_input(exc: BridgeError) -> None:
    """Print refused input as one bounded `error:` line (a usd-core diagnostic in the
    problem can span lines, and the engine passes on only the first)."""
    print(one_line(f"error: {exc}"), file=sys.stderr)


def report_internal(path: str | os.PathLike[str], exc: BaseException) -> None:
    """Print a bug as one `error:` line (the traceback only with SCENEGRAMMAR_DEBUG)."""
    if debug():
        traceback.print_exc()
    msg = one_line(str(exc)) or type(exc).__name__
    print(f"error: {os.fspath(path)}: internal error ({type(exc).__name__}): {msg}", file=sys.stderr)
