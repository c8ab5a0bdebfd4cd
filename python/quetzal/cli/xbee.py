"""``quetzal xbee setup PORT --pan ID --addr A --dest B --baud N``: configure a radio pair member.

Addresses and the PAN id are hex, as the radio and Digi's tools show them (``--pan 3332``,
``--addr 1``); 0x prefixes are accepted. Exit codes as quetzal.cli: 2 for bad input, including a
PORT that cannot be opened; 1 when the radio does not answer or refuses a setting.
"""

from __future__ import annotations

import argparse
import sys

from quetzal.clitypes import Parser, finite
from quetzal.errors import UsageError

PROG = "quetzal xbee"


def _hex(top: int):
    def parse(text: str) -> int:
        try:
            value = int(text, 16)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not a hex number") from None
        if not 0 <= value <= top:
            raise argparse.ArgumentTypeError(f"must be in [0, {top:X}] (hex), got {text}")
        return value

    return parse


def register(subparsers) -> None:
    """Adds the ``xbee`` command to ``subparsers`` (quetzal's top level)."""
    from quetzal.xbee.at import BAUD_CODES

    p = subparsers.add_parser("xbee", help="configure XBee radios for the ground link",
                              description="XBee radio tools (docs/ground-station.md, XBee set-up).")
    sub = p.add_subparsers(dest="xbee", metavar="WHAT", required=True, parser_class=Parser)
    s = sub.add_parser(
        "setup", help="set PAN id, own and peer address and baud rate through AT command mode",
        description="Enters AT command mode (guard time, +++, OK), sets ATID (PAN id), ATMY (own 16-bit "
                    "address), ATDH 0 / ATDL (the peer's address) and ATBD (the baud rate), reads them back, "
                    "saves them (ATWR) and leaves command mode (ATCN), after which the radio runs at --baud. "
                    "Give the two radios of a pair the same --pan and swapped --addr/--dest. Values are hex.")
    s.add_argument("port", metavar="PORT", help="the radio's serial port, e.g. /dev/ttyUSB0")
    s.add_argument("--pan", metavar="ID", type=_hex(0xFFFF), required=True, help="PAN id, hex (e.g. 3332)")
    s.add_argument("--addr", metavar="A", type=_hex(0xFFFF), required=True, help="this radio's address, hex")
    s.add_argument("--dest", metavar="B", type=_hex(0xFFFF), required=True,
                   help="the other radio's address, hex (FFFF: broadcast)")
    s.add_argument("--baud", metavar="N", type=int, choices=sorted(BAUD_CODES), required=True,
                   help="the radio's serial rate from now on (e.g. 57600)")
    s.add_argument("--port-baud", metavar="N", type=int, choices=sorted(BAUD_CODES), default=9600,
                   help="the rate the radio runs at now (default: %(default)s, the factory setting)")
    s.add_argument("--guard-time", metavar="S", type=finite("the guard time", 0.01, 10.0), default=1.1,
                   help="silence around +++, s; must exceed the radio's ATGT (default: %(default)s, ATGT is 1 s "
                        "from the factory)")
    s.add_argument("--timeout", metavar="S", type=finite("the timeout", 0.05, 10.0), default=1.0,
                   help="wait for each answer (default: %(default)s s)")
    s.set_defaults(run=run)


def run(args) -> int:
    from quetzal.xbee.at import XBeeError, XBeeSettings, configure, open_port

    try:
        settings = XBeeSettings(args.pan, args.addr, args.dest, args.baud)
    except XBeeError as exc:
        raise UsageError(str(exc), PROG) from None
    try:
        port = open_port(args.port, args.port_baud)
    except XBeeError as exc:  # no such port, or not a serial device: bad input
        raise UsageError(str(exc), PROG) from None
    try:
        read = configure(port, settings, guard_s=args.guard_time, timeout=args.timeout)
    except XBeeError as exc:  # the radio did not answer or refused: the work failed
        print(f"{PROG}: error: {exc}", file=sys.stderr)
        return 1
    finally:
        port.close()
    print(f"{args.port}: PAN {read['ID']:X}, address {read['MY']:X}, destination {read['DH']:X}:{read['DL']:X}, "
          f"{args.baud} baud (ATBD {read['BD']:X}); saved (ATWR), left command mode")
    return 0
