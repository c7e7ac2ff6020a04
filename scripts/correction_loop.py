"""The correction loop of asset-library cleanup, measured through the real command line.

    .venv/bin/python scripts/correction_loop.py --dataset datasets/bathroom-overseg \
        [--seed-scenes 10] [--pool 12] [--k 1 3 5] [--random-repeats 3] [--splits 3] [--work DIR]
        [--out FILE.json]

A generated dataset's scenes are split (seeded) into annotated seed scenes, a pool
of unannotated ones and a held-out test set. A grammar learned from the seed scenes
parses the pool's raw stages (`scenegrammar parse`, USD out, with confidences); a
simulated curator looks at k nodes per pool scene, in the review page's order (most
likely wrong first, `doubt`) or at random, and writes the right label of each from the
scene's annotated twin into a corrections file applied by `scenegrammar correct`;
`scenegrammar train` then learns from the seed scenes and the corrected outputs together, and `scenegrammar eval --grammar` scores that grammar
on the test set. Baselines: the seed grammar alone, re-learning from the uncorrected
outputs (k = 0: self-training), and from the pool's annotations (every node right).
Each figure is the mean over `--splits` splits (random k: also over `--random-repeats`
draws).

A node's right label (`right_label`) is that of the true object or group its meshes
overlap most, by area IoU >= 0.5; a node that matches none (a fragment of an object, a
group that mixes two) cannot be fixed by a label, and a curator who looks at it fixes
nothing (the look still counts against k). Re-learned grammars skip calibration (`--no-calibrate`):
it changes confidences, not labels, so not the F1 scored here.
"""

from __future__ import annotations

import argparse
import json
import os
import random
import subprocess
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "usd_plugin" / "python"))

from pxr import Usd  # noqa: E402

from scenegrammar.bridge.export import export_stage  # noqa: E402

METRICS = ("object_f1", "object_instance_f1", "hierarchy_f1", "group_instance_f1")
BINARY = Path(os.environ.get("SCENEGRAMMAR_BIN", REPO / "target" / "release" / "scenegrammar"))


def sg(*args: object) -> dict:
    p = subprocess.run([str(BINARY), "--json", "-q", *map(str, args)], capture_output=True, text=True)
    if p.returncode != 0:
        raise SystemExit(f"scenegrammar {' '.join(map(str, args))}: exit {p.returncode}\n{p.stderr}")
    return json.loads(p.stdout)


# --- the truth of a pool scene, and the nodes of its parse -----------------------------------


def truth_of(annotated: Path) -> dict:
    """The annotated twin: its root label, its objects and its groups below the root (each
    a label and its meshes), and each mesh's area."""
    doc = export_stage(annotated)
    truth: dict = {"root": doc["truth"]["label"], "objects": [], "groups": [],
                   "areas": {lf["id"]: float(lf["area_m2"]) for lf in doc["leaves"]}}

    def walk(node: dict, depth: int) -> frozenset[str]:
        if "leaves" in node:
            below = frozenset(node["leaves"])
            truth["objects"].append((node["label"], below))
            return below
        below = frozenset().union(*(walk(child, depth + 1) for child in node["children"]))
        if depth > 0:
            truth["groups"].append((node["label"], below))
        return below

    walk(doc["truth"], 0)
    return truth


def parsed_nodes(parsed: Path, raw: Path) -> list[dict]:
    """Every labeled node of a parsed stage: prim, label, confidence, kind and its meshes
    named by their annotated twin's paths (output mesh → `semantic:sourcePath` in the raw
    stage → that mesh's `semantic:twinPath`)."""
    stage = Usd.Stage.Open(str(parsed))
    raw_stage = Usd.Stage.Open(str(raw))
    doc = export_stage(stage, truth_optional=True, lenient=True, truth_prims=True)

    def twin(leaf: str) -> str:
        source = stage.GetPrimAtPath(leaf).GetAttribute("semantic:sourcePath").Get()
        return raw_stage.GetPrimAtPath(source).GetAttribute("semantic:twinPath").Get()

    out: list[dict] = []

    def walk(node: dict, depth: int) -> set[str]:
        prim = stage.GetPrimAtPath(node["prim"])
        conf = prim.GetAttribute("semantic:confidence").Get()
        entry = {"prim": node["prim"], "label": node["label"], "confidence": float(conf), "depth": depth}
        out.append(entry)
        if "leaves" in node:
            meshes = {twin(leaf) for leaf in node["leaves"]}
            entry["kind"] = "object"
        else:
            meshes = set()
            for child in node["children"]:
                meshes |= walk(child, depth + 1)
            entry["kind"] = "root" if depth == 0 else "group"
        entry["meshes"] = meshes
        return meshes

    walk(doc["truth"], 0)
    return out


def right_label(node: dict, truth: dict) -> str | None:
    """The label a curator would give the node, or None where no label makes it right:
    the root's true label; else the label of the true object (for an object) or group
    (for a group) whose meshes overlap the node's most, by area IoU >= 0.5. A fragment
    of an object (one of a shower's parts, parsed as an object of its own) has none:
    labeling it `shower` would teach the grammar a one-part shower beside the rest."""
    if node["kind"] == "root":
        return truth["root"]
    areas = truth["areas"]
    area = lambda s: sum(areas.get(m, 0.0) for m in s)  # noqa: E731
    best, best_iou = None, 0.0
    for label, members in truth["objects" if node["kind"] == "object" else "groups"]:
        iou = area(node["meshes"] & members) / max(area(node["meshes"] | members), 1e-12)
        if iou > best_iou:
            best, best_iou = label, iou
    return best if best_iou >= 0.5 else None


# --- the loop ---------------------------------------------------------------------------


def doubt(node: dict) -> float:
    """The review order (`scenegrammar review`'s queue): the probability that the label
    written is wrong. A node left `unknown` carries the confidence of the label it was
    parsed as, and is wrong when that label is right."""
    return node["confidence"] if node["label"] == "unknown" else 1.0 - node["confidence"]


def choose(nodes: list[dict], k: int, how: str, rng: random.Random) -> list[dict]:
    if how == "least":
        return sorted(nodes, key=lambda n: (-doubt(n), n["prim"]))[:k]
    return rng.sample(nodes, min(k, len(nodes)))


def errors_found(nodes: dict, truths: dict, ks: list[int]) -> dict:
    """Per k, the fixable errors among the first k nodes of each pool scene: in the queue's
    order, by the stored confidence alone (every `unknown` first), and at random (mean of
    20 draws)."""
    def found(pick) -> float:
        return sum(1 for s in nodes for n in pick(s) if (lab := right_label(n, truths[s])) and lab != n["label"])

    out = {}
    for k in ks:
        draws = [found(lambda s, r=r: random.Random(1000 * k + r).sample(nodes[s], min(k, len(nodes[s]))))
                 for r in range(20)]
        out[str(k)] = {
            "queue": found(lambda s: choose(nodes[s], k, "least", random.Random(0))),
            "stored_confidence": found(lambda s: sorted(nodes[s], key=lambda n: (n["confidence"], n["prim"]))[:k]),
            "random": sum(draws) / len(draws),
        }
    return out


def object_f1(grammar: Path, test: list[Path]) -> dict:
    doc = sg("eval", *test, "--grammar", grammar, "--methods", "hierarchical")
    s = doc["summaries"][0]
    return {key: s[key] for key in METRICS}


def run_split(args: argparse.Namespace, split: int) -> dict:
    """One split of the dataset (seeded by `split`): every row of the table."""
    manifest = json.loads((args.dataset / "manifest.json").read_text())
    scenes = sorted(args.dataset / s["path"] for s in manifest["scenes"])
    random.Random(split).shuffle(scenes)
    n_seed, n_pool = args.seed_scenes, args.pool
    seed, pool, test = scenes[:n_seed], scenes[n_seed:n_seed + n_pool], scenes[n_seed + n_pool:]
    work = args.work / f"split{split}"
    (work / "parsed").mkdir(parents=True, exist_ok=True)
    g0 = work / "seed.grammar.json"
    sg("train", *seed, "-o", g0)
    raws = {s: s.parent / "raw" / s.name for s in pool}
    parsed = {}
    for s in pool:
        parsed[s] = work / "parsed" / s.name
        sg("parse", raws[s], "--grammar", g0, "-o", parsed[s])
    nodes = {s: parsed_nodes(parsed[s], raws[s]) for s in pool}
    truths = {s: truth_of(s) for s in pool}
    found = errors_found(nodes, truths, args.k)
    if args.found_only:
        return {"split": split, "found": found}

    def relearn(name: str, stages: list[Path]) -> dict:
        g = work / f"{name}.grammar.json"
        sg("train", *seed, *stages, "-o", g, "--no-calibrate")
        return object_f1(g, test)

    rows = [{"strategy": "seed scenes only", "k": None, **object_f1(g0, test)},
            {"strategy": "uncorrected outputs (self-training)", "k": 0, **relearn("self", list(parsed.values()))},
            {"strategy": "pool annotated (every node right)", "k": None, **relearn("oracle", pool)}]
    for k in args.k:
        for how, repeats in (("least", 1), ("random", args.random_repeats)):
            runs = []
            for r in range(repeats):
                rng = random.Random(1000 * k + r)
                folder = work / f"{how}-k{k}-r{r}"
                folder.mkdir(exist_ok=True)
                stages, fixed = [], 0
                for s in pool:
                    fixes = {n["prim"]: lab for n in choose(nodes[s], k, how, rng)
                             if (lab := right_label(n, truths[s])) is not None and lab != n["label"]}
                    fixed += len(fixes)
                    if not fixes:
                        stages.append(parsed[s])
                        continue
                    corrections = folder / f"{s.stem}.corrections.json"
                    corrections.write_text(json.dumps(fixes, indent=1))
                    out = folder / s.name
                    sg("correct", parsed[s], corrections, "-o", out)
                    stages.append(out)
                runs.append({"fixed": fixed, **relearn(f"{how}-k{k}-r{r}", stages)})
            rows.append({"strategy": "least confident" if how == "least" else "random", "k": k,
                         **_mean(runs), "runs": runs})
    return {"split": split, "found": found, "seed_scenes": len(seed), "pool": len(pool), "test": len(test),
            "pool_nodes": sum(len(nodes[s]) for s in pool),
            "pool_wrong_nodes": sum(n["label"] != right_label(n, truths[s]) for s in pool for n in nodes[s]),
            "rows": rows}


def _mean(rows: list[dict]) -> dict:
    return {key: sum(r[key] for r in rows) / len(rows) for key in rows[0] if key in METRICS or key == "fixed"}


def run(args: argparse.Namespace) -> dict:
    """Every split, and the rows averaged over them."""
    started = time.perf_counter()
    splits = [run_split(args, split) for split in range(args.splits)]
    if args.found_only:
        return {"dataset": str(args.dataset), "splits": splits, "seconds": time.perf_counter() - started}
    rows = []
    for i, row in enumerate(splits[0]["rows"]):
        same = [s["rows"][i] for s in splits]
        rows.append({"strategy": row["strategy"], "k": row["k"], **_mean(same)})
    wins = {}
    for k in args.k:
        pairs = [(next(r for r in s["rows"] if r["strategy"] == "least confident" and r["k"] == k),
                  next(r for r in s["rows"] if r["strategy"] == "random" and r["k"] == k)) for s in splits]
        wins[k] = sum(least["object_f1"] > rand["object_f1"] for least, rand in pairs)
    return {"dataset": str(args.dataset), "splits": splits, "rows": rows, "least_wins": wins,
            "random_repeats": args.random_repeats, "seconds": time.perf_counter() - started,
            "command": "scripts/correction_loop.py " + " ".join(sys.argv[1:])}


def table(result: dict) -> str:
    base = next(r for r in result["rows"] if r["k"] == 0)["object_f1"]
    lines = ["| re-learned from | k | labels changed per split | object F1 | gain over uncorrected | "
             "object instance F1 | hierarchy F1 |", "|---|---|---|---|---|---|---|"]
    for r in result["rows"]:
        k = "" if r["k"] is None else str(r["k"])
        fixed = f"{r['fixed']:.1f}" if "fixed" in r else ""
        lines.append(f"| {r['strategy']} | {k} | {fixed} | {100 * r['object_f1']:.1f} | "
                     f"{100 * (r['object_f1'] - base):+.1f} | {100 * r['object_instance_f1']:.1f} | "
                     f"{100 * r['hierarchy_f1']:.1f} |")
    return "\n".join(lines)


def main() -> int:
    p = argparse.ArgumentParser(prog="scripts/correction_loop.py", description=__doc__.split("\n\n")[0])
    p.add_argument("--dataset", type=Path, required=True)
    p.add_argument("--seed-scenes", type=int, default=10)
    p.add_argument("--pool", type=int, default=12)
    p.add_argument("--k", type=int, nargs="+", default=[1, 3, 5])
    p.add_argument("--random-repeats", type=int, default=3)
    p.add_argument("--splits", type=int, default=3, help="splits of the dataset, seeded 0, 1, ...")
    p.add_argument("--work", type=Path, default=None)
    p.add_argument("--out", type=Path, default=None)
    p.add_argument("--found-only", action="store_true",
                   help="only count the fixable errors among each pool scene's first k nodes, per order (no re-learning)")
    args = p.parse_args()
    args.work = args.work or args.dataset.parent / ".reproduce" / f"correction-loop-{args.dataset.name}"
    result = run(args)
    if args.found_only:
        for split in result["splits"]:
            print(f"split {split['split']}: fixable errors in the first k nodes per scene: " + "; ".join(
                f"k = {k}: queue {f['queue']}, stored confidence {f['stored_confidence']}, random {f['random']:.1f}"
                for k, f in split["found"].items()))
        return 0
    result["table"] = table(result)
    print(result["table"])
    wrong = sum(s["pool_wrong_nodes"] for s in result["splits"])
    nodes = sum(s["pool_nodes"] for s in result["splits"])
    print(f"{wrong} of {nodes} pool nodes wrong under the seed grammars; least confident beat random "
          f"(object F1) in {result['least_wins']} of {len(result['splits'])} splits; {result['seconds']:.0f} s")
    if args.out:
        args.out.write_text(json.dumps(result, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
