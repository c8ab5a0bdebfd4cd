"""``quetzal log plot FILE.tlog [--out DIR]``: a recorded session as PNG plots.

Writes attitude.png, esc.png, battery.png and link.png to DIR (default out/log/NAME) and prints
a one-paragraph summary. Exit codes as quetzal.cli (2 for a missing, empty or malformed file, or
for PNGs already in DIR without --force, checked before the file is read).
"""

from __future__ import annotations

from pathlib import Path

from quetzal.clitypes import Parser
from quetzal.errors import UsageError
from quetzal.outputs import file_name, make_dir, planned_dir

PROG = "quetzal log"


def register(subparsers) -> None:
    """Adds the ``log`` command to ``subparsers`` (quetzal's top level)."""
    p = subparsers.add_parser("log", help="recorded ground-link sessions (.tlog)",
                              description="Tools for .tlog files (quetzal gcs --tlog, the UI's r key, QGC, MAVProxy).")
    sub = p.add_subparsers(dest="log", metavar="WHAT", required=True, parser_class=Parser)
    s = sub.add_parser("plot", help="plot attitude, ESC outputs, battery and link events of a .tlog",
                       description="Reads a .tlog with pymavlink and writes attitude.png (ATTITUDE), esc.png "
                                   "(SERVO_OUTPUT_RAW), battery.png (BATTERY_STATUS) and link.png (packets lost "
                                   "by sequence number, heartbeat gaps, arming and status texts).")
    s.add_argument("file", metavar="FILE.tlog")
    s.add_argument("--out", metavar="DIR", help="directory for the PNGs (default: out/log/NAME)")
    s.add_argument("--force", action="store_true", help="replace the PNGs if --out already has them")
    s.set_defaults(run=run)


def run(args) -> int:
    from quetzal.log.plot import FIGURES
    from quetzal.log.tlog import TlogError, read_tlog

    # The PNGs must be new (or --force given) before the file is read, and nothing is created
    # until it has been.
    out = planned_dir(args.out or str(Path("out/log") / file_name(Path(args.file).stem, "log")), FIGURES,
                      force=args.force, prog=PROG)
    try:
        data = read_tlog(args.file)
    except TlogError as exc:
        raise UsageError(str(exc), PROG) from None
    make_dir(out, PROG)
    written = []
    try:
        for name, make in FIGURES.items():
            make(data).savefig(out / name, dpi=100)
            written.append(str(out / name))
    except OSError as exc:
        raise UsageError(f"cannot write to {str(out)!r}: {exc.strerror or exc}", PROG) from None
    lost = int(data.loss_n.sum()) if len(data.loss_n) else 0
    print(f"{args.file}: {data.messages} packets over {data.duration_s:.1f} s, {lost} lost, {data.bad_packets} bad; "
          f"{len(data.attitude_t)} ATTITUDE, {len(data.esc_t)} SERVO_OUTPUT_RAW, {len(data.battery_t)} BATTERY_STATUS, "
          f"{len(data.events)} events")
    print("wrote " + ", ".join(written))
    return 0
