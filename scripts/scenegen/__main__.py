"""Command line of the scene-dataset generator: parses arguments and calls the library.

    python -m scenegen scene --type bedroom --seed 3 [--variant clean|overseg|realistic|raw]
                             [--raw-of clean|overseg|realistic] [--study-corner] [--hard]
                             [--small] [--y-up-cm] [--instanced] [--author-scale LO HI] -o out.usda
    python -m scenegen house --rooms bedroom,kitchen,... [--seed 0] [--variant realistic] [--y-up-cm] -o out.usda
    python -m scenegen datasets --out DIR [--seed 0] [--quick] [--jobs N] [--only NAME ...]
    python -m scenegen plan SCENE.usda -o plan.png
    python -m scenegen lookalike [--scenes N]
    python -m scenegen fixtures --out tests/fixtures/scenes
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from . import datasets as D
from . import lookalike
from .plan import render_plan
from .rooms import generate
from .usdwrite import Y_UP_CM, Z_UP_M, write_stage
from .vocabulary import SCENE_TYPES


def _cmd_scene(a: argparse.Namespace) -> int:
    variant = a.raw_of if a.variant == "raw" else a.variant
    if a.author_scale:
        from . import objects
        objects.SCALE_JITTER = tuple(a.author_scale)
    scene = D.make_scene(a.type, a.seed, variant, hard=a.hard, small=a.small,
                         layout="study_corner" if a.study_corner else "standard")
    frame = Y_UP_CM if a.y_up_cm else Z_UP_M
    out = Path(a.output)
    if a.variant == "raw":
        twin = Path(a.twin) if a.twin else out.with_name(out.stem + "_annotated.usda")
        D.write_scene_pair(scene, a.raw_of, twin, out, frame=frame, instanced=a.instanced)
        print(f"wrote {out} (raw) and {twin} (annotated twin)")
    else:
        write_stage(D.build_stage(scene, a.variant, instanced=a.instanced), out, frame)
        print(f"wrote {out}")
    return 0


def _cmd_house(a: argparse.Namespace) -> int:
    from .house import house_stage
    types = [t for t in a.rooms.split(",") if t]
    unknown = sorted(set(types) - set(SCENE_TYPES))
    if unknown:
        raise SystemExit(f"scenegen house: unknown room type(s) {', '.join(unknown)} (known: {', '.join(SCENE_TYPES)})")
    write_stage(house_stage(types, a.seed, a.variant), Path(a.output), Y_UP_CM if a.y_up_cm else Z_UP_M)
    print(f"wrote {a.output} ({len(types)} rooms)")
    return 0


def _cmd_datasets(a: argparse.Namespace) -> int:
    t0 = time.monotonic()
    D.build_datasets(a.out, seed=a.seed, quick=a.quick, jobs=a.jobs, only=a.only)
    print(f"datasets written to {a.out} in {time.monotonic() - t0:.1f} s")
    return 0


def _cmd_plan(a: argparse.Namespace) -> int:
    render_plan(a.scene, a.output, size_px=a.size)
    print(f"wrote {a.output}")
    return 0


def _cmd_lookalike(a: argparse.Namespace) -> int:
    n = {t: a.scenes or lookalike.CHECK_SCENES[t] for t in lookalike.CHECK_SCENES}
    print("| scene type | pair | option | objects per label | 1-NN accuracy | nearest-centroid accuracy |")
    print("|---|---|---|---|---|---|")
    for t in n:
        for hard in (False, True):
            for c in lookalike.check(t, n[t], hard=hard):
                print(f"| {t} | {c.pair[0]} vs {c.pair[1]} | {'hard' if hard else 'standard'} | {c.n_per_label} "
                      f"| {c.one_nn:.2f} | {c.centroid:.2f} |")
    return 0


FIXTURES = (
    # (file, scene type, seed, variant, small, frame, instanced)
    ("small_bedroom_clean.usda", "bedroom", 1, "clean", True, Z_UP_M, False),
    ("bedroom_overseg.usda", "bedroom", 2, "overseg", False, Z_UP_M, False),
    ("library_small_raw.usda", "library", 3, "raw", True, Z_UP_M, False),
    ("classroom_yup_cm_instanced.usda", "classroom", 4, "clean", False, Y_UP_CM, True),
)


def _cmd_fixtures(a: argparse.Namespace) -> int:
    out = Path(a.out)
    for name, t, seed, variant, small, frame, inst in FIXTURES:
        scene = generate(t, seed, small=small)
        if variant == "raw":
            twin = out / name.replace("_raw.usda", "_annotated.usda")
            D.write_scene_pair(scene, "clean", twin, out / name, frame=frame, instanced=inst)
            print(f"wrote {out / name} and {twin}")
        else:
            write_stage(D.build_stage(scene, variant, instanced=inst), out / name, frame)
            print(f"wrote {out / name}")
    return 0


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="scenegen", description="Procedural annotated scene datasets for scenegrammar.")
    sub = p.add_subparsers(dest="command", required=True)

    s = sub.add_parser("scene", help="write one scene")
    s.add_argument("--type", required=True, choices=SCENE_TYPES)
    s.add_argument("--seed", type=int, default=0)
    s.add_argument("--variant", choices=(*D.VARIANTS, "raw"), default="clean")
    s.add_argument("--raw-of", choices=D.VARIANTS, default="clean",
                   help="with --variant raw: which annotated variant the raw file is the twin of")
    s.add_argument("--study-corner", action="store_true",
                   help="the study-corner room (with --type library and a realistic variant)")
    s.add_argument("--twin", help="with --variant raw: where to write the annotated twin (default OUT_annotated.usda)")
    s.add_argument("--hard", action="store_true", help="look-alike pairs from one shared distribution")
    s.add_argument("--small", action="store_true", help="basic objects only, at most 10 leaves")
    s.add_argument("--y-up-cm", action="store_true", help="write a Y-up stage in centimetres")
    s.add_argument("--instanced", action="store_true", help="identical repeats as native instances")
    s.add_argument("--author-scale", type=float, nargs=2, metavar=("LO", "HI"),
                   help="realistic variant: the range of the author scale jitter (default 0.85 1.25)")
    s.add_argument("-o", "--output", required=True)
    s.set_defaults(fn=_cmd_scene)

    s = sub.add_parser("house", help="write a floor of several rooms side by side, annotated house → room → ...")
    s.add_argument("--rooms", required=True, help="room types, comma-separated (repeat a type for several rooms)")
    s.add_argument("--seed", type=int, default=0, help="room i is drawn with seed SEED + i")
    s.add_argument("--variant", choices=D.VARIANTS, default="realistic")
    s.add_argument("--y-up-cm", action="store_true", help="write a Y-up stage in centimetres")
    s.add_argument("-o", "--output", required=True)
    s.set_defaults(fn=_cmd_house)

    s = sub.add_parser("datasets", help="write all datasets with manifests and print statistics")
    s.add_argument("--out", required=True)
    s.add_argument("--seed", type=int, default=0)
    s.add_argument("--quick", action="store_true", help="a few scenes per dataset (CI)")
    s.add_argument("--jobs", type=int, default=1, help="worker processes")
    s.add_argument("--only", nargs="+", metavar="NAME", help=f"subset of {[d.name for d in D.DATASETS]}")
    s.set_defaults(fn=_cmd_datasets)

    s = sub.add_parser("plan", help="plan-view PNG of a scene, coloured by label")
    s.add_argument("scene")
    s.add_argument("-o", "--output", required=True)
    s.add_argument("--size", type=int, default=900, help="picture size in pixels (room part)")
    s.set_defaults(fn=_cmd_plan)

    s = sub.add_parser("lookalike", help="bounding-box classifier on the look-alike pairs, standard and hard")
    s.add_argument("--scenes", type=int, default=0, help="scenes per type (default: the test's numbers)")
    s.set_defaults(fn=_cmd_lookalike)

    s = sub.add_parser("fixtures", help="write the small scenes checked in under tests/fixtures/scenes")
    s.add_argument("--out", default="tests/fixtures/scenes")
    s.set_defaults(fn=_cmd_fixtures)
    return p


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    try:
        return args.fn(args)
    except (ValueError, RuntimeError, OSError) as e:
        print(f"scenegen: error: {e}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
