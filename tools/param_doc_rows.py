#!/usr/bin/env python3
"""Rewrites the table rows of docs/parameters.md from the compiled parameter table.

    .venv/bin/python tools/param_doc_rows.py [docs/parameters.md]

The prose stays as written; every row starting with "| `" is replaced, in table order, with the
row firmware/tests/test_params_doc.c expects (same fields, floats as C's "%.9g" of the float32).
Run it after changing firmware/src/qz_params.c; the C test then checks the result.
"""

import sys
from pathlib import Path

import numpy as np

from quetzal.core import ffi, lib


def rows() -> list[str]:
    info = ffi.new("QzParamInfo *")
    out = []
    for i in range(lib.qz_params_count()):
        lib.qz_params_info(i, info)
        num = lambda x: "%.9g" % float(np.float32(x))  # noqa: E731
        out.append("| `%s` | `%s` | %s | %s | %s | %s | %s |" % (
            ffi.string(info.name).decode(), ffi.string(info.path).decode(), ffi.string(info.unit).decode(),
            "int32" if info.type == lib.QZ_PARAM_INT32 else "float",
            num(info.min_value), num(info.max_value), num(info.default_value)))
    return out


def main(argv: list[str]) -> int:
    path = Path(argv[1] if len(argv) > 1 else "docs/parameters.md")
    lines = path.read_text(encoding="utf-8").split("\n")
    at = [i for i, line in enumerate(lines) if line.startswith("| `")]
    if not at:
        print(f"{path}: no parameter rows found", file=sys.stderr)
        return 1
    lines[at[0]:at[-1] + 1] = rows()
    path.write_text("\n".join(lines), encoding="utf-8")
    print(f"{path}: {lib.qz_params_count()} rows")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
