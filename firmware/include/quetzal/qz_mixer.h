/*
 * Rotor layout and mixing: collective thrust and body torque -> per-motor thrust.
 *
 * Rotor numbering and spin follow the paper (§II): rotors 1 and 3 spin
 * clockwise seen from above, 2 and 4 counter-clockwise; 1-3 and 2-4 are
 * opposite pairs. Body axes are FRD (x forward, y right, z down).
 *   "+" frame: 1 front, 2 right, 3 rear, 4 left (on the axes).
 *   "X" frame: 1 front-right, 2 rear-right, 3 rear-left, 4 front-left (at 45 deg).
 * A rotor at (x, y) lifting F gives roll torque -y*F and pitch torque +x*F;
 * its drag gives yaw torque -kM/kF*F for clockwise rotors and +kM/kF*F for
 * counter-clockwise ones (the body reacts against the spin).
 *
 * Saturation keeps attitude authority: torque is kept and the collective is
 * moved first (down when a motor would exceed full thrust, up when one would
 * need negative thrust and allow_collective_raise is set); only when the
 * torque alone does not fit is yaw scaled down, then roll and pitch.
 * Motor indices in arrays are 0..3 for rotors 1..4.
 */
#ifndef QZ_MIXER_H
#define QZ_MIXER_H

#include <stdbool.h>
#include <stdint.h>
#include "qz_math.h"
#include "qz_status.h"

enum { QZ_MOTOR_COUNT = 4 };

typedef enum {
    QZ_FRAME_PLUS = 0,
    QZ_FRAME_X = 1
} QzFrame;

typedef enum {
    QZ_SPIN_CW = 1,   /* clockwise seen from above */
    QZ_SPIN_CCW = -1
} QzSpin;

/* The range of each setting, declared once: qz_mixer_init checks against these, and the parameter
 * table (qz_params.c) offers the same bounds to the ground station. */
#define QZ_MIX_ARM_MIN_M 0.01f
#define QZ_MIX_ARM_MAX_M 5.0f
#define QZ_MIX_YAW_K_MIN_M 1e-5f
#define QZ_MIX_YAW_K_MAX_M 1.0f
#define QZ_MIX_THRUST_MIN_N 0.01f
#define QZ_MIX_THRUST_MAX_N 1000.0f

typedef struct {
    QzFrame frame;
    float arm_length_m;            /* centre to rotor axis, m */
    float torque_to_thrust_m;      /* kM / kF, m: yaw torque per newton of thrust */
    float max_thrust_n;            /* full thrust of one rotor, N */
    bool allow_collective_raise;   /* raise the collective to keep torque at low throttle ("air mode") */
} QzMixerSettings;

typedef struct {
    QzMixerSettings settings;
    float x_m[QZ_MOTOR_COUNT];     /* rotor positions in body axes, m */
    float y_m[QZ_MOTOR_COUNT];
    QzSpin spin[QZ_MOTOR_COUNT];
} QzMixer;

typedef enum {
    QZ_MIX_COLLECTIVE_CHANGED = 1, /* the collective was moved to make room for torque */
    QZ_MIX_YAW_LIMITED = 2,        /* yaw torque was scaled down */
    QZ_MIX_ROLL_PITCH_LIMITED = 4  /* roll and pitch torque were scaled down */
} QzMixFlags;

typedef struct {
    float thrust_n[QZ_MOTOR_COUNT];   /* per-rotor thrust, N, in [0, max_thrust_n] */
    float fraction[QZ_MOTOR_COUNT];   /* thrust_n / max_thrust_n, in [0, 1] */
    float collective_n;               /* total thrust delivered, N */
    QzVec3 torque_nm;                 /* body torque delivered, N*m */
    uint8_t flags;                    /* QzMixFlags */
} QzMixerOutput;

/* The GAUI 330X "+" layout of docs/airframe.md. */
QzMixerSettings qz_mixer_default_settings(void);

/* QZ_ERR_ARG (mixer untouched) on a bad frame or a length or thrust outside its QZ_MIX_* range. */
QzStatus qz_mixer_init(QzMixer *mixer, const QzMixerSettings *settings);

/*
 * Per-motor thrust for the collective thrust (N, >= 0, along -z) and the body
 * torque (N*m). Non-finite inputs give all motors zero thrust and QZ_ERR_ARG.
 */
QzStatus qz_mixer_mix(const QzMixer *mixer, float collective_n, QzVec3 torque_nm,
                      QzMixerOutput *out);

/*
 * Throttle in [0, 1] for a thrust fraction in [0, 1] under the quadratic
 * rotor model F = kF*omega^2 with omega proportional to throttle: sqrt(f).
 */
float qz_throttle_from_fraction(float fraction);

#endif
