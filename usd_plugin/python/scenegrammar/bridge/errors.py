"""The one exception type of the bridge: bad input, named by file and problem."""

from __future__ import annotations

import os


class BridgeError(Exception):
    """Raised for input the bridge refuses: a missing or non-USD file, a stage with no
    meshes, a mesh with bad indices or non-finite points, a malformed hierarchy, a leaf
    id that is not in the stage. The CLI prints it as ``error: <path>: <problem>`` and
    exits with status 2; anything else is a bug (status 1)."""

    def __init__(self, path: str | os.PathLike[str] | None, problem: str) -> None:
        self.path = None if path is None else os.fspath(path)
        self.problem = problem
        super().__init__(f"{self.path}: {problem}" if self.path else problem)
