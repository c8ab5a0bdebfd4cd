"""``quetzal gcs URL [ACTION]``: the ground station UI, or one action for scripts and tests.

Actions: arm | disarm | kill | motor-test N DUTY_PCT SECONDS | param get NAME |
param set NAME VALUE | param load FILE.json. Each waits for the vehicle's heartbeat, does its
one thing, and exits 0 on success or 1 with a one-line error when the vehicle does not answer or
refuses. Exit 2 (one line) is bad input: the command line, a file it names, an existing --tlog
without --force, or a URL that cannot be opened (no such serial device, a UDP port in use).
"""

from __future__ import annotations

import sys

from quetzal.clitypes import Parser, count, finite
from quetzal.errors import UsageError
from quetzal.outputs import check_outputs

PROG = "quetzal gcs"


def register(subparsers) -> None:
    """Adds the ``gcs`` command to ``subparsers`` (quetzal's top level)."""
    p = subparsers.add_parser(
        "gcs", help="ground station: the terminal UI, or one command (arm, kill, motor-test, param ...)",
        description="Connects to a MAVLink vehicle (quetzal sitl, a board over an XBee, PX4 or ArduPilot SITL). "
                    "URL is udp:HOST:PORT (listen there and answer the sender, as QGroundControl does; "
                    "quetzal sitl sends to udp:127.0.0.1:14550), udpout:HOST:PORT (send there) or "
                    "serial:DEVICE:BAUD. With no ACTION it starts the terminal UI (docs/ground-station.md).",
        epilog="motor-test takes the ESC duty in % of the 20 ms PWM period: 5 % (1.0 ms, stop) to 10 % "
               "(2.0 ms, full) map linearly to DO_MOTOR_TEST's throttle 0-100 %; the vehicle then applies its "
               "own ESC limits and motor-test cap. After `arm` the vehicle's link-loss failsafe disarms it "
               "once this command has exited (no ground heartbeat). Exit codes: 0 done, 1 failed (no answer, refused), "
               "2 bad input (including a URL that cannot be opened and an existing --tlog without --force).")
    p.add_argument("url", metavar="URL", help="udp:HOST:PORT, udpout:HOST:PORT or serial:DEVICE:BAUD")
    p.add_argument("--timeout", metavar="S", type=finite("the timeout", 0.05, 60.0), default=5.0,
                   help="how long to wait for the vehicle's heartbeat (default: %(default)s s)")
    p.add_argument("--reply-timeout", metavar="S", type=finite("the reply timeout", 0.05, 10.0), default=1.0,
                   help="wait for each COMMAND_ACK / PARAM_VALUE before resending (default: %(default)s s)")
    p.add_argument("--tries", type=count(1, 10), default=3, help="sends before giving up (default: %(default)s)")
    p.add_argument("--signing-key", metavar="FILE", help="sign what is sent with this key (64 hex characters)")
    p.add_argument("--tlog", metavar="FILE", help="record the session to this .tlog from the start")
    p.add_argument("--force", action="store_true", help="replace --tlog if it exists")
    p.add_argument("--throttle-step", metavar="PCT", type=finite("the throttle step", 1.0, 50.0), default=5.0,
                   help="UI: throttle change per key press, %% (default: %(default)s)")
    p.add_argument("--test-duty", metavar="DUTY_PCT", type=finite("the test duty", 5.0, 10.0), default=6.0,
                   help="UI: duty of the 1-4 motor-test keys, %% (default: %(default)s)")
    p.add_argument("--test-seconds", metavar="S", type=finite("the test time", 0.1, 60.0), default=2.0,
                   help="UI: length of a motor test (default: %(default)s s)")
    actions = p.add_subparsers(dest="action", metavar="ACTION", required=False, parser_class=Parser)
    actions.add_parser("arm", help="arm (COMMAND_LONG 400, param1 = 1)")
    actions.add_parser("disarm", help="disarm (COMMAND_LONG 400, param1 = 0)")
    actions.add_parser("kill", help="stop the motors at once from any state (400 with param2 = 21196)")
    mt = actions.add_parser("motor-test", help="spin one motor (DO_MOTOR_TEST, disarmed only)")
    mt.add_argument("motor", metavar="N", type=count(1, 4), help="motor 1-4")
    mt.add_argument("duty", metavar="DUTY_PCT", type=finite("DUTY_PCT", 5.0, 10.0), help="ESC duty, 5-10 %%")
    mt.add_argument("seconds", metavar="SECONDS", type=finite("SECONDS", 0.1, 60.0), help="how long")
    param = actions.add_parser("param", help="read, set or upload parameters")
    pa = param.add_subparsers(dest="param_action", metavar="get|set|load", required=True, parser_class=Parser)
    pa.add_parser("get", help="print one parameter").add_argument("name", metavar="NAME")
    ps = pa.add_parser("set", help="set one parameter and check the vehicle kept it")
    ps.add_argument("name", metavar="NAME")
    ps.add_argument("value", metavar="VALUE", type=finite("VALUE", -3.4e38, 3.4e38))
    pa.add_parser("load", help="set every parameter of a JSON file ({\"NAME\": value} or quetzal params output)"
                  ).add_argument("file", metavar="FILE.json")
    p.set_defaults(run=run)


def _fail(text: str) -> int:
    print(f"{PROG}: error: {text}", file=sys.stderr)
    return 1


def run(args) -> int:
    from pathlib import Path

    from quetzal.link import LinkError, open_link, parse_url, read_key_file
    from quetzal.link.param_file import read_param_file

    try:
        parse_url(args.url)
        key = read_key_file(args.signing_key) if args.signing_key else None
        values = read_param_file(args.file) if getattr(args, "param_action", None) == "load" else None
    except LinkError as exc:
        raise UsageError(str(exc), PROG) from None
    check_outputs(args.tlog, force=getattr(args, "force", False), prog=PROG)
    try:
        if args.tlog and Path(args.tlog).exists():
            Path(args.tlog).write_bytes(b"")  # --force: the link appends, so a new session starts it afresh
        link = open_link(args.url, signing_key=key, tlog=args.tlog)
    except OSError as exc:
        raise UsageError(f"cannot write {args.tlog!r}: {exc.strerror or exc}", PROG) from None
    except LinkError as exc:  # the URL names a port or device that cannot be opened: bad input
        raise UsageError(str(exc), PROG) from None
    try:
        if args.action is None:
            return _run_ui(link, args)
        link.wait_heartbeat(args.timeout)
        return _run_action(link, args, values)
    except LinkError as exc:
        return _fail(str(exc))
    finally:
        link.close()


def _run_ui(link, args) -> int:
    from quetzal.gcs.app import GroundStation

    app = GroundStation(link, throttle_step=args.throttle_step / 100.0, test_duty_pct=args.test_duty,
                        test_seconds=args.test_seconds)
    return int(app.run() or 0)


def _run_action(link, args, values) -> int:
    from quetzal.link import commands
    from quetzal.link.errors import LinkError
    from quetzal.link.params import ParamClient

    kw = dict(timeout=args.reply_timeout, tries=args.tries)
    if args.action in ("arm", "disarm", "kill"):
        ack = getattr(commands, args.action)(link, **kw)
        print(f"{args.action}: {ack.result_name}")
        return 0
    if args.action == "motor-test":
        pct = commands.duty_to_throttle_pct(args.duty)
        ack = commands.motor_test(link, args.motor, pct, args.seconds, **kw)
        print(f"motor-test M{args.motor} at {args.duty:g} % duty ({pct:.0f} % throttle) for {args.seconds:g} s: "
              f"{ack.result_name}")
        return 0
    client = ParamClient(link, timeout=args.reply_timeout, tries=args.tries)
    if args.param_action == "get":
        p = client.get(args.name)
        print(f"{p.name} = {p.text()}")
        return 0
    if args.param_action == "set":
        old = client.get(args.name)
        p = client.set(args.name, args.value)
        print(f"{p.name} = {p.text()} (was {old.text()})")
        return 0
    failures = []
    for name, value in values.items():
        try:
            p = client.set(name, value)
            print(f"{p.name} = {p.text()}")
        except LinkError as exc:
            failures.append(str(exc))
            print(f"{PROG}: {exc}", file=sys.stderr)
    if failures:
        return _fail(f"{len(failures)} of {len(values)} parameters from {args.file} not set")
    print(f"set {len(values)} parameters from {args.file}")
    return 0
