"""Dataset specs at the paper's scale (Sec. 6.1), one-command generation into a folder
with manifests, and the statistics printed per dataset.

Scene i of a dataset built with seed S uses scene seed S * 1000 + i, so
`scenegen scene --type bedroom --seed 3` is scene_003 of the seed-0 bedroom dataset, and
bedroom-overseg scene i is the over-segmented version of bedroom scene i. The realistic
sets (`*-realistic`, `study-corner`) build their rooms with author scale jitter, so their
scene i is another room than the clean set's scene i (same seed, same draws, other sizes).
The project's four scene types (living_room, kitchen, office, bathroom) have a clean, an
over-segmented and a realistic set each.
"""

from __future__ import annotations

import json
import multiprocessing
import os
import statistics
import tempfile
from collections import Counter
from dataclasses import dataclass
from pathlib import Path

from . import realistic as R
from . import variants as V
from .rooms import LEAF_TARGETS, SMALL_LEAF_TARGET, Scene, generate
from .usdwrite import Frame, Z_UP_M, _umask, write_stage

MANIFEST_FORMAT = "scenegrammar.manifest/1"
INDEX_FORMAT = "scenegrammar.datasets/1"


@dataclass(frozen=True)
class DatasetSpec:
    name: str
    scene_type: str
    variant: str          # clean | overseg | realistic
    scenes: int
    quick_scenes: int
    hard: bool = False
    small: bool = False
    layout: str = "standard"  # standard | study_corner (realistic.study_corner, library)

    @property
    def leaf_target(self) -> tuple[int, int]:
        if self.small:
            return SMALL_LEAF_TARGET
        if self.variant == "realistic":
            return R.LEAF_LIMITS["study_corner" if self.layout == "study_corner" else self.scene_type]
        if self.variant == "overseg":
            return V.OVERSEG_LEAF_TARGETS[self.scene_type]
        return LEAF_TARGETS[self.scene_type]


DATASETS: tuple[DatasetSpec, ...] = (
    DatasetSpec("bedroom", "bedroom", "clean", 77, 3),
    DatasetSpec("classroom", "classroom", "clean", 30, 2),
    DatasetSpec("library", "library", "clean", 8, 2),
    DatasetSpec("small-bedroom", "bedroom", "clean", 17, 3, small=True),
    DatasetSpec("small-library", "library", "clean", 8, 3, small=True),
    DatasetSpec("bedroom-overseg", "bedroom", "overseg", 77, 3),
    DatasetSpec("bedroom-hard", "bedroom", "clean", 77, 2, hard=True),
    DatasetSpec("classroom-hard", "classroom", "clean", 30, 2, hard=True),
    DatasetSpec("library-hard", "library", "clean", 8, 2, hard=True),
    DatasetSpec("bedroom-realistic", "bedroom", "realistic", 77, 2),
    DatasetSpec("classroom-realistic", "classroom", "realistic", 30, 2),
    DatasetSpec("library-realistic", "library", "realistic", 24, 2),
    DatasetSpec("study-corner", "library", "realistic", 4, 2, layout="study_corner"),
    # The project's scene types (docs/vocabulary.md), at the classroom's scale, but for
    # realistic living rooms: with 30, the bedroom grammar (231 rooms, lounge areas of
    # the same designs) explained held-out living rooms better than their own grammar
    # did, and `auto` typed 4 of 16 as bedrooms (docs/algorithm.md, "A grammar that loses
    # its own rooms"). Scene 49 of seed 0 falls below the realistic living room's leaf target.
    *(DatasetSpec(f"{t}{suffix}", t, variant, 49 if (t, variant) == ("living_room", "realistic") else 30, 2)
      for t in ("living_room", "kitchen", "office", "bathroom")
      for suffix, variant in (("", "clean"), ("-overseg", "overseg"), ("-realistic", "realistic"))),
)

VARIANTS = ("clean", "overseg", "realistic")


def scene_seed(dataset_seed: int, index: int) -> int:
    return dataset_seed * 1000 + index


def seed_tag(scene: Scene) -> str:
    tag = f"{scene.scene_type}:{scene.seed}:{scene.hard}:{scene.small}"
    return tag if scene.layout == "standard" else f"{tag}:{scene.layout}"


def make_scene(scene_type: str, seed: int, variant: str, *, hard: bool = False, small: bool = False,
               layout: str = "standard") -> Scene:
    """The scene an annotated variant is built from: realistic rooms are built with author
    scale jitter; the study corner is a room of its own (library)."""
    if layout == "study_corner":
        if scene_type != "library" or variant != "realistic" or hard or small:
            raise ValueError("the study corner is a realistic library room (no hard, no small)")
        return R.study_corner(seed)
    if layout != "standard":
        raise ValueError(f"unknown room layout {layout!r}")
    return generate(scene_type, seed, hard=hard, small=small, jitter=variant == "realistic")


def build_stage(scene: Scene, variant: str, *, instanced: bool = False) -> V.Stage:
    if variant == "realistic":
        if instanced:
            raise ValueError("realistic stages are not instanced (every copy carries its own books and meshes)")
        return R.annotated(scene, seed_tag=seed_tag(scene))
    stage = V.annotated(scene, variant, seed_tag=seed_tag(scene))
    return V.instance_repeats(stage) if instanced else stage


def write_scene_pair(scene: Scene, variant: str, annotated_path: Path, raw_path: Path | None, *,
                     frame: Frame = Z_UP_M, instanced: bool = False) -> V.Stage:
    """Writes the annotated stage and (if raw_path) its raw twin; returns the annotated
    stage."""
    stage = build_stage(scene, variant, instanced=instanced)
    write_stage(stage, annotated_path, frame)
    if raw_path is not None:
        rel = os.path.relpath(annotated_path, raw_path.parent)
        write_stage(V.raw_twin(stage, seed_tag=seed_tag(scene), annotated_file=rel), raw_path, frame)
    return stage


def _build_one(job: tuple[DatasetSpec, int, int, str]) -> dict:
    spec, index, dataset_seed, out_dir = job
    seed = scene_seed(dataset_seed, index)
    scene = make_scene(spec.scene_type, seed, spec.variant, hard=spec.hard, small=spec.small, layout=spec.layout)
    name = f"scene_{index:03d}.usda"
    d = Path(out_dir) / spec.name
    stage = write_scene_pair(scene, spec.variant, d / name, d / "raw" / name)
    if spec.variant == "realistic":  # every labeled object: vocabulary, architecture, unknown
        labels = Counter(R.stage_objects(stage))
    else:
        labels = Counter(n.label for n in scene.root.objects())
    n_leaves = len(V.leaves(stage))
    lo, hi = spec.leaf_target
    if not lo <= n_leaves <= hi:
        raise RuntimeError(f"{spec.name} {name}: {n_leaves} leaves, outside the target {lo}-{hi}")
    return {"path": name, "raw": f"raw/{name}", "seed": seed, "leaves": n_leaves,
            "objects": sum(labels.values()), "labels": dict(sorted(labels.items()))}


def dataset_stats(entries: list[dict]) -> dict:
    leaves = [e["leaves"] for e in entries]
    per_label: Counter = Counter()
    for e in entries:
        per_label.update(e["labels"])
    return {"scenes": len(entries), "leaves_min": min(leaves), "leaves_median": statistics.median(leaves),
            "leaves_max": max(leaves), "labels_used": len(per_label),
            "objects_per_label": dict(sorted(per_label.items()))}


def format_stats(name: str, st: dict) -> str:
    med = st["leaves_median"]
    med = int(med) if float(med).is_integer() else med
    lines = [f"{name}: {st['scenes']} scenes, leaves min/median/max {st['leaves_min']}/{med}/{st['leaves_max']}, "
             f"{st['labels_used']} object labels"]
    items = [f"{k} {v}" for k, v in st["objects_per_label"].items()]
    for i in range(0, len(items), 6):
        lines.append("    " + ", ".join(items[i:i + 6]))
    return "\n".join(lines)


def _write_json(path: Path, data: dict) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
    with os.fdopen(fd, "w", encoding="utf-8", newline="\n") as f:
        json.dump(data, f, indent=2)
        f.write("\n")
    os.chmod(tmp, 0o666 & ~_umask())
    os.replace(tmp, path)


def _clear_scenes(d: Path) -> None:
    """Removes scene files of an earlier run (only our own file names)."""
    for sub in (d, d / "raw"):
        if sub.is_dir():
            for f in sub.glob("scene_[0-9][0-9][0-9].usda"):
                f.unlink()


def build_datasets(out: str | os.PathLike, *, seed: int = 0, quick: bool = False, jobs: int = 1,
                   only: list[str] | None = None, log=print) -> dict[str, dict]:
    out = Path(out)
    specs = [s for s in DATASETS if not only or s.name in only]
    unknown = set(only or ()) - {s.name for s in DATASETS}
    if unknown:
        raise ValueError(f"unknown datasets {sorted(unknown)}; known: {[s.name for s in DATASETS]}")
    jobs_list = []
    for spec in specs:
        _clear_scenes(out / spec.name)
        n = spec.quick_scenes if quick else spec.scenes
        jobs_list += [(spec, i, seed, str(out)) for i in range(n)]
    if jobs > 1:
        with multiprocessing.get_context("fork").Pool(jobs) as pool:
            results = pool.map(_build_one, jobs_list, chunksize=2)
    else:
        results = [_build_one(j) for j in jobs_list]
    by_name: dict[str, list[dict]] = {}
    for (spec, _i, _s, _o), r in zip(jobs_list, results):
        by_name.setdefault(spec.name, []).append(r)
    all_stats: dict[str, dict] = {}
    index = {"format": INDEX_FORMAT, "seed": seed, "quick": quick, "datasets": []}
    for spec in specs:
        entries = by_name[spec.name]
        st = dataset_stats(entries)
        all_stats[spec.name] = st
        manifest = {
            "format": MANIFEST_FORMAT, "name": spec.name, "scene_type": spec.scene_type,
            "variant": spec.variant, "hard": spec.hard, "small": spec.small, "seed": seed,
            "meters_per_unit": 1.0, "up_axis": "Z", "leaf_target": list(spec.leaf_target),
            "scenes": [{k: e[k] for k in ("path", "raw", "seed", "leaves", "objects")} for e in entries],
            "stats": st,
        }
        _write_json(out / spec.name / "manifest.json", manifest)
        index["datasets"].append({"name": spec.name, "manifest": f"{spec.name}/manifest.json",
                                  "scene_type": spec.scene_type, "variant": spec.variant, "hard": spec.hard,
                                  "scenes": len(entries)})
        log(format_stats(spec.name, st))
    _write_json(out / "manifest.json", index)
    return all_stats
