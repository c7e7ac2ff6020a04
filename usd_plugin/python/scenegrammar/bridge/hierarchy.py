"""The annotated-USD convention: `semantic:label` prims into the true hierarchy.

docs/formats.md: a prim with a string `semantic:label` is a node; its semantic parent is
its nearest labeled ancestor; a labeled mesh is an object with one leaf; a labeled prim
whose subtree holds meshes but no labeled prims is an object whose meshes are its
subparts; other labeled prims are groups; the topmost labeled prim is the root (the
scene type). Export uses this to write `truth`; author writes stages that read back
through it to the hierarchy it was given. Hierarchy files themselves are read and checked
here too, once for author and render.
"""

from __future__ import annotations

import json
import math
import os
import unicodedata
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TypeVar

from pxr import Usd

from .errors import BridgeError, warn
from .schema import LABEL_ATTR

HIERARCHY_FORMAT = "scenegrammar.hierarchy/1"

NodeKey = tuple[str, int | None]
"""A labeled prim's path, with the PointInstancer instance index for prims inside a
prototype (each instance carries its own copy of the prototype's labels)."""


@dataclass(frozen=True)
class ChainLink:
    key: NodeKey
    label: str


def label_of(prim: Usd.Prim) -> str | None:
    """The prim's `semantic:label`, or None when it is unauthored, blocked or empty.
    Raises BridgeError for a label that is not a string or holds a control character."""
    attr = prim.GetAttribute(LABEL_ATTR)
    if not attr or not attr.HasAuthoredValue():
        return None
    value = attr.Get()
    if value is None:
        return None
    if not isinstance(value, str):
        raise BridgeError(
            prim.GetStage().GetRootLayer().identifier,
            f"{prim.GetPath()}: {LABEL_ATTR} must be a string, found {type(value).__name__}",
        )
    if any(unicodedata.category(c) == "Cc" for c in value):
        # As the engine refuses it in a leaves file's truth; found here, the message names
        # the stage rather than the engine's temporary leaves file.
        raise BridgeError(
            prim.GetStage().GetRootLayer().identifier,
            f"{prim.GetPath()}: {LABEL_ATTR} {value!r} holds a control character",
        )
    return value or None


T = TypeVar("T")


def uncached_ancestors(prim: Usd.Prim, cache: dict[str, T]) -> tuple[list[tuple[str, Usd.Prim]], T | None]:
    """`prim` and its ancestors below the nearest one whose path is in `cache`, outermost
    first, with that one's cached value (None if there is none). A loop, not recursion: a
    prim hierarchy may be deeper than Python's stack."""
    pending: list[tuple[str, Usd.Prim]] = []
    p = prim
    while p and not p.IsPseudoRoot():
        path = str(p.GetPath())
        if path in cache:
            return pending[::-1], cache[path]
        pending.append((path, p))
        p = p.GetParent()
    return pending[::-1], None


class ChainCache:
    """Labeled ancestors (outermost first, the prim itself included) of prims, cached
    per path so that a traversal costs one label lookup per prim."""

    def __init__(self) -> None:
        self._chains: dict[str, tuple[ChainLink, ...]] = {}

    def chain(self, prim: Usd.Prim) -> tuple[ChainLink, ...]:
        pending, hit = uncached_ancestors(prim, self._chains)
        base: tuple[ChainLink, ...] = hit if hit is not None else ()
        for path, p in pending:
            label = label_of(p)
            base = base + (ChainLink((path, None), label),) if label else base
            self._chains[path] = base
        return base

    def instance_chain(
        self, instancer: Usd.Prim, prim: Usd.Prim, instance_index: int
    ) -> tuple[ChainLink, ...]:
        """Chain of `prim` inside a prototype of `instancer`, as seen by one instance:
        the instancer's own chain, then the labeled prims between the instancer and
        `prim`, keyed by the instance index."""
        inner: list[ChainLink] = []
        p = prim
        stop = instancer.GetPath()
        while p and p.GetPath() != stop and not p.IsPseudoRoot():
            label = label_of(p)
            if label:
                inner.append(ChainLink((str(p.GetPath()), instance_index), label))
            p = p.GetParent()
        return self.chain(instancer) + tuple(reversed(inner))


@dataclass
class TruthEntry:
    """One leaf as the hierarchy sees it."""

    leaf_id: str
    key: NodeKey  # the leaf prim itself (path, instance index)
    chain: tuple[ChainLink, ...]


@dataclass
class _Node:
    key: NodeKey
    label: str
    children: dict[NodeKey, "_Node"] = field(default_factory=dict)
    own_leaf: str | None = None  # set when this node is a labeled leaf
    direct_leaves: list[str] = field(default_factory=list)  # unlabeled meshes right below


def _fmt(key: NodeKey) -> str:
    return key[0] if key[1] is None else f"{key[0]}[{key[1]}]"


def build_truth(
    entries: Sequence[TruthEntry], *, path: str, lenient: bool = False
) -> tuple[dict[str, Any] | None, set[str]]:
    """The true hierarchy over `entries`, and the ids of leaves dropped in lenient mode.

    Returns (None, set()) when no leaf has a labeled ancestor (an unannotated stage).
    Raises BridgeError for a stage with several topmost labeled prims, for unlabeled
    meshes outside any object (not lenient), and for a labeled leaf with labeled
    prims below it."""
    if not any(e.chain for e in entries):
        return None, set()
    dropped: set[str] = set()
    roots: dict[NodeKey, _Node] = {}
    for e in entries:
        if not e.chain:
            _refuse(path, f"unlabeled mesh {e.leaf_id} is not under the labeled root", lenient)
            dropped.add(e.leaf_id)
            continue
        level = roots
        node = None
        for link in e.chain:
            node = level.get(link.key)
            if node is None:
                node = level[link.key] = _Node(link.key, link.label)
            level = node.children
        assert node is not None
        if node.key == e.key:
            node.own_leaf = e.leaf_id
        else:
            node.direct_leaves.append(e.leaf_id)
    if len(roots) > 1:
        names = ", ".join(_fmt(k) for k in list(roots)[:4])
        raise BridgeError(path, f"several topmost labeled prims ({names}); a scene has one root")

    def convert(node: _Node) -> dict[str, Any] | None:
        if node.own_leaf is not None:
            if node.children:
                raise BridgeError(path, f"labeled mesh {_fmt(node.key)} has labeled prims below it")
            return {"label": node.label, "leaves": [node.own_leaf]}
        if not node.children:
            return {"label": node.label, "leaves": list(node.direct_leaves)}
        for leaf in node.direct_leaves:
            _refuse(
                path,
                f"unlabeled mesh {leaf} lies directly under group {_fmt(node.key)} "
                f"({node.label!r}), not under an object",
                lenient,
            )
            dropped.add(leaf)
        children = [c for c in (convert(ch) for ch in node.children.values()) if c]
        return {"label": node.label, "children": children} if children else None

    root = convert(next(iter(roots.values())))
    return root, dropped


def _refuse(path: str, problem: str, lenient: bool) -> None:
    if not lenient:
        raise BridgeError(path, problem + " (use --lenient to skip such meshes)")
    warn(path, f"{problem}; skipped")


def leaf_ids(node: dict[str, Any]) -> Iterable[str]:
    """All leaf ids under a hierarchy node, in tree order."""
    if "leaves" in node:
        yield from node["leaves"]
    for child in node.get("children", ()):
        yield from leaf_ids(child)


def _not_json(constant: str) -> Any:
    raise ValueError(f"{constant} is not a JSON number")


def read_json(path: str | os.PathLike[str]) -> Any:
    """A JSON file given to the bridge or to render (hierarchy, leaves). Strict:
    Python's json reads `NaN` and `Infinity`, which are not JSON (RFC 8259) and which no
    schema allows, as floats that would reach USD attributes and pictures."""
    p = Path(path)
    if not p.is_file():
        raise BridgeError(path, "no such file")
    try:
        with p.open(encoding="utf-8") as f:
            return json.load(f, parse_constant=_not_json)
    except (ValueError, UnicodeDecodeError) as exc:  # JSONDecodeError is a ValueError
        raise BridgeError(path, f"not valid JSON: {exc}") from None
    except OSError as exc:
        raise BridgeError(path, f"cannot read the file: {exc.strerror}") from None


def validate_hierarchy(doc: Any, path: str | os.PathLike[str]) -> dict[str, Any]:
    """Structural check of a hierarchy document (hierarchy.schema.json: format, the node
    tree, the total energy); returns its root node."""
    where = os.fspath(path)
    if not isinstance(doc, dict):
        raise BridgeError(where, "a hierarchy document must be a JSON object")
    if doc.get("format") != HIERARCHY_FORMAT:
        raise BridgeError(where, f"format must be {HIERARCHY_FORMAT!r}, found {doc.get('format')!r}")
    if "root" not in doc:
        raise BridgeError(where, "missing root")
    validate_node(doc["root"], "root", where)
    _check_energy(doc.get("energy"), "energy", where)
    return doc["root"]


def _is_number(x: Any) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)


def _check_energy(energy: Any, where: str, path: str) -> None:
    if energy is not None and not (isinstance(energy, dict) and _is_number(energy.get("total"))):
        raise BridgeError(path, f"{where}: must be an object with a finite numeric total")


def validate_node(node: Any, where: str, path: str) -> None:
    """Structural check of a hierarchy node (hierarchy.schema.json's node), with the
    JSON path of the first defect."""
    if not isinstance(node, dict):
        raise BridgeError(path, f"{where}: a node must be an object")
    label = node.get("label")
    if not isinstance(label, str) or not label:
        raise BridgeError(path, f"{where}.label: must be a non-empty string")
    has_children, has_leaves = "children" in node, "leaves" in node
    if has_children == has_leaves:
        raise BridgeError(path, f"{where}: a node has either children (a group) or leaves (an object)")
    if has_children:
        kids = node["children"]
        if not isinstance(kids, list) or not kids:
            raise BridgeError(path, f"{where}.children: must be a non-empty array")
        for i, child in enumerate(kids):
            validate_node(child, f"{where}.children[{i}]", path)
    else:
        leaves = node["leaves"]
        if not isinstance(leaves, list) or not leaves or not all(isinstance(x, str) and x for x in leaves):
            raise BridgeError(path, f"{where}.leaves: must be a non-empty array of leaf ids")
    _check_energy(node.get("energy"), f"{where}.energy", path)
    share = node.get("area_share")
    if share is not None and not _is_number(share):
        raise BridgeError(path, f"{where}.area_share: must be a finite number")
    parsed_as = node.get("parsed_as")
    if parsed_as is not None and not (isinstance(parsed_as, str) and parsed_as):
        raise BridgeError(path, f"{where}.parsed_as: must be a non-empty string")
