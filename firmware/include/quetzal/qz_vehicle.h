/*
 * One vehicle tick: the whole sensor-synchronous pipeline of the paper's flight test, as the
 * simulator, the SITL process and a board all run it. qz_step is the list of its stages, each a
 * module with a typed result (qz_stages.h):
 *
 *   ADC counts -> qz_imu (calibrated rates, specific force) -> qz_estimate (qz_ahrs, Quetzal's
 *   estimator, or the paper's RK4) -> qz_setpoint (the ground's demand) -> qz_safety (qz_supervisor:
 *   arming checks, failsafes, kill, motor test) -> qz_flight (OPEN_LOOP, the paper's speed command;
 *   STABILIZED / RATE: qz_control) -> qz_motors (qz_mixer, thrust linearisation, the gate) -> qz_esc
 *
 * The port owns the QzVehicle instance and calls qz_step once per gyro sample with the time of
 * that sample. Nothing here reads a clock.
 */
#ifndef QZ_VEHICLE_H
#define QZ_VEHICLE_H

#include <stdbool.h>
#include <stdint.h>
#include "qz_estimate.h"
#include "qz_flight.h"
#include "qz_imu.h"
#include "qz_motors.h"
#include "qz_safety.h"
#include "qz_setpoint.h"
#include "qz_stages.h"
#include "qz_vehicle_settings.h"

/* What a tick reports: its stages' results themselves, as each stage wrote them (no copy), for the
 * node, the simulator's log and telemetry. */
typedef struct {
    QzImuSample imu;              /* the sample, converted and levelled */
    QzEstimate estimate;          /* attitude (body-to-NED; 3-2-1 angles: qz_quat_to_euler, at the rate
                                     they are needed), gyro bias, rest, convergence */
    QzDecision decision;          /* the supervisor's: state, events, refusal, failsafe */
    QzControlOutput control;      /* the mode flown, its rate set-point and torque, the collective */
    QzMotorCommand motors;        /* per-motor throttle sent to the ESCs, the mix, which ESCs ran */
    QzEscOutput esc;              /* PWM pulses */
    bool armed;                   /* decision.armed, for the many who ask only that */
    uint32_t flags;               /* QzVehicleFlags of this tick, every stage's */
} QzVehicleOutputs;

/* A vehicle: its settings and each stage's state (the port owns the instance). */
typedef struct {
    QzVehicleSettings settings;
    QzImuLevel level;             /* qz_imu: the board's rotation into the airframe */
    QzEstimatorState estimator;   /* qz_estimate */
    QzSafety safety;              /* qz_safety: the supervisor and what it watches */
    QzFlight flight;              /* qz_flight: the controllers */
    QzMotors motors;              /* qz_motors: the mixer */
    uint8_t mixer_saturation;     /* QzMotorCommand.saturation of the last tick, for anti-windup */
    bool armed;                   /* the supervisor's decision of the last tick */
} QzVehicle;

/* QZ_ERR_ARG (vehicle untouched) when any module's settings are invalid. Starts disarmed, level. */
QzStatus qz_vehicle_init(QzVehicle *vehicle, const QzVehicleSettings *settings);

/*
 * Runs one tick: the stages of qz_stages.h in their order. Always fills *out with safe outputs:
 * disarmed, or on any fault that makes the command meaningless, the ESCs get the stop pulse; only
 * the ESCs the supervisor's decision lets run get any other. Arming happens on a rising request
 * when every enforced arming check passes (qz_supervisor).
 * Returns QZ_OK, or the attitude stage's status for this sample.
 */
QzStatus qz_step(QzVehicle *vehicle, const QzVehicleInputs *in, QzVehicleOutputs *out);

/*
 * The board-to-airframe rotation matrix of level_rad (roll, pitch), so that
 * v_airframe = *out v_board. QZ_ERR_ARG (out untouched) unless both angles are finite and within
 * QZ_LEVEL_MAX_RAD.
 */
QzStatus qz_vehicle_level_rotation(const float level_rad[2], QzMat3 *out);

/*
 * The level_rad that would make the current estimate level ("level horizon"): the roll and pitch
 * of the sensor board's own attitude, composed exactly with the level_rad in use, so applying the
 * result and letting the estimator settle again gives roll = pitch = 0 (heading is kept).
 * QZ_ERR_ARG (out untouched) unless Quetzal's estimator is converged and has been still for
 * 3 tau_acc_s, the vehicle is disarmed and the result is within QZ_LEVEL_MAX_RAD.
 */
QzStatus qz_vehicle_level_offsets(const QzVehicle *vehicle, float out_rad[2]);

#endif
