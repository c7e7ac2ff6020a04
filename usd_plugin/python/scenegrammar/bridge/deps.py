"""The files a stage depends on: its root layer and every layer reached through
sublayers, references and payloads, found by reading layers only (no composition), so
that the engine can refuse an output that would replace one of them before doing any
work (crates/core/src/guard.rs holds the check; this only lists)."""

from __future__ import annotations

import os
from pathlib import Path

from pxr import Sdf, Tf


def dependencies(stage_path: str | os.PathLike[str]) -> list[str]:
    """Absolute paths of the existing files behind `stage_path`'s layer stack and its
    composition arcs, the stage itself first, each once. A layer that cannot be opened is
    still listed (it is a file the user has) but not followed; an arc to a missing file
    is left out (the export reports it)."""
    root = Path(stage_path).absolute()
    seen: list[str] = []
    todo = [str(root)]
    while todo:
        path = todo.pop()
        if path in seen or not os.path.isfile(path):
            continue
        seen.append(path)
        try:
            layer = Sdf.Layer.FindOrOpen(path)
        except Tf.ErrorException:
            layer = None
        if layer is None:
            continue
        for dep in layer.GetCompositionAssetDependencies():
            resolved = layer.ComputeAbsolutePath(dep)
            # Package-relative paths (a.usdz[b.usdc]) live inside the package file.
            todo.append(resolved.split("[", 1)[0] if resolved.endswith("]") else resolved)
    return seen
