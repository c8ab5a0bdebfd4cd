"""Figures of a simulated run. Each function takes a :class:`~quetzal.sim.log.Log` and returns a Figure.

Figures are built without pyplot (the Agg canvas draws them on savefig), so no
display and no global figure state are involved; only the CLI saves them.
"""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from quetzal.kinematics import quat_to_euler
from quetzal.sim.log import Log, true_attitude

__all__ = ["attitude", "rates", "motors", "esc", "battery", "rate_table", "position", "figures", "file_names"]

_ANGLES = (("roll", "\\phi", 2), ("pitch", "\\theta", 1), ("yaw", "\\psi", 0))  # index into [psi, theta, phi]
_AXES = ("x", "y", "z")
_MOTOR_COLOURS = ("tab:blue", "tab:orange", "tab:green", "tab:red")


def _figure(rows: int = 1, height: float = 2.2) -> tuple[Figure, list]:
    fig = Figure(figsize=(8.0, 0.8 + height * rows), layout="constrained")
    axes = fig.subplots(rows, 1, sharex=True, squeeze=False)[:, 0]
    for ax in axes:
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("time, s")
    return fig, list(axes)


def _title(fig: Figure, log: Log, what: str) -> None:
    fig.suptitle(f"{log.scenario}: {what}", fontsize="medium")


def _break_wraps(deg: np.ndarray) -> np.ndarray:
    # An angle wrapping from +180 to -180 would draw a vertical line across the axes.
    out = deg.copy()
    out[1:][np.abs(np.diff(deg, axis=0)) > 180.0] = np.nan
    return out


def attitude(log: Log) -> Figure:
    """3-2-1 angles, deg: the true attitude relative to the start against the firmware's estimate.

    Parameters
    ----------
    log : Log
        A simulator log: time ``t`` (N,) in s, true ``q`` (N, 4) and estimated ``euler_est`` (N, 3), rad.

    Returns
    -------
    matplotlib.figure.Figure
        Three panels, yaw, pitch and roll in deg against time in s.
    """
    true = _break_wraps(np.degrees(quat_to_euler(true_attitude(log))))
    est = _break_wraps(np.degrees(log.euler_est))
    fig, axes = _figure(3)
    for ax, (name, greek, i) in zip(axes, _ANGLES):
        ax.plot(log.t, true[:, i], color="k", lw=1.2, label="true (from the start)")
        ax.plot(log.t, est[:, i], color="tab:blue", lw=1.0, ls="--", label="firmware estimate")
        ax.set_ylabel(f"{name} ${greek}$, deg")
    axes[0].legend(loc="upper left", fontsize="small")
    _title(fig, log, "attitude, true vs estimated")
    return fig


def rates(log: Log) -> Figure:
    """Body rates, deg/s: the truth and the firmware's calibrated gyro reading.

    Parameters
    ----------
    log : Log
        A simulator log: time ``t`` (N,) in s, ``omega`` and ``gyro_rate`` (N, 3) in rad/s.

    Returns
    -------
    matplotlib.figure.Figure
        Three panels, one per body axis, deg/s against time in s.
    """
    fig, axes = _figure(3)
    for i, ax in enumerate(axes):
        ax.plot(log.t, np.degrees(log.gyro_rate[:, i]), color="tab:blue", lw=0.8, label="firmware gyro rate")
        ax.plot(log.t, np.degrees(log.omega[:, i]), color="k", lw=1.2, label="true")
        ax.set_ylabel(f"$\\omega_{_AXES[i]}$, deg/s")
    axes[0].legend(loc="upper left", fontsize="small")
    _title(fig, log, "body rates")
    return fig


def motors(log: Log) -> Figure:
    """Rotor speeds, rpm, rotors 1..4.

    Parameters
    ----------
    log : Log
        A simulator log: time ``t`` (N,) in s and rotor speeds ``motor_w`` (N, 4) in rad/s.

    Returns
    -------
    matplotlib.figure.Figure
        One panel, rpm against time in s.
    """
    fig, (ax,) = _figure(1, 3.2)
    for i in range(4):
        ax.plot(log.t, log.motor_w[:, i] * 60.0 / (2.0 * np.pi), color=_MOTOR_COLOURS[i], lw=1.0,
                label=f"rotor {i + 1}")
    ax.set_ylabel("rotor speed, rpm")
    ax.legend(loc="upper left", fontsize="small")
    _title(fig, log, "motor speeds")
    return fig


def esc(log: Log) -> Figure:
    """Duty cycle each ESC latched, %, with the armed state shaded.

    Parameters
    ----------
    log : Log
        A simulator log: time ``t`` (N,) in s, ``esc_duty`` (N, 4) in % and ``armed`` (N,).

    Returns
    -------
    matplotlib.figure.Figure
        One panel, duty in % against time in s.
    """
    fig, (ax,) = _figure(1, 3.2)
    for i in range(4):
        ax.step(log.t, log.esc_duty[:, i], where="post", color=_MOTOR_COLOURS[i], lw=1.0, label=f"ESC {i + 1}")
    armed = log.armed.astype(bool)
    if armed.any():
        ax.fill_between(log.t, 0, 1, where=armed, step="post", transform=ax.get_xaxis_transform(), color="0.9",
                        label="armed")
    latched = log.esc_duty[log.esc_duty > 0.0]  # before an ESC's first frame it reads 0
    if latched.size:
        ax.set_ylim(latched.min() - 0.3, latched.max() + 0.3)
    ax.set_ylabel("duty, %")
    ax.legend(loc="upper left", fontsize="small")
    _title(fig, log, "ESC duty")
    return fig


def battery(log: Log) -> Figure:
    """Battery terminal voltage (V) and current (A).

    Parameters
    ----------
    log : Log
        A simulator log: time ``t`` (N,) in s, ``vbat`` (N,) in V, ``ibat`` (N,) in A and ``soc`` (N,), a fraction.

    Returns
    -------
    matplotlib.figure.Figure
        Two panels, voltage and current against time in s.
    """
    fig, (top, bottom) = _figure(2)
    top.plot(log.t, log.vbat, color="tab:green", lw=1.0)
    top.set_ylabel("voltage, V")
    bottom.plot(log.t, log.ibat, color="tab:red", lw=1.0)
    bottom.set_ylabel("current, A")
    _title(fig, log, f"battery (state of charge {log.soc[0]:.0%} -> {log.soc[-1]:.1%})")
    return fig


def rate_table(log: Log) -> Figure:
    """Rate-table platform rate against its set-point, deg/s, and the tracking error.

    Parameters
    ----------
    log : Log
        A rate-table run's log: time ``t`` (N,) in s, ``table_rate`` and ``table_setpoint`` (N,) in rad/s.

    Returns
    -------
    matplotlib.figure.Figure
        Two panels: rate and set-point, and their difference, deg/s against time in s.
    """
    fig, (top, bottom) = _figure(2, 2.6)
    top.step(log.t, np.degrees(log.table_setpoint), where="post", color="k", lw=1.2, ls="--", label="set-point")
    top.plot(log.t, np.degrees(log.table_rate), color="tab:blue", lw=1.0, label="table rate")
    top.set_ylabel("rate, deg/s")
    top.legend(loc="upper left", fontsize="small")
    bottom.plot(log.t, np.degrees(log.table_rate - log.table_setpoint), color="tab:red", lw=0.8)
    bottom.set_ylabel("error, deg/s")
    _title(fig, log, "rate table")
    return fig


def position(log: Log) -> Figure:
    """Height above the ground (-z) and horizontal position, m.

    Parameters
    ----------
    log : Log
        A simulator log: time ``t`` (N,) in s and position ``pos`` (N, 3), m, NED.

    Returns
    -------
    matplotlib.figure.Figure
        Two panels: height and north/east position, m against time in s.
    """
    fig, (top, bottom) = _figure(2)
    top.plot(log.t, -log.pos[:, 2], color="k", lw=1.2)
    top.set_ylabel("height -z, m")
    for i, colour in ((0, "tab:blue"), (1, "tab:orange")):
        bottom.plot(log.t, log.pos[:, i], color=colour, lw=1.0, label="north" if i == 0 else "east")
    bottom.set_ylabel("position, m")
    bottom.legend(loc="upper left", fontsize="small")
    _title(fig, log, "position (NED)")
    return fig


_PLOTS = {"attitude.png": attitude, "rates.png": rates, "motors.png": motors, "esc.png": esc,
          "battery.png": battery, "rate_table.png": rate_table, "position.png": position}


def file_names(mount: str) -> tuple[str, ...]:
    """The file names :func:`figures` gives for a run on a mount of this kind (before the run).

    Parameters
    ----------
    mount : str
        The scenario's mount kind: "free", "tether", "gimbal" or "rate_table".

    Returns
    -------
    tuple of str
        PNG file names, e.g. ("attitude.png", "rates.png", ...).
    """
    return tuple(name for name in _PLOTS if (name != "rate_table.png" or mount == "rate_table")
                 and (name != "position.png" or mount in ("free", "tether")))


def figures(log: Log) -> dict[str, Figure]:
    """File name -> Figure of every plot that applies to the run's mount.

    Parameters
    ----------
    log : Log
        A simulator log; ``log.mount`` selects the plots.

    Returns
    -------
    dict of str to matplotlib.figure.Figure
        PNG file name -> its figure, in the order of :func:`file_names`.
    """
    return {name: _PLOTS[name](log) for name in file_names(log.mount)}
