"""scenegrammar: consistent scene graphs from a probabilistic grammar (Liu et al. 2014).

The compiled engine (`scenegrammar._engine`) is imported lazily by whoever needs it,
so that the pure-Python usd-core bridge (`scenegrammar.bridge`) works without it.
"""

__all__ = ["bridge"]
