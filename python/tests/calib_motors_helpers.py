"""Synthetic bench data shared by the motor characterisation tests (test_calib_motors*.py): the
simulator's powertrain written out, Table 2 made a bench sweep, and first-order step logs."""

import math

import numpy as np

from quetzal.calib import motors

# The simulator's powertrain (docs/simulator.md): the same constants, written out here.
KF, KM, KV, R_WIND, I0 = 5.8e-6, 7.7e-8, 1050.0, 0.35, 0.5
KT = 60.0 / (2.0 * math.pi * KV)
TABLE2_MIN = {1: (5.4, 787.5), 2: (5.4, 792.75), 3: (5.5, 808.5), 4: (6.0, 835.8)}  # duty %, rpm
TABLE2_MAX = {1: 942.9, 2: 943.95, 3: 949.2, 4: 945.0}                                # at 7.6 %
RPM = 60.0 / (2.0 * math.pi)
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def omega_ss(duty, start, full=7.6, vbat=11.1):
    """Steady rotor speed, rad/s: ESC deadband and saturation, winding equation, load kM w^2."""
    throttle = np.clip((np.asarray(duty) - start) / (full - start), 0.0, 1.0)
    v = np.clip(throttle * vbat - R_WIND * I0, 0.0, None)
    return 2.0 * v / (KT + np.sqrt(KT * KT + 4.0 * (R_WIND * KM / KT) * v))


def series(motor, duty, rpm, thrust=None, torque=None, t=None):
    nan = np.full(len(duty), np.nan)
    pick = lambda x: nan if x is None else np.asarray(x, float)  # noqa: E731
    return motors.MotorSeries(motor, np.asarray(duty, float), np.asarray(rpm, float), pick(thrust), pick(torque),
                              nan, nan, t)


def table2_like(esc_full=7.6, rng=None):
    """Table 2's rows made a bench sweep: still below each motor's minimum, linear to 7.6 %, flat beyond."""
    out = []
    d = np.round(np.arange(5.0, 10.001, 0.2), 3)
    for m, (d_min, r_min) in TABLE2_MIN.items():
        rpm = np.where(d < d_min - 1e-9, 0.0, r_min + (TABLE2_MAX[m] - r_min) * (np.minimum(d, esc_full) - d_min)
                       / (7.6 - d_min))
        if rng is not None:
            rpm = np.where(rpm > 0, rpm + rng.normal(0.0, 1.0, d.size), 0.0)
        out.append(series(m, d, rpm))
    return out


def write_csv(path, header, rows):
    path.write_text(",".join(header) + "\n" + "\n".join(",".join(str(c) for c in r) for r in rows) + "\n")
    return path


def step_log(rng, dt, tau_up=0.03, tau_down=0.06, hold=0.5, noise_rpm=5.0):
    """First-order rpm response to duty holds; each command lands 0.3 dt after a sample."""
    duties = [5.0, 5.6, 6.2, 6.8, 7.4, 6.6, 5.8, 5.0]
    speed = {d: omega_ss(d, 5.2) * RPM for d in duties}
    t = np.arange(0.0, hold * len(duties), dt)
    k = np.minimum((t // hold).astype(int), len(duties) - 1)
    duty_cmd = np.array(duties)[k]
    rpm = np.zeros_like(t)
    for i in range(1, len(duties)):
        t0 = i * hold + 0.3 * dt
        r0, r1 = speed[duties[i - 1]], speed[duties[i]]
        tau = tau_up if r1 > r0 else tau_down
        after = t >= t0
        rpm += np.where(after, (r1 - r0) * (1 - np.exp(-(t - t0) / tau)), 0.0)
    # The log records the duty at each sample: a command after a sample shows from the next one.
    logged = np.array(duties)[np.minimum(((t - 0.3 * dt) // hold).astype(int).clip(0), len(duties) - 1)]
    rpm = np.clip(rpm + speed[duties[0]] + rng.normal(0.0, noise_rpm, t.size) * (rpm > 0), 0.0, None)  # a tachometer
    return series(1, logged, rpm, t=t), duty_cmd
