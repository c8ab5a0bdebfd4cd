"""The noise terms for people and tools: datasheet units, Kalibr's imu.yaml and the log-log plot."""

from __future__ import annotations

import math

from quetzal.calib.noise_allan import NoiseInputError
from quetzal.calib.noise_terms import AxisNoise, SlopeFit

# Datasheet units: (label, factor from SI) per sensor and term.
_DEG = 180.0 / math.pi
_UNITS = {
    "gyro": {"white": ("angle random walk", "rad/s/sqrt(Hz)", "deg/sqrt(h)", _DEG * 60.0),
             "bias": ("bias instability", "rad/s", "deg/h", _DEG * 3600.0),
             "random_walk": ("rate random walk", "rad/s^2/sqrt(Hz)", "deg/h/sqrt(h)", _DEG * 3600.0 * 60.0)},
    "acc": {"white": ("velocity random walk", "m/s^2/sqrt(Hz)", "m/s/sqrt(h)", 60.0),
            "bias": ("bias instability", "m/s^2", "mg", 1000.0 / 9.80665),
            "random_walk": ("acceleration random walk", "m/s^3/sqrt(Hz)", "m/s/h/sqrt(h)", 3600.0 * 60.0)},
}


def in_units(axis: AxisNoise) -> dict:
    """The three terms with their units spelled out in the keys, for reports and JSON.

    Parameters
    ----------
    axis : AxisNoise
        One axis' noise terms, SI units.

    Returns
    -------
    dict
        "white_noise", "bias_instability" and "random_walk", each with values in SI and in the
        datasheet unit (keys name the units), intervals and tau ranges (s).
    """
    u = _UNITS[axis.sensor]

    def line(term: str, fit: SlopeFit) -> dict:
        name, si, alt, factor = u[term]
        return {"term": name, "kind": fit.kind, f"value_{si}": fit.value, f"value_{alt}": fit.value * factor,
                f"interval_{si}": [fit.low, fit.high], "tau_range_s": [fit.tau_min, fit.tau_max],
                "points": fit.points, "read_at_tau_s": fit.tau_ref}

    name, si, alt, factor = u["bias"]
    b = axis.bias
    bias = {"term": name, "kind": "upper bound" if b.at_edge else "minimum", f"curve_minimum_{si}": b.minimum,
            f"curve_minimum_{alt}": b.minimum * factor, f"interval_{si}": [b.low, b.high],
            f"over_0.664_{si}": b.value, f"over_0.664_{alt}": b.value * factor, "at_tau_s": b.tau}
    return {"white_noise": line("white", axis.white), "bias_instability": bias,
            "random_walk": line("random_walk", axis.random_walk)}


def unit_labels(sensor: str) -> dict:
    """{term: (name, SI unit, datasheet unit, factor SI -> datasheet)} for ``"gyro"`` or ``"acc"``.

    Parameters
    ----------
    sensor : {"gyro", "acc"}
        The sensor.

    Returns
    -------
    dict of str to tuple
        "white", "bias" and "random_walk" -> (term name, SI unit, datasheet unit, factor SI -> datasheet).
    """
    return dict(_UNITS[sensor])


def kalibr_yaml(axes, sample_rate_hz: float, rostopic: str = "/imu0", source: str = "") -> str:
    """Kalibr's IMU noise file (imu.yaml) from three gyro and three accelerometer :class:`AxisNoise`.

    Kalibr takes one value per sensor for all axes: each is the largest of the three axes, so
    no axis is noisier than the file says. Units as in Kalibr's wiki (IMU Noise Model):
    noise densities rad/s/sqrt(Hz) and m/s^2/sqrt(Hz), random walks rad/s^2/sqrt(Hz) and
    m/s^3/sqrt(Hz), continuous time; ``update_rate`` in Hz.

    Parameters
    ----------
    axes : sequence of AxisNoise
        Three gyro and three accelerometer axes.
    sample_rate_hz : float
        The IMU's rate, Hz (``update_rate``).
    rostopic : str, optional
        The IMU's ROS topic.
    source : str, optional
        The log's name, written in the header comment.

    Returns
    -------
    str
        The YAML text.

    Raises
    ------
    NoiseInputError
        Without all six axes.
    """
    by = {s: [a for a in axes if a.sensor == s] for s in ("gyro", "acc")}
    if len(by["gyro"]) != 3 or len(by["acc"]) != 3:
        raise NoiseInputError("a Kalibr imu.yaml needs all three gyro and all three accelerometer axes")
    lines = ["# IMU noise model for Kalibr, from the overlapping Allan deviation (quetzal noise"
             + (f" {source}" if source else "") + ")",
             "# each value is the largest of the three axes; per axis: " + ", ".join(
                 f"{a.name} {a.white.value:.3g}/{a.random_walk.value:.3g}" for a in (*by["gyro"], *by["acc"]))]

    def entry(key: str, fits: list, unit: str, what: str) -> str:
        worst = max(fits, key=lambda f: f.value)
        note = "; an upper bound: the log is too short to show it" if worst.kind != "fit" else ""
        return f"{key}: {worst.value:.6e}  # {unit}, {what}{note}"

    lines += ["", "# Accelerometers",
              entry("accelerometer_noise_density", [a.white for a in by["acc"]], "m/s^2/sqrt(Hz)",
                    "white noise (continuous time)"),
              entry("accelerometer_random_walk", [a.random_walk for a in by["acc"]], "m/s^3/sqrt(Hz)",
                    "bias random walk"),
              "", "# Gyroscopes",
              entry("gyroscope_noise_density", [a.white for a in by["gyro"]], "rad/s/sqrt(Hz)",
                    "white noise (continuous time)"),
              entry("gyroscope_random_walk", [a.random_walk for a in by["gyro"]], "rad/s^2/sqrt(Hz)",
                    "bias random walk"),
              "", f"rostopic: {rostopic}  # placeholder: the IMU's ROS topic",
              f"update_rate: {sample_rate_hz:.6g}  # Hz, for discretising the values above", ""]
    return "\n".join(lines)


def figure(axes, title: str = ""):
    """Log-log Allan deviation of each axis with its confidence band and fitted lines; a Figure.

    One panel per sensor present (gyro in rad/s, accelerometer in m/s^2). Fitted lines are solid
    over the tau range they were fitted on and dotted beyond; bounds are not drawn.

    Parameters
    ----------
    axes : sequence of AxisNoise
        The analysed axes (gyro in rad/s, accelerometer in m/s^2).
    title : str, optional
        The figure's title.

    Returns
    -------
    matplotlib.figure.Figure
        One log-log panel per sensor.
    """
    from matplotlib.figure import Figure

    sensors = [s for s in ("gyro", "acc") if any(a.sensor == s for a in axes)]
    fig = Figure(figsize=(6.5 * len(sensors), 4.8), layout="constrained")
    for panel, sensor in enumerate(sensors):
        ax = fig.add_subplot(1, len(sensors), panel + 1)
        for k, axis in enumerate(a for a in axes if a.sensor == sensor):
            al, color = axis.allan, f"C{k}"
            ax.fill_between(al.tau, al.low, al.high, color=color, alpha=0.2, lw=0)
            ax.loglog(al.tau, al.adev, "o-", color=color, ms=3, lw=1.2, label=axis.name)
            for fit in (axis.white, axis.random_walk):
                if fit.kind == "fit":
                    line = fit.value * (al.tau / fit.tau_ref) ** fit.slope
                    ax.loglog(al.tau, line, ":", color=color, lw=0.8)
                    on = (al.tau >= fit.tau_min) & (al.tau <= fit.tau_max)
                    ax.loglog(al.tau[on], line[on], "-", color=color, lw=2.5, alpha=0.5)
            ax.plot([axis.bias.tau], [axis.bias.minimum], "v", color=color, ms=8)
        unit = "rad/s" if sensor == "gyro" else "m/s$^2$"
        ax.set_xlabel(r"cluster time $\tau$, s")
        ax.set_ylabel(rf"Allan deviation $\sigma(\tau)$, {unit}")
        ax.set_title(f"{'gyroscope' if sensor == 'gyro' else 'accelerometer'}: band "
                     f"{axes[0].allan.confidence:.0%} confidence, lines -1/2 and +1/2, "
                     r"$\blacktriangledown$ minimum", fontsize="medium")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize="small")
    if title:
        fig.suptitle(title)
    return fig
