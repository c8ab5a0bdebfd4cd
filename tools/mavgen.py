#!/usr/bin/env python3
"""Generates the MAVLink 2 C headers the firmware's link is built on, into a build directory.

    tools/mavgen.py OUTDIR      (OUTDIR/common/mavlink.h, OUTDIR/mavlink_helpers.h, ...)

The headers come from pymavlink's own mavgen and its bundled common.xml, so the firmware speaks
exactly the dialect pymavlink (the tests' independent decoder) speaks; nothing generated is
committed. The host and ARM CMake builds and the cffi build (python/quetzal/_build_core.py) all
call this script. It writes into a temporary directory and renames it into place, so an
interrupted run never leaves a half set behind, and it does nothing when OUTDIR already holds the
headers of the same pymavlink version.
Exit status: 0 done, 2 bad usage or no pymavlink (one line on stderr), 1 mavgen failed.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

STAMP = ".pymavlink-version"


def fail(code: int, message: str) -> "NoReturn":  # noqa: F821 - a string annotation, no import needed
    print(f"mavgen.py: {message}", file=sys.stderr)
    sys.exit(code)


def pymavlink_xml() -> tuple[str, Path]:
    """(pymavlink version, path of its bundled MAVLink 2 common.xml)."""
    try:
        import pymavlink
        from importlib.metadata import version
    except ImportError:
        fail(2, f"pymavlink is not installed for {sys.executable} (pip install pymavlink)")
    xml = Path(pymavlink.__file__).resolve().parent / "dialects" / "v20" / "common.xml"
    if not xml.is_file():
        fail(2, f"pymavlink has no bundled {xml}")
    try:
        ver = version("pymavlink")
    except Exception:  # an unpacked checkout has no metadata; the file itself still identifies it
        ver = f"unknown-{xml.stat().st_mtime_ns}"
    return ver, xml


def generate(outdir: Path) -> bool:
    """Generates into outdir unless it is up to date; True when it (re)generated."""
    ver, xml = pymavlink_xml()
    stamp = outdir / STAMP
    if (outdir / "common" / "mavlink.h").is_file() and stamp.is_file() and stamp.read_text() == ver:
        return False
    outdir.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=".mavgen-", dir=outdir.parent))
    try:
        cmd = [sys.executable, "-m", "pymavlink.tools.mavgen", "--lang=C", "--wire-protocol=2.0",
               f"--output={tmp}", str(xml)]
        run = subprocess.run(cmd, capture_output=True, text=True)
        if run.returncode != 0 or not (tmp / "common" / "mavlink.h").is_file():
            detail = (run.stderr or run.stdout).strip().splitlines()
            fail(1, f"mavgen failed: {detail[-1] if detail else 'no output'}")
        (tmp / STAMP).write_text(ver)
        if outdir.exists():
            shutil.rmtree(outdir)
        os.replace(tmp, outdir)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return True


def main(argv: list[str]) -> int:
    if len(argv) != 1 or argv[0].startswith("-"):
        fail(2, "usage: mavgen.py OUTDIR")
    generate(Path(argv[0]).resolve())
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
