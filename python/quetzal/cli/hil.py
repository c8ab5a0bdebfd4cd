"""``quetzal hil``: one scenario flown by the ARM flight image under QEMU, in lockstep with the plant.

The run is checked against the host lockstep (``quetzal sim``'s ``qs_run``) of the same scenario:
the same core compiled for another CPU, its commands from the script instead of over MAVLink, so
the largest difference of the true attitude says whether the port flies what the host flies.
"""

from __future__ import annotations

import dataclasses
import sys
import tempfile
from pathlib import Path

from quetzal.cli.sim import _scenario_path
from quetzal.errors import UsageError
from quetzal.outputs import file_name, make_dir, planned_dir

PROG = "quetzal hil"


def register(sub) -> None:
    """Adds ``hil`` to the top-level subparsers."""
    p = sub.add_parser(
        "hil", help="fly a scenario with the ARM flight image on the emulated board (QEMU), in lockstep",
        description="Hardware in the loop on the emulated board (docs/porting.md): the ARM build of the "
                    "flight firmware runs under QEMU, its sensors from the simulated plant and its ESC "
                    "pulses driving it, one tick at a time; the scenario's script is its ground station "
                    "(MAVLink) and its disturbances play in the plant. Prints a summary with the largest "
                    "difference from the host lockstep run of the same scenario, writes hil.npz and "
                    "attitude.png to --out. SCENARIO is a file or a name from scenarios/.")
    p.add_argument("scenario", metavar="SCENARIO", help="scenario file, or a name from scenarios/")
    p.add_argument("--out", metavar="DIR", help="directory for hil.npz and attitude.png (default: out/hil/NAME)")
    p.add_argument("--image", metavar="ELF", help="the flight image (default: $QZ_ARM_BUILD/qz_flight_qemu.elf, "
                                                  "QZ_ARM_BUILD defaulting to the repository's build/arm)")
    p.add_argument("--params", metavar="PARAMS.json",
                   help="lay a `quetzal params` file's firmware.gyro/esc/acc tables over the scenario's [firmware]")
    p.add_argument("--set", metavar="KEY=VALUE", action="append", default=[], dest="assignments",
                   help="change one scenario value (after --params; repeatable), as for quetzal sim, "
                        "e.g. --set scenario.duration_s=5")
    p.add_argument("--force", action="store_true", help="overwrite hil.npz and attitude.png in --out")
    p.add_argument("--no-plots", action="store_true", help="write only hil.npz")
    p.set_defaults(run=run)


def _image(text: str | None) -> Path:
    """The flight image to boot; a UsageError if it, or QEMU, is missing (before any work)."""
    from quetzal.hil import board

    path = Path(text) if text else board.default_image()
    reason = board.missing(path)
    if reason is not None:
        raise UsageError(reason, PROG)
    return path


def run(args) -> int:
    from quetzal import sim
    from quetzal.sim.overrides import load_scenario_for_run

    try:
        scenario = load_scenario_for_run(_scenario_path(args.scenario), args.params, tuple(args.assignments))
    except sim.ScenarioError as exc:
        raise UsageError(str(exc), PROG) from None
    image = _image(args.image)
    # The default folder is named from inside the scenario file: made one safe path component, so
    # that a name such as "../../x" cannot put the outputs outside out/hil.
    names = ["hil.npz"] + ([] if args.no_plots else ["attitude.png"])
    out = planned_dir(args.out or str(Path("out") / "hil" / file_name(scenario.name, "scenario")), names,
                      force=args.force, prog=PROG)
    targets = [out / n for n in names]

    # Logged at the tick rate, the host run has a row for every HIL tick, at the same time.
    reference = dataclasses.replace(scenario, log_rate_hz=scenario.firmware.rate_hz)
    try:
        host = sim.run(reference)
    except sim.ScenarioError as exc:
        raise UsageError(str(exc), PROG) from None
    from quetzal.hil import HilError, run_hil

    with tempfile.TemporaryDirectory(prefix="quetzal-hil-") as board_dir:
        try:
            # No link parameters: the board boots with all of the scenario's firmware settings in its
            # parameter store, so it flies the settings the host run flies.
            log = run_hil(scenario, image, Path(board_dir), link_params={})
        except HilError as exc:
            print(f"{PROG}: error: {exc}", file=sys.stderr)
            return 1
    compared = _compare(log, host, scenario.firmware.rate_hz)
    make_dir(out, PROG)
    try:
        _save(log, scenario, compared, targets[0])
        if not args.no_plots:
            _attitude_figure(log, compared, scenario.name).savefig(targets[1], dpi=100)
    except OSError as exc:
        raise UsageError(f"cannot write to {str(out)!r}: {exc.strerror or exc}", PROG) from None
    print(_summary(log, compared, scenario))
    print("\nwrote " + ", ".join(str(p) for p in targets))
    return 0


def _roll_pitch_deg(q):
    import numpy as np

    w, x, y, z = np.asarray(q).T
    return np.degrees(np.stack([np.arctan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y)),
                                np.arcsin(np.clip(2 * (w * y - z * x), -1.0, 1.0))], axis=1))


def _compare(log, host, rate_hz: float) -> dict:
    """HIL and host true roll/pitch on the HIL's ticks, and their largest difference."""
    import numpy as np

    host_t = np.asarray(host.t)
    # The host row nearest each tick (the same time: both are at the tick rate).
    idx = np.clip(np.searchsorted(host_t, log.t - 0.5 / rate_hz), 0, len(host_t) - 1)
    hil_rp, host_rp = log.roll_pitch_deg(), _roll_pitch_deg(host.q)[idx]
    diff = np.abs((hil_rp - host_rp + 180.0) % 360.0 - 180.0).max(axis=1)  # roll may wrap at +-180
    worst = int(np.argmax(diff))
    return {"hil": hil_rp, "host": host_rp, "diff_deg": float(diff[worst]), "diff_t": float(log.t[worst])}


def _save(log, scenario, compared: dict, path: Path) -> None:
    import numpy as np

    np.savez_compressed(path, t=log.t, q=log.q, pulse_us=log.pulse_us, armed=log.armed, mode=log.mode,
                        dropped=log.dropped, resent=log.resent, bad_replies=log.bad_replies,
                        wall_s=log.wall_s, boot_line=log.boot_line, host_roll_pitch_deg=compared["host"],
                        scenario=scenario.name, scenario_text=scenario.text)


def _attitude_figure(log, compared: dict, name: str):
    from matplotlib.figure import Figure

    fig = Figure(figsize=(8.0, 5.2), layout="constrained")
    axes = fig.subplots(2, 1, sharex=True)
    for ax, i, label in zip(axes, (0, 1), ("roll $\\phi$, deg", "pitch $\\theta$, deg")):
        ax.plot(log.t, compared["host"][:, i], color="k", lw=1.2, label="host lockstep (qs_run)")
        ax.plot(log.t, compared["hil"][:, i], color="tab:orange", lw=1.0, ls="--", label="HIL (ARM image, QEMU)")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    axes[0].legend(loc="upper left", fontsize="small")
    axes[-1].set_xlabel("time, s")
    fig.suptitle(f"{name}: true attitude, hardware in the loop vs host", fontsize="medium")
    return fig


def _summary(log, compared: dict, scenario) -> str:
    import numpy as np

    rate = scenario.firmware.rate_hz
    rp = compared["hil"]
    worst = np.abs(rp).max(axis=0)
    simulated = log.t[-1] - log.t[0] if len(log.t) else 0.0
    rows = [["board", log.boot_line or "(no boot line)"],
            ["ticks", f"{len(log.t)} at {rate:g} Hz ({simulated:.2f} s)"],
            ["wall time", f"{log.wall_s:.1f} s ({log.ticks_per_s:,.0f} ticks per wall second)"],
            ["frames", f"{log.dropped} dropped by the board, {log.resent} resent, {log.bad_replies} bad replies"],
            ["armed", f"{np.count_nonzero(log.armed) / rate:.2f} s"],
            ["true roll/pitch, final", f"{rp[-1, 0]:.2f} / {rp[-1, 1]:.2f} deg"],
            ["true |roll|/|pitch|, largest", f"{worst[0]:.2f} / {worst[1]:.2f} deg"],
            ["HIL vs host lockstep", f"largest roll/pitch difference {compared['diff_deg']:.3g} deg "
             + (f"(t = {compared['diff_t']:.3f} s)" if compared["diff_deg"] > 0 else "(bit for bit)")],
            ["board MAVLink", f"{len(log.messages)} messages"]]
    head = f"Quetzal hil: {scenario.name}" + (f" - {scenario.description}" if scenario.description else "")
    width = max(len(k) for k, _ in rows)
    return "\n".join([head] + [f"  {k.ljust(width)}  {v}" for k, v in rows])
