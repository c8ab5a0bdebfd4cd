"""Calibration JSON in, the firmware's parameter file out (docs/calibration.md, "Into the firmware").

The gyro calibration is fitted in the sensor's raw unit (ADC counts for a simulator log), while the
firmware's ``qz_gyro`` applies ``omega = cal_matrix · (reading − cal_bias)`` to *readings*, with
``reading_j = c_j · counts_j − z_j`` (``c = adc_vref_v / adc_full_scale / sensitivity_v_per_unit``,
``z = zero_rate_v / sensitivity_v_per_unit``). Substituting ``counts = (reading + z) / c`` gives
``cal_matrix[i, j] = matrix[i, j] / c_j`` and ``cal_bias_j = c_j · bias_j − z_j``.

Pure functions on already-read JSON documents; file I/O and the command are in quetzal.cli.params.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["ParamsError", "Chain", "default_chain", "default_acc_chain", "chain_from_scenario_gyro", "gyro_in_readings",
           "acc_in_readings",
           "esc_from_motors", "ahrs_from_latency", "params_document", "firmware_sections", "FORMAT_VERSION"]

FORMAT_VERSION = 1
AXES = "xyz"
MOTORS = 4


class ParamsError(ValueError):
    """Input that cannot become firmware parameters; the message is one line."""


@dataclass(frozen=True)
class Chain:
    """The firmware's counts -> reading chain (QzGyroSettings' analog fields), per axis where (3,)."""

    adc_vref_v: float = 3.3
    adc_full_scale: int = 1023
    zero_rate_v: tuple = (1.35, 1.35, 1.35)
    sensitivity_v_per_unit: tuple = (0.002, 0.002, 0.002)
    reading_unit_rad_s: float = math.pi / 180.0

    def counts_to_reading(self) -> tuple[np.ndarray, np.ndarray]:
        """(c, z), both (3,): reading = c · counts − z, c in reading units per count, z in reading units.

        Returns
        -------
        c : numpy.ndarray, shape (3,)
            Per axis, ``adc_vref_v / adc_full_scale / sensitivity_v_per_unit``: reading units per ADC count.
        z : numpy.ndarray, shape (3,)
            Per axis, ``zero_rate_v / sensitivity_v_per_unit``: the zero-rate offset, reading units.
        """
        sens = np.asarray(self.sensitivity_v_per_unit, float)
        return self.adc_vref_v / self.adc_full_scale / sens, np.asarray(self.zero_rate_v, float) / sens


def default_chain() -> Chain:
    """The C core's qz_gyro_default_settings(), read from the compiled core (float32 values as written).

    Returns
    -------
    Chain
        ADC reference (V), full scale (counts), zero-rate voltages (3,) V, sensitivities (3,) V per
        reading unit and the reading unit in rad/s.
    """
    from quetzal.core import lib

    s = lib.qz_gyro_default_settings()
    return Chain(_f32(s.adc_vref_v), int(s.adc_full_scale), tuple(_f32(v) for v in s.zero_rate_v),
                 tuple(_f32(v) for v in s.sensitivity_v_per_unit), _f32(s.reading_unit_rad_s))


def default_acc_chain() -> Chain:
    """The C core's qz_acc_default_settings(): the same analog chain, readings in m/s^2.

    Returns
    -------
    Chain
        ADC reference (V), full scale (counts), zero-g voltages (3,) V, sensitivities (3,) V per
        reading unit and the reading unit's factor.
    """
    from quetzal.core import lib

    s = lib.qz_acc_default_settings()
    return Chain(_f32(s.adc_vref_v), int(s.adc_full_scale), tuple(_f32(v) for v in s.zero_rate_v),
                 tuple(_f32(v) for v in s.sensitivity_v_per_unit), _f32(s.reading_unit_rad_s))


def _f32(value: float) -> float:
    # The shortest text that rounds back to the same float32: 3.3f is written as 3.3, not 3.2999999523.
    return float(str(np.float32(value)))


def chain_from_scenario_gyro(gyro: dict, base: Chain) -> Chain:
    """``base`` with the analog keys a scenario's [firmware.gyro] overrides.

    Parameters
    ----------
    gyro : dict
        A scenario's [firmware.gyro] table (SI units: V, counts, rad/s).
    base : Chain
        The chain whose other keys are kept.

    Returns
    -------
    Chain
        The chain with the scenario's analog keys.
    """
    names = ("adc_vref_v", "adc_full_scale", "zero_rate_v", "sensitivity_v_per_unit", "reading_unit_rad_s")
    return Chain(**{n: (tuple(gyro[n]) if isinstance(gyro.get(n), (list, tuple)) else gyro.get(n, getattr(base, n)))
                    for n in names})


def _array(doc: dict, key: str, shape: tuple, what: str) -> np.ndarray:
    value = doc.get(key)
    try:
        arr = np.array([[np.nan if v is None else v for v in row] for row in value] if len(shape) == 2
                       else [np.nan if v is None else v for v in value], dtype=float)
    except (TypeError, ValueError):
        raise ParamsError(f"{what}: {key} must be a list of numbers of shape {shape}, got {value!r:.60}") from None
    if arr.shape != shape:
        raise ParamsError(f"{what}: {key} must have shape {shape}, got {arr.shape}")
    return arr


def _calibration(cal: dict, kind: str, sensor: str, unit: str, what: str) -> tuple[str, np.ndarray, np.ndarray]:
    """A calibration document's (raw_unit, matrix (3, 3), bias (3,)), its kind, version and unit checked."""
    if not isinstance(cal, dict) or cal.get("kind") != kind:
        raise ParamsError(f"{what}: not a{'n' if sensor[0] in 'aeiou' else ''} {sensor} calibration (kind must be "
                          f"'{kind}', from quetzal calibrate {kind.split('_')[0]})")
    if cal.get("format_version") != 1:
        raise ParamsError(f"{what}: format_version must be 1, got {cal.get('format_version')!r}")
    raw = cal.get("raw_unit")
    if raw not in ("counts", unit):
        raise ParamsError(f"{what}: raw_unit must be 'counts' or '{unit}', got {raw!r}")
    return raw, _array(cal, "matrix", (3, 3), what), _array(cal, "bias", (3,), what)


def _in_readings(raw: str, matrix: np.ndarray, bias: np.ndarray, chain: Chain, unit_si: float, unit: str,
                 si: str, what: str) -> tuple[np.ndarray, np.ndarray]:
    """matrix, bias per raw unit -> per firmware reading: counts = (reading + z) / c gives matrix / c and
    c bias - z; a calibration already in readings needs the firmware's reading unit to be the same."""
    if raw == "counts":
        c, z = chain.counts_to_reading()
        return matrix / c[None, :], c * bias - z
    if not math.isclose(chain.reading_unit_rad_s, unit_si, rel_tol=1e-6):
        raise ParamsError(f"{what}: readings in {unit} but the firmware's reading unit is "
                          f"{chain.reading_unit_rad_s:g} {si}")
    return matrix.copy(), bias.copy()


def gyro_in_readings(cal: dict, chain: Chain, what: str = "calibration") -> tuple[np.ndarray, np.ndarray, list]:
    """A gyro calibration document -> (cal_matrix (3, 3) rad/s per reading unit, cal_bias (3,) reading units, notes).

    A matrix row with null/NaN (an axis the fit could not calibrate) gets the nominal identity
    scale ``reading_unit_rad_s`` on its diagonal; a null bias becomes 0 reading units.

    Parameters
    ----------
    cal : dict
        A gyro calibration document (kind "gyro_calibration"): matrix and bias in counts or deg/s.
    chain : Chain
        The firmware's counts -> reading chain the calibration is converted through.
    what : str, optional
        The document's name, for messages.

    Returns
    -------
    tuple
        (cal_matrix, numpy.ndarray (3, 3), rad/s per reading unit; cal_bias, numpy.ndarray (3,),
        reading units; notes, list of str).

    Raises
    ------
    ParamsError
        When the document is not a gyro calibration or holds infinite values.
    """
    unit, matrix, bias = _calibration(cal, "gyro_calibration", "gyro", "deg/s", what)
    if np.any(np.isinf(matrix)) or np.any(np.isinf(bias)):
        raise ParamsError(f"{what}: the matrix or bias is infinite")
    # deg/s readings are the firmware's readings already, provided its reading unit is deg/s too.
    cal_matrix, cal_bias = _in_readings(unit, matrix, bias, chain, math.pi / 180.0, "deg/s", "rad/s", what)
    notes = []
    for i, axis in enumerate(AXES):
        if not np.all(np.isfinite(cal_matrix[i])):
            cal_matrix[i] = 0.0
            cal_matrix[i, i] = chain.reading_unit_rad_s
            notes.append(f"gyro {axis}: not calibrated (the {cal.get('model', '?')} fit left it null); "
                         f"it keeps the nominal scale {chain.reading_unit_rad_s:.6g} rad/s per reading unit")
        if not math.isfinite(cal_bias[i]):
            cal_bias[i] = 0.0
            notes.append(f"gyro {axis}: no bias in the calibration; 0 reading units kept")
    return cal_matrix, cal_bias, notes


def acc_in_readings(cal: dict, chain: Chain, what: str = "accelerometer") -> tuple[np.ndarray, np.ndarray]:
    """An accelerometer calibration document -> (cal_matrix (3, 3) m/s^2 per reading unit, cal_bias (3,) readings).

    The gyro's algebra: counts = (reading + z) / c, so cal_matrix = matrix / c and cal_bias = c bias - z.

    Parameters
    ----------
    cal : dict
        An accelerometer calibration document (kind "acc_calibration"): matrix and bias in counts or m/s^2.
    chain : Chain
        The firmware's counts -> reading chain for the accelerometer.
    what : str, optional
        The document's name, for messages.

    Returns
    -------
    tuple of numpy.ndarray
        (cal_matrix (3, 3), m/s^2 per reading unit; cal_bias (3,), reading units).

    Raises
    ------
    ParamsError
        When the document is not an accelerometer calibration or holds non-finite values.
    """
    unit, matrix, bias = _calibration(cal, "acc_calibration", "accelerometer", "m/s^2", what)
    if not (np.all(np.isfinite(matrix)) and np.all(np.isfinite(bias))):
        raise ParamsError(f"{what}: the matrix or bias is not finite")
    return _in_readings(unit, matrix, bias, chain, 1.0, "m/s^2", "m/s^2", what)


def esc_from_motors(doc: dict, what: str = "motors") -> tuple[list, list, list]:
    """A motor calibration document -> (min_duty_pct (4,), max_duty_pct (4,), notes).

    min is the start duty (the lowest that turns the motor), max the highest usable duty
    (where the rpm stops rising): the firmware's throttle 0..1 then spans the motor's real range.

    Parameters
    ----------
    doc : dict
        A motor calibration document (the JSON of ``quetzal calibrate motors``).
    what : str, optional
        The document's name, for messages.

    Returns
    -------
    tuple of (list of float, list of float, list of str)
        min_duty_pct and max_duty_pct of motors 1..4, % of the PWM period, and notes.

    Raises
    ------
    ParamsError
        When a motor is missing or lacks a start or usable-maximum duty.
    """
    motors = doc.get("motors") if isinstance(doc, dict) else None
    if not isinstance(motors, list):
        raise ParamsError(f"{what}: no 'motors' list (expected the JSON of quetzal calibrate motors)")
    by_number = {m.get("motor"): m for m in motors if isinstance(m, dict)}
    lows, highs = [], []
    for n in range(1, MOTORS + 1):
        m = by_number.get(n)
        if m is None:
            raise ParamsError(f"{what}: motor {n} is missing (the firmware drives {MOTORS})")
        low, high = m.get("start_duty_pct"), m.get("max_usable_duty_pct")
        for key, v in (("start_duty_pct", low), ("max_usable_duty_pct", high)):
            if not isinstance(v, (int, float)) or isinstance(v, bool) or not math.isfinite(v):
                raise ParamsError(f"{what}: motor {n} has no {key} ({v!r}); the bench data did not allow it")
        if not 0.0 < low < high <= 100.0:
            raise ParamsError(f"{what}: motor {n}: start duty {low:g} % must be below the usable maximum {high:g} %")
        lows.append(float(low))
        highs.append(float(high))
    return lows, highs, [f"esc: min/max duty from the start and usable-maximum duty of motors 1-{MOTORS}"]


def ahrs_from_latency(doc: dict, estimator_rate_hz: float, what: str = "latency") -> tuple[dict, list]:
    """A latency document (quetzal calibrate latency) -> ({'latency_s': s}, notes) for an estimator
    updating at estimator_rate_hz: the measured delay less half the estimator's period (its
    integration already takes each gyro sample for the period it ends), clipped to EST_LATENCY's
    range. The delay is the sensor's, in seconds, so it holds at any rate; the half period is the
    estimator's, which is why the setting is worked out here and not where the delay was measured.

    Parameters
    ----------
    doc : dict
        A latency calibration document (kind "latency_calibration", ``delay_s`` in s).
    estimator_rate_hz : float
        The estimator's update rate, Hz.
    what : str, optional
        The document's name, for messages.

    Returns
    -------
    tuple of (dict, list of str)
        {"latency_s": value in s} and notes.

    Raises
    ------
    ParamsError
        For another document, a bad delay or a non-positive rate.
    """
    from quetzal.calib.latency import LATENCY_MAX_S, latency_setting

    if not isinstance(doc, dict) or doc.get("kind") != "latency_calibration":
        raise ParamsError(f"{what}: not a latency calibration (kind must be 'latency_calibration', "
                          "from quetzal calibrate latency)")
    if doc.get("format_version") != 1:
        raise ParamsError(f"{what}: format_version must be 1, got {doc.get('format_version')!r}")
    delay = doc.get("delay_s")
    if not isinstance(delay, (int, float)) or isinstance(delay, bool) or not math.isfinite(delay) \
            or abs(delay) > 2 * LATENCY_MAX_S:
        raise ParamsError(f"{what}: delay_s must be a number within +-{2 * LATENCY_MAX_S:g} s, got {delay!r:.40}")
    if not (math.isfinite(estimator_rate_hz) and estimator_rate_hz > 0):
        raise ParamsError(f"the estimator rate must be a positive number of Hz, got {estimator_rate_hz!r}")
    value = latency_setting(float(delay), estimator_rate_hz)
    return {"latency_s": _g(value)}, [f"ahrs: latency_s {1e3 * value:.3f} ms: the gyro's measured delay "
                                      f"{1e3 * delay:.3f} ms less half the estimator's period at "
                                      f"{estimator_rate_hz:g} Hz"]


def params_document(cal: dict, chain: Chain, motors: dict | None = None, sources: dict | None = None,
                    acc: dict | None = None, acc_chain: Chain | None = None, latency: dict | None = None,
                    estimator_rate_hz: float | None = None) -> dict:
    """The parameter file (format_version 1) as a JSON-ready dict; estimator_rate_hz is needed with
    a latency document (the setting is the delay less half the estimator's period).

    Parameters
    ----------
    cal : dict
        A gyro calibration document.
    chain : Chain
        The gyro's counts -> reading chain.
    motors : dict or None, optional
        A motor calibration document, for the ESC duty range.
    sources : dict or None, optional
        Where each document came from ("gyro", "motors", "acc", "latency" -> name).
    acc : dict or None, optional
        An accelerometer calibration document.
    acc_chain : Chain or None, optional
        The accelerometer's chain; the core's default when None.
    latency : dict or None, optional
        A latency calibration document.
    estimator_rate_hz : float or None, optional
        The estimator's rate, Hz; required with ``latency``.

    Returns
    -------
    dict
        The document (kind "firmware_params"): firmware sections, calibrated axes, sources, notes and units.

    Raises
    ------
    ParamsError
        When a document is invalid, or ``latency`` comes without ``estimator_rate_hz``.
    """
    cal_matrix, cal_bias, notes = gyro_in_readings(cal, chain, (sources or {}).get("gyro", "calibration"))
    gyro = {"cal_matrix": [[_g(v) for v in row] for row in cal_matrix], "cal_bias": [_g(v) for v in cal_bias]}
    if cal.get("raw_unit") == "counts":
        # cal_bias depends on the chain it was converted with, so the chain travels with it.
        gyro.update(adc_vref_v=chain.adc_vref_v, adc_full_scale=chain.adc_full_scale,
                    zero_rate_v=list(chain.zero_rate_v), sensitivity_v_per_unit=list(chain.sensitivity_v_per_unit))
    gyro["reading_unit_rad_s"] = chain.reading_unit_rad_s
    firmware = {"gyro": gyro}
    if motors is not None:
        low, high, esc_notes = esc_from_motors(motors, (sources or {}).get("motors", "motors"))
        firmware["esc"] = {"min_duty_pct": low, "max_duty_pct": high}
        notes += esc_notes
    if acc is not None:
        ac = acc_chain or default_acc_chain()
        a_matrix, a_bias = acc_in_readings(acc, ac, (sources or {}).get("acc", "accelerometer"))
        firmware["acc"] = {"cal_matrix": [[_g(v) for v in row] for row in a_matrix],
                           "cal_bias": [_g(v) for v in a_bias]}
        if acc.get("raw_unit") == "counts":
            firmware["acc"].update(adc_vref_v=ac.adc_vref_v, adc_full_scale=ac.adc_full_scale,
                                   zero_rate_v=list(ac.zero_rate_v),
                                   sensitivity_v_per_unit=list(ac.sensitivity_v_per_unit))
        notes.append(f"acc: the {acc.get('model', '?')} fit, cal_matrix in m/s^2 per reading unit")
    if latency is not None:
        if estimator_rate_hz is None:
            raise ParamsError("a latency calibration needs the estimator's rate (estimator_rate_hz)")
        firmware["ahrs"], ahrs_notes = ahrs_from_latency(latency, estimator_rate_hz,
                                                         (sources or {}).get("latency", "latency"))
        notes += ahrs_notes
    calibrated = "".join(a for i, a in enumerate(AXES) if not any(n.startswith(f"gyro {a}: not") for n in notes))
    return {"format_version": FORMAT_VERSION, "kind": "firmware_params", "firmware": firmware,
            "calibrated_axes": calibrated, "gyro_model": cal.get("model"), "gyro_raw_unit": cal.get("raw_unit"),
            "sources": sources or {}, "notes": notes,
            "units": {"cal_matrix": "rad/s per reading unit", "cal_bias": "reading units",
                      "reading_unit_rad_s": "rad/s", "zero_rate_v": "V", "sensitivity_v_per_unit": "V per reading unit",
                      "adc_vref_v": "V", "adc_full_scale": "counts", "min_duty_pct": "% of the PWM period",
                      "max_duty_pct": "% of the PWM period", "latency_s": "s"}}


def _g(value: float) -> float:
    return float(f"{float(value):.10g}")


def firmware_sections(doc: dict, what: str = "params") -> dict:
    """The {'gyro': {...}, 'esc': {...}, 'acc': {...}, 'ahrs': {...}} overrides of a parameter file, checked
    for shape only.

    Parameters
    ----------
    doc : dict
        A parameter document, as :func:`params_document` writes it.
    what : str, optional
        Its name, for messages.

    Returns
    -------
    dict of str to dict
        Section ("gyro", "esc", "acc", "ahrs") -> its keys, in firmware units.

    Raises
    ------
    ParamsError
        For another kind or format version, or a 'firmware' that does not hold those tables.
    """
    if not isinstance(doc, dict) or doc.get("kind") != "firmware_params":
        raise ParamsError(f"{what}: not a firmware parameter file "
                          "(kind must be 'firmware_params', from quetzal params)")
    if doc.get("format_version") != FORMAT_VERSION:
        raise ParamsError(f"{what}: format_version must be {FORMAT_VERSION}, got {doc.get('format_version')!r}")
    fw = doc.get("firmware")
    if not isinstance(fw, dict) or not fw or any(k not in ("gyro", "esc", "acc", "ahrs") or not isinstance(v, dict)
                                                 for k, v in fw.items()):
        raise ParamsError(f"{what}: 'firmware' must hold the tables 'gyro', 'esc', 'acc' and/or 'ahrs'")
    return fw
