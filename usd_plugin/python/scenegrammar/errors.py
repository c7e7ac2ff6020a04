"""The exceptions scenegrammar raises, from one base: catch `scenegrammar.Error` for all of
them, `InputError` for input the tool refuses (it names the file or value and the
problem), `InternalError` for a bug. Pure Python: importing it needs neither usd-core nor
the compiled engine."""

from __future__ import annotations


class Error(Exception):
    """Base of every error scenegrammar raises."""


class InputError(Error, ValueError):
    """Input refused: a missing or malformed file, a bad stage, a bad argument. A
    `ValueError` too, as the engine's errors were before this hierarchy."""


class InternalError(Error, RuntimeError):
    """A bug of scenegrammar: please report it with the input."""
