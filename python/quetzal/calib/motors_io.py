"""Reading motor-bench CSV files and drawing the characterisation (``quetzal calibrate motors``).

The CSV format is in docs/calibration.md ("Motors and ESCs"): a header row, one row per
steady point (``motor, duty_pct, rpm`` and optional ``thrust_n``, ``torque_nm``, ``voltage_v``,
``current_a``) or per sample of a timed step log (with ``t``). Every problem is a
:class:`~quetzal.calib.motors.MotorDataError` with a one-line message naming the file and line.
"""

from __future__ import annotations

import csv
import io
import math
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from quetzal.calib.motor_fits import holds
from quetzal.calib.motors import (
    PAPER_KV_RPM_PER_V,
    RPM_TO_RAD_S,
    MotorDataError,
    MotorSeries,
    MotorsReport,
    Table2Derived,
    derive_table2,
)

GRAMS_TO_N = 9.80665e-3
# Alternative spellings of one quantity: giving two of them is a units mix-up.
_ALTERNATIVES = {"speed": ("rpm", "omega_rad_s"), "vrms": ("vrms_v", "vrms_mv"), "thrust": ("thrust_n", "thrust_g"),
                 "time": ("t", "t_s")}
_UNITLESS = {"thrust": ("thrust_n", "thrust_g"), "torque": ("torque_nm",), "speed": ("rpm", "omega_rad_s"),
             "omega": ("omega_rad_s",), "voltage": ("voltage_v",), "current": ("current_a",), "duty": ("duty_pct",),
             "pwm": ("duty_pct",), "vrms": ("vrms_v", "vrms_mv"), "time": ("t",)}


def read_bench(path: str | Path, kv_rpm_per_v: float = PAPER_KV_RPM_PER_V):
    """``(series per motor, Table 2 rows derived from a Vrms column)`` from a bench CSV file.

    Parameters
    ----------
    path : str or pathlib.Path
        A bench CSV file (columns motor, duty_pct, rpm or omega_rad_s or vrms_v/vrms_mv, optional time,
        thrust_n, torque_nm, voltage_v, current_a).
    kv_rpm_per_v : float, optional
        Kv, rpm/V, converting a Vrms column to speed.

    Returns
    -------
    tuple
        (list of MotorSeries, tuple of Table2Derived).

    Raises
    ------
    MotorDataError
        When the file cannot be read or its contents are not bench data.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8-sig")
    except (OSError, UnicodeDecodeError) as exc:
        raise MotorDataError(f"cannot read {str(path)!r}: {getattr(exc, 'strerror', None) or exc}") from None
    return parse_bench(text, path.name, kv_rpm_per_v)


# The largest magnitude a cell of each column may hold: far beyond any hobby powertrain, so that
# only a typo (1e308 rpm) is refused, by name, before it overflows the fits' squares.
LIMITS = {"motor": 1000.0, "duty_pct": 1e6, "rpm": 1e6, "omega_rad_s": 1e5, "vrms_v": 1e4, "vrms_mv": 1e7,
          "thrust_n": 1e5, "thrust_g": 1e7, "torque_nm": 1e4, "voltage_v": 1e4, "current_a": 1e5, "t": 1e10,
          "t_s": 1e10}


def _number(text: str, column: str, where: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise MotorDataError(f"{where}: {column} {text!r} is not a number") from None
    if not math.isfinite(value):
        raise MotorDataError(f"{where}: {column} is {text} (NaN and infinity are not data; leave an optional "
                             "cell empty instead)")
    limit = LIMITS.get(column, 1e9)
    if abs(value) > limit:
        raise MotorDataError(f"{where}: {column} {text} is not a physical value (|{column}| <= {limit:g})")
    return value


def _header(rows, name):
    for lineno, row in rows:
        cells = [c.strip().lower() for c in row]
        if not any(cells) or cells[0].startswith("#"):
            continue
        dup = sorted({c for c in cells if c and cells.count(c) > 1})
        if dup:
            raise MotorDataError(f"{name}: column {dup[0]!r} appears twice in the header")
        return lineno, cells
    raise MotorDataError(f"{name}: no header row (the file is empty)")


def parse_bench(text: str, name: str = "bench", kv_rpm_per_v: float = PAPER_KV_RPM_PER_V):
    """Like :func:`read_bench`, from the file's text; ``name`` labels the error messages.

    Parameters
    ----------
    text : str
        The CSV text.
    name : str, optional
        The file's name, for messages.
    kv_rpm_per_v : float, optional
        Kv, rpm/V, converting a Vrms column to speed.

    Returns
    -------
    tuple
        (list of MotorSeries, tuple of Table2Derived).

    Raises
    ------
    MotorDataError
        For a missing or unitless column, mixed units, a bad row or no data.
    """
    rows = ((i, r) for i, r in enumerate(csv.reader(io.StringIO(text)), start=1))
    _, header = _header(rows, name)
    missing = [c for c in ("motor", "duty_pct") if c not in header]
    if missing:
        raise MotorDataError(f"{name}: missing column{'s' * (len(missing) > 1)} {', '.join(missing)} "
                             f"(header: {', '.join(header)})")
    chosen = {}
    for kind, names in _ALTERNATIVES.items():
        given = [c for c in names if c in header]
        if len(given) > 1:
            raise MotorDataError(f"{name}: mixed units: both {given[0]} and {given[1]} given; keep one")
        chosen[kind] = given[0] if given else None
    if chosen["speed"] is None:
        chosen["speed"] = chosen["vrms"]  # Table 2-style: rpm = Kv * Vrms
    if chosen["speed"] is None:
        raise MotorDataError(f"{name}: missing column rpm (or omega_rad_s; or vrms_v / vrms_mv for Table 2-style "
                             "data)")
    for c in header:  # other columns are ignored, but a known quantity without its unit is a mix-up
        if c in _UNITLESS:
            raise MotorDataError(f"{name}: column {c!r} has no unit: name it {' or '.join(_UNITLESS[c])}")
    required = ["motor", "duty_pct", chosen["speed"]] + ([chosen["time"]] if chosen["time"] else [])
    used = {"motor", "duty_pct", "torque_nm", "voltage_v", "current_a", *(c for c in chosen.values() if c)}
    data = {c: [] for c in header if c in used}
    lines = []
    for lineno, row in rows:
        if not any(c.strip() for c in row) or row[0].strip().startswith("#"):
            continue
        where = f"{name} line {lineno}"
        if len(row) != len(header):
            raise MotorDataError(f"{where}: {len(row)} fields, the header has {len(header)}")
        for col, cell in zip(header, row):
            cell = cell.strip()
            if col not in used:
                continue
            if not cell:
                if col in required:
                    raise MotorDataError(f"{where}: {col} is empty")
                data[col].append(math.nan)
            else:
                data[col].append(_number(cell, col, where))
        lines.append(lineno)
    if not lines:
        raise MotorDataError(f"{name}: a header but no data rows")
    return _to_series({k: np.array(v) for k, v in data.items()}, np.array(lines), chosen, name, kv_rpm_per_v)


def _to_series(data, lines, chosen, name, kv):
    motor, duty = data["motor"], data["duty_pct"]
    bad = np.flatnonzero((motor != np.round(motor)) | (motor < 1))
    if bad.size:
        raise MotorDataError(f"{name} line {lines[bad[0]]}: motor {motor[bad[0]]:g} is not a whole number >= 1")
    bad = np.flatnonzero((duty < 0) | (duty > 100))
    if bad.size:
        hint = " (a pulse width in microseconds? give duty_pct = pulse / period x 100)" if duty[bad[0]] > 100 else ""
        raise MotorDataError(f"{name} line {lines[bad[0]]}: duty_pct {duty[bad[0]]:g} is outside 0..100{hint}")
    if duty.max() <= 1.0:
        raise MotorDataError(f"{name}: every duty_pct is <= 1: a fraction rather than percent? (mixed units; "
                             "give percent of the PWM period, e.g. 7.6)")
    speed = data[chosen["speed"]]
    bad = np.flatnonzero(speed < 0)
    if bad.size:
        raise MotorDataError(f"{name} line {lines[bad[0]]}: {chosen['speed']} {speed[bad[0]]:g} is negative "
                             "(give the speed's magnitude)")
    derived: tuple[Table2Derived, ...] = ()
    vrms_col = chosen["vrms"]
    if vrms_col:
        vrms = data[vrms_col] / (1000.0 if vrms_col == "vrms_mv" else 1.0)
        ok = np.isfinite(vrms)
        derived = derive_table2(zip(motor[ok], duty[ok], vrms[ok]), kv)
    rpm = {"rpm": lambda s: s, "omega_rad_s": lambda s: s / RPM_TO_RAD_S,
           "vrms_v": lambda s: kv * s, "vrms_mv": lambda s: kv * s / 1000.0}[chosen["speed"]](speed)
    nan = np.full(len(motor), np.nan)
    thrust = data.get("thrust_n", data["thrust_g"] * GRAMS_TO_N if "thrust_g" in data else nan)
    t = data[chosen["time"]] if chosen["time"] else None
    out = []
    for m in np.unique(motor).astype(int):
        sel = motor == m
        ts = None
        if t is not None:
            ts = t[sel]
            back = np.flatnonzero(np.diff(ts) <= 0)
            if back.size:
                i = back[0]
                raise MotorDataError(f"{name} line {lines[sel][i + 1]}: motor {m}: time is not increasing "
                                     f"(t {ts[i + 1]:g} after {ts[i]:g})")
        out.append(MotorSeries(int(m), duty[sel], rpm[sel], thrust[sel], data.get("torque_nm", nan)[sel],
                               data.get("voltage_v", nan)[sel], data.get("current_a", nan)[sel], ts))
    return out, derived


# ---------------------------------------------------------------------------------------------
# The figure


def figure(report: MotorsReport, series: list[MotorSeries] | None = None) -> Figure:
    """rpm against duty with the fits; thrust against ω² with kF; normalised step responses.

    The step panel needs the timed ``series`` the report came from, and appears only for them.

    Parameters
    ----------
    report : MotorsReport
        The bench analysis.
    series : list of MotorSeries or None, optional
        The timed series it came from, for the step panel.

    Returns
    -------
    matplotlib.figure.Figure
        One to three panels side by side.
    """
    has_thrust = any(np.isfinite(m.level_thrust_n).any() for m in report.motors if m.level_thrust_n)
    has_steps = bool(series) and any(m.steps for m in report.motors)
    panels = 1 + has_thrust + has_steps
    fig = Figure(figsize=(5.0 * panels, 4.2), layout="constrained")
    axes = fig.subplots(1, panels, squeeze=False)[0]
    colors = {m.motor: f"C{i % 10}" for i, m in enumerate(report.motors)}
    ax = axes[0]
    for m in report.motors:
        c = colors[m.motor]
        ax.plot(m.level_duty_pct, m.level_rpm, "o", ms=3.5, color=c, label=f"motor {m.motor}")
        spinning = [d for d, r in zip(m.level_duty_pct, m.level_rpm) if r > report.settings.spin_threshold_rpm]
        if m.rpm_fit and spinning:
            d = np.linspace(spinning[0], m.max_usable_duty_pct, 100)  # the range it was fitted on
            ax.plot(d, m.rpm_fit(d), "-", color=c, lw=1.0)
        if m.saturation_duty_pct is not None:
            ax.axvline(m.saturation_duty_pct, color=c, ls=":", lw=0.8)
        if m.hover_duty_pct is not None and m.hover_rpm is not None:
            ax.plot([m.hover_duty_pct], [m.hover_rpm], "x", color=c, ms=8)
    ax.set_xlabel("duty, % of the PWM period")
    ax.set_ylabel("rotor speed, rpm")
    ax.set_title("rpm vs duty (fit, : saturation, x hover)", fontsize="medium")
    ax.grid(alpha=0.3)
    ax.legend(fontsize="small")
    k = 1
    if has_thrust:
        ax = axes[k]
        k += 1
        for m in report.motors:
            w2 = (np.asarray(m.level_rpm) * RPM_TO_RAD_S) ** 2
            f = np.asarray(m.level_thrust_n)
            ax.plot(w2, f, "o", ms=3.5, color=colors[m.motor])
            if m.kf:
                ax.plot([0, w2.max()], [0, m.kf.k * w2.max()], "-", lw=1.0, color=colors[m.motor],
                        label=f"{m.motor}: kF = {m.kf.k:.3g} ± {m.kf.se:.1g}")
        ax.set_xlabel("ω², (rad/s)²")
        ax.set_ylabel("thrust, N")
        ax.set_title("thrust vs ω² (F = kF·ω²)", fontsize="medium")
        ax.grid(alpha=0.3)
        ax.legend(fontsize="small")
    if has_steps:
        _steps_panel(axes[k], report, series, colors)
    return fig


def _steps_panel(ax, report, series, colors):
    by_motor = {s.motor: s for s in series}
    t_max = 0.0
    for m in report.motors:
        s = by_motor.get(m.motor)
        if s is None or s.t_s is None:
            continue
        for step in m.steps:
            lo, hi = np.searchsorted(s.t_s, step.t_step_s), None
            for a, b in holds(s.duty_pct):
                if a > lo:
                    hi = b
                    break
            tt = s.t_s[lo:hi] - step.t_step_s
            y = (s.rpm[lo:hi] - step.rpm_from) / (step.rpm_to - step.rpm_from)
            ax.plot(tt, y, ".", ms=2, color=colors[m.motor], alpha=0.5)
            t_max = max(t_max, min(tt[-1], 8 * step.tau_s + step.delay_s))
    tt = np.linspace(0, max(t_max, 1e-3), 200)
    for m in report.motors:
        for tau, ls, name in ((m.tau_up_s, "-", "up"), (m.tau_down_s, "--", "down")):
            if tau is not None:
                ax.plot(tt, 1 - np.exp(-tt / tau), ls, color=colors[m.motor], lw=1.0,
                        label=f"{m.motor} {name}: tau = {tau * 1e3:.1f} ms")
    ax.set_xlim(0, max(t_max, 1e-3))
    ax.set_xlabel("time after the step, s")
    ax.set_ylabel("(rpm − from) / (to − from)")
    ax.set_title("step responses (1 − exp(−t/τ) without dead time)", fontsize="medium")
    ax.grid(alpha=0.3)
    ax.legend(fontsize="small")
