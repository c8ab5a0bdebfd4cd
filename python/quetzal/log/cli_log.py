"""``quetzal log plot FILE.tlog [--out DIR]``: a recorded session as PNG plots.

Writes attitude.png, esc.png, battery.png and link.png to DIR (default out/log/NAME) and prints
a one-paragraph summary. Exit codes as quetzal.cli (2 for a missing, empty or malformed file).
"""

from __future__ import annotations

from pathlib import Path

PROG = "quetzal log"


def register(subparsers) -> None:
    """Adds the ``log`` command to ``subparsers`` (quetzal's top level)."""
    from quetzal.cli import _Parser

    p = subparsers.add_parser("log", help="recorded ground-link sessions (.tlog)",
                              description="Tools for .tlog files (quetzal gcs --tlog, the UI's r key, QGC, MAVProxy).")
    sub = p.add_subparsers(dest="log", metavar="WHAT", required=True, parser_class=_Parser)
    s = sub.add_parser("plot", help="plot attitude, ESC outputs, battery and link events of a .tlog",
                       description="Reads a .tlog with pymavlink and writes attitude.png (ATTITUDE), esc.png "
                                   "(SERVO_OUTPUT_RAW), battery.png (BATTERY_STATUS) and link.png (packets lost "
                                   "by sequence number, heartbeat gaps, arming and status texts).")
    s.add_argument("file", metavar="FILE.tlog")
    s.add_argument("--out", metavar="DIR", help="directory for the PNGs (default: out/log/NAME)")
    s.set_defaults(run=run)


def run(args) -> int:
    from quetzal.cli import UsageError, _output_dir
    from quetzal.log.tlog import TlogError, read_tlog

    try:
        data = read_tlog(args.file)
    except TlogError as exc:
        raise UsageError(str(exc), PROG) from None
    from quetzal.log.plot import FIGURES

    out = _output_dir(args.out or str(Path("out/log") / Path(args.file).stem))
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
