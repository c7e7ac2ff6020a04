"""The module graph of each Rust crate, from its `use` paths; fails on a cycle.

A module is a file (`grammar/learn`); an edge is a path to another module of the same
crate (`crate::`, `super::`, `self::`), test modules left out. Two checks: no cycle among
files, and none among top-level modules (`grammar`, `parse`, ...). A child naming its
parent module (`super::Thing` from `parse/dp` to `parse`) is not an edge: a parent and
its children are one module at the top level.

    python scripts/module_graph.py            # checks every crate, prints the top level
"""

import re
import sys
from pathlib import Path

CRATES = ["crates/core/src", "crates/cli/src", "bindings/python/src"]
PATH = re.compile(r"\b(crate|super|self)((?:::[A-Za-z_]\w*)*)(::\{[^;]*?\})?")


def modules(root: Path) -> dict[str, str]:
    """Module name (`grammar/learn`, '' for the crate root) -> its text without tests."""
    out = {}
    for f in sorted(root.rglob("*.rs")):
        name = f.relative_to(root).with_suffix("").as_posix()
        name = "" if name in ("lib", "main") else name.removesuffix("/mod")
        text = f.read_text().split("#[cfg(test)]")[0]
        out[name] = re.sub(r"//.*", "", text)
    return out


def edges(mods: dict[str, str]) -> dict[str, set[str]]:
    graph = {}
    for name, text in mods.items():
        own = name.split("/") if name else []  # what `self::` names
        deps = set()
        for m in PATH.finditer(text):
            kind, rest, brace = m.groups()
            if not rest and not brace:
                continue  # `self` the receiver, or a bare `super`
            base = {"crate": [], "self": own, "super": own[:-1]}[kind]
            segs = base + [s for s in rest.split("::") if s]
            paths = [segs]
            if brace:
                paths += [segs + item.strip().split("::") for item in brace[3:-1].split(",") if item.strip()]
            for p in paths:
                target = next(("/".join(p[:i]) for i in range(len(p), 0, -1) if "/".join(p[:i]) in mods), None)
                if target and target != name and not name.startswith(target + "/"):
                    deps.add(target)
        graph[name] = deps
    return graph


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components of more than one node (Tarjan)."""
    index, low, stack, on, found = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in sorted(graph.get(v, ())):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                found.append(sorted(comp))

    sys.setrecursionlimit(10_000)
    for v in sorted(graph):
        if v not in index:
            visit(v)
    return found


def layers(graph: dict[str, set[str]]) -> list[list[str]]:
    """Modules by layer, each using only modules of lower layers (the graph has no cycle)."""
    depth: dict[str, int] = {}

    def level(v):
        if v not in depth:
            depth[v] = 1 + max((level(w) for w in graph[v]), default=0)
        return depth[v]

    for v in graph:
        level(v)
    return [sorted(v for v in graph if depth[v] == d) for d in range(1, max(depth.values(), default=0) + 1)]


def main() -> int:
    repo = Path(__file__).resolve().parents[1]
    failed = False
    for crate in CRATES:
        root = repo / crate
        graph = edges(modules(root))
        top: dict[str, set[str]] = {name.split("/")[0]: set() for name in graph if name}
        for a, deps in graph.items():
            for b in deps:
                ta, tb = a.split("/")[0], b.split("/")[0]
                if ta and ta != tb:
                    top[ta].add(tb)
        print(f"{crate}:")
        for m in sorted(top):
            print(f"  {m} -> {', '.join(sorted(top[m])) or '-'}")
        found = [(kind, c) for kind, g in (("files", graph), ("top-level modules", top)) for c in cycles(g)]
        for kind, c in found:
            print(f"module_graph: a cycle among {kind} of {crate}: {' <-> '.join(c)}", file=sys.stderr)
        if found:
            failed = True
        elif top:
            for n, layer in enumerate(layers(top), 1):
                print(f"  layer {n}: {' '.join(layer)}")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
