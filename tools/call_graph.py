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


def cycles(g: dict[str, set[str]]) -> list[list[str]]:
    """One chain per strongly connected component of more than one file (Tarjan)."""
    index, low, stack, on, out = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in sorted(g.get(v, ())):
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
                out.append(sorted(comp))

    for v in sorted(g):
        if v not in index:
            visit(v)
    return out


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
