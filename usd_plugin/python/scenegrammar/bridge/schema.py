"""Registers the codeless USD schema of the attributes the bridge authors.

`ScenegrammarNodeAPI` (schemas/usd/schema.usda) documents `semantic:label`, `semantic:confidence`,
`semantic:energy`, `semantic:areaShare` and `semantic:sourcePath`. usd-core builds its
schema registry once, on first use, so the plugin must be registered before any stage
is opened: importing `scenegrammar.bridge` does it. If the registry was built before
(pxr used first), authoring still works -- the attributes are created with explicit
types and the API name is written with `AddAppliedSchema` -- but usd-core will not know
their documentation; `registered()` tells which case holds.
"""

from __future__ import annotations

import os
from pathlib import Path

API_NAME = "ScenegrammarNodeAPI"
"""The applied API schema's identifier, as it appears in `apiSchemas`."""

LABEL_ATTR = "semantic:label"
ENERGY_ATTR = "semantic:energy"
AREA_SHARE_ATTR = "semantic:areaShare"
SOURCE_PATH_ATTR = "semantic:sourcePath"
PARSED_AS_ATTR = "semantic:parsedAs"
CONFIDENCE_ATTR = "semantic:confidence"

ENV_DIR = "SCENEGRAMMAR_USD_SCHEMA_DIR"


def schema_dir() -> Path | None:
    """The directory holding plugInfo.json: $SCENEGRAMMAR_USD_SCHEMA_DIR, else a copy
    inside the installed package (`scenegrammar/usd_schema`), else the repository's
    `schemas/usd` (running from a checkout)."""
    candidates = []
    if os.environ.get(ENV_DIR):
        candidates.append(Path(os.environ[ENV_DIR]))
    here = Path(__file__).resolve().parent
    candidates.append(here.parent / "usd_schema")
    candidates.append(here.parents[3] / "schemas" / "usd")
    for c in candidates:
        if (c / "plugInfo.json").is_file():
            return c
    return None


_REGISTERED: bool | None = None


def register() -> bool:
    """Register the plugin with usd-core (idempotent). Returns whether usd-core's schema
    registry knows `ScenegrammarNodeAPI` afterwards."""
    global _REGISTERED
    if _REGISTERED is not None:
        return _REGISTERED
    from pxr import Plug, Usd

    d = schema_dir()
    if d is not None:
        try:
            Plug.Registry().RegisterPlugins(str(d))
        except Exception:  # a clash with an already registered copy is harmless
            pass
    _REGISTERED = Usd.SchemaRegistry().FindAppliedAPIPrimDefinition(API_NAME) is not None
    return _REGISTERED


def registered() -> bool:
    """Whether usd-core knows the schema (after `register()`)."""
    return bool(register())
