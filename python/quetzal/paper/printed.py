"""The seed paper's printed numbers, recomputed: the calibration constants (1.13)-(1.15), Table 2
and the hover rotor speed (errata 3 and 4 of docs/conventions.md).

Every figure that has a function in the C core is computed there (rotor speeds, hover thrust),
so the reproduction exercises the code that flies.

Status words (see docs/paper-reproduction.md):
  reproduces - the recomputed value, rounded to the printed digits, is the printed value;
  rounding   - it is not, but the difference changes the result by at most
               ROUNDING_TOL (relative; for calibration constants, of the corrected
               rate at the calibration's 50 deg/s full scale);
  erratum    - a larger difference: the printed value does not follow from its inputs.
"""

from __future__ import annotations

from dataclasses import dataclass

from quetzal.core import lib

# (1.10)-(1.12): reading = m * rate + b, deg/s, per axis x, y, z.
PAPER_FIT_M = (0.64, 0.63, 0.627)
PAPER_FIT_B = (0.273, -0.090, 9.045)
# (1.13)-(1.15) as printed: gain * (reading - offset). (1.14) prints "+ 0.0909", i.e. offset -0.0909.
PRINTED_GAIN = ("1.5625", "1.5625", "1.6129")
PRINTED_OFFSET = ("0.273", "-0.0909", "9.0454")
CAL_FULL_SCALE_DEG_S = 50.0  # the rotating table was stepped 0..50 deg/s
ROUNDING_TOL = 1e-3
PAPER_KV_RPM_PER_V = 1050.0
PAPER_MASS_KG = 0.4
AXES = ("x", "y", "z")

# Table 2 exactly as printed: (group, motor, PWM %, Vrms mV, rpm, deg/s).
TABLE2_PRINTED = (
    ("min", 1, "5.40", "750", "787.5", "4725"),
    ("min", 2, "5.40", "755", "792.8", "4757"),
    ("min", 3, "5.50", "770", "808.5", "4851"),
    ("min", 4, "6.00", "796", "835.8", "5015"),
    ("max", 1, "7.60", "898", "942.9", "5657"),
    ("max", 2, "7.60", "899", "944", "5664"),
    ("max", 3, "7.60", "904", "949.2", "5695"),
    ("max", 4, "7.60", "900", "945", "5670"),
)


@dataclass(frozen=True)
class Comparison:
    """One recomputed number next to the paper's; ``rel_difference`` is |difference| / scale."""

    recomputed: float
    printed: float
    printed_text: str
    difference: float
    rel_difference: float
    status: str


def compare(recomputed: float, printed_text: str, scale: float) -> Comparison:
    """Classifies ``recomputed`` against the printed value (module docstring).

    ``scale`` is what the difference is relative to. Half a unit of the last
    printed digit counts as agreement, with 1e-6 relative slack because the C
    core computes in single precision.
    """
    printed = float(printed_text)
    decimals = len(printed_text.split(".")[1]) if "." in printed_text else 0
    diff = recomputed - printed
    rel = abs(diff) / abs(scale)
    if abs(diff) <= 0.5 * 10.0**-decimals + 1e-6 * abs(printed):
        status = "reproduces"
    elif rel <= ROUNDING_TOL:
        status = "rounding"
    else:
        status = "erratum"
    return Comparison(recomputed, printed, printed_text, diff, rel, status)


@dataclass(frozen=True)
class CalibrationRow:
    axis: str
    m: float                 # fitted sensitivity, reading per deg/s
    b: float                 # fitted bias, deg/s of reading
    gain: Comparison         # 1/m vs the printed gain
    offset: Comparison       # b vs the printed offset
    printed_gain_implies_m: float  # 1 / printed gain


def calibration_table() -> tuple[CalibrationRow, ...]:
    """(1.13)-(1.15) recomputed from (1.10)-(1.12) (erratum 3)."""
    rows = []
    for axis, m, b, g_txt, b_txt in zip(AXES, PAPER_FIT_M, PAPER_FIT_B, PRINTED_GAIN, PRINTED_OFFSET):
        gain = compare(1.0 / m, g_txt, scale=1.0 / m)
        # An offset error shifts the corrected rate by d/m; relative to the full-scale rate that
        # is d / (m * 50). Dividing by b itself would be meaningless for a bias near zero.
        offset = compare(b, b_txt, scale=m * CAL_FULL_SCALE_DEG_S)
        rows.append(CalibrationRow(axis, m, b, gain, offset, 1.0 / float(g_txt)))
    return tuple(rows)


@dataclass(frozen=True)
class Table2Row:
    group: str
    motor: int
    pwm_pct: float
    vrms_v: float
    rpm: Comparison          # Kv * Vrms
    deg_s: Comparison        # 6 * rpm
    rad_s: float


def table2(kv_rpm_per_v: float = PAPER_KV_RPM_PER_V) -> tuple[Table2Row, ...]:
    """Table 2's rpm and deg/s columns recomputed from its Vrms column (erratum 4: omega = Kv * V)."""
    rows = []
    for group, motor, pwm, mv, rpm_txt, degs_txt in TABLE2_PRINTED:
        volts = float(mv) / 1000.0
        rpm = float(lib.qz_kv_speed_rpm(kv_rpm_per_v, volts))
        rows.append(Table2Row(group, motor, float(pwm), volts,
                              compare(rpm, rpm_txt, scale=rpm),
                              compare(6.0 * rpm, degs_txt, scale=6.0 * rpm),
                              float(lib.qz_rpm_to_rad_s(rpm))))
    return tuple(rows)


@dataclass(frozen=True)
class HoverCheck:
    mass_kg: float
    thrust_per_rotor_n: float      # m g / 4, (1.17)
    kf_n_s2: float                 # the airframe's estimated kF
    hover_rad_s: float             # sqrt(F / kF), (1.16)
    hover_rpm: float
    table2_rpm_min: float
    table2_rpm_max: float
    hover_over_table2_max: float   # how far above Table 2's fastest entry hover is
    battery_v: float               # nominal pack voltage
    no_load_rpm: float             # Kv * battery voltage


def hover_check(mass_kg: float = PAPER_MASS_KG) -> HoverCheck:
    """Hover rotor speed of the GAUI 330X next to Table 2's rpm (erratum 4)."""
    frame = lib.qz_airframe_gaui330x()
    thrust = float(lib.qz_hover_thrust_per_rotor(mass_kg))
    omega = float(lib.qz_rotor_speed_for_thrust(frame.kf_n_s2, thrust))
    rpm = float(lib.qz_rad_s_to_rpm(omega))
    t2 = [r.rpm.recomputed for r in table2()]
    battery_v = float(frame.battery_cells * frame.cell_nominal_v)
    return HoverCheck(mass_kg, thrust, float(frame.kf_n_s2), omega, rpm, min(t2), max(t2),
                      rpm / max(t2), battery_v, float(lib.qz_kv_speed_rpm(frame.kv_rpm_per_v, battery_v)))
