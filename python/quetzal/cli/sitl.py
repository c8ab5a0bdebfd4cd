"""``quetzal sitl [SCENARIO]``: the firmware and the simulated vehicle as a live MAVLink system.

By default it sends to UDP 127.0.0.1:14550, where QGroundControl, MAVProxy (``udpin``) and
``quetzal gcs udp:127.0.0.1:14550`` listen, and answers whoever writes to it, as PX4's SITL does.
``--serial`` offers a pseudo-terminal that behaves like the paper's XBee link instead.
"""

from __future__ import annotations

from pathlib import Path

from quetzal.clitypes import count, finite
from quetzal.errors import UsageError
from quetzal.sitl import DEFAULT_SCENARIO

__all__ = ["register", "run"]

# The UDP port QGroundControl listens on out of the box, whatever --gcs says: the well-known default
# of QGC's automatic UDP link (also where PX4's and ArduPilot's SITL send), relied on here as such,
# not looked up in QGC's documentation. Any other --gcs port needs a UDP link added in QGC by hand.
QGC_UDP_PORT = 14550


def register(sub) -> None:
    p = sub.add_parser(
        "sitl", help="run the firmware and the simulated vehicle live, speaking MAVLink 2",
        description="Software in the loop: the firmware application (qz_node) and the simulator's plant, "
                    "paced to the wall clock, on UDP (default) or a pseudo-terminal (docs/sitl.md).")
    p.add_argument("scenario", nargs="?", type=Path, default=None,
                   help="scenario file for the plant, sensors and disturbances (default: scenarios/sitl-stand.toml)")
    p.add_argument("--gcs", default="udp:127.0.0.1:14550", metavar="udp:HOST:PORT",
                   help="where to send telemetry (default udp:127.0.0.1:14550)")
    p.add_argument("--bind", default="127.0.0.1:0", metavar="HOST:PORT",
                   help="local UDP address (default 127.0.0.1 and a free port)")
    p.add_argument("--serial", action="store_true", help="offer a pseudo-terminal instead of UDP")
    p.add_argument("--baud", type=count(1, 4_000_000), default=57600, help="serial link rate, bit/s (default 57600)")
    p.add_argument("--payload", type=count(1, 65_535), default=100, help="radio packet payload, bytes (XBee: 100)")
    p.add_argument("--latency", type=finite("the latency", 0.0, 10.0), default=0.01, metavar="S",
                   help="radio packet latency, s (default 0.01)")
    p.add_argument("--loss", type=finite("the loss", 0.0, 0.999), default=0.0,
                   help="radio packet loss probability, [0, 1)")
    p.add_argument("--serial-link", default=None, metavar="PATH", help="also make PATH a symlink to the terminal")
    # Positive: a speed or duration of 0 would never advance or stop at once.
    p.add_argument("--speed", type=finite("the speed", 1e-3, 1e4), default=1.0, metavar="X",
                   help="simulated seconds per wall second (default 1)")
    p.add_argument("--duration", type=finite("the duration", 1e-3, 1e9), default=None, metavar="S",
                   help="stop after S simulated seconds")
    p.add_argument("--params", type=Path, default=None, metavar="FILE",
                   help="parameter file (default: out/sitl/<scenario>/params.json)")
    p.add_argument("--signing-key", type=Path, default=None, metavar="FILE",
                   help="MAVLink 2 signing key: a file with 64 hex characters")
    p.add_argument("--sysid", type=count(1, 255), default=1, help="MAVLink system id, 1-255 (default 1)")
    p.add_argument("--quiet", action="store_true", help="do not echo the vehicle's STATUSTEXT")
    p.set_defaults(run=run)


def read_key(path: Path) -> bytes:
    try:
        text = path.read_text(encoding="ascii").strip()
    except (OSError, UnicodeDecodeError) as e:
        raise UsageError(f"--signing-key {path}: cannot read it ({e.__class__.__name__})", "quetzal sitl") from None
    try:
        key = bytes.fromhex(text)
    except ValueError:
        key = b""
    if len(key) != 32:
        raise UsageError(f"--signing-key {path}: expected 64 hex characters", "quetzal sitl")
    return key


def run(args) -> int:
    """Exit codes as quetzal.cli: a scenario, key, address or terminal that cannot be used at
    start-up (SitlError, TransportError) is bad input, 2, one line on stderr; warnings go to stderr
    too, so that stdout holds only the banner and the summary."""
    import sys

    from quetzal.sitl.engine import Engine, SitlError
    from quetzal.sitl.process import serve
    from quetzal.sitl.transport import PtyTransport, TransportError, UdpTransport, parse_host_port

    prog = "quetzal sitl"
    scenario = args.scenario or DEFAULT_SCENARIO
    if not scenario.is_file():
        raise UsageError(f"no scenario file {scenario}", prog)
    key = read_key(args.signing_key) if args.signing_key else None
    params = args.params or Path("out") / "sitl" / scenario.stem / "params.json"
    try:
        # The addresses first: they cost nothing to check, the engine builds the whole scenario.
        if not args.serial:
            if not args.gcs.startswith("udp:"):
                raise UsageError(f"--gcs must be udp:HOST:PORT, got {args.gcs!r}", prog)
            addresses = parse_host_port(args.gcs[4:], "--gcs"), parse_host_port(args.bind, "--bind")
        engine = Engine(scenario, params, system_id=args.sysid, signing_key=key)
        if args.serial:
            transport = PtyTransport(args.baud, args.payload, args.latency, args.loss, link=args.serial_link)
        else:
            transport = UdpTransport(*addresses)
    except (SitlError, TransportError) as e:
        raise UsageError(str(e), prog) from None
    for warning in engine.params.warnings:
        print(f"{prog}: warning: {warning}", file=sys.stderr)
    _banner(args, engine, transport, scenario, params)
    try:
        summary = serve(engine, transport, speed=args.speed, duration_s=args.duration, quiet=args.quiet)
    finally:
        transport.close()
    print(f"{prog}: stopped ({summary['stopped_by']}) at t = {summary['sim_s']:.2f} s simulated, "
          f"{summary['wall_s']:.2f} s wall ({summary['realtime_factor']:.1f}x); "
          f"{engine.params.saves} parameter save(s) to {params}", flush=True)
    return 0


def _banner(args, engine, transport, scenario, params) -> None:
    rate = 1.0 / engine.dt_s
    print(f"quetzal sitl: {scenario.name}, firmware at {rate:g} Hz, {args.speed:g}x real time, "
          f"system id {args.sysid}{', signing on' if args.signing_key else ''}; parameters in {params}")
    if args.serial:
        print(f"quetzal sitl: serial link {transport.name} ({args.baud} baud, {args.payload}-byte packets, "
              f"{args.latency * 1e3:g} ms, loss {args.loss:g})"
              + (f", also {args.serial_link}" if args.serial_link else ""))
        print(f"  connect: quetzal gcs serial:{transport.name}:{args.baud}   |   "
              f"mavproxy.py --master={transport.name} --baudrate {args.baud}")
    else:
        host, port = transport.local
        gh, gp = transport.gcs
        print(f"quetzal sitl: UDP {host}:{port}, sending telemetry to {gh}:{gp} (--gcs)")
        # Name the port the telemetry goes to, and QGC's own: with another --gcs, QGC sees nothing until told.
        if gp == QGC_UDP_PORT:
            qgc = f"QGroundControl on {gh} (listens on UDP {QGC_UDP_PORT} by default)"
        else:
            qgc = (f"QGroundControl listens on UDP {QGC_UDP_PORT}, not {gp}: it will not see this vehicle "
                   f"unless given a UDP link on port {gp}")
        print(f"  connect: {qgc}   |   quetzal gcs udp:{gh}:{gp}   |   mavproxy.py --master=udpin:{gh}:{gp}")
    print("  stop: Ctrl-C", flush=True)
