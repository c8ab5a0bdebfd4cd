"""The key tables of a scenario file, section by section (docs/scenarios.md lists them with units).

Each table maps a key to its :class:`~quetzal.sim.schema.Key`. Names are the C
field names; the tests check every table against the cffi struct it fills, so
a header change that adds or renames a field shows up here.
"""

from __future__ import annotations

import dataclasses
import re

from quetzal.sim.schema import Key, choice, fraction, integer, nonneg, positive, real, refused, table

MOUNT_KINDS = ("free", "gimbal", "tether", "rate_table")
COMMANDS = ("arm", "disarm", "throttle", "force", "torque", "motor_efficiency", "sensor_fault", "temperature",
            "mode", "sticks")
MODES = {"open_loop": 0, "stabilized": 3, "rate": 4}  # QzFlightMode
FAULTS = ("none", "stuck", "rail_high", "rail_low", "nan")  # in QsFault order
SENSORS = ("gyro", "acc")
AXES = ("x", "y", "z")

# The bounds that keep a run's step count finite (docs/scenarios.md, "Limits"): a plant step below
# 10 us buys no accuracy (the stiffest springs of the model, the ground and the stops, ring at
# 300 rad/s at most) but would make a 1 ms tick a hundred thousand RK4 steps, and one below that
# made a run spin for hours; a loop under 1 Hz is no flight controller. The log rate only sets the
# decimation, but a vanishing one would overflow it.
MIN_PLANT_STEP_S = 1e-5
MAX_PLANT_STEP_S = 1e-3
MIN_FIRMWARE_RATE_HZ = 1.0
MAX_FIRMWARE_RATE_HZ = 10000.0  # IMU_RATE's top; [firmware] rate_hz takes its range from the parameter table below
MIN_LOG_RATE_HZ = 1e-3
MAX_DURATION_S = 1e6

# [scenario]: name and description are free text, read in scenario.py (the name must be a plain
# file-name token: it names the default output folder).
SCENARIO = table(
    positive("duration_s", high=MAX_DURATION_S),
    integer("seed", 0, 2**64 - 1),
    Key("log_rate_hz", (), MIN_LOG_RATE_HZ, MAX_FIRMWARE_RATE_HZ),
    Key("plant_step_s", (), MIN_PLANT_STEP_S, MAX_PLANT_STEP_S),
)

# QsVehicleParams: [airframe]
AIRFRAME = table(
    positive("mass_kg"),
    positive("inertia_kgm2", (3,)),
    choice("frame", plus=0, x=1),
    positive("arm_length_m"),
    nonneg("drag_linear_n_per_mps"),
    nonneg("drag_angular_nm_per_rads"),
    nonneg("gravity_mps2", high=100.0),
    nonneg("gear_height_m"),
    positive("kf_n_s2"),
    nonneg("km_nm_s2"),
    positive("kv_rpm_per_v"),
    positive("winding_resistance_ohm"),
    nonneg("no_load_current_a"),
    positive("tau_up_s"),
    positive("tau_down_s"),
    fraction("motor_efficiency", (4,)),
    refused("esc_rate_hz", "set [firmware.esc] rate_hz instead: the ESCs are driven at the firmware's PWM rate"),
    nonneg("esc_start_duty_pct", (4,), high=100.0),
    positive("esc_full_duty_pct", (4,), high=100.0),
    integer("cells", 1, 14),
    positive("cell_full_v", high=10.0),
    positive("cell_empty_v", high=10.0),
    positive("capacity_ah"),
    nonneg("internal_resistance_ohm"),
    fraction("initial_soc"),
)

# QsMountParams: [mount], each key valid for the mount kinds listed.
MOUNT = table(
    real("pivot_ned_m", (3,)),
    real("com_from_pivot_body_m", (3,)),
    nonneg("friction_viscous_nm_per_rads"),
    nonneg("friction_dry_nm"),
    real("roll_limit_rad"),
    real("pitch_limit_rad"),
    real("yaw_limit_rad"),
    real("anchor_ned_m", (3,)),
    positive("tether_length_m"),
    positive("tether_stiffness_n_per_m"),
    nonneg("tether_damping_n_s_per_m"),
    real("table_axis_body", (3,)),
    positive("table_inertia_kgm2"),
    positive("table_motor_kt"),
    positive("table_motor_resistance_ohm"),
    nonneg("table_friction_nm_per_rads"),
    positive("table_supply_v"),
    nonneg("table_kp"),
    nonneg("table_ki"),
    nonneg("table_kd"),
    refused("profile_len", "give the rate profile as profile = [{t_s = ..., rate_dps = ...}, ...]"),
    refused("profile_t_s", "give the rate profile as profile = [{t_s = ..., rate_dps = ...}, ...]"),
    refused("profile_rate_rad_s", "give the rate profile as profile = [{t_s = ..., rate_dps = ...}, ...]"),
)
MOUNT_KEY_KINDS = {
    "gimbal": ("pivot_ned_m", "com_from_pivot_body_m", "friction_viscous_nm_per_rads", "friction_dry_nm",
               "roll_limit_rad", "pitch_limit_rad", "yaw_limit_rad"),
    "tether": ("anchor_ned_m", "tether_length_m", "tether_stiffness_n_per_m", "tether_damping_n_s_per_m"),
    "rate_table": ("pivot_ned_m", "table_axis_body", "table_inertia_kgm2", "table_motor_kt",
                   "table_motor_resistance_ohm", "table_friction_nm_per_rads", "table_supply_v", "table_kp",
                   "table_ki", "table_kd"),
    "free": (),
}
TABLE_AXES = {"x": (1.0, 0.0, 0.0), "y": (0.0, 1.0, 0.0), "z": (0.0, 0.0, 1.0),
              "-x": (-1.0, 0.0, 0.0), "-y": (0.0, -1.0, 0.0), "-z": (0.0, 0.0, -1.0)}
PROFILE_POINT = table(nonneg("t_s"), real("rate_rad_s"))

# QsImuParams: [sensors]; QsSensorParams: [sensors.gyro] and [sensors.acc]
IMU = table(
    real("imu_pos_body_m", (3,)),
    real("temperature_c"),
    refused("sample_rate_hz", "set [firmware] rate_hz instead: the IMU is sampled once per firmware tick"),
)
SENSOR = table(
    positive("unit_per_si"),
    real("scale", (3,)),
    real("misalignment", (3, 3)),
    real("bias", (3,)),
    nonneg("noise_density", (3,)),
    nonneg("bias_rw_density", (3,)),
    real("temp_coeff", (3,)),
    real("zero_v", (3,)),
    real("sensitivity_v", (3,)),
    positive("adc_vref_v"),
    integer("adc_full_scale", 1, 65535),
    nonneg("bandwidth_hz"),  # below half [firmware] rate_hz: qs_imu_init checks it
)

# QzVehicleSettings and its modules: [firmware], [firmware.attitude], [firmware.esc], [firmware.gyro],
# [firmware.acc], [firmware.ahrs]
FIRMWARE = table(
    Key("rate_hz", (), MIN_FIRMWARE_RATE_HZ, MAX_FIRMWARE_RATE_HZ),
    choice("estimator", quetzal=0, paper=1),
    refused("imu_rate_hz", "set [firmware] rate_hz instead: the IMU is sampled once per firmware tick"),
    integer("ahrs_divider", 1, 16),
    integer("control_divider", 1, 16),
    integer("timer_clock_hz", 1, 2**32 - 1),
    integer("timer_max_counts", 0, 2**32 - 1),
    nonneg("battery_ref_v", high=100.0),
    Key("level_rad", (2,), -0.35, 0.35),  # QZ_LEVEL_MAX_RAD: roll, pitch of the board on the airframe
)
ATTITUDE = table(positive("step_s", high=10.0), choice("rates", hold=0, linear=1), positive("max_dt_s"))
ESC = table(
    choice("protocol", pwm=0, pwm400=1, oneshot125=2),
    positive("rate_hz", high=500.0),
    nonneg("oneshot_rate_hz", high=4000.0),
    positive("stop_duty_pct", high=100.0),
    positive("min_duty_pct", (4,), high=100.0),
    positive("max_duty_pct", (4,), high=100.0),
)
# The analog front end and calibration both sensors share (QzGyroSettings).
_FRONT_END = (
    real("cal_matrix", (3, 3)),
    real("cal_bias", (3,)),
    positive("adc_vref_v"),
    integer("adc_full_scale", 1, 65535),
    real("zero_rate_v", (3,)),
    real("sensitivity_v_per_unit", (3,)),
    integer("rail_margin_counts", 0, 65535),
)
GYRO = table(real("m", (3,)), real("b", (3,)), *_FRONT_END, positive("reading_unit_rad_s"))

# QzGyroSettings for the accelerometer: [firmware.acc] (readings in m/s^2; no per-axis paper fit)
ACC = table(*_FRONT_END)
# QzAhrsSettings: [firmware.ahrs]
AHRS = table(
    positive("tau_acc_s"),
    nonneg("tau_rate_ref_rad_s"),
    positive("bias_tau_rest_s"),
    nonneg("bias_tau_motion_s"),
    nonneg("bias_max_rad_s"),
    positive("rest_gyr_rad_s"),
    positive("rest_acc_mps2"),
    nonneg("rest_time_s"),
    positive("rest_filter_tau_s"),
    positive("acc_range_mps2"),
    positive("gyro_range_rad_s"),
    positive("gravity_mps2"),
    nonneg("latency_s", high=0.1),
)

# QzSupervisorSettings: [firmware.supervisor] (docs/safety.md)
SUPERVISOR = table(
    integer("arm_checks", 0, 255),
    fraction("arm_max_throttle"),
    positive("arm_max_tilt_rad", high=3.1415927),
    nonneg("arm_min_battery_v", high=100.0),
    positive("fs_max_tilt_rad", high=3.1415927),
    nonneg("fs_min_battery_v", high=100.0),
    nonneg("gyro_fault_s", high=60.0),
    nonneg("battery_fault_s", high=600.0),
    Key("action", (6,), 0, 2, integer=True),
    fraction("motor_test_max_throttle"),
    nonneg("motor_test_max_s", high=600.0),
)

# QzControlSettings: [firmware.control] (docs/control.md)
CONTROL = table(
    nonneg("att_p", (3,)),
    positive("rate_max_rad_s", (3,)),
    nonneg("rate_p", (3,)),
    nonneg("rate_i", (3,)),
    nonneg("rate_d", (3,)),
    nonneg("rate_ff", (3,)),
    nonneg("i_max_nm", (3,)),
    positive("d_cutoff_hz"),
    positive("max_tilt_rad", high=1.5707964),
    positive("stab_yaw_rate_rad_s"),
    positive("acro_rate_rad_s", (3,)),
    fraction("thrust_model_factor"),
)

# [[script]]: the keys each command takes beyond t_s and cmd (required ones first).
SCRIPT_VALUE = {
    "throttle": fraction("value"),
    "force": real("value", (3,)),
    "torque": real("value", (3,)),
    "motor_efficiency": fraction("value"),
    "temperature": real("value"),
    "sticks": Key("value", (3,), -1.0, 1.0),
}
SCRIPT_KEYS = {
    "arm": ((), ()),
    "disarm": ((), ()),
    "throttle": (("value",), ()),
    "force": (("value",), ("duration_s",)),
    "torque": (("value",), ("duration_s",)),
    "motor_efficiency": (("motor", "value"), ("duration_s",)),
    "sensor_fault": (("sensor", "axis", "fault"), ("duration_s",)),
    "temperature": (("value",), ()),
    "mode": (("mode",), ()),
    "sticks": (("value",), ()),
}
SCRIPT_COMMON = table(nonneg("t_s"), positive("duration_s"), integer("motor", 1, 4),
                      choice("sensor", gyro=0, acc=1), choice("axis", x=0, y=1, z=2),
                      choice("fault", **{name: i for i, name in enumerate(FAULTS)}), choice("mode", **MODES))


def _firmware_ranges_from_the_parameter_table() -> None:
    """Every [firmware.*] key that is a parameter takes its range from the firmware's parameter
    table, the one place the firmware declares it (qz_params.c, from each module's header), so a
    scenario is refused here, in one line naming the key, exactly when the firmware would refuse
    the value (issue 14: each range declared once)."""
    from quetzal.core import ffi, lib

    info = ffi.new("QzParamInfo *")
    ranges: dict[str, tuple[float, float]] = {}
    for i in range(lib.qz_params_count()):
        if lib.qz_params_describe(i, info) != lib.QZ_OK:
            raise RuntimeError(f"qz_params_describe({i}) failed")
        path = re.sub(r"\[\d+\]", "", ffi.string(info.path).decode())  # an array's rows share one key
        lo, hi = float(info.min_value), float(info.max_value)
        old = ranges.get(path, (lo, hi))
        ranges[path] = (min(old[0], lo), max(old[1], hi))
    sections = ((FIRMWARE, ""), (ATTITUDE, "attitude."), (ESC, "esc."), (GYRO, "gyro."), (ACC, "acc."),
                (AHRS, "ahrs."), (SUPERVISOR, "supervisor."), (CONTROL, "control."))
    for keys, prefix in sections:
        for name, key in list(keys.items()):
            path = "imu_rate_hz" if keys is FIRMWARE and name == "rate_hz" else prefix + name
            if path in ranges and not key.choices and not key.refused:
                lo, hi = ranges[path]
                keys[name] = dataclasses.replace(key, low=lo, high=hi, low_open=False, float32=True)


_firmware_ranges_from_the_parameter_table()
