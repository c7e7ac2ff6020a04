"""The usd-core bridge: USD stages to leaves files (export) and hierarchies back to
labeled USD stages (author). Importing it registers scenegrammar's USD schema, which
must happen before usd-core first builds its schema registry."""

from . import schema as _schema

_schema.register()

from .author import author_stage  # noqa: E402
from .errors import BridgeError  # noqa: E402
from .export import export_stage, export_to_file, write_json_atomic  # noqa: E402

BRIDGE_VERSION = "1"

__all__ = ["BRIDGE_VERSION", "BridgeError", "author_stage", "export_stage", "export_to_file", "write_json_atomic"]
