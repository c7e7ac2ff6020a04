"""The usd-core bridge: USD stages to leaves files (export) and hierarchies back to
labeled USD stages (author). Importing it registers scenegrammar's USD schema, which
must happen before usd-core first builds its schema registry."""

import warnings as _warnings

from . import schema as _schema

if not _schema.register():
    _warnings.warn(
        "scenegrammar's USD schema (ScenegrammarNodeAPI) is not registered: usd-core built its schema registry "
        "before scenegrammar was imported. Outputs are still written, but usd-core will not document their "
        f"attributes; import scenegrammar before using pxr, or set PXR_PLUGINPATH_NAME={_schema.schema_dir()}",
        stacklevel=2)

from .author import author_into_layer, author_stage  # noqa: E402
from .errors import BridgeError  # noqa: E402
from .export import export_stage, export_to_file, write_json_atomic  # noqa: E402

BRIDGE_VERSION = "1"

__all__ = ["BRIDGE_VERSION", "BridgeError", "author_into_layer", "author_stage", "export_stage", "export_to_file", "write_json_atomic"]
