"""Author: a stage plus a hierarchy (schemas/hierarchy.schema.json) to a new labeled stage.

The new stage's root layer sublayers the input, so every non-leaf prim (materials,
lights, cameras) is kept at its own path and bindings keep resolving. The hierarchy
becomes Xforms under the input's default prim, a model hierarchy (assembly, groups,
components); each leaf is a new prim that references the input's leaf prim (for a point
instance, its prototype mesh), with its transform replaced by one matrix op that
reproduces its world transform exactly (usd-notes.md: the reference approach), and an
object that is a whole native instance stays an instance of the same prototype. The
input prims the move empties are deactivated in the new layer, at their top (native
instances above them are de-instanced first; moved point instances are deactivated by
id). The result reads back through the annotated-USD convention (hierarchy.py) to the
hierarchy it was given, and records how it was made in `customLayerData`.
"""

from __future__ import annotations

import json
import os
import shutil
import tempfile
from collections import defaultdict
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from pxr import Gf, Kind, Pcp, Sdf, Usd, UsdGeom, UsdSemantics, UsdShade, UsdUtils

from . import naming
from .errors import BridgeError, warn
from .export import DEFAULT_PURPOSES, LeafSource, collect_leaves, composition_text, open_stage, stage_frame
from .hierarchy import is_label_attribute, label_of, leaf_ids, read_json, validate_hierarchy
from .schema import API_NAME, AREA_SHARE_ATTR, CONFIDENCE_ATTR, ENERGY_ATTR, LABEL_ATTR, PARSED_AS_ATTR, SOURCE_PATH_ATTR

OBJECT_TAXONOMY = "class"
GROUP_TAXONOMY = "scenegrammar_group"
OUTPUT_EXTENSIONS = (".usda", ".usdc", ".usd", ".usdz")
_XFORM_SUFFIX = "scenegrammarWorld"


def load_leaves_source(path: str | os.PathLike[str]) -> dict[str, Any]:
    """The `source` record of a leaves file, without parsing its geometry when the file
    was written by export (which puts `source` before `leaves`)."""
    p = Path(path)
    if not p.is_file():
        raise BridgeError(path, "no such file")
    with p.open(encoding="utf-8") as f:
        head = f.read(1 << 16)
    cut = head.find('"leaves":')
    if cut > 0:
        try:
            doc = json.loads(head[:cut].rstrip().rstrip(",") + "}")
            if isinstance(doc.get("source"), dict):
                return {"format": doc.get("format"), "source": doc["source"]}
        except json.JSONDecodeError:
            pass
    doc = read_json(path)
    if not isinstance(doc, dict) or not isinstance(doc.get("source"), dict):
        raise BridgeError(path, "not a leaves file (no source record)")
    return {"format": doc.get("format"), "source": doc["source"]}


def _asset_path(target: Path, anchor_dir: Path) -> str:
    try:
        rel = os.path.relpath(target, anchor_dir)
    except ValueError:  # another drive
        return target.as_posix()
    rel = Path(rel).as_posix()
    return rel if rel.startswith("../") else "./" + rel


def _set_label(prim: Usd.Prim, node: dict[str, Any], taxonomy: str) -> None:
    label = node["label"]
    prim.AddAppliedSchema(API_NAME)
    prim.CreateAttribute(LABEL_ATTR, Sdf.ValueTypeNames.String).Set(label)
    energy = node.get("energy")
    if isinstance(energy, dict) and "total" in energy:
        prim.CreateAttribute(ENERGY_ATTR, Sdf.ValueTypeNames.Double).Set(float(energy["total"]))
    if "area_share" in node:
        prim.CreateAttribute(AREA_SHARE_ATTR, Sdf.ValueTypeNames.Double).Set(float(node["area_share"]))
    if "parsed_as" in node:
        prim.CreateAttribute(PARSED_AS_ATTR, Sdf.ValueTypeNames.String).Set(str(node["parsed_as"]))
    if "confidence" in node:
        prim.CreateAttribute(CONFIDENCE_ATTR, Sdf.ValueTypeNames.Float).Set(float(node["confidence"]))
    UsdSemantics.LabelsAPI.Apply(prim, taxonomy).CreateLabelsAttr([label])


def _clear_source_labels(prim: Usd.Prim) -> None:
    """Hide labels a referenced leaf brings from the input, in every convention (it is
    re-labeled here)."""
    for name in prim.GetAppliedSchemas():
        if name.startswith("SemanticsLabelsAPI:"):
            prim.RemoveAppliedSchema(name)
    for attr in prim.GetAuthoredAttributes():
        if is_label_attribute(attr.GetName()) and attr.HasAuthoredValue():
            attr.Block()


class _Author:
    def __init__(self, src_path: str, stage: Usd.Stage, new: Usd.Stage, src_asset: str, anchor: Path | None,
                 sources: dict[str, LeafSource], time: Usd.TimeCode, parent_world: np.ndarray):
        self.src_path = src_path
        self.stage = stage
        self.new = new
        self.src_asset = src_asset
        self.src_real = Path(stage.GetRootLayer().realPath).resolve()
        self.anchor = anchor
        self.sources = sources
        self.time = time
        self.parent_world_inv = np.linalg.inv(parent_world)
        self.parent_path: Sdf.Path | None = None
        self.flattened: dict[tuple[Sdf.Path, ...], Sdf.Layer] = {}
        self.authored_leaves = 0
        self.authored_nodes = 0
        self.kept_instances = 0
        # The leaves below each native instance of the input (point instances aside).
        self.instance_leaves: dict[Sdf.Path, set[str]] = defaultdict(set)
        for src in sources.values():
            if src.instancer is None:
                for inst in _instance_ancestors(src.prim):
                    self.instance_leaves[inst].add(src.id)

    # -- nodes ---------------------------------------------------------------------
    def node(self, node: dict[str, Any], path: Sdf.Path, *, root: bool = False) -> None:
        """Author `node` at `path`: the model hierarchy usdview and `Usd.PrimIsModel`
        walk, the scene an `assembly`, its groups `group`s, its objects `component`s and
        an object's part meshes `subcomponent`s."""
        self.authored_nodes += 1
        if "children" in node:
            prim = UsdGeom.Xform.Define(self.new, path).GetPrim()
            Usd.ModelAPI(prim).SetKind(Kind.Tokens.assembly if root else Kind.Tokens.group)
            _set_label(prim, node, GROUP_TAXONOMY)
            names = naming.sibling_names([c["label"] for c in node["children"]])
            for child, name in zip(node["children"], names):
                self.node(child, path.AppendChild(name))
            return
        leaves = node["leaves"]
        kept = self._instance_to_keep(leaves, node["label"])
        if kept is not None:
            instance, labeled_inside = kept
            prim = self.instance(instance, path)
            Usd.ModelAPI(prim).SetKind(Kind.Tokens.component)
            if not labeled_inside:
                _set_label(prim, node, OBJECT_TAXONOMY)
            return
        if len(leaves) == 1:
            # A labeled mesh is an object with one leaf (docs/formats.md).
            prim = self.leaf(self.sources[leaves[0]], path)
            Usd.ModelAPI(prim).SetKind(Kind.Tokens.component)
            _set_label(prim, node, OBJECT_TAXONOMY)
            return
        prim = UsdGeom.Xform.Define(self.new, path).GetPrim()
        Usd.ModelAPI(prim).SetKind(Kind.Tokens.component)
        _set_label(prim, node, OBJECT_TAXONOMY)
        bases = []
        for leaf_id in leaves:
            src = self.sources[leaf_id]
            base = src.prim.GetName()
            bases.append(base if src.instance_index is None else f"{base}_{src.instance_index}")
        for leaf_id, name in zip(leaves, naming.sibling_names(bases)):
            # A part of a component: named in the model hierarchy, not a model itself.
            Usd.ModelAPI(self.leaf(self.sources[leaf_id], path.AppendChild(name))).SetKind(Kind.Tokens.subcomponent)

    # -- native instances ----------------------------------------------------------
    def _instance_to_keep(self, leaves: Sequence[str], label: str) -> tuple[Usd.Prim, bool] | None:
        """The input's native instance an object can stay, when the object is exactly the
        leaves of one (the outermost such), and whether its prototype labels it already.
        A prototype is shared, so nothing inside an instance can be edited: it is kept
        when its prototype holds no label, or one label, on a prim above every leaf, that
        is the object's; when no relationship inside it targets outside it (composition
        would drop the target); and when nothing in it moves in time. Otherwise None:
        the object's leaves are authored one by one, as for any other object."""
        sources = [self.sources[i] for i in leaves]
        if any(s.instancer is not None or s.time_varying for s in sources):
            return None
        wanted = set(leaves)
        instance = next((self.stage.GetPrimAtPath(p) for p in _instance_ancestors(sources[0].prim)
                         if self.instance_leaves[p] == wanted), None)
        if instance is None:
            return None
        root = instance.GetPath()
        labels: list[tuple[Usd.Prim, str | None]] = []
        for prim in Usd.PrimRange(instance, Usd.TraverseInstanceProxies(Usd.PrimDefaultPredicate)):
            for rel in prim.GetRelationships():
                if any(not t.HasPrefix(root) for t in rel.GetTargets()):
                    return None
            if prim != instance and any(is_label_attribute(a.GetName()) and a.HasAuthoredValue()
                                        for a in prim.GetAuthoredAttributes()):
                try:
                    labels.append((prim, label_of(prim)))
                except BridgeError:
                    return None
        if not labels:
            return instance, False
        if len(labels) == 1 and labels[0][1] == label and all(s.prim.GetPath().HasPrefix(labels[0][0].GetPath())
                                                              for s in sources):
            return instance, True
        return None

    def instance(self, instance: Usd.Prim, path: Sdf.Path) -> Usd.Prim:
        """A new instance of the same prototype as `instance`, where the object goes: it
        references the input's instance prim, stays instanceable, and has its world
        transform and the material its ancestors bound."""
        self.kept_instances += 1
        self.authored_leaves += len(self.instance_leaves[instance.GetPath()])
        prim = self.new.DefinePrim(path)
        arcs = self._prototype_arcs(instance)
        if arcs is None:  # an instance of a prototype of its own, still an instance
            prim.GetReferences().AddReference(self.src_asset, instance.GetPath())
        else:
            for payload, asset, target in arcs:
                (prim.GetPayloads().AddPayload if payload else prim.GetReferences().AddReference)(asset, target)
            prim.SetSpecifier(Sdf.SpecifierDef)
            prim.SetTypeName(instance.GetTypeName())
            for attr in instance.GetAuthoredAttributes():
                name = attr.GetName()
                if name.startswith("xformOp") or is_label_attribute(name) or attr.GetNumTimeSamples():
                    continue
                value = attr.Get()
                if value is not None:
                    prim.CreateAttribute(name, attr.GetTypeName(), attr.IsCustom()).Set(value)
        prim.SetInstanceable(True)
        _clear_source_labels(prim)
        prim.AddAppliedSchema(API_NAME)
        prim.CreateAttribute(SOURCE_PATH_ATTR, Sdf.ValueTypeNames.String).Set(str(instance.GetPath()))
        xf = UsdGeom.Xformable(prim)
        xf.ClearXformOpOrder()
        world = np.array(UsdGeom.XformCache(self.time).GetLocalToWorldTransform(instance))
        xf.AddTransformOp(opSuffix=_XFORM_SUFFIX).Set(Gf.Matrix4d((world @ self.parent_world_inv).tolist()))
        self._keep_materials(instance, prim, str(instance.GetPath()))
        return prim

    def _prototype_arcs(self, instance: Usd.Prim) -> list[tuple[bool, str, Sdf.Path]] | None:
        """The references and payloads the input's instance composes its prototype from,
        as (is payload, asset path from the output, target prim), so that new instances
        share the input's prototypes; None when anything else shapes it (variants,
        inherits, specializes, an anonymous layer)."""
        if instance.GetVariantSets().GetNames():
            return None
        q = Usd.PrimCompositionQuery(instance)
        f = q.filter
        f.dependencyTypeFilter = Usd.PrimCompositionQuery.DependencyTypeFilter.Direct
        f.arcIntroducedFilter = Usd.PrimCompositionQuery.ArcIntroducedFilter.IntroducedInRootLayerStack
        q.filter = f
        arcs = []
        for arc in q.GetCompositionArcs():
            kind = arc.GetArcType()
            if kind == Pcp.ArcTypeRoot:
                continue
            layer = arc.GetTargetLayer()
            if kind not in (Pcp.ArcTypeReference, Pcp.ArcTypePayload) or arc.IsImplicit() or layer is None \
                    or not layer.realPath:
                return None
            target = Path(layer.realPath).resolve()
            asset = self.src_asset if target == self.src_real else \
                _asset_path(target, self.anchor) if self.anchor is not None else target.as_posix()
            arcs.append((kind == Pcp.ArcTypePayload, asset, arc.GetTargetPrimPath()))
        return arcs or None

    # -- leaves --------------------------------------------------------------------
    def leaf(self, src: LeafSource, path: Sdf.Path) -> Usd.Prim:
        self.authored_leaves += 1
        src_root = src.prim.GetPath()
        prim = self.new.DefinePrim(path)
        prim.GetReferences().AddReference(self.src_asset, src_root)
        errors = prim.GetPrimIndex().localErrors
        if errors:
            self._copy_composed(src, prim, errors[0])
        _clear_source_labels(prim)
        prim.AddAppliedSchema(API_NAME)
        prim.CreateAttribute(SOURCE_PATH_ATTR, Sdf.ValueTypeNames.String).Set(src.id)

        xf = UsdGeom.Xformable(prim)
        xf.ClearXformOpOrder()
        op = xf.AddTransformOp(opSuffix=_XFORM_SUFFIX)
        op.Set(Gf.Matrix4d((src.world @ self.parent_world_inv).tolist()))
        if src.time_varying and src.instancer is None:
            self._sample_transform(src, op)

        self._retarget_relationships(src, prim)
        self._keep_materials(src.prim, prim, src.id)
        return prim

    def _copy_composed(self, src: LeafSource, prim: Usd.Prim, error: object) -> None:
        """Replace the reference by a copy of the leaf as the input composes it. A leaf
        can be in the stage and yet not be referenceable: in a reference cycle (a.usda's
        /A/b references b.usda, whose /B/a references a.usda) the input shows
        /A/b/a/mesh, but a reference to that site re-enters a.usda above it and Pcp
        refuses the arc, so the leaf would vanish from the output. The copy comes from
        the input flattened (native instances above the leaf made editable first)."""
        warn(self.src_path, f"{src.id}: a reference to it does not compose ({composition_text(error)}); "
             "its composed prim is copied instead")
        instances = tuple(_instance_ancestors(src.prim))
        flat = self.flattened.get(instances)
        if flat is None:
            session = Sdf.Layer.CreateAnonymous(".usda")
            for path in instances:
                Sdf.CreatePrimInLayer(session, path).instanceable = False
            flat = Usd.Stage.Open(self.stage.GetRootLayer(), session, Usd.Stage.LoadAll).Flatten()
            self.flattened[instances] = flat
        if not Sdf.CopySpec(flat, src.prim.GetPath(), self.new.GetRootLayer(), prim.GetPath()):
            raise RuntimeError(f"usd-core could not copy {src.prim.GetPath()} from the flattened input")

    def _sample_transform(self, src: LeafSource, op: UsdGeom.XformOp) -> None:
        """Bake one matrix per time sample of the leaf's transform stack."""
        times: set[float] = set()
        p = src.prim
        while p and not p.IsPseudoRoot():
            if p.IsA(UsdGeom.Xformable):
                times.update(UsdGeom.Xformable(p).GetTimeSamples())
            p = p.GetParent()
        parent = self.stage.GetPrimAtPath(self.parent_path) if self.parent_path else None
        for t in sorted(times):
            cache = UsdGeom.XformCache(Usd.TimeCode(t))
            world = np.array(cache.GetLocalToWorldTransform(src.prim))
            pw = np.array(cache.GetLocalToWorldTransform(parent)) if parent else np.eye(4)
            op.Set(Gf.Matrix4d((world @ np.linalg.inv(pw)).tolist()), Usd.TimeCode(t))

    def _retarget_relationships(self, src: LeafSource, prim: Usd.Prim) -> None:
        """Relationship targets outside the referenced prim are dropped by composition;
        re-author them (same paths: the input is sublayered, so they still resolve)."""
        src_root = src.prim.GetPath()
        new_root = prim.GetPath()
        for sp in Usd.PrimRange(src.prim, Usd.TraverseInstanceProxies(Usd.PrimAllPrimsPredicate)):
            for rel in sp.GetRelationships():
                targets = rel.GetTargets()
                if not targets or all(t.HasPrefix(src_root) for t in targets):
                    continue
                mapped = [t.ReplacePrefix(src_root, new_root) if t.HasPrefix(src_root) else t for t in targets]
                dst_path = sp.GetPath().ReplacePrefix(src_root, new_root)
                dst = self.new.GetPrimAtPath(dst_path)
                if dst and dst.IsInstanceProxy():
                    # An instanceable leaf: its insides cannot be edited until the new
                    # prim is made an ordinary one (found by scripts/fuzz_usd.py).
                    prim.SetInstanceable(False)
                    dst = self.new.GetPrimAtPath(dst_path)
                if not dst:
                    continue
                name = rel.GetName()
                dst_rel = dst.GetRelationship(name) or dst.CreateRelationship(name, rel.IsCustom())
                dst_rel.SetTargets(mapped)
                if name.startswith("material:binding") and not dst.HasAPI(UsdShade.MaterialBindingAPI):
                    UsdShade.MaterialBindingAPI.Apply(dst)

    def _keep_materials(self, src: Usd.Prim, prim: Usd.Prim, where: str) -> None:
        """Bindings inherited from the input prim's old ancestors or from collections do
        not follow it: bind what the input resolved, directly."""
        for purpose in (UsdShade.Tokens.allPurpose, UsdShade.Tokens.preview, UsdShade.Tokens.full):
            mat, _ = UsdShade.MaterialBindingAPI(src).ComputeBoundMaterial(purpose)
            if not mat:
                continue
            have, _ = UsdShade.MaterialBindingAPI(prim).ComputeBoundMaterial(purpose)
            if have and have.GetPath() == mat.GetPath():
                continue
            target = UsdShade.Material(self.new.GetPrimAtPath(mat.GetPath()))
            if not target:
                warn(self.src_path, f"{where}: bound material {mat.GetPath()} is not in the output; binding dropped")
                continue
            UsdShade.MaterialBindingAPI.Apply(prim).Bind(target, materialPurpose=purpose)


def _instance_ancestors(prim: Usd.Prim) -> list[Sdf.Path]:
    out = []
    p = prim
    while p and not p.IsPseudoRoot():
        if p.IsInstance():
            out.append(p.GetPath())
        p = p.GetParent()
    return list(reversed(out))


_CONTAINER_TYPES = ("", "Xform", "Scope")


def _emptied_roots(stage: Usd.Stage, gone: set[Sdf.Path], keep: Sdf.Path | None) -> list[Sdf.Path]:
    """The highest prims of the input that the move empties: each holds a `gone` prim
    and nothing else but gone prims, inactive ones and containers (Xforms, Scopes) that
    hold the same. Deactivating these instead of each moved leaf leaves no empty raw
    grouping beside the new hierarchy. `keep` (where the hierarchy goes) and its
    ancestors are never among them, nor is anything that held no gone prim."""
    everything = Usd.TraverseInstanceProxies(Usd.PrimAllPrimsPredicate)
    top = stage.GetPseudoRoot()
    # Pre-order, then reversed: every prim after its descendants, without recursion (a
    # prim hierarchy may be deeper than Python's stack).
    order: list[Usd.Prim] = []
    prims = iter(Usd.PrimRange(top, everything))
    for prim in prims:
        order.append(prim)
        if prim.GetPath() in gone:
            prims.PruneChildren()
    emptied: set[Sdf.Path] = set()
    state: dict[Sdf.Path, tuple[bool, bool]] = {}  # (holds nothing once moved, holds a gone prim)
    for prim in reversed(order):
        path = prim.GetPath()
        if path in gone:
            state[path] = (True, True)
        elif not prim.IsActive():
            state[path] = (True, False)
        else:
            below = [state[c.GetPath()] for c in prim.GetFilteredChildren(everything)]
            container = prim.GetTypeName() in _CONTAINER_TYPES and prim.IsDefined() and not prim.IsAbstract()
            state[path] = (container and all(e for e, _ in below), any(h for _, h in below))
        if state[path] == (True, True):
            emptied.add(path)
    roots: list[Sdf.Path] = []
    prims = iter(Usd.PrimRange(top, everything))
    for prim in prims:
        path = prim.GetPath()
        if path in emptied and prim != top and not (keep is not None and keep.HasPrefix(path)):
            roots.append(path)
            prims.PruneChildren()
    return roots


def _retire_sources(layer: Sdf.Layer, stage: Usd.Stage, moved: Sequence[LeafSource],
                    all_sources: Sequence[LeafSource], keep: Sdf.Path | None) -> dict[Sdf.Path, list[int]]:
    """Deactivate in the new root layer (Sdf level, so that paths inside native instances
    can be de-instanced first) the highest input prims the moved leaves leave empty.
    Returns point-instance ids to deactivate per instancer path, for the Usd-level pass."""
    per_instancer: dict[Sdf.Path, set[int]] = defaultdict(set)
    all_ids: dict[Sdf.Path, set[int]] = defaultdict(set)
    for s in all_sources:
        if s.instancer is not None:
            all_ids[s.instancer.GetPath()].add(int(s.instance_index))
    gone: set[Sdf.Path] = set()
    for src in moved:
        if src.instancer is None:
            gone.add(src.prim.GetPath())
        else:
            per_instancer[src.instancer.GetPath()].add(int(src.instance_index))
    ids: dict[Sdf.Path, list[int]] = {}
    for ipath, moved_ids in per_instancer.items():
        if moved_ids >= all_ids[ipath]:
            gone.add(ipath)
        else:
            ids[ipath] = sorted(moved_ids)
    roots = _emptied_roots(stage, gone, keep)
    with Sdf.ChangeBlock():
        for root in roots:
            for inst in _instance_ancestors(stage.GetPrimAtPath(root).GetParent()):
                Sdf.CreatePrimInLayer(layer, inst).instanceable = False
            Sdf.CreatePrimInLayer(layer, root).active = False
        # Old labels would make the input's own hierarchy read back around the new one.
        retired = set(roots)
        prims = iter(Usd.PrimRange(stage.GetPseudoRoot(), Usd.TraverseInstanceProxies(Usd.PrimDefaultPredicate)))
        for prim in prims:
            if prim.GetPath() in retired:
                prims.PruneChildren()
                continue
            for attr in prim.GetAuthoredAttributes():
                name = attr.GetName()
                if is_label_attribute(name):
                    spec = Sdf.CreatePrimInLayer(layer, prim.GetPath())
                    a = spec.attributes.get(name) or Sdf.AttributeSpec(spec, name, attr.GetTypeName())
                    a.default = Sdf.ValueBlock()
    return ids


def author_stage(
    stage_path: str | os.PathLike[str],
    hierarchy_doc: dict[str, Any],
    out_path: str | os.PathLike[str],
    *,
    leaves_doc: dict[str, Any] | None = None,
    time_code: float | None = None,
    purposes: Sequence[str] = DEFAULT_PURPOSES,
    hierarchy_path: str | os.PathLike[str] | None = None,
    self_contained: bool = False,
    relative_paths: bool = True,
    target_layer: Sdf.Layer | None = None,
) -> dict[str, Any]:
    """Write `out_path` (.usda, .usdc, .usd or .usdz): the stage at `stage_path` with
    `hierarchy_doc` authored over it. The transforms are baked at `time_code`, else the
    leaves document's `source.time_code`, else export's default rule. Returns a small
    summary. The input is never modified; the output appears complete or not at all.

    By default the output sublayers the input by relative path, so it stays small and
    follows edits of the input, but cannot move without it. `self_contained` writes the
    composed result flattened instead: geometry, materials and labels in one layer that
    names no input layer; asset files it still names (textures) are given by absolute
    path, one warning each (a .usdz output packages them). `relative_paths=False` names
    the input by absolute path, and `target_layer` is refused if the input's stage uses
    it: for content that will be moved into that layer (`author_into_layer`)."""
    src_path = os.fspath(stage_path)
    hwhere = os.fspath(hierarchy_path) if hierarchy_path is not None else "hierarchy"
    root = validate_hierarchy(hierarchy_doc, hwhere)

    out = Path(out_path)
    ext = out.suffix.lower()
    if ext not in OUTPUT_EXTENSIONS:
        raise BridgeError(out_path, f"output must end in {', '.join(OUTPUT_EXTENSIONS)}")
    out_dir = out.parent if str(out.parent) else Path(".")
    if not out_dir.is_dir():
        raise BridgeError(out_path, "output directory does not exist")

    stage = open_stage(src_path)
    src_abs = Path(src_path).resolve()
    used = {Path(layer.realPath).resolve() for layer in stage.GetUsedLayers() if layer.realPath}
    if out.resolve() in used or out.resolve() == src_abs:
        raise BridgeError(out_path, "output would overwrite an input layer")
    if target_layer is not None and any(layer.identifier == target_layer.identifier for layer in stage.GetUsedLayers()):
        raise BridgeError(target_layer.identifier, "is a layer of the input's own stage; give a new layer")
    frame = stage_frame(stage, src_path)
    if time_code is None and leaves_doc is not None:
        time_code = (leaves_doc.get("source") or {}).get("time_code")
    all_sources, t = collect_leaves(stage, path=src_path, time_code=time_code, purposes=purposes)
    by_id = {s.id: s for s in all_sources}

    wanted = list(leaf_ids(root))
    missing = [i for i in wanted if i not in by_id]
    if missing:
        more = f" (and {len(missing) - 1} more)" if len(missing) > 1 else ""
        raise BridgeError(hwhere, f"leaf id {missing[0]} is not a leaf of {src_path}{more}")
    dupes = {i for i in wanted if wanted.count(i) > 1} if len(set(wanted)) != len(wanted) else set()
    if dupes:
        raise BridgeError(hwhere, f"leaf id {sorted(dupes)[0]} appears more than once")
    left = len(all_sources) - len(wanted)
    if left:
        warn(src_path, f"{left} leaves are not in the hierarchy and stay where they are")

    # Where the new hierarchy goes: under the input's default prim when it can hold it.
    dp = stage.GetDefaultPrim()
    leaf_paths = {s.prim.GetPath() for s in all_sources}
    if dp and not dp.IsInstance() and not dp.IsInstanceProxy() and dp.GetPath() not in leaf_paths \
            and not dp.IsA(UsdGeom.PointInstancer) and not dp.IsA(UsdGeom.Gprim):
        parent = dp
        parent_world = np.array(UsdGeom.XformCache(t).GetLocalToWorldTransform(dp))
        taken = dp.GetAllChildrenNames()
    else:
        parent = None
        parent_world = np.eye(4)
        taken = [p.GetName() for p in stage.GetPseudoRoot().GetAllChildren()]
    root_name = naming.unique_name(root["label"], taken)

    try:
        if ext == ".usdz":
            work = Path(tempfile.mkdtemp(prefix=f".{out.stem}.", dir=out_dir))
            layer_file = work / f"{out.stem}.usdc"
            anchor = work
        else:
            work = None
            fd, tmp = tempfile.mkstemp(prefix=f".{out.stem}.", suffix=ext, dir=out_dir)
            os.close(fd)
            os.unlink(tmp)
            layer_file = Path(tmp)
            anchor = out_dir.resolve()
    except OSError as exc:
        raise BridgeError(out, f"cannot write the output: {exc.strerror or exc}") from None
    try:
        new = Usd.Stage.CreateNew(str(layer_file), load=Usd.Stage.LoadAll)
        layer = new.GetRootLayer()
        src_asset = _asset_path(src_abs, anchor.resolve()) if relative_paths else src_abs.as_posix()
        if any(ord(ch) < 32 or ord(ch) == 127 for ch in src_asset):
            raise BridgeError(src_path, "its path holds a control character (a newline?), which no USD asset path "
                                        "may hold, so a USD output cannot name it: rename the file, or write .json")
        layer.subLayerPaths.append(src_asset)
        UsdGeom.SetStageUpAxis(new, frame.up_axis)
        UsdGeom.SetStageMetersPerUnit(new, frame.meters_per_unit)
        src_layer = stage.GetRootLayer()
        for key in ("timeCodesPerSecond", "framesPerSecond", "startTimeCode", "endTimeCode"):
            if src_layer.pseudoRoot.HasInfo(key):
                layer.pseudoRoot.SetInfo(key, src_layer.pseudoRoot.GetInfo(key))
        layer.documentation = f"Labeled by scenegrammar from {Path(src_path).name}"
        layer.customLayerData = {"scenegrammar": _provenance(hierarchy_doc, root, src_asset)}

        parent_path = parent.GetPath() if parent is not None else Sdf.Path.absoluteRootPath
        moved = [by_id[i] for i in wanted]
        inactive_ids = _retire_sources(layer, stage, moved, all_sources, parent.GetPath() if parent else None)
        for ipath, ids in inactive_ids.items():
            UsdGeom.PointInstancer(new.GetPrimAtPath(ipath)).DeactivateIds(ids)

        a = _Author(src_path, stage, new, src_asset, anchor.resolve() if relative_paths else None, by_id, t,
                    parent_world)
        a.parent_path = parent.GetPath() if parent is not None else None
        root_path = parent_path.AppendChild(root_name)
        a.node(root, root_path, root=True)
        if parent is not None:
            holder = new.GetPrimAtPath(parent.GetPath())
            # The model hierarchy must be unbroken from the top for PrimIsModel to reach it.
            if Usd.ModelAPI(holder).GetKind() not in (Kind.Tokens.assembly, Kind.Tokens.group):
                Usd.ModelAPI(holder).SetKind(Kind.Tokens.assembly)
            new.SetDefaultPrim(holder)
        else:
            new.SetDefaultPrim(new.GetPrimAtPath(root_path))
        if self_contained:
            _write_flattened(new, layer_file, src_path)
        else:
            layer.Save()
        del a
        try:
            if ext == ".usdz":
                packed = work / f"{out.stem}.usdz"
                _package_usdz(layer_file, packed, src_path, work)
                os.replace(packed, out)
            else:
                os.replace(layer_file, out)
        except OSError as exc:
            raise BridgeError(out, f"cannot write the output: {exc.strerror or exc}") from None
        return {"out": os.fspath(out), "root": str(root_path), "nodes": a_nodes(root), "leaves": len(wanted)}
    finally:
        if work is not None:
            shutil.rmtree(work, ignore_errors=True)
        elif layer_file.exists():
            layer_file.unlink()


def _provenance(doc: dict[str, Any], root: dict[str, Any], src_asset: str) -> dict[str, str]:
    """How the output was made, for its `customLayerData`: the engine that parsed it
    (`tool`, from the hierarchy file), grammar id, scene type, method and the input as
    the output names it. Fields a hand-written hierarchy lacks are left out."""
    v = Usd.GetVersion()
    out = {key: str(doc[key]) for key in ("tool", "grammar_id", "method") if key in doc}
    out.update(scene_type=str(root["label"]), input=src_asset, usd_core=f"{v[1]}.{v[2]:02d}")
    return out


def _prune_inactive(layer: Sdf.Layer) -> None:
    """Remove the prim specs deactivated in a flattened layer: in one layer of its own the
    retired input prims need not stay as inactive `over`s."""
    doomed: list[Sdf.Path] = []

    def visit(spec: Sdf.PrimSpec) -> None:
        for child in spec.nameChildren:
            if child.HasInfo("active") and not child.GetInfo("active"):
                doomed.append(child.path)
            else:
                visit(child)

    visit(layer.pseudoRoot)
    with Sdf.ChangeBlock():
        for path in doomed:
            parent = layer.GetPrimAtPath(path.GetParentPath()) if path.GetParentPath() != Sdf.Path.absoluteRootPath \
                else layer.pseudoRoot
            del parent.nameChildren[path.name]


def author_into_layer(stage_path: str | os.PathLike[str], hierarchy_doc: dict[str, Any], layer: Sdf.Layer,
                      **options: Any) -> dict[str, Any]:
    """`author_stage`'s output written into `layer` instead of a file: a layer a DCC
    shows (`Usd.Stage.Open(layer)`) and saves where it likes. Its content is replaced;
    it names its input by absolute path, since it has no place of its own yet. The
    layer must not be one the input's stage uses (the output sublayers that stage)."""
    with tempfile.TemporaryDirectory(prefix="scenegrammar-") as d:
        tmp = Path(d) / "labeled.usda"
        summary = author_stage(stage_path, hierarchy_doc, tmp, relative_paths=False, target_layer=layer, **options)
        layer.TransferContent(Sdf.Layer.FindOrOpen(str(tmp)))
    return dict(summary, out=layer.identifier)


def _write_flattened(stage: Usd.Stage, layer_file: Path, src_path: str) -> None:
    """The composed `stage` as one layer at `layer_file`, saying which asset files it
    still depends on (Flatten makes every asset path absolute)."""
    flat = stage.Flatten()
    # Flatten notes the temporary file's name; outputs must be identical run to run.
    flat.documentation = stage.GetRootLayer().documentation
    flat.customLayerData = stage.GetRootLayer().customLayerData
    _prune_inactive(flat)
    named: list[str] = []

    def note(path: str) -> str:
        if path and path not in named:
            named.append(path)
        return path

    UsdUtils.ModifyAssetPaths(flat, note)
    for path in named:
        warn(src_path, f"the self-contained output still names asset {path} (a .usdz output packages it)")
    if not flat.Export(str(layer_file)):
        raise RuntimeError(f"usd-core could not write {layer_file}")


def _package_usdz(layer_file: Path, packed: Path, src_path: str, work: Path) -> None:
    """Package `layer_file` and what it depends on into `packed`, taking only files under
    the input's folder: usd-core would copy in any file an asset path names
    (`@/etc/passwd@`, `@../../.ssh/id_rsa@`), and a package is made to be sent
    elsewhere. Other asset paths are dropped, one warning each, while usd-core localizes
    the dependencies into `work` (copies: the input's layers are not edited). Its
    localized folder is laid out as the package (paths inside are package-relative), so
    it is zipped as it is, root layer first, which is what CreateNewUsdzPackage does."""
    folder = Path(os.path.realpath(Path(src_path).absolute().parent))
    left_out: set[str] = set()

    def inside_only(layer: Sdf.Layer, dep: UsdUtils.DependencyInfo) -> UsdUtils.DependencyInfo:
        authored = dep.assetPath
        # Package-relative paths (a.usdz[b.png]) live inside the package file.
        target = layer.ComputeAbsolutePath(authored).split("[", 1)[0] if authored else ""
        if not authored or Path(os.path.realpath(target)).is_relative_to(folder):
            return dep
        if authored not in left_out:
            left_out.add(authored)
            warn(src_path, f"asset {authored} is outside {folder}, not packaged")
        return UsdUtils.DependencyInfo()

    local = work / "localized"
    if not UsdUtils.LocalizeAsset(Sdf.AssetPath(str(layer_file)), str(local), False, inside_only):
        raise RuntimeError("usd-core could not gather the files of the usdz package")
    root = local / layer_file.name
    zf = Sdf.ZipFileWriter.CreateNew(str(packed))
    for f in [root, *sorted(p for p in local.rglob("*") if p.is_file() and p != root)]:
        zf.AddFile(str(f), f.relative_to(local).as_posix())
    if not zf.Save():
        raise RuntimeError("usd-core could not write the usdz package")


def a_nodes(node: dict[str, Any]) -> int:
    return 1 + sum(a_nodes(c) for c in node.get("children", ()))
