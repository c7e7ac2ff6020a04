"""Reproduces the paper's Section 6 on the generated datasets: regenerates the datasets,
runs every experiment through `scenegrammar eval --json`, and writes `docs/results.md`
with tables, paper-style plots (docs/img/results/) and example parses drawn like the
paper's Figure 10 (`scenegrammar render`).

    scripts/reproduce [--quick] [--out docs] [--datasets DIR] [--work DIR] [--seed 0] [--procthor DIR]

`--quick` builds the `--quick` datasets (2-3 scenes each) and uses split protocols: it
checks the pipeline end to end in a few minutes, not the numbers. Results of each `eval`
run are cached in the work folder by command line; `--fresh` ignores the cache.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import platform
import shlex
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parent.parent
MAPS = REPO / "scripts" / "maps"

SMALL = ["small-bedroom", "small-library"]
CLEAN = ["bedroom", "classroom", "library"]
HARD = ["bedroom-hard", "classroom-hard", "library-hard"]
OVERSEG = "bedroom-overseg"
METHODS = ["hierarchical", "flat", "shape-only"]
COLORS = {"shape-only": "#d62728", "flat": "#2ca02c", "hierarchical": "#1f77b4", "exact": "#9467bd"}
NAMES = {"shape-only": "Shape only", "flat": "Flat grammar", "hierarchical": "Ours (hierarchical)"}

# What the paper says for each experiment (Liu et al. 2014, Sec. 6). The paper prints
# most results as plots only; where the text gives no number we quote its claim.
PAPER = {
    "fig6": "≈100 % F1 on the small clean sets (17 bedrooms, 8 libraries); ≈80 % on the Trimble 3D "
    "Warehouse sets (bedroom 77, classroom 30, library 8). Numbers beyond these are only in the bars.",
    "fig7": "Hierarchical above flat above shape-only on every dataset (bars only, no numbers in the text).",
    "fig8": "Bedroom-oversegmented: ours above flat above shape-only overall; shape-only is better only on "
    "mattresses, flat only on chairs (bars only).",
    "fig9": "Grammar learned on their Bedroom set, 90 Sketch2Scene bedrooms parsed, scored at the leaves on "
    "Sketch2Scene's coarser labels: hierarchical best on average, flat worse than shape-only on several "
    "labels, results similar to the leave-one-out ones.",
    "fig11": "About 40 % of the training scenes give about the accuracy of 100 %, except on Library "
    "(8 scenes); accuracy rises with more training data on every dataset.",
    "fig12": "Disabling any term lowers F1; geometry matters most in bedrooms, spatial and cardinality "
    "in libraries.",
    "fig13": "DP finds the exhaustive optimum on 16 of 17 small bedrooms (the miss: a true internal node "
    "not proposed). Very few true internal nodes missing on well-segmented sets, mixed results on "
    "over-segmented ones; the truth is in the search space for 85 % of scenes, and of those only one "
    "parse has a higher energy than the truth.",
    "fig14": "Running time grows with leaf count but stays tractable up to ~150 leaves (log-seconds axis "
    "0-20); exhaustive search takes 35 min on 10 leaves where the DP takes 3 s.",
}


# --- running the engine ------------------------------------------------------------------


@dataclass
class Ctx:
    exe: Path
    datasets: Path
    work: Path
    out: Path
    quick: bool
    seed: int
    fresh: bool
    threads: int | None
    reuse: bool = False
    procthor: Path | None = None
    exe_hash: str = ""
    realistic_runs: dict[str, dict] = field(default_factory=dict)
    runs: list[dict[str, Any]] = field(default_factory=list)
    env: dict[str, str] = field(default_factory=lambda: dict(os.environ))

    @property
    def img(self) -> Path:
        return self.out / "img" / "results"

    def shown(self, path: Path) -> str:
        """A path as it appears in the commands printed in results.md."""
        if self.procthor is not None and path.is_relative_to(self.procthor):
            return "procthor/" + str(path.relative_to(self.procthor))
        try:
            return "datasets/" + str(path.relative_to(self.datasets))
        except ValueError:
            try:
                return str(path.relative_to(REPO))
            except ValueError:
                return str(path)


def log(msg: str) -> None:
    print(f"[reproduce] {msg}", file=sys.stderr, flush=True)


def protocol_args(ctx: Ctx, protocol: str, test_share: float | None = None) -> list[str]:
    if ctx.quick:
        return ["--protocol", "split", "--test-share", "0.5"]
    if protocol == "loo":
        return ["--protocol", "loo"]
    if protocol == "kfold":
        return ["--protocol", "kfold", "--folds", "5"]
    return ["--protocol", "split", "--test-share", str(test_share)]


def protocol_text(args: list[str]) -> str:
    if "loo" in args:
        return "leave-one-out"
    if "kfold" in args:
        return f"{args[args.index('--folds') + 1]}-fold cross-validation"
    share = float(args[args.index("--test-share") + 1])
    return f"seeded split, {share:.0%} of scenes parsed, the rest trains"


def run_eval(ctx: Ctx, key: str, dataset: str, proto: list[str], *, methods: list[str], extra: list[str] = ()) -> dict:
    """`scenegrammar eval DATASET ... --json`, cached in the work folder by command line."""
    args = [ctx.datasets / dataset, *proto, "--methods", ",".join(methods), "--seed", str(ctx.seed), *extra, "--json"]
    cmd = [str(ctx.exe), "eval", *map(str, args)]
    if ctx.threads:
        cmd[1:1] = ["--threads", str(ctx.threads)]
    shown = "scenegrammar eval " + " ".join(ctx.shown(a) if isinstance(a, Path) else shlex.quote(str(a)) for a in args)
    shown = shown.replace(str(ctx.datasets), "datasets")
    cache = ctx.work / f"{key}.json"
    if cache.exists() and not ctx.fresh:
        stored = json.loads(cache.read_text())
        if stored.get("cmd") == cmd and stored.get("exe") == ctx.exe_hash:
            ctx.runs.append({"key": key, "command": shown, "secs": stored["secs"], "cached": True})
            return stored["result"]
    log(f"{key}: {shown}")
    started = time.monotonic()
    proc = subprocess.run(cmd, capture_output=True, text=True, env=ctx.env)
    secs = time.monotonic() - started
    if proc.returncode != 0:
        raise SystemExit(f"reproduce: {shown} failed (exit {proc.returncode}):\n{proc.stderr[-3000:]}")
    result = json.loads(proc.stdout)
    _atomic_write(cache, json.dumps({"cmd": cmd, "exe": ctx.exe_hash, "secs": secs, "result": result}))
    log(f"{key}: {secs:.1f} s")
    ctx.runs.append({"key": key, "command": shown, "secs": secs, "cached": False})
    return result


def _atomic_write(path: Path, text: str | bytes) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    with os.fdopen(fd, "wb") as f:
        f.write(text.encode() if isinstance(text, str) else text)
    os.replace(tmp, path)


def summary(result: dict, method: str = "hierarchical") -> dict:
    return next(s for s in result["summaries"] if s["method"] == method)


def method_result(result: dict, method: str = "hierarchical") -> dict:
    return next(r for r in result["results"] if r["method"] == method)


def f1(c: dict) -> float:
    p = c["correct"] / c["predicted"] if c["predicted"] > 0 else 0.0
    r = c["correct"] / c["truth"] if c["truth"] > 0 else 0.0
    return 2 * p * r / (p + r) if p + r > 0 else 0.0


def per_label_f1(result: dict, method: str) -> dict[str, float]:
    return {label: f1(c) for label, c in method_result(result, method)["score"]["objects"].items()}


def label_areas(result: dict) -> dict[str, float]:
    """True surface area per object label, labels of the test truth only."""
    return {label: c["truth"] for label, c in method_result(result, "hierarchical")["score"]["objects"].items()
            if c["truth"] > 0}


def vanished(result: dict, method: str = "hierarchical") -> list[str]:
    """Labels of the test truth the method never gets right (F1 0), `unknown` aside: the
    real-scenes issue asks that no label seen in training vanish. Where the grammars were
    learned, only labels some test scene was taught by at least two training scenes count
    (`trained_on`); with given grammars every label of the truth counts."""
    r = method_result(result, method)
    taught = r.get("trained_on") or {}
    return sorted(label for label, c in r["score"]["objects"].items()
                  if c["truth"] > 0 and label != "unknown" and f1(c) == 0.0
                  and (not taught or taught.get(label, 0) >= 2))


def absent_note(result: dict) -> str:
    """Labels predicted by some method that the test scenes' truth does not have."""
    absent = sorted({label for r in result["results"] for label, c in r["score"]["objects"].items()
                     if c["truth"] == 0 and c["predicted"] > 0})
    return (f" Predicted but absent from the test truth (F1 0 in the look-alike mean, left out of the per-label "
            f"rows): {', '.join(absent)}." if absent else "")


# --- plots -------------------------------------------------------------------------------


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    plt.rcParams.update({"font.size": 10, "axes.spines.top": False, "axes.spines.right": False,
                         "savefig.dpi": 110, "figure.dpi": 110})
    return plt


def _save(ctx: Ctx, fig, name: str) -> str:
    ctx.img.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{name}.", suffix=".png", dir=ctx.img)
    os.close(fd)
    fig.savefig(tmp, bbox_inches="tight", metadata={"Software": None})
    os.replace(tmp, ctx.img / name)
    _plt().close(fig)
    return f"img/results/{name}"


def bars(ctx: Ctx, name: str, groups: list[str], series: dict[str, list[float]], *, ylabel: str, title: str,
         colors: dict[str, str] | None = None, ylim: tuple[float, float] = (0, 100), rotate: bool = False) -> str:
    plt = _plt()
    import numpy as np

    width = max(6.0, 0.42 * len(groups) * max(1, len(series)) * 0.8 + 1.5)
    fig, ax = plt.subplots(figsize=(min(width, 16), 3.6))
    x = np.arange(len(groups))
    w = 0.8 / max(1, len(series))
    for i, (label, values) in enumerate(series.items()):
        color = (colors or {}).get(label)
        bs = ax.bar(x + (i - (len(series) - 1) / 2) * w, [100 * v for v in values], w, label=label, color=color)
        if len(groups) * len(series) <= 40:
            ax.bar_label(bs, fmt="%.1f", fontsize=6.5, padding=2, rotation=90)
    ax.set_xticks(x, groups, rotation=45 if rotate else 0, ha="right" if rotate else "center")
    ax.set_ylabel(ylabel)
    ax.set_ylim(ylim[0], ylim[1] * 1.12)
    ax.set_yticks(range(int(ylim[0]), int(ylim[1]) + 1, 20))
    ax.set_title(title, pad=24)
    ax.grid(axis="y", alpha=0.3)
    ax.legend(loc="lower center", bbox_to_anchor=(0.5, 1.0), ncol=len(series), fontsize=8, frameon=False)
    return _save(ctx, fig, name)


# --- experiments -------------------------------------------------------------------------


def fmt(v: float | None, pct: bool = True) -> str:
    if v is None:
        return "–"
    return f"{100 * v:.1f}" if pct else f"{v:.3f}"


def table(header: list[str], rows: list[list[str]]) -> str:
    out = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    out += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(out)


@dataclass
class Section:
    title: str
    body: str


def main_runs(ctx: Ctx) -> dict[str, dict]:
    """Figures 6 and 7: every clean dataset (and the hard ones), leave-one-out, three methods."""
    out = {}
    for ds in SMALL + CLEAN + HARD:
        out[ds] = run_eval(ctx, f"main-{ds}", ds, protocol_args(ctx, "loo"), methods=METHODS)
    return out


def overseg_run(ctx: Ctx) -> dict:
    return run_eval(ctx, "overseg", OVERSEG, protocol_args(ctx, "split", 0.2), methods=METHODS)


def fig6(ctx: Ctx, main: dict[str, dict], over: dict) -> Section:
    sets = SMALL + CLEAN + HARD + [OVERSEG]
    res = {**main, OVERSEG: over}
    hier = [summary(res[d])["hierarchy_f1"] for d in sets]
    obj = [summary(res[d])["object_f1"] for d in sets]
    png = bars(ctx, "fig06_hierarchical_f1.png", sets, {"all labels (objects and groups)": hier, "object labels": obj},
               ylabel="% F1 score", title="Figure 6: hierarchical parsing, F1 per dataset",
               colors={"all labels (objects and groups)": "#1f77b4", "object labels": "#aec7e8"}, rotate=True)
    rows = []
    for d in sets:
        s = summary(res[d])
        rows.append([d, str(s["scenes"]), fmt(s["hierarchy_f1"]), fmt(s["object_f1"]), fmt(s["group_instance_f1"]),
                     fmt(s["object_instance_f1"]), "≈100" if d in SMALL else "≈80 (Trimble)" if d in CLEAN else "–"])
    body = (f"**Paper:** {PAPER['fig6']}\n\n![Figure 6]({png})\n\n"
            + table(["dataset", "scenes", "F1 all labels", "F1 objects", "group instance F1", "object instance F1",
                     "paper F1 %"], rows)
            + "\n\nF1 all labels is the paper's measure (surface-area-weighted precision and recall per label, over "
            "every node but the root); instance F1 counts a predicted node right when a true node of the same label "
            "covers the same leaves with IoU ≥ 0.5. Protocol: leave-one-out, except bedroom-overseg (a seeded "
            "split, 20 % parsed; Figure 8).")
    return Section("Figure 6 — hierarchical parsing", body)


def fig7(ctx: Ctx, main: dict[str, dict], over: dict) -> tuple[Section, list[list[str]]]:
    sets = SMALL + CLEAN + HARD + [OVERSEG]
    res = {**main, OVERSEG: over}
    series = {NAMES[m]: [summary(res[d], m)["object_f1"] for d in sets] for m in ["shape-only", "flat", "hierarchical"]}
    colors = {NAMES[m]: COLORS[m] for m in METHODS}
    png = bars(ctx, "fig07_methods.png", sets, series, ylabel="% F1 score (object labels)",
               title="Figure 7: object labels, three methods", colors=colors, rotate=True)
    look = {NAMES[m]: [summary(res[d], m)["lookalike_f1"] or 0.0 for d in sets] for m in ["shape-only", "flat", "hierarchical"]}
    png2 = bars(ctx, "fig07_lookalikes.png", sets, look, ylabel="% mean F1, look-alike labels",
                title="Figure 7 (look-alike labels only)", colors=colors, rotate=True)
    rows = []
    for d in sets:
        h, fl, sh = (summary(res[d], m) for m in METHODS)
        rows.append([d, fmt(h["object_f1"]), fmt(fl["object_f1"]), fmt(sh["object_f1"]),
                     fmt(h["lookalike_f1"]), fmt(fl["lookalike_f1"]), fmt(sh["lookalike_f1"]),
                     f"{h['mean_parse_secs']:.2f} / {fl['mean_parse_secs']:.2f}"])
    body = (f"**Paper:** {PAPER['fig7']}\n\n![Figure 7]({png})\n\n![Figure 7, look-alikes]({png2})\n\n"
            + table(["dataset", "hier. obj F1", "flat obj F1", "shape obj F1", "hier. look-alike F1",
                     "flat look-alike F1", "shape look-alike F1", "parse s/scene hier. / flat"], rows)
            + "\n\nObject F1 is area-weighted over the object labels at the leaves (the paper's Figure 7 measure); "
            "the look-alike F1 is the unweighted mean F1 over the annotation guide's look-alikes, the objects only "
            "context separates: each label marked ⚠ in `docs/vocabulary.md` and the labels it is marked with "
            "(`crates/core/src/eval.rs`, `lookalikes`).")
    return Section("Figure 7 — hierarchy against flat grammar and shape only", body), rows


def fig8(ctx: Ctx, over: dict) -> Section:
    areas = label_areas(over)
    labels = sorted(areas, key=lambda k: -areas[k])
    per = {m: per_label_f1(over, m) for m in METHODS}
    groups = ["overall"] + labels
    series = {NAMES[m]: [summary(over, m)["object_f1"]] + [per[m].get(lab, 0.0) for lab in labels]
              for m in ["shape-only", "flat", "hierarchical"]}
    png = bars(ctx, "fig08_overseg.png", groups, series, ylabel="% F1 score",
               title="Figure 8: over-segmented bedrooms, per object label",
               colors={NAMES[m]: COLORS[m] for m in METHODS}, rotate=True)
    rows = [["overall (area-weighted)"] + [fmt(summary(over, m)["object_f1"]) for m in METHODS],
            ["look-alike mean"] + [fmt(summary(over, m)["lookalike_f1"]) for m in METHODS]]
    rows += [[lab] + [fmt(per[m].get(lab)) for m in METHODS] for lab in labels]
    s = summary(over)
    cmd = next(r["command"] for r in ctx.runs if r["key"] == "overseg")
    body = (f"**Paper:** {PAPER['fig8']}\n\n![Figure 8]({png})\n\n"
            + table(["label", "hierarchical", "flat", "shape only"], rows)
            + f"\n\nProtocol: {protocol_text(cmd.split())}; {s['scenes']} scenes parsed. Leaves are object parts "
            "(median 127 per room); the grammar learns a part label per object category (`chair#part`), so the "
            "parser must also find the objects. Shape-only labels each part on its own." + absent_note(over))
    return Section("Figure 8 — over-segmented bedrooms", body)


def fig9(ctx: Ctx) -> Section:
    src, dst = "bedroom", "bedroom-hard"
    mp = MAPS / "sketch2scene_bedroom.json"
    res = run_eval(ctx, "cross", dst, [], methods=METHODS,
                   extra=["--train", ctx.datasets / src, "--map", mp])
    areas = label_areas(res)
    labels = sorted(areas, key=lambda k: -areas[k])
    per = {m: per_label_f1(res, m) for m in METHODS}
    series = {NAMES[m]: [summary(res, m)["object_f1"]] + [per[m].get(lab, 0.0) for lab in labels]
              for m in ["shape-only", "flat", "hierarchical"]}
    png = bars(ctx, "fig09_cross.png", ["overall"] + labels, series, ylabel="% F1 score (mapped labels)",
               title=f"Figure 9: trained on {src}, parsing {dst}, coarse labels",
               colors={NAMES[m]: COLORS[m] for m in METHODS}, rotate=True)
    fine = run_eval(ctx, "cross-fine", dst, [], methods=METHODS, extra=["--train", ctx.datasets / src])
    rows = [["overall (area-weighted)"] + [fmt(summary(res, m)["object_f1"]) for m in METHODS],
            ["*without the map: object F1 on our labels*"] + [fmt(summary(fine, m)["object_f1"]) for m in METHODS],
            ["*without the map: look-alike F1*"] + [fmt(summary(fine, m)["lookalike_f1"]) for m in METHODS]]
    rows += [[lab] + [fmt(per[m].get(lab)) for m in METHODS] for lab in labels]
    mapping = json.loads(mp.read_text())
    coarse: dict[str, list[str]] = {}
    for k, v in mapping.items():
        coarse.setdefault(v, []).append(k)
    maptext = "; ".join(f"{v} ← {', '.join(ks)}" for v, ks in sorted(coarse.items()))
    body = (f"**Paper:** {PAPER['fig9']}\n\n![Figure 9]({png})\n\n"
            + table(["mapped label", "hierarchical", "flat", "shape only"], rows)
            + f"\n\nWe have no Sketch2Scene data; the stand-in is a source with another style: grammars are learned "
            f"once on all of `{src}` and every scene of `{dst}` ({summary(res)['scenes']} scenes, look-alike "
            "pairs drawn from one shared distribution of designs and sizes) is parsed, then both parse and truth "
            f"are mapped to a coarser label set before scoring (`{ctx.shown(mp)}`: {maptext}; other labels kept). "
            "As in the paper, the coarse labels hide the hard part: the look-alike pairs of the hard set mostly merge "
            "(nightstand and cabinet, table and desk lamps), so the rows without the map are the stricter test of "
            "transfer." + absent_note(res))
    return Section("Figure 9 — another dataset, coarser labels", body)


def fig11(ctx: Ctx) -> Section:
    fractions = [0.4, 1.0] if ctx.quick else [0.1, 0.4, 0.7, 1.0]
    plan = [(OVERSEG, protocol_args(ctx, "split", 0.2)), ("bedroom", protocol_args(ctx, "loo")),
            ("library", protocol_args(ctx, "loo")), ("classroom", protocol_args(ctx, "split", 0.3))]
    if ctx.quick:  # the over-segmented rooms are the slow ones; the quick run checks the pipeline
        plan = plan[1:]
    curves: dict[str, list[float]] = {}
    looks: dict[str, list[float | None]] = {}
    protos = {}
    for ds, proto in plan:
        curves[ds], looks[ds] = [], []
        protos[ds] = protocol_text(proto)
        for fr in fractions:
            r = run_eval(ctx, f"fraction-{ds}-{fr}", ds, proto, methods=["hierarchical"],
                         extra=["--train-fraction", str(fr)])
            curves[ds].append(summary(r)["object_f1"])
            looks[ds].append(summary(r)["lookalike_f1"])
    plt = _plt()
    fig, ax = plt.subplots(figsize=(5.5, 3.8))
    for ds, ys in curves.items():
        ax.plot(fractions, [100 * y for y in ys], marker="o", label=ds)
    ax.set_xlabel("Fraction of training set")
    ax.set_ylabel("% F1 score (object labels)")
    ax.set_xlim(0, 1.05)
    ax.set_ylim(0, 100)
    ax.grid(alpha=0.3)
    ax.legend(loc="lower right")
    ax.set_title("Figure 11: training-set size")
    png = _save(ctx, fig, "fig11_training_fraction.png")
    rows = [[ds, protos[ds]] + [f"{fmt(y)} ({fmt(lk)})" for y, lk in zip(curves[ds], looks[ds])] for ds in curves]
    body = (f"**Paper:** {PAPER['fig11']}\n\n![Figure 11]({png})\n\n"
            + table(["dataset", "protocol"] + [f"{int(100 * f)} %" for f in fractions], rows)
            + "\n\nCells: object F1 (look-alike F1), hierarchical method; each test scene's grammar is learned on "
            "that share of its training scenes, drawn with the seed.")
    return Section("Figure 11 — training-set size", body)


def fig12(ctx: Ctx) -> Section:
    plan = [("bedroom", protocol_args(ctx, "loo")), ("classroom", protocol_args(ctx, "split", 0.3)),
            ("library", protocol_args(ctx, "loo"))]
    variants = [("all terms", []), ("no geometry", ["--disable-term", "geometry"]),
                ("no spatial", ["--disable-term", "spatial"]), ("no cardinality", ["--disable-term", "cardinality"])]
    vals: dict[str, list[float]] = {v: [] for v, _ in variants}
    looks: dict[str, list[float | None]] = {v: [] for v, _ in variants}
    protos = {}
    for ds, proto in plan:
        protos[ds] = protocol_text(proto)
        for v, extra in variants:
            r = run_eval(ctx, f"ablation-{ds}-{v.replace(' ', '-')}", ds, proto, methods=["hierarchical"], extra=extra)
            vals[v].append(summary(r)["object_f1"])
            looks[v].append(summary(r)["lookalike_f1"])
    colors = {"all terms": "#1f77b4", "no geometry": "#ff7f0e", "no spatial": "#bcbd22", "no cardinality": "#7f7f7f"}
    png = bars(ctx, "fig12_ablation.png", [d for d, _ in plan], vals, ylabel="% F1 score (object labels)",
               title="Figure 12: energy terms switched off one at a time", colors=colors)
    rows = [[ds, protos[ds]] + [f"{fmt(vals[v][i])} ({fmt(looks[v][i])})" for v, _ in variants]
            for i, (ds, _) in enumerate(plan)]
    body = (f"**Paper:** {PAPER['fig12']}\n\n![Figure 12]({png})\n\n"
            + table(["dataset", "protocol"] + [v for v, _ in variants], rows)
            + "\n\nCells: object F1 (look-alike F1), hierarchical method, `--disable-term` as in the column.")
    return Section("Figure 12 — energy terms", body)


def fig13(ctx: Ctx, main: dict[str, dict], over: dict) -> Section:
    ds = "small-bedroom"
    lines = []
    try:
        ex = run_eval(ctx, "exact", ds, protocol_args(ctx, "loo"), methods=["hierarchical", "exact"])
    except SystemExit as e:
        ex = None
        lines.append(f"The exact-search comparison could not run (`--methods hierarchical,exact` failed: {e}); only "
                     "the missing-candidate curve is reported.")
    if ex is not None:
        dp = {r["scene"]: r for r in method_result(ex, "hierarchical")["per_scene"]}
        exact = {r["scene"]: r for r in method_result(ex, "exact")["per_scene"]}
        both = sorted(set(dp) & set(exact))
        agree = [s for s in both if abs(dp[s]["energy"] - exact[s]["energy"]) <= 1e-6 * max(1.0, abs(exact[s]["energy"]))]
        worse = [s for s in both if s not in agree]
        lower = [s for s in both if dp[s]["energy"] < exact[s]["energy"] - 1e-6 * max(1.0, abs(exact[s]["energy"]))]
        dsecs = [dp[s]["secs"] for s in both]
        esecs = [exact[s]["secs"] for s in both]
        most = max(both, key=lambda s: exact[s]["leaves"]) if both else None
        lines.append(
            f"**Exact search on {ds}** ({len(both)} scenes, ≤ 10 leaves; {protocol_text(protocol_args(ctx, 'loo'))}): "
            f"the DP's energy equals the exhaustive optimum (within 10⁻⁶ relative) on **{len(agree)} of {len(both)}** "
            f"scenes (paper: 16 of 17)" + (f"; it differs on {', '.join(worse)}" if worse else "")
            + (f" (lower than 'exact' on {', '.join(lower)}: a bug)" if lower else "") + ". "
            + (f"Exhaustive search takes {sum(esecs) / len(esecs):.2f} s per scene on average "
               f"({exact[most]['secs']:.1f} s on {exact[most]['leaves']} leaves), the DP {sum(dsecs) / len(dsecs) * 1000:.0f} ms "
               "(paper: 35 min against 3 s on 10 leaves)." if both else ""))
        s = summary(ex, "hierarchical")
        se = summary(ex, "exact")
        lines.append(f"Object F1 on these scenes: DP {fmt(s['object_f1'])}, exact {fmt(se['object_f1'])}.")
    # Cumulative curves of the share of missing true internal nodes.
    curves = {OVERSEG: over, "bedroom": main["bedroom"], "classroom": main["classroom"], "library": main["library"]}
    plt = _plt()
    import numpy as np

    fig, ax = plt.subplots(figsize=(5.5, 3.8))
    rows = []
    xs = np.linspace(0, 100, 201)
    for name, r in curves.items():
        hr = method_result(r)
        miss = np.array(hr["missing_true_internal"]) * 100
        if not len(miss):
            continue
        ys = [(miss <= x + 1e-9).mean() * 100 for x in xs]
        ax.plot(xs, ys, label=name)
        pairs = [(p["energy"], p["truth_energy"]) for p in hr["per_scene"]]
        complete = [i for i, m in enumerate(miss) if m == 0]
        higher = [i for i in complete if i < len(pairs) and pairs[i][1] is not None
                  and pairs[i][0] > pairs[i][1] + 1e-9 * max(1.0, abs(pairs[i][1]))]
        s = summary(r)
        rows.append([name, str(len(miss)), f"{(miss == 0).mean() * 100:.0f} %", f"{miss.mean():.1f} %",
                     f"{miss.max():.1f} %", fmt(s["parse_at_most_truth"]),
                     f"{len(higher)} of {len(complete)}"])
    worst = max((float(np.max(method_result(r)["missing_true_internal"] or [0])) * 100 for r in curves.values()),
                default=0.0)
    ax.set_xlabel("% nodes missing from the hypothesis")
    ax.set_ylabel("% scene graphs")
    ax.set_xlim(0, min(100.0, max(10.0, 1.3 * worst)))
    ax.set_ylim(0, 102)
    ax.grid(alpha=0.3)
    ax.legend(loc="lower right")
    ax.set_title("Figure 13: true internal nodes not proposed (x axis cut at the worst scene)")
    png = _save(ctx, fig, "fig13_missing_nodes.png")
    body = (f"**Paper:** {PAPER['fig13']}\n\n" + "\n\n".join(lines) + f"\n\n![Figure 13]({png})\n\n"
            + table(["dataset", "scenes", "scenes with every true group proposed", "mean % missing", "worst % missing",
                     "% parses with energy ≤ truth", "complete scenes whose parse has higher energy than the truth"],
                    rows)
            + "\n\nA curve's Y at X is the share of scenes in which at most X % of the true internal nodes (groups, "
            "and objects made of several leaves) were not among the candidate groups (Sec. 5.2.1). Same runs as "
            "Figures 7 and 8.")
    return Section("Figure 13 — search approximations", body)


def fig14(ctx: Ctx, main: dict[str, dict], over: dict) -> Section:
    plt = _plt()
    import numpy as np

    fig, ax = plt.subplots(figsize=(5.5, 3.8))
    rows = []
    for name, r, color in [(OVERSEG, over, "#1f77b4"), ("bedroom", main["bedroom"], "#ff7f0e"),
                           ("classroom", main["classroom"], "#2ca02c"), ("library", main["library"], "#9467bd")]:
        t = np.array(method_result(r)["timings"], dtype=float)
        if not len(t):
            continue
        ax.scatter(t[:, 0], t[:, 1], s=14, label=name, color=color, alpha=0.8)
        rows.append([name, str(len(t)), f"{t[:, 0].min():.0f}–{t[:, 0].max():.0f}", f"{np.median(t[:, 1]):.2f}",
                     f"{t[:, 1].max():.2f}"])
    ax.set_yscale("log")
    ax.set_xlabel("Number of input leaf nodes")
    ax.set_ylabel("Running time (s, log scale)")
    ax.grid(alpha=0.3, which="both")
    ax.legend(loc="lower right")
    ax.set_title("Figure 14: parse time against leaf count")
    png = _save(ctx, fig, "fig14_parse_time.png")
    body = (f"**Paper:** {PAPER['fig14']}\n\n![Figure 14]({png})\n\n"
            + table(["dataset", "scenes", "leaves", "median s", "max s"], rows)
            + "\n\nWall-clock parse time of the hierarchical method per scene (candidates and DP, not reading the "
            "stage), taken from the Figure 7 and 8 runs, in which scenes are parsed two at a time on the two "
            "cores, so each time includes some contention.")
    return Section("Figure 14 — parse time", body)


# --- examples (Figure 10) ----------------------------------------------------------------


PROCTHOR_ROOMS = ("bedroom", "living_room", "kitchen")
# Decor, toys, sports gear and appliances held out as out of vocabulary to measure
# `unknown` on real data (labels a room type lacks are ignored).
PROCTHOR_OUT_OF_VOCABULARY = ("statue", "vase", "box", "dog_bed", "safe", "teddy_bear", "baseball_bat", "basket_ball",
                              "tennis_racket", "candle", "cart", "garbage_bag", "kettle", "toaster", "coffee_machine")


def real_data(ctx: Ctx) -> Section:
    """ProcTHOR-1k's train split (real-scenes issue, item 7): 5-fold cross-validation per
    room type, the paper's method against shape-only."""
    assert ctx.procthor is not None
    rows = []
    for room in PROCTHOR_ROOMS:
        if not (ctx.procthor / room).is_dir():
            raise SystemExit(f"reproduce: {ctx.procthor / room} is missing (scripts/procthor_to_usd.py writes it)")
        r = run_eval(ctx, f"procthor_{room}_kfold5", str(ctx.procthor / room), ["--protocol", "kfold", "--folds", "5"],
                     methods=["hierarchical", "shape-only"])
        for m in ("hierarchical", "shape-only"):
            s = summary(r, m)
            rows.append([room.replace("_", " "), m, str(s["scenes"]), fmt(s["object_f1"]), fmt(s["object_instance_f1"]),
                         fmt(s["group_instance_f1"]), fmt(s["missing_true_internal"]), fmt(s["parse_at_most_truth"]),
                         ", ".join(vanished(r, m)) or "none"])
    body = ("ProcTHOR-1k (`Ram81/procthor-1k`, asset groups of `allenai/procthor`) is a real, independently made set "
            "of houses: objects are their assets' boxes, groups the asset-group templates they were placed from, plus "
            "walls, floor, doors and windows (`docs/datasets.md`). Only its train split is used here (all its houses "
            "are single rooms), converted by `scripts/procthor_to_usd.py`; the data stays out of the repository, and "
            "this section is written only when `scripts/reproduce --procthor DIR` is given the converted folder. "
            "5-fold cross-validation (seeded): every room parsed once with a grammar learned from the other four "
            "folds. Object F1 is area-weighted (architecture included); instance F1 counts objects and groups "
            "matched by their leaf sets; 'missing' is the share of true groups that are not candidates; "
            "'E ≤ truth' the share of rooms whose parse has at most the annotation's energy; 'labels at F1 0' the "
            "labels of the parsed rooms' truth that the method never gets right although some room holding them "
            "was parsed with a grammar taught by at least two training rooms holding them (`trained_on`; the "
            "issue's \"seen in ≥ 2 training scenes\"; `docs/algorithm.md`, \"Evaluation\").\n\n")
    body += table(["room type", "method", "rooms", "object F1 %", "object instance F1 %", "group instance F1 %",
                   "missing %", "E ≤ truth %", "labels at F1 0"], rows)
    oov = [a for label in PROCTHOR_OUT_OF_VOCABULARY for a in ("--out-of-vocabulary", label)]
    rows = []
    for room in PROCTHOR_ROOMS:
        for threshold in ("off", "learned"):
            r = run_eval(ctx, f"procthor_{room}_kfold5_oov_{threshold}", str(ctx.procthor / room),
                         ["--protocol", "kfold", "--folds", "5"], methods=["hierarchical"],
                         extra=[*oov, "--unknown-threshold", threshold])
            s = summary(r, "hierarchical")
            rows.append([room.replace("_", " "), threshold, fmt(s["object_f1"]), fmt(s["object_instance_f1"]),
                         fmt(s["group_instance_f1"]), fmt(s["unknown_recall"]), fmt(s["unknown_precision"]),
                         fmt(s["false_unknown"])])
    body += ("\n\nUnknown on real data: the labels " + ", ".join(f"`{label}`" for label in PROCTHOR_OUT_OF_VOCABULARY)
             + " are held out as out of vocabulary (`eval --out-of-vocabulary`): removed from every training fold, "
             "annotated `unknown` in the parsed rooms. 'OOV left unknown' is the share of their area the parse left "
             "`unknown`; 'precision' the share of the area left unknown that is out of vocabulary; 'false unknown' "
             "the share of in-vocabulary object area wrongly left unknown. ProcTHOR's objects are their assets' "
             "boxes, so a vase and a bowl differ only in size: a hard case for any shape-based unknown.\n\n")
    body += table(["room type", "unknown threshold", "object F1 %", "object instance F1 %", "group instance F1 %",
                   "OOV left unknown %", "precision %", "false unknown %"], rows)
    return Section("Real data: ProcTHOR-1k train split, 5-fold", body)


# Held-out realistic rooms (real-scenes issue, item 6): scene type, embedded grammar, rooms,
# extra `scenegen scene` flags. Seeds from 1000 on: the embedded grammars train on seed 0's
# datasets, whose scenes are numbered from 0.
REALISTIC_ROOMS = (("bedroom", "bedroom", 20, ()), ("living_room", "living_room", 8, ()),
                   ("kitchen", "kitchen", 8, ()), ("bathroom", "bathroom", 8, ()), ("classroom", "classroom", 4, ()),
                   ("library", "library", 4, ()), ("office", "office", 2, ()),
                   ("study corner", "library", 2, ("--study-corner",)))
REALISTIC_SEED = 1000
# Each realistic room is parsed at three seeds of the per-leaf point sampling, scores
# pooled: on these few rooms one draw moves clutter recall by up to 18 points
# (docs/algorithm.md, "Evaluation").
REALISTIC_SAMPLE_SEEDS = "0,1,2"


def typed_right(result: dict) -> tuple[str, str]:
    """How many scenes `--grammar auto` gave their true type ("k of n"), and the others
    ("bedroom as office, ..." or "none")."""
    types = method_result(result)["scene_types"]
    wrong = ", ".join(f"{t} as {c}" for t, c in types if t != c) or "none"
    return f"{sum(t == c for t, c in types)} of {len(types)}", wrong


def realistic_kinds(ctx: Ctx) -> tuple:
    """The realistic room kinds to run: with --quick, two bedrooms."""
    return (("bedroom", "bedroom", 2, ()),) if ctx.quick else REALISTIC_ROOMS


def realistic_rooms(ctx: Ctx) -> Path:
    """Writes the held-out realistic rooms (once) and returns their folder."""
    root = ctx.work / "realistic"
    for name, scene_type, count, flags in realistic_kinds(ctx):
        folder = root / name.replace(" ", "_")
        for i in range(count):
            out = folder / f"{name.replace(' ', '_')}_{i:03d}.usda"
            if out.exists():
                continue
            folder.mkdir(parents=True, exist_ok=True)
            subprocess.run([sys.executable, "-m", "scenegen", "scene", "--type", scene_type, "--variant", "realistic",
                            "--seed", str(REALISTIC_SEED + i), *flags, "-o", str(out)],
                           check=True, stdout=subprocess.DEVNULL, env=dict(ctx.env, PYTHONPATH=str(REPO / "scripts")))
    return root


def realistic(ctx: Ctx) -> Section:
    """Held-out realistic rooms parsed with the embedded default grammars, no training
    (real-scenes issue, done-when): object and instance F1, unknown recall and precision."""
    root = realistic_rooms(ctx)
    rows = []
    for name, scene_type, _, _ in realistic_kinds(ctx):
        folder = root / name.replace(" ", "_")
        r = run_eval(ctx, f"realistic_{folder.name}", str(folder),
                     ["--grammar", scene_type, "--sample-seeds", REALISTIC_SAMPLE_SEEDS],
                     methods=["hierarchical", "shape-only"])
        ctx.realistic_runs[name] = r
        for m in ("hierarchical", "shape-only"):
            s = summary(r, m)
            leaves = [sc["leaves"] for sc in method_result(r, m)["per_scene"]] if m == "hierarchical" else []
            rows.append([name.replace("_", " "), m, str(s["scenes"]),
                         f"{min(leaves)}-{max(leaves)}" if leaves else "", fmt(s["object_f1"]),
                         fmt(s["object_instance_f1"]), fmt(s["group_instance_f1"]), fmt(s.get("unknown_recall")),
                         fmt(s.get("unknown_precision")), fmt(s.get("false_unknown")), f"{s['mean_parse_secs']:.1f}",
                         ", ".join(vanished(r, m)) or "none"])
    body = ("Realistic generated rooms (`scenegen scene --variant realistic`, seeds from "
            f"{REALISTIC_SEED}, never trained on): parts split by material (a keyboard of key meshes, every book "
            "a mesh), out-of-vocabulary clutter annotated `unknown`, walls, floors, ceilings, doors and windows, "
            "author scale 0.85-1.25. Each is parsed with the embedded default grammar of its type "
            f"(`scenegrammar eval FOLDER --grammar TYPE --sample-seeds {REALISTIC_SAMPLE_SEEDS}`), no training; every "
            "room is parsed once per seed of the per-leaf point sampling and the scores pooled, so a figure is not "
            "one draw of the descriptors' sampling noise ('scenes' counts room × seed). The issue's bars: object "
            "F1 ≥ 90 %, object instance F1 ≥ 85 % (study corner: object F1 ≥ 80 %), ≥ 80 % of the clutter's area left unknown, "
            "< 3 % of the furniture's area wrongly unknown. 'Unknown' is the share of the clutter's area left "
            "`unknown`, 'precision' the share of the area left unknown that is clutter, 'wrongly' the share of the "
            "furniture's area (architecture left out) wrongly left unknown; 'labels at F1 0' the labels of the "
            "rooms' truth that the method never gets right (every label of an embedded grammar was seen in its "
            "training).\n\n")
    body += table(["rooms", "method", "scenes", "meshes", "object F1 %", "object instance F1 %",
                   "group instance F1 %", "unknown %", "precision %", "wrongly %", "s / room", "labels at F1 0"], rows)
    # The same rooms as `parse` takes them by default: the grammar chosen room by room.
    typed = []
    for name, _, _, _ in realistic_kinds(ctx):
        folder = root / name.replace(" ", "_")
        r = run_eval(ctx, f"realistic_auto_{folder.name}", str(folder), ["--grammar", "auto"], methods=["hierarchical"])
        s = summary(r)
        right, wrong = typed_right(r)
        typed.append([name.replace("_", " "), right, fmt(s["object_f1"]),
                      fmt(s["object_instance_f1"]), fmt(s["group_instance_f1"]), fmt(s.get("unknown_recall")),
                      fmt(s.get("false_unknown")), f"{s['mean_parse_secs']:.1f}", wrong])
    body += ("\n\nThe same rooms parsed as `parse` takes a file by default, with `--grammar auto` (`scenegrammar eval "
             "FOLDER --grammar auto`, the grammar's own sampling seed): each room gets the embedded grammar of lowest "
             "selection energy among those its shapes shortlist (`docs/algorithm.md`, \"Rooms\"); a study corner's "
             "type is library.\n\n")
    body += table(["rooms", "typed right", "object F1 %", "object instance F1 %", "group instance F1 %",
                   "unknown %", "wrongly %", "s / room", "typed wrong"], typed)
    return Section("Realistic rooms, embedded grammars", body)


# Whole floors (scale issue, item 2): houses of held-out realistic rooms side by side,
# `scenegen house`, room i of house k drawn with seed HOUSE_SEED + 4k + i.
HOUSE_ROOMS = ("bedroom", "living_room", "kitchen", "bathroom")
HOUSES = 5
HOUSE_SEED = 1000


def houses(ctx: Ctx) -> Section:
    """Floors of several rooms parsed with `--grammar auto`: rooms found, typed, scored."""
    folder = ctx.work / "houses"
    count = 1 if ctx.quick else HOUSES
    for k in range(count):
        out = folder / f"house_{k}.usda"
        if not out.exists():
            folder.mkdir(parents=True, exist_ok=True)
            subprocess.run([sys.executable, "-m", "scenegen", "house", "--rooms", ",".join(HOUSE_ROOMS),
                            "--seed", str(HOUSE_SEED + len(HOUSE_ROOMS) * k), "-o", str(out)],
                           check=True, stdout=subprocess.DEVNULL, env=dict(ctx.env, PYTHONPATH=str(REPO / "scripts")))
    r = run_eval(ctx, "houses", str(folder), ["--grammar", "auto"], methods=["hierarchical"])
    rooms, s = r["rooms"], summary(r)
    right, wrong = typed_right(r)
    leaves = [sc["leaves"] for sc in method_result(r)["per_scene"]]
    body = (f"{count} floors of {len(HOUSE_ROOMS)} held-out realistic rooms each ({', '.join(HOUSE_ROOMS)}; "
            f"`scenegen house --rooms {','.join(HOUSE_ROOMS)} --seed {HOUSE_SEED}+{len(HOUSE_ROOMS)}k`), "
            "each room with its own floor, walls and clutter, the rooms 0.3 m apart. `parse` cuts a floor into rooms "
            "at its floors and gives each the embedded grammar of lowest selection energy (`docs/algorithm.md`, "
            "\"Rooms\"); `eval --grammar auto` scores the rooms it cuts. The scale issue's bars: rooms found and "
            "typed correctly in ≥ 95 % of rooms, object F1 ≥ 90 %.\n\n")
    body += table(["houses", "true rooms", "rooms found", "found exactly", "typed right", "meshes a room",
                   "object F1 %", "object instance F1 %", "group instance F1 %", "wrongly unknown %", "s / room",
                   "typed wrong"],
                  [[str(rooms["houses"]), str(rooms["true_rooms"]), str(rooms["found"]), str(rooms["exact"]),
                    right, f"{min(leaves)}-{max(leaves)}",
                    fmt(s["object_f1"]), fmt(s["object_instance_f1"]), fmt(s["group_instance_f1"]),
                    fmt(s.get("false_unknown")), f"{s['mean_parse_secs']:.1f}", wrong]])
    body += ("\n\n's / room' is the parse of the winning grammar; `auto` parses each room in full with the two "
             "embedded grammars whose shapes explain its meshes best, the second only while its shapes trail the "
             "first's by less than 4 nats a mesh (`docs/algorithm.md`, \"A shortlist of grammars\").\n")
    return Section("Whole floors: rooms found and typed", body)


def confidence(ctx: Ctx, main: dict[str, dict]) -> Section:
    """Per-node confidence (confidence issue): calibration and discrimination of object
    and group nodes' confidence on held-out parses, and a reliability diagram."""
    plt = _plt()
    overseg_proto = protocol_args(ctx, "kfold")
    over = run_eval(ctx, "confidence-overseg", OVERSEG, overseg_proto, methods=["hierarchical"])
    runs = [(d, protocol_text(protocol_args(ctx, "loo")), main[d]) for d in SMALL + CLEAN + HARD]
    runs.append((OVERSEG, protocol_text(overseg_proto), over))
    runs += [(f"realistic {name.replace('_', ' ')}", "embedded grammar", r) for name, r in ctx.realistic_runs.items()]
    rows = []
    for name, proto, r in runs:
        c = summary(r).get("confidence")
        if not c:
            continue
        own = fmt(c["object_ece_own"], pct=False) if "embedded" in proto else "–"
        ok = (c["object_ece"] is not None and c["object_ece"] <= 0.05
              and c["object_auroc"] is not None and c["object_auroc"] >= 0.80)
        # With no wrong node AUROC is undefined: the bar can be neither met nor missed.
        met = "yes" if ok else ("n/a (no wrong node)" if c["object_auroc"] is None and c["object_accuracy"] == 1.0
                                 else "**no**")
        rows.append([name, proto, str(c["objects"]), fmt(c["object_accuracy"]), fmt(c["object_ece_uncalibrated"], pct=False),
                     fmt(c["object_ece"], pct=False), own, fmt(c["object_auroc"], pct=False), str(c["groups"]),
                     fmt(c["group_ece"], pct=False), fmt(c["group_auroc"], pct=False), met])
    fig, ax = plt.subplots(figsize=(4.6, 4.2))
    ax.plot([0, 1], [0, 1], color="#999", lw=0.8, ls="--", label="perfect calibration")
    for name, _, r in runs:
        if name not in ("bedroom", "bedroom-hard", OVERSEG, "realistic bedroom"):
            continue
        c = summary(r).get("confidence") or {}
        bins = [b for b in c.get("object_reliability", []) if b["count"] > 0]
        ax.plot([b["confidence"] for b in bins], [b["accuracy"] for b in bins], marker="o", ms=3, lw=1, label=name)
    ax.set_xlabel("confidence (10 bins)")
    ax.set_ylabel("share of object nodes right")
    ax.set_xlim(0, 1)
    ax.set_ylim(0, 1.02)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="upper left")
    ax.set_title("Reliability of object-node confidence", fontsize=9)
    png = _save(ctx, fig, "confidence_reliability.png")
    body = ("Every object and group node of a parse carries a confidence: the probability that its label (and a "
            "group's membership) is right, from the energy gaps of changing that node (or a group and its objects "
            "together), at a temperature and through an isotonic map fitted on held-out training scenes "
            "(`docs/algorithm.md`, \"Confidence\"). "
            "Here the temperatures and maps are cross-fitted over each set's held-out parses (fitted on every "
            "other parsed scene, applied to the rest, and the other way round), so no node's confidence was "
            "fitted on its own scene; 'ECE own' is the embedded grammar's own calibration, fitted when it was "
            "trained. ECE is the expected calibration error over 10 equal-width bins; AUROC the probability "
            "that a right node is more confident than a wrong one. The issue's bars (object nodes): ECE ≤ 0.05 "
            "and AUROC ≥ 0.80.\n\n")
    body += table(["set", "protocol", "object nodes", "right %", "ECE uncalibrated", "ECE", "ECE own", "AUROC",
                   "group nodes", "group ECE", "group AUROC", "bars met"], rows)
    body += f"\n\n![Reliability diagram]({png})"
    return Section("Confidence", body)


CORRECTION_SET = "bathroom-overseg"


def correction_loop(ctx: Ctx) -> Section | None:
    """The correction loop (confidence issue, item 4): `scripts/correction_loop.py`, which
    drives parse, correct, train and eval, cached by its command line and the engine."""
    if ctx.quick:
        return None
    args = ["--dataset", str(ctx.datasets / CORRECTION_SET), "--seed-scenes", "10", "--pool", "12", "--splits", "3",
            "--random-repeats", "3", "--work", str(ctx.work / "correction-loop")]
    cmd = [str(REPO / ".venv" / "bin" / "python"), str(REPO / "scripts" / "correction_loop.py"), *args]
    shown = (f"scripts/correction_loop.py --dataset datasets/{CORRECTION_SET} --seed-scenes 10 --pool 12 --splits 3 "
             "--random-repeats 3")
    cache = ctx.work / "correction-loop.json"
    stored = json.loads(cache.read_text()) if cache.exists() and not ctx.fresh else {}
    if stored.get("cmd") == cmd and stored.get("exe") == ctx.exe_hash:
        result, secs = stored["result"], stored["secs"]
        ctx.runs.append({"key": "correction-loop", "command": shown, "secs": secs, "cached": True})
    else:
        log(f"correction-loop: {shown}")
        started = time.monotonic()
        out = ctx.work / "correction-loop.result.json"
        proc = subprocess.run([*cmd, "--out", str(out)], capture_output=True, text=True,
                              env=dict(ctx.env, SCENEGRAMMAR_BIN=str(ctx.exe)))
        secs = time.monotonic() - started
        if proc.returncode != 0:
            raise SystemExit(f"reproduce: {shown} failed (exit {proc.returncode}):\n{proc.stderr[-3000:]}")
        result = json.loads(out.read_text())
        _atomic_write(cache, json.dumps({"cmd": cmd, "exe": ctx.exe_hash, "secs": secs, "result": result}))
        ctx.runs.append({"key": "correction-loop", "command": shown, "secs": secs, "cached": False})
    split = result["splits"][0]
    wins = ", ".join(f"k = {k}: {n} of {len(result['splits'])}" for k, n in result["least_wins"].items())
    body = (f"Asset-library cleanup as a loop (`docs/pipeline.md`, \"Corrections\"), on `{CORRECTION_SET}`: per split, "
            f"{split['seed_scenes']} annotated seed scenes train a grammar that parses a pool of {split['pool']} raw "
            f"stages (`parse`, USD out); a simulated curator looks at k nodes per pool scene, in the order of "
            f"the review page's queue (least confident in the label written first: a node left `unknown` by the "
            f"confidence of the label it was parsed as) or k at random, and fixes the label of each that is wrong and that a label can fix "
            f"(`correct`; a fragment of an object has no right label, `scripts/correction_loop.py`); `train` "
            f"re-learns from the seed scenes and the pool's outputs, and `eval --grammar` scores that grammar on "
            f"the remaining {split['test']} scenes. Means over {len(result['splits'])} splits (random: also over "
            f"{result['random_repeats']} draws each); 'labels changed' is the corrections made in the whole pool. "
            f"Least confident beat random on object F1 in {wins} splits.\n\n")
    body += result["table"]
    return Section("Correction loop", body)


def examples(ctx: Ctx) -> Section:
    """A few held-out parses drawn by `scenegrammar render`."""
    picks = [("bedroom", 4), (OVERSEG, 4), ("classroom", 1), ("library", 2), ("library-hard", 1)]
    if ctx.quick:
        picks = [("bedroom", 0), (OVERSEG, 0)]
    tmp = ctx.work / "examples"
    tmp.mkdir(parents=True, exist_ok=True)
    items = []
    for ds, i in picks:
        manifest = json.loads((ctx.datasets / ds / "manifest.json").read_text())
        stages = [ctx.datasets / ds / s["path"] for s in manifest["scenes"]]
        target = stages[i]
        others = [s for s in stages if s != target]
        stem = f"{ds}_{target.stem}"
        leaves = tmp / f"{stem}.leaves.json"
        grammar = tmp / f"{stem}.grammar.json"
        hier = tmp / f"{stem}.h.json"
        png = ctx.img / f"fig10_{stem.replace('-', '_')}.png"
        py = REPO / ".venv" / "bin" / "python"
        steps = [
            [str(py), "-m", "scenegrammar.bridge", "export", str(target), "-o", str(leaves)],
            [str(ctx.exe), "train", *map(str, others), "-o", str(grammar)],
            [str(ctx.exe), "parse", str(leaves), "--grammar", str(grammar), "-o", str(hier)],
            [str(ctx.exe), "render", str(leaves), str(hier), "-o", str(png), "--width", "1500"],
        ]
        for cmd in steps:
            proc = subprocess.run(cmd, capture_output=True, text=True, env=ctx.env)
            if proc.returncode != 0:
                raise SystemExit(f"reproduce: {' '.join(cmd)} failed:\n{proc.stderr[-2000:]}")
        items.append((ds, target.stem, f"img/results/{png.name}"))
        log(f"example {ds}/{target.stem} → {png.name}")
    body = ("Held-out parses (grammar learned on the other scenes of the dataset), drawn by `scenegrammar render`: "
            "the plan view coloured by object label with dashed outlines around the groups, and the hierarchy "
            "(single-child chains merged with '/', identical siblings drawn once with 'xn'). Red labels are wrong "
            "against the annotation, as in the paper.\n\n"
            "```sh\nscenegrammar train datasets/bedroom/scene_*.usda (all but scene_004) -o g.json\n"
            "scenegrammar parse datasets/bedroom/scene_004.usda --grammar g.json -o h.json\n"
            "scenegrammar render datasets/bedroom/scene_004.usda h.json -o scene_004.png\n```\n\n")
    body += "\n\n".join(f"**{ds} {stem}**\n\n![{ds} {stem}]({png})" for ds, stem, png in items)
    return Section("Figure 10 — example parses", body)


# --- goals -------------------------------------------------------------------------------


def goals(main: dict[str, dict], over: dict) -> tuple[str, list[str]]:
    res = {**main, OVERSEG: over}
    rows, misses = [], []

    def check(what: str, value: float | None, bar: float) -> None:
        ok = value is not None and value >= bar - 1e-12
        rows.append([what, fmt(value), f"≥ {100 * bar:.0f}", "yes" if ok else "**no**"])
        if not ok:
            misses.append(f"{what}: {fmt(value)} < {100 * bar:.0f}")

    for d in SMALL:
        check(f"{d} object F1", summary(res[d])["object_f1"], 0.98)
    for d in CLEAN + HARD:
        check(f"{d} object F1", summary(res[d])["object_f1"], 0.93)
        check(f"{d} look-alike F1", summary(res[d])["lookalike_f1"], 0.90)
    check(f"{OVERSEG} object F1", summary(over)["object_f1"], 0.85)
    check(f"{OVERSEG} look-alike F1", summary(over)["lookalike_f1"], 0.80)
    for d in SMALL + CLEAN + HARD + [OVERSEG]:
        h, f, s = (summary(res[d], m) for m in METHODS)
        order = h["object_f1"] > f["object_f1"] > s["object_f1"]
        rows.append([f"{d}: hierarchical > flat > shape-only (object F1)",
                     f"{fmt(h['object_f1'])} / {fmt(f['object_f1'])} / {fmt(s['object_f1'])}", "strictly ordered",
                     "yes" if order else "**no**"])
        if not order:
            misses.append(f"{d}: object F1 not ordered hierarchical > flat > shape-only "
                          f"({fmt(h['object_f1'])} / {fmt(f['object_f1'])} / {fmt(s['object_f1'])})")
        if h["lookalike_f1"] is not None:
            d1 = h["lookalike_f1"] - f["lookalike_f1"]
            d2 = f["lookalike_f1"] - s["lookalike_f1"]
            ok = d1 >= 0.05 and d2 >= 0.05
            rows.append([f"{d}: look-alike margins hier − flat, flat − shape", f"{100 * d1:+.1f} / {100 * d2:+.1f}",
                         "≥ +5 / ≥ +5", "yes" if ok else "**no**"])
            if not ok:
                misses.append(f"{d}: look-alike margins {100 * d1:+.1f} (hier − flat) / {100 * d2:+.1f} (flat − shape)")
    return table(["goal (issue 7)", "measured %", "bar %", "met"], rows), misses


# --- the document ------------------------------------------------------------------------


def write_doc(ctx: Ctx, sections: list[Section], goals_table: str, misses: list[str], total_secs: float,
              extra_notes: str) -> None:
    mode = "quick (pipeline check, not the numbers)" if ctx.quick else "full"
    lines = [
        "# Results: the paper's Section 6 on the generated datasets",
        "",
        "Written by `scripts/reproduce` (do not edit by hand): it regenerates the datasets "
        "(`scripts/generate-datasets`, seed 0), runs every experiment with `scenegrammar eval --json` and draws "
        "the plots. Each figure puts the paper's result (Liu et al. 2014, Sec. 6) beside ours and names the "
        "commands that produced it (listed at the end). The paper's datasets are downloaded Trimble 3D Warehouse "
        "scenes; ours are generated rooms with the same structure (`docs/datasets.md`), so the comparison is of "
        "behaviour, not of numbers on the same data.",
        "",
        f"Mode: {mode}; seed {ctx.seed}; {platform.machine()}, {os.cpu_count()} cores; "
        f"the `eval` runs took {sum(r['secs'] for r in ctx.runs) / 60:.1f} min of wall-clock time when they were made "
        f"({sum(1 for r in ctx.runs if r['cached'])} of {len(ctx.runs)} reused from the cache this time); this page "
        f"was assembled in {total_secs / 60:.1f} min.",
        "",
        "## Goals",
        "",
        goals_table,
        "",
    ]
    if misses:
        lines += ["Missed:", ""] + [f"- {m}" for m in misses] + [""]
    if extra_notes:
        lines += [extra_notes, ""]
    discussion = REPO / "scripts" / "reproduce_discussion.md"
    if discussion.exists() and not ctx.quick:
        lines += [discussion.read_text().strip(), ""]
    for s in sections:
        lines += [f"## {s.title}", "", s.body, ""]
    lines += ["## Commands", "", "Every `eval` run behind this page (`datasets/` is the folder the datasets were "
              "generated into), with its wall-clock time:", "", "```sh"]
    lines += [f"{r['command']}   # {r['secs']:.1f} s" for r in ctx.runs]
    lines += ["```", ""]
    _atomic_write(ctx.out / "results.md", "\n".join(lines))


def notes(main: dict[str, dict], over: dict, misses: list[str]) -> str:
    """Why we fall short, where we do: computed hints, the rest is in the report."""
    if not misses:
        return ""
    out = ["Where the numbers fall short, the per-label tables below show which labels carry it:"]
    for d in SMALL + CLEAN + HARD + [OVERSEG]:
        r = {**main, OVERSEG: over}[d]
        per = per_label_f1(r, "hierarchical")
        worst = sorted(per.items(), key=lambda kv: kv[1])[:3]
        if worst and worst[0][1] < 0.9:
            out.append(f"- {d}: lowest hierarchical F1 on " + ", ".join(f"{k} {100 * v:.0f}" for k, v in worst))
    return "\n".join(out)


def generate(ctx: Ctx) -> None:
    if (ctx.datasets / "manifest.json").exists() and ctx.reuse:
        log(f"reusing datasets in {ctx.datasets}")
        return
    cmd = [str(REPO / "scripts" / "generate-datasets"), "--out", str(ctx.datasets), "--seed", "0"]
    if ctx.quick:
        cmd.append("--quick")
    log(" ".join(cmd))
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)


def run(ctx: Ctx) -> list[str]:
    started = time.monotonic()
    generate(ctx)
    main = main_runs(ctx)
    over = overseg_run(ctx)
    s6 = fig6(ctx, main, over)
    s7, _ = fig7(ctx, main, over)
    sections = [s6, s7, fig8(ctx, over), fig9(ctx), examples(ctx), fig11(ctx), fig12(ctx), fig13(ctx, main, over),
                fig14(ctx, main, over)]
    sections.append(realistic(ctx))
    sections.append(houses(ctx))
    sections.append(confidence(ctx, main))
    loop = correction_loop(ctx)
    if loop is not None:
        sections.append(loop)
    if ctx.procthor is not None:
        sections.append(real_data(ctx))
    gt, misses = goals(main, over)
    write_doc(ctx, sections, gt, misses, time.monotonic() - started, notes(main, over, misses))
    summaries = {k: v["summaries"] for k, v in {**main, OVERSEG: over}.items()}
    _atomic_write(ctx.out / "img" / "results" / "summaries.json", json.dumps(summaries, indent=1, sort_keys=True) + "\n")
    log(f"wrote {ctx.out / 'results.md'} in {(time.monotonic() - started) / 60:.1f} min")
    return misses


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="scripts/reproduce", description=__doc__.split("\n\n")[0])
    p.add_argument("--quick", action="store_true", help="tiny datasets and split protocols: checks the pipeline")
    p.add_argument("--out", type=Path, default=REPO / "docs", help="where results.md and img/results/ go (default: docs)")
    p.add_argument("--datasets", type=Path, default=None,
                   help="reuse the datasets in DIR if it has a manifest.json, else generate into it "
                        "(default: regenerate into ./datasets, or a temporary folder with --quick)")
    p.add_argument("--work", type=Path, default=None, help="cache of eval results (default: DATASETS/.reproduce)")
    p.add_argument("--seed", type=int, default=0, help="seed of splits and training subsets")
    p.add_argument("--threads", type=int, default=None, help="engine worker threads (default: all cores)")
    p.add_argument("--fresh", action="store_true", help="ignore cached eval results")
    p.add_argument("--exe", type=Path, default=REPO / "target" / "release" / "scenegrammar")
    p.add_argument("--procthor", type=Path, default=None,
                   help="ProcTHOR-1k stages converted by scripts/procthor_to_usd.py (DIR/bedroom, DIR/living_room, "
                        "DIR/kitchen): adds the real-data section; without it the section is skipped")
    return p


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    if not args.exe.exists():
        raise SystemExit(f"reproduce: {args.exe} not found; run scripts/setup (cargo build --release)")
    tmp = None
    if args.datasets is None:
        if args.quick:
            tmp = tempfile.TemporaryDirectory(prefix="scenegrammar-quick-")
            datasets = Path(tmp.name) / "datasets"
        else:
            datasets = REPO / "datasets"
        reuse = False
    else:
        datasets, reuse = args.datasets.resolve(), True
    work = (args.work or datasets / ".reproduce").resolve()
    # A frozen copy of the engine, so that a rebuild during the run cannot mix versions; it
    # finds the bridge through the environment instead of its checkout.
    frozen = work / "bin" / "scenegrammar"
    frozen.parent.mkdir(parents=True, exist_ok=True)
    shutil.copy2(args.exe, frozen)
    env = dict(os.environ, SCENEGRAMMAR_PYTHON=str(REPO / ".venv" / "bin" / "python"))
    env["PYTHONPATH"] = os.pathsep.join(p for p in [str(REPO / "usd_plugin" / "python"), env.get("PYTHONPATH", "")] if p)
    ctx = Ctx(exe=frozen, datasets=datasets, work=work, out=args.out.resolve(),
              quick=args.quick, seed=args.seed, fresh=args.fresh, threads=args.threads, reuse=reuse,
              procthor=args.procthor.resolve() if args.procthor else None,
              exe_hash=hashlib.sha256(frozen.read_bytes()).hexdigest(), env=env)
    try:
        misses = run(ctx)
    finally:
        if tmp is not None:
            tmp.cleanup()
    for m in misses:
        log(f"goal missed: {m}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
