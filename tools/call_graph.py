#!/usr/bin/env python3
"""File-level call graph of the firmware core, and its cycles (issue 14: dependencies one way).

  tools/call_graph.py OBJDIR [SRCDIR]   # build/host/CMakeFiles/quetzal_core.dir/src firmware/src

Reads each object file's defined and undefined symbols with `nm` (from the compiled code, so
static inline helpers and macros do not count, and every real call does), draws an edge from a
file to each file that defines a symbol it uses, and prints the cycles. Exit status: 0 no cycle,
1 a cycle (each printed as a chain of files), 2 bad usage.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path


def symbols(obj: Path, nm: str = "nm") -> tuple[set[str], set[str]]:
    """(defined, undefined) global symbols of one object file."""
    out = subprocess.run([nm, obj], capture_output=True, text=True, check=True).stdout
    defined, undefined = set(), set()
    for line in out.splitlines():
        parts = line.split()
        if len(parts) == 2 and parts[0] == "U":
            undefined.add(parts[1])
        elif len(parts) == 3 and parts[1] in "TDBR":
            defined.add(parts[2])
    return defined, undefined


def graph(objdir: Path, sources: Path | None = None, nm: str = "nm") -> dict[str, set[str]]:
    """file -> the files whose functions it calls (names without the object suffixes). With
    sources, only the objects of the .c files there count (a build directory keeps the objects of
    files since deleted)."""
    objs = sorted(p for p in objdir.iterdir() if p.name.endswith((".o", ".obj")))
    if sources is not None:
        objs = [p for p in objs if (sources / p.name.split(".c.")[0]).with_suffix(".c").is_file()]
    name = {p: p.name.split(".c.")[0] for p in objs}
    table = {p: symbols(p, nm) for p in objs}
    owner = {sym: name[p] for p, (defined, _) in table.items() for sym in defined}
    return {name[p]: {owner[s] for s in undefined if s in owner and owner[s] != name[p]}
            for p, (_, undefined) in table.items()}


def cycles(g) -> list[list[str]]:
    """The strongly connected components of more than one node, each sorted (Tarjan's algorithm,
    iterative so that a deep graph cannot hit the recursion limit). ``g`` maps a node to the nodes
    it depends on (any iterable of them; a node that is no key has no edges)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []
    for root in sorted(g):
        if root in index:
            continue
        work = [(root, iter(sorted(g[root])))]
        index[root] = low[root] = len(index)
        stack.append(root)
        on_stack.add(root)
        while work:
            node, children = work[-1]
            child = next(children, None)
            if child is not None:
                if child not in index:
                    index[child] = low[child] = len(index)
                    stack.append(child)
                    on_stack.add(child)
                    work.append((child, iter(sorted(g.get(child, ())))))
                elif child in on_stack:
                    low[node] = min(low[node], index[child])
                continue
            work.pop()
            if work:
                low[work[-1][0]] = min(low[work[-1][0]], low[node])
            if low[node] == index[node]:
                component = []
                while True:
                    member = stack.pop()
                    on_stack.discard(member)
                    component.append(member)
                    if member == node:
                        break
                if len(component) > 1:
                    found.append(sorted(component))
    return found


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if len(argv) not in (1, 2) or not all(Path(a).is_dir() for a in argv):
        print("usage: call_graph.py OBJDIR [SRCDIR]", file=sys.stderr)
        return 2
    found = cycles(graph(Path(argv[0]), Path(argv[1]) if len(argv) == 2 else None))
    for comp in found:
        print("cycle: " + " <-> ".join(comp))
    return 1 if found else 0


if __name__ == "__main__":
    sys.exit(main())
