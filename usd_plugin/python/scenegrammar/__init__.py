"""scenegrammar: consistent scene graphs from a probabilistic grammar (Liu et al. 2014).

The compiled engine (`scenegrammar._engine`) is imported lazily by whoever needs it,
so that the pure-Python usd-core bridge (`scenegrammar.bridge`) works without it.
Every error raised is a `scenegrammar.Error` (`InputError` for refused input,
`InternalError` for a bug).
"""

from __future__ import annotations

from .errors import Error, InputError, InternalError

__all__ = ["Error", "InputError", "InternalError", "__version__", "bridge"]


def __getattr__(name: str) -> str:
    """`__version__`, looked up on first use: the installed package's, else the compiled
    engine's (a checkout), without importing either at start-up."""
    if name != "__version__":
        raise AttributeError(f"module 'scenegrammar' has no attribute {name!r}")
    from importlib import metadata

    try:
        version = metadata.version("scenegrammar")
    except metadata.PackageNotFoundError:
        try:
            from . import _engine

            version = _engine.version()
        except ImportError:
            version = "unknown"
    globals()["__version__"] = version
    return version
