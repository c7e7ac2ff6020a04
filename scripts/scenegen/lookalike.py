"""The look-alike check of the `hard` option: can a classifier that sees only an
object's bounding-box size tell the two labels of a ⚠ pair apart? With `hard` it should
do no better than chance; without it the pairs look alike but stay separable.

Features: the object's local bounding-box dimensions, sorted (orientation-free). Each
distinct object model counts once per scene (identical repeats would let 1-NN match an
object with its own copy). Classes are balanced by subsampling before leave-one-out.
"""

from __future__ import annotations

import random
from dataclasses import dataclass

import numpy as np

from .rooms import generate
from .vocabulary import HARD_PAIRS


@dataclass(frozen=True)
class PairCheck:
    scene_type: str
    pair: tuple[str, str]
    hard: bool
    n_per_label: int
    one_nn: float
    centroid: float


def bbox_features(scene_type: str, n_scenes: int, *, hard: bool, first_seed: int = 0) -> dict[str, list[np.ndarray]]:
    feats: dict[str, list[np.ndarray]] = {}
    for s in range(first_seed, first_seed + n_scenes):
        sc = generate(scene_type, s, hard=hard)
        seen: set[int] = set()
        for n in sc.root.objects():
            if id(n.obj) in seen:
                continue
            seen.add(id(n.obj))
            feats.setdefault(n.label, []).append(np.sort(n.obj.size)[::-1])
    return feats


def _balanced(a: list[np.ndarray], b: list[np.ndarray], rng: random.Random) -> tuple[np.ndarray, np.ndarray]:
    k = min(len(a), len(b))
    return np.array(rng.sample(a, k)), np.array(rng.sample(b, k))


def loo_accuracies(a: np.ndarray, b: np.ndarray) -> tuple[float, float]:
    """Leave-one-out accuracy of 1-NN and nearest-centroid on features standardised by
    the pooled mean and deviation."""
    x = np.vstack([a, b])
    y = np.array([0] * len(a) + [1] * len(b))
    x = (x - x.mean(axis=0)) / (x.std(axis=0) + 1e-9)
    dist = np.linalg.norm(x[:, None, :] - x[None, :, :], axis=2)
    np.fill_diagonal(dist, np.inf)
    nn = (y[np.argmin(dist, axis=1)] == y).mean()
    correct = 0
    for i in range(len(x)):
        mask = np.arange(len(x)) != i
        c0 = x[mask & (y == 0)].mean(axis=0)
        c1 = x[mask & (y == 1)].mean(axis=0)
        pred = int(np.linalg.norm(x[i] - c1) < np.linalg.norm(x[i] - c0))
        correct += pred == y[i]
    return float(nn), float(correct / len(x))


def check(scene_type: str, n_scenes: int, *, hard: bool, repeats: int = 5) -> list[PairCheck]:
    """Accuracies averaged over `repeats` balanced subsamples."""
    feats = bbox_features(scene_type, n_scenes, hard=hard)
    out = []
    for pair in HARD_PAIRS[scene_type]:
        rng = random.Random(f"lookalike:{scene_type}:{pair}")
        nn, cen, k = [], [], 0
        for _ in range(repeats):
            a, b = _balanced(feats.get(pair[0], []), feats.get(pair[1], []), rng)
            k = len(a)
            if k < 5:
                raise ValueError(f"{scene_type} {pair}: only {k} objects per label in {n_scenes} scenes")
            x, y = loo_accuracies(a, b)
            nn.append(x)
            cen.append(y)
        out.append(PairCheck(scene_type, pair, hard, k, float(np.mean(nn)), float(np.mean(cen))))
    return out


# Scenes per scene type for the check: enough objects per label (~70-150) that chance
# accuracy is 0.5 with a spread well under 0.1. The scene types with a `hard` option
# (vocabulary.HARD_PAIRS).
CHECK_SCENES = {"bedroom": 150, "classroom": 100, "library": 50}
