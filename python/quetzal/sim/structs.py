"""A checked :class:`~quetzal.sim.scenario.Scenario` into the C structs of sim/include/qzsim/qs_run.h.

Every struct starts from its C default (``qs_vehicle_default_params``,
``qs_mount_default_params``, ``qs_imu_default_params``,
``qz_vehicle_default_settings``) and the scenario's overrides are copied over
it by field name. The C checks (``qs_plant_init``, the firmware modules'
``*_check_settings``) then run here, so a value that is fine alone but not
together with the others fails before the run, as the same one-line
:class:`ScenarioError`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from quetzal.core import ffi, lib
from quetzal.sim import keys as K
from quetzal.sim.scenario import Scenario
from quetzal.sim.schema import ScenarioError

ERR_LEN = 256
MOUNT_KIND_C = {"free": "QS_MOUNT_FREE", "gimbal": "QS_MOUNT_GIMBAL", "tether": "QS_MOUNT_TETHER",
                "rate_table": "QS_MOUNT_RATE_TABLE"}
COMMAND_C = {"arm": "QS_CMD_ARM", "disarm": "QS_CMD_ARM", "throttle": "QS_CMD_THROTTLE", "force": "QS_CMD_FORCE",
             "torque": "QS_CMD_TORQUE", "motor_efficiency": "QS_CMD_MOTOR_EFFICIENCY",
             "sensor_fault": "QS_CMD_SENSOR_FAULT", "temperature": "QS_CMD_TEMPERATURE", "mode": "QS_CMD_MODE",
             "sticks": "QS_CMD_STICKS"}


@dataclass(frozen=True)
class Built:
    """``scenario`` is a ``QsScenario *`` ready for qs_run; ``commands`` keeps its command array alive."""

    scenario: Any
    commands: Any


def assign(struct, name: str, value) -> None:
    """Sets a field from a number, a tuple (array) or a tuple of tuples (matrix).

    Parameters
    ----------
    struct : cffi struct
        The C struct (or pointer to it) holding the field.
    name : str
        The field's C name.
    value : float, int or tuple
        A number; a tuple of numbers for an array field; a tuple of tuples for a matrix field
        (e.g. (3, 3)). Units are those of the field's name, SI.
    """
    if not isinstance(value, tuple):
        setattr(struct, name, value)
        return
    target = getattr(struct, name)
    for i, v in enumerate(value):
        if isinstance(v, tuple):
            for j, x in enumerate(v):
                target[i][j] = x
        else:
            target[i] = v


def c_error(err) -> str:
    """The text a C init function wrote into its error buffer, whitespace collapsed.

    Parameters
    ----------
    err : cffi char array
        The NUL-terminated error buffer.

    Returns
    -------
    str
        The message on one line, or "refused without a reason" when the buffer is empty.
    """
    return " ".join(ffi.string(err).decode("utf-8", "replace").split()) or "refused without a reason"


# The plant's messages start with the part they are about; name the file's section instead.
_SECTION_OF_PREFIX = {"vehicle": "airframe", "gimbal": "mount", "tether": "mount", "rate table": "mount",
                      "mount": "mount", "plant": "scenario.plant_step_s", "imu": "sensors"}


def c_error_key(message: str, default: str) -> tuple[str, str]:
    """(section, rest) from a C message such as 'vehicle: mass_kg must be > 0'.

    Parameters
    ----------
    message : str
        A C error message, "<prefix>: <problem>".
    default : str
        The section to name when the prefix is not a known one.

    Returns
    -------
    tuple of (str, str)
        The scenario section the prefix stands for and the rest of the message, or ``default``
        and the whole message.
    """
    prefix, sep, rest = message.partition(": ")
    if sep and prefix in _SECTION_OF_PREFIX:
        return _SECTION_OF_PREFIX[prefix], rest
    return default, message


def vehicle_params(sc: Scenario):
    """``QsVehicleParams *``: the GAUI 330X defaults with [airframe] over them; the ESC rate is the firmware's.

    Parameters
    ----------
    sc : Scenario
        The scenario: its [airframe] overrides, [firmware.esc] and firmware rate (Hz).

    Returns
    -------
    cffi pointer to QsVehicleParams
        The plant's vehicle parameters, SI units; ``esc_rate_hz`` is the frame rate of the firmware's ESC output, Hz.
    """
    v = ffi.new("QsVehicleParams *")
    lib.qs_vehicle_default_params(v)
    for name, value in sc.airframe.items():
        assign(v, name, value)
    # The simulated ESCs latch at the firmware's frame rate (PWM rate_hz, or OneShot125's).
    esc = ffi.new("QzEscSettings *", lib.qz_esc_default_settings())
    for name, value in sc.firmware.esc.items():
        assign(esc[0], name, value)
    v.esc_rate_hz = lib.qz_esc_frame_rate_hz(esc, sc.firmware.rate_hz) or esc.rate_hz
    return v


def mount_params(sc: Scenario):
    """``QsMountParams *``: the defaults of the scenario's mount kind with [mount] and its rate profile over them.

    Parameters
    ----------
    sc : Scenario
        The scenario: mount kind, its parameter overrides and the rate-table profile
        ((t_s, rate_rad_s) pairs, s and rad/s).

    Returns
    -------
    cffi pointer to QsMountParams
        The plant's mount parameters.
    """
    m = ffi.new("QsMountParams *")
    lib.qs_mount_default_params(m, getattr(lib, MOUNT_KIND_C[sc.mount.kind]))
    for name, value in sc.mount.params.items():
        assign(m, name, value)
    if sc.mount.profile:
        m.profile_len = len(sc.mount.profile)
        for i, (t, rate) in enumerate(sc.mount.profile):
            m.profile_t_s[i], m.profile_rate_rad_s[i] = t, rate
    return m


def imu_params(sc: Scenario, out) -> None:
    """Fills a ``QsImuParams *`` (or the ``imu`` of a QsScenario) with the defaults and [sensors].

    Parameters
    ----------
    sc : Scenario
        The scenario: [sensors] overrides and the firmware rate, which is the IMU's sample rate (Hz).
    out : cffi pointer to QsImuParams
        Filled in place.
    """
    lib.qs_imu_default_params(out)
    for name, value in sc.sensors.imu.items():
        assign(out, name, value)
    for sensor, overrides in (("gyro", sc.sensors.gyro), ("acc", sc.sensors.acc)):
        for name, value in overrides.items():
            assign(getattr(out, sensor), name, value)
    out.sample_rate_hz = sc.firmware.rate_hz


def firmware_settings(sc: Scenario):
    """``QzVehicleSettings`` (a struct value): the paper's vehicle with [firmware] over it, each module checked.

    Parameters
    ----------
    sc : Scenario
        The scenario: its [firmware] tables (vehicle, module sections, gyro, rate in Hz).

    Returns
    -------
    QzVehicleSettings
        The firmware's settings (cffi struct value), accepted by every module's check and by qz_vehicle_init.

    Raises
    ------
    ScenarioError
        Naming the [firmware] section whose settings the firmware refuses.
    """
    fw, s = sc.firmware, lib.qz_vehicle_default_settings()
    for name, value in fw.vehicle.items():
        assign(s, name, value)
    # The module tables of [firmware] are named as the QzVehicleSettings fields they set.
    for section in ("attitude", "esc", "acc", "ahrs", "control", "supervisor"):
        module = getattr(s, section)
        for name, value in getattr(fw, section).items():
            assign(module, name, value)
    s.imu_rate_hz = fw.rate_hz
    for name, value in fw.gyro.items():
        if name not in ("m", "b"):
            assign(s.gyro, name, value)
    if "m" in fw.gyro:
        gyro = ffi.new("QzGyroSettings *", s.gyro)
        if lib.qz_gyro_set_axis_calibration(gyro, fw.gyro["m"], fw.gyro["b"]) != lib.QZ_OK:
            raise ScenarioError(sc.source, "firmware.gyro.m", "the core refuses this calibration")
        s.gyro = gyro[0]
    checks = (("firmware.gyro", lib.qz_gyro_check_settings, "QzGyroSettings *", s.gyro),
              ("firmware.attitude", lib.qz_paper_attitude_check_settings, "QzPaperAttitudeSettings *", s.attitude),
              ("firmware.acc", lib.qz_gyro_check_settings, "QzGyroSettings *", s.acc),
              ("firmware.esc", lib.qz_esc_check_settings, "QzEscSettings *", s.esc),
              ("firmware.control", lib.qz_control_check_settings, "QzControlSettings *", s.control))
    supervisor = ffi.new("QzSupervisorSettings *", s.supervisor)
    if lib.qz_supervisor_init(ffi.new("QzSupervisor *"), supervisor) != lib.QZ_OK:
        raise ScenarioError(sc.source, "firmware.supervisor",
                            "the supervisor refuses these settings; see docs/safety.md")
    for where, check, ctype, value in checks:
        if check(ffi.new(ctype, value)) != lib.QZ_OK:
            raise ScenarioError(sc.source, where, f"the firmware refuses these settings ({check.__name__}); "
                                "see the ranges in docs/scenarios.md")
    ahrs = ffi.new("QzAhrs *")
    if lib.qz_ahrs_init(ahrs, ffi.new("QzAhrsSettings *", s.ahrs), 1.0 / fw.rate_hz) != lib.QZ_OK:
        raise ScenarioError(sc.source, "firmware.ahrs", "the estimator refuses these settings (qz_ahrs_init): "
                            "tau_acc_s must be at least 2 firmware periods; see docs/attitude.md")
    probe = ffi.new("QzVehicle *")
    if lib.qz_vehicle_init(probe, ffi.new("QzVehicleSettings *", s)) != lib.QZ_OK:
        raise ScenarioError(sc.source, "firmware", "the firmware refuses its settings (qz_vehicle_init): check "
                            "timer_clock_hz and timer_max_counts against the ESC rate")
    return s


def commands(sc: Scenario, vehicle) -> list[tuple]:
    """The script as (t_s, kind, index, value[3], duration_s) rows, with the restores that end timed faults.

    A timed motor_efficiency or sensor_fault is undone at t_s + duration_s by a
    command that goes before any file command at that same time.

    Parameters
    ----------
    sc : Scenario
        The scenario: its script (times in s) and duration (s).
    vehicle : cffi pointer to QsVehicleParams
        The plant's parameters; its motor efficiencies are what a timed motor_efficiency restores.

    Returns
    -------
    list of tuple
        (t_s, kind, index, value, duration_s) per command, sorted by time: t_s and duration_s in s,
        kind a QS_CMD_* constant, index an int, value three floats (in the command's unit).
    """
    efficiency = [vehicle.motor_efficiency[i] for i in range(4)]
    rows = []
    for order, c in enumerate(sc.script):
        kind, index, value = getattr(lib, COMMAND_C[c.cmd]), 0, list(c.value)
        undo = None
        if c.cmd in ("arm", "disarm"):
            value = [1.0 if c.cmd == "arm" else 0.0]
        elif c.cmd in ("force", "torque"):
            # No duration: the disturbance lasts to the end of the run.
            duration = c.duration_s if c.duration_s is not None else sc.duration_s - c.t_s + 1.0
            rows.append(((c.t_s, 1, order), kind, 0, value, duration))
            continue
        elif c.cmd == "motor_efficiency":
            index = c.motor - 1
            undo = [efficiency[index]]
            efficiency[index] = value[0]
        elif c.cmd == "mode":
            index = K.MODES[c.mode]
        elif c.cmd == "sensor_fault":
            index = 3 * K.SENSORS.index(c.sensor) + K.AXES.index(c.axis)
            value, undo = [float(K.FAULTS.index(c.fault))], [float(lib.QS_FAULT_NONE)]
        rows.append(((c.t_s, 1, order), kind, index, value, 0.0))
        if undo is not None and c.duration_s is not None:
            rows.append(((c.t_s + c.duration_s, 0, order), kind, index, undo, 0.0))
    rows.sort(key=lambda r: r[0])
    return [(key[0], kind, index, (value + [0.0, 0.0, 0.0])[:3], duration)
            for key, kind, index, value, duration in rows]


def build(sc: Scenario) -> Built:
    """A ``QsScenario *`` for qs_run: plant initialised, IMU and firmware set, script attached.

    Parameters
    ----------
    sc : Scenario
        A checked scenario.

    Returns
    -------
    Built
        The ``QsScenario *`` and the command array it points to (kept alive with it).

    Raises
    ------
    ScenarioError
        When the C plant, IMU or firmware refuses a value, naming its section.
    """
    err = ffi.new("char[]", ERR_LEN)
    run = ffi.new("QsScenario *")
    vehicle, mount = vehicle_params(sc), mount_params(sc)
    if lib.qs_plant_init(ffi.addressof(run, "plant"), vehicle, mount, sc.plant_step_s, err, ERR_LEN) != 0:
        raise ScenarioError(sc.source, *c_error_key(c_error(err), "airframe/mount"))
    imu_params(sc, ffi.addressof(run, "imu"))
    probe = ffi.new("QsImu *")
    if lib.qs_imu_init(probe, ffi.addressof(run, "imu"), sc.seed, err, ERR_LEN) != 0:
        raise ScenarioError(sc.source, *c_error_key(c_error(err), "sensors"))
    run.seed = sc.seed
    run.firmware = firmware_settings(sc)
    run.firmware_rate_hz = sc.firmware.rate_hz
    run.duration_s = sc.duration_s
    run.log_rate_hz = sc.log_rate_hz
    rows = commands(sc, vehicle)
    cmds = ffi.new("QsCommand[]", max(len(rows), 1))
    for i, (t, kind, index, value, duration) in enumerate(rows):
        cmds[i].t_s, cmds[i].kind, cmds[i].index, cmds[i].duration_s = t, kind, index, duration
        for j in range(3):
            cmds[i].value[j] = value[j]
    run.commands, run.n_commands = cmds, len(rows)
    return Built(run, cmds)
