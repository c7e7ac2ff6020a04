"""Command line of the usd-core bridge; the Rust CLI runs it as a subprocess.

    python -m scenegrammar.bridge export STAGE [STAGE ...] (-o OUT.json | --out-dir DIR)
        [--time T] [--purpose default,render] [--scene-id ID] [--lenient] [--taxonomy NAME]
    python -m scenegrammar.bridge export --manifest FILE.json [options as above]
    python -m scenegrammar.bridge author STAGE HIERARCHY.json -o OUT.(usda|usdc|usdz)
        [--leaves LEAVES.json] [--time T]
    python -m scenegrammar.bridge deps STAGE [STAGE ...]
    python -m scenegrammar.bridge check
    python -m scenegrammar.bridge serve     (commands as JSON lines on stdin: serve.py)

`export` and `deps` print, one JSON line per stage on stdout, the files the stage depends
on (`{"stage": ..., "depends_on": [...]}`), so the engine can refuse an output that would
replace one of them.

Exit status: 0 success, 2 bad input (one `error: <file>: <problem>` line per bad file
on stderr), 1 anything unexpected.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from .errors import report_bad_input, report_internal, set_strict


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # usage errors are bad input: exit 2
        self.print_usage(sys.stderr)
        print(f"error: {self.prog}: {message}", file=sys.stderr)
        raise SystemExit(2)


def _parser() -> argparse.ArgumentParser:
    p = _Parser(prog="python -m scenegrammar.bridge", description="scenegrammar's usd-core bridge")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)
    e = sub.add_parser("export", help="USD stages to leaves files")
    e.add_argument("stages", nargs="*", metavar="STAGE")
    dest = e.add_mutually_exclusive_group(required=True)
    dest.add_argument("-o", "--output", metavar="OUT.json", help="the leaves file (one stage)")
    dest.add_argument("--out-dir", metavar="DIR", help="write <stem>.leaves.json per stage")
    dest.add_argument("--manifest", metavar="FILE.json",
                      help='a JSON list of {"stage", "output", "scene_id"}: each stage to its own leaves file '
                           '(how the engine exports a library whose files share names); no STAGE arguments')
    e.add_argument("--time", type=float, default=None, metavar="T", help="time code (default: the default time; first frame if animated)")
    e.add_argument("--purpose", default="default,render", metavar="LIST", help="purposes kept, comma separated (default: default,render)")
    e.add_argument("--scene-id", default=None, metavar="ID", help="scene id (default: the file stem; one stage only)")
    e.add_argument("--lenient", action="store_true", help="skip unlabeled meshes outside objects of an annotated stage, with a warning")
    e.add_argument("--taxonomy", default="class", metavar="NAME",
                   help="the UsdSemantics taxonomy labels are read in, beside semantic:label and the legacy "
                        "SemanticsAPI (default: class)")
    e.add_argument("--optional-truth", action="store_true",
                   help="an annotation that breaks the convention is ignored with a warning (to parse), not refused")
    for name, what in (("meshes", "meshes"), ("triangles", "triangles"), ("instances", "point instances"), ("depth", "prim levels")):
        e.add_argument(f"--max-{name}", type=int, default=None, metavar="N", help=f"stop with exit 2 past N {what} (default: no cap)")
    a = sub.add_parser("author", help="a stage and a hierarchy to a new labeled stage")
    a.add_argument("stage", metavar="STAGE")
    a.add_argument("hierarchy", metavar="HIERARCHY.json")
    a.add_argument("-o", "--output", required=True, metavar="OUT.usda")
    a.add_argument("--leaves", default=None, metavar="LEAVES.json", help="the leaves file the hierarchy was parsed from (its time code is used)")
    a.add_argument("--time", type=float, default=None, metavar="T")
    a.add_argument("--purpose", default="default,render", metavar="LIST")
    a.add_argument("--self-contained", action="store_true", help="write the composed result flattened: the output names no input layer")
    c = sub.add_parser("correct", help="a labeled stage and {prim path: label} corrections to a new stage")
    c.add_argument("stage", metavar="STAGE")
    c.add_argument("corrections", metavar="CORRECTIONS.json")
    c.add_argument("-o", "--output", required=True, metavar="OUT.usda")
    c.add_argument("--self-contained", action="store_true", help="write the composed result flattened")
    for cmd in (e, a, c):
        cmd.add_argument("--strict", action="store_true", help="a warning about the input is an error (exit 2)")
    d = sub.add_parser("deps", help="list the files each stage depends on, as JSON lines")
    d.add_argument("stages", nargs="+", metavar="STAGE")
    sub.add_parser("check", help="print the usd-core and bridge versions as JSON")
    sub.add_parser("serve", help="run the commands of JSON lines on stdin in this one process (serve.py)")
    return p


def _purposes(text: str) -> tuple[str, ...]:
    return tuple(x.strip() for x in text.split(",") if x.strip())


def _export(args: argparse.Namespace) -> int:
    from .errors import BridgeError
    from .export import Limits, export_to_file

    stages = args.stages
    ids: list[str | None] = [args.scene_id] * len(stages)
    if args.manifest:
        if stages:
            print("error: export: --manifest names the stages; give no STAGE arguments", file=sys.stderr)
            return 2
        try:
            entries = json.loads(Path(args.manifest).read_text(encoding="utf-8"))
            stages = [str(e["stage"]) for e in entries]
            outs = [Path(e["output"]) for e in entries]
            ids = [e.get("scene_id") for e in entries]
        except (OSError, ValueError, KeyError, TypeError) as exc:
            print(f"error: {args.manifest}: not an export manifest ({exc})", file=sys.stderr)
            return 2
    elif not stages:
        print("error: export: no stage given", file=sys.stderr)
        return 2
    if args.output and len(stages) != 1:
        print("error: export: -o takes one stage; use --out-dir for several", file=sys.stderr)
        return 2
    if args.scene_id and len(stages) != 1:
        print("error: export: --scene-id takes one stage", file=sys.stderr)
        return 2
    if args.out_dir:
        out_dir = Path(args.out_dir)
        if not out_dir.is_dir():
            print(f"error: {args.out_dir}: output directory does not exist", file=sys.stderr)
            return 2
        outs = [out_dir / f"{Path(s).stem}.leaves.json" for s in stages]
        seen: dict[Path, str] = {}
        for s, o in zip(stages, outs):
            if o in seen:
                print(f"error: {s}: same output name {o.name} as {seen[o]}", file=sys.stderr)
                return 2
            seen[o] = s
    elif args.output:
        outs = [Path(args.output)]
    limits = Limits(meshes=args.max_meshes, triangles=args.max_triangles, instances=args.max_instances, depth=args.max_depth)
    status = 0
    for stage, out, scene_id in zip(stages, outs, ids):
        try:
            _print_deps(stage)
            export_to_file(stage, out, time_code=args.time, purposes=_purposes(args.purpose), scene_id=scene_id,
                           lenient=args.lenient, limits=limits, truth_optional=args.optional_truth,
                           taxonomy=args.taxonomy)
        except BridgeError as exc:
            report_bad_input(exc)
            _print_failure(stage, str(exc), internal=False)
            status = status or 2
        except Exception as exc:  # a bug: say so in one line, carry on with the batch
            report_internal(stage, exc)
            _print_failure(stage, f"internal error ({type(exc).__name__}): {exc}", internal=True)
            status = 1
    return status


def _print_failure(stage: str, why: str, *, internal: bool) -> None:
    """The stage's failure as a JSON line on stdout, for the engine to report per stage."""
    from .errors import one_line

    print(json.dumps({"stage": stage, "error": one_line(why), "internal": internal}), flush=True)


def _print_deps(stage: str) -> None:
    from .deps import dependencies

    print(json.dumps({"stage": stage, "depends_on": dependencies(stage)}), flush=True)


def _deps(args: argparse.Namespace) -> int:
    for stage in args.stages:
        try:
            _print_deps(stage)
        except Exception as exc:
            report_internal(stage, exc)
            return 1
    return 0


def _author(args: argparse.Namespace) -> int:
    from .author import author_stage, load_leaves_source
    from .errors import BridgeError
    from .hierarchy import read_json

    try:
        hierarchy = read_json(args.hierarchy)
        leaves = load_leaves_source(args.leaves) if args.leaves else None
        author_stage(args.stage, hierarchy, args.output, leaves_doc=leaves, time_code=args.time,
                     purposes=_purposes(args.purpose), hierarchy_path=args.hierarchy,
                     self_contained=args.self_contained)
    except BridgeError as exc:
        report_bad_input(exc)
        return 2
    except Exception as exc:
        report_internal(args.stage, exc)
        return 1
    return 0


def _correct(args: argparse.Namespace) -> int:
    from .correct import correct_stage, load_corrections
    from .errors import BridgeError

    try:
        done = correct_stage(args.stage, load_corrections(args.corrections), args.output,
                             corrections_path=args.corrections, self_contained=args.self_contained)
    except BridgeError as exc:
        report_bad_input(exc)
        return 2
    except Exception as exc:
        report_internal(args.stage, exc)
        return 1
    print(json.dumps(done))
    return 0


def _check() -> int:
    from pxr import Usd

    from . import BRIDGE_VERSION, schema

    v = Usd.GetVersion()
    if not schema.registered():
        print("warning: scenegrammar's USD schema is not registered with usd-core", file=sys.stderr)
    print(json.dumps({"usd_core": f"{v[1]}.{v[2]:02d}", "bridge": BRIDGE_VERSION}))
    return 0


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    if args.command == "serve":
        from .serve import serve

        return serve(main)
    from . import schema  # registers the USD schema before any stage is opened

    schema.register()
    set_strict(getattr(args, "strict", False))
    if args.command == "export":
        return _export(args)
    if args.command == "author":
        return _author(args)
    if args.command == "correct":
        return _correct(args)
    if args.command == "deps":
        return _deps(args)
    return _check()


if __name__ == "__main__":
    sys.exit(main())
