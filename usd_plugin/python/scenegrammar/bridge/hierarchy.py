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


DEFAULT_TAXONOMY = "class"
GROUP_TAXONOMY = "scenegrammar_group"
"""The taxonomy author writes groups' labels in; read as well as the chosen one."""


def is_label_attribute(name: str) -> bool:
    """Whether an attribute holds a label in some convention, whatever its taxonomy (what
    author blocks on the input's prims, so that old labels cannot disagree with new ones)."""
    return name == LABEL_ATTR or name.startswith("semantics:labels:") or (
        name.startswith("semantic:") and name.endswith(":params:semanticData") and name.count(":") == 3)


def label_attributes(prim: Usd.Prim, taxonomy: str = DEFAULT_TAXONOMY) -> list[Usd.Attribute]:
    """The prim's authored label attributes in every convention read: `semantic:label`;
    UsdSemantics' `semantics:labels:<taxonomy>` and `semantics:labels:scenegrammar_group`
    (the `SemanticsLabelsAPI` Isaac Sim's Replicator writes); Isaac's older `SemanticsAPI`,
    `semantic:<instance>:params:semanticData` where that instance's `semanticType` is the
    taxonomy. Blocked values are left out."""
    out = []
    for attr in prim.GetAuthoredPropertiesInNamespace("semantic"):
        name = attr.GetName()
        if not isinstance(attr, Usd.Attribute) or not attr.HasAuthoredValue():
            continue
        if name == LABEL_ATTR:
            out.append(attr)
        elif name.endswith(":params:semanticData") and name.count(":") == 3:
            kind = prim.GetAttribute(name.replace(":semanticData", ":semanticType"))
            if kind and kind.Get() == taxonomy:
                out.append(attr)
    for t in dict.fromkeys((taxonomy, GROUP_TAXONOMY)):
        attr = prim.GetAttribute(f"semantics:labels:{t}")
        if attr and attr.HasAuthoredValue():
            out.append(attr)
    return out


def label_of(prim: Usd.Prim, taxonomy: str = DEFAULT_TAXONOMY) -> str | None:
    """The prim's label ([`label_attributes`]), or None when no convention gives one.
    Raises BridgeError, naming the prim, for a label that is not a string or token (or a
    list of one), that holds a control character, or that two conventions disagree on."""
    where = prim.GetStage().GetRootLayer().identifier
    found: dict[str, str] = {}
    for attr in label_attributes(prim, taxonomy):
        value = attr.Get()
        name = attr.GetName()
        if value is not None and not isinstance(value, str):
            if name == LABEL_ATTR:
                raise BridgeError(where, f"{prim.GetPath()}: {name} must be a string, found {type(value).__name__}")
            values = list(value) if hasattr(value, "__len__") and all(isinstance(v, str) for v in value) else None
            if values is None or len(set(values)) > 1:
                what = f"{len(set(values))} different labels" if values else f"a {type(value).__name__}"
                raise BridgeError(where, f"{prim.GetPath()}: {name} must hold one label, found {what}")
            value = values[0] if values else None
        if any(unicodedata.category(c) == "Cc" for c in value or ""):
            # As the engine refuses it in a leaves file's truth; found here, the message names
            # the stage rather than the engine's temporary leaves file.
            raise BridgeError(where, f"{prim.GetPath()}: {name} {value!r} holds a control character")
        if value:
            found[name] = value
    if len(set(found.values())) > 1:
        said = ", ".join(f"{name} {value!r}" for name, value in found.items())
        raise BridgeError(where, f"{prim.GetPath()}: its labels disagree ({said}); make them one label")
    return next(iter(found.values()), None)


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

    def __init__(self, taxonomy: str = DEFAULT_TAXONOMY, *, tolerant: bool = False) -> None:
        """`tolerant`: a bad label ([`label_of`] raises) counts as none and the first such
        error is kept in `bad`, for readers that need no annotation (a parse, author)."""
        self._chains: dict[str, tuple[ChainLink, ...]] = {}
        self.taxonomy = taxonomy
        self.tolerant = tolerant
        self.bad: BridgeError | None = None

    def _label(self, prim: Usd.Prim) -> str | None:
        try:
            return label_of(prim, self.taxonomy)
        except BridgeError as exc:
            if not self.tolerant:
                raise
            self.bad = self.bad or exc
            return None

    def chain(self, prim: Usd.Prim) -> tuple[ChainLink, ...]:
        pending, hit = uncached_ancestors(prim, self._chains)
        base: tuple[ChainLink, ...] = hit if hit is not None else ()
        for path, p in pending:
            label = self._label(p)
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
            label = self._label(p)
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
    entries: Sequence[TruthEntry], *, path: str, lenient: bool = False, prims: bool = False
) -> tuple[dict[str, Any] | None, set[str]]:
    """The true hierarchy over `entries`, and the ids of leaves dropped in lenient mode.
    With `prims` each node also names its prim (`"prim"`, not in the leaves schema: for
    readers in memory, such as the review page, that read more of the prim).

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
        out = convert_bare(node)
        if out is not None and prims:
            out["prim"] = _fmt(node.key)
        return out

    def convert_bare(node: _Node) -> dict[str, Any] | None:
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
    confidence = node.get("confidence")
    if confidence is not None and not (_is_number(confidence) and 0 <= confidence <= 1):
        raise BridgeError(path, f"{where}.confidence: must be a number in [0, 1]")
