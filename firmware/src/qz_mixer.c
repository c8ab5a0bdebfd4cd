/* Rotor layout and mixing with attitude-preserving saturation (see qz_mixer.h). */
#include "quetzal/qz_mixer.h"

#include <math.h>

QzMixerSettings qz_mixer_default_settings(void)
{
    /* Values of qz_airframe_gaui330x(): 0.165 m arms, kM/kF = 0.0133 m, 4.9 N full thrust. */
    QzMixerSettings s = {QZ_FRAME_PLUS, 0.165f, 0.0133f, 4.9f, false};
    return s;
}

QzStatus qz_mixer_init(QzMixer *mixer, const QzMixerSettings *s)
{
    if ((s->frame != QZ_FRAME_PLUS && s->frame != QZ_FRAME_X) ||
        !(s->arm_length_m >= QZ_MIX_ARM_MIN_M && s->arm_length_m <= QZ_MIX_ARM_MAX_M) ||
        !(s->torque_to_thrust_m >= QZ_MIX_YAW_K_MIN_M && s->torque_to_thrust_m <= QZ_MIX_YAW_K_MAX_M) ||
        !(s->max_thrust_n >= QZ_MIX_THRUST_MIN_N && s->max_thrust_n <= QZ_MIX_THRUST_MAX_N)) {
        return QZ_ERR_ARG;
    }
    /* Rotor 1 first, going clockwise seen from above (through +y, right, in FRD). */
    static const float kPlusX[QZ_MOTOR_COUNT] = {1.0f, 0.0f, -1.0f, 0.0f};
    static const float kPlusY[QZ_MOTOR_COUNT] = {0.0f, 1.0f, 0.0f, -1.0f};
    static const float kXX[QZ_MOTOR_COUNT] = {1.0f, -1.0f, -1.0f, 1.0f};
    static const float kXY[QZ_MOTOR_COUNT] = {1.0f, 1.0f, -1.0f, -1.0f};
    float diag = s->arm_length_m * 0.70710678f;
    mixer->settings = *s;
    for (int i = 0; i < QZ_MOTOR_COUNT; i++) {
        bool plus = s->frame == QZ_FRAME_PLUS;
        mixer->x_m[i] = plus ? kPlusX[i] * s->arm_length_m : kXX[i] * diag;
        mixer->y_m[i] = plus ? kPlusY[i] * s->arm_length_m : kXY[i] * diag;
        mixer->spin[i] = (i % 2 == 0) ? QZ_SPIN_CW : QZ_SPIN_CCW; /* rotors 1, 3 CW; 2, 4 CCW */
    }
    return QZ_OK;
}

/*
 * Per-motor thrust (about zero mean) that produces the torque: the minimum-norm
 * solution of the allocation. Both layouts are symmetric, so each axis has a
 * closed form: roll/pitch from the rotor lever arms, yaw spread equally.
 */
static void torque_share(const QzMixer *m, QzVec3 torque, float roll_pitch[QZ_MOTOR_COUNT],
                         float yaw[QZ_MOTOR_COUNT])
{
    float sum_yy = 0.0f, sum_xx = 0.0f;
    for (int i = 0; i < QZ_MOTOR_COUNT; i++) {
        sum_yy += m->y_m[i] * m->y_m[i];
        sum_xx += m->x_m[i] * m->x_m[i];
    }
    float k = m->settings.torque_to_thrust_m;
    for (int i = 0; i < QZ_MOTOR_COUNT; i++) {
        /* roll torque = -sum(y F), pitch torque = sum(x F), yaw torque = sum(-spin kM/kF F). */
        roll_pitch[i] = -m->y_m[i] * torque.x / sum_yy + m->x_m[i] * torque.y / sum_xx;
        yaw[i] = -(float)m->spin[i] * torque.z / (4.0f * k);
    }
}

/* fminf and fmaxf, inline: a library call each otherwise (without -ffast-math), and the
 * mixer makes dozens. Same results: a NaN argument gives the other one, ties give b, as both
 * glibc's and newlib's. */
static inline float min_f(float a, float b) { return (a < b || b != b) ? a : b; }
static inline float max_f(float a, float b) { return (a > b || b != b) ? a : b; }

static float min4(const float v[QZ_MOTOR_COUNT])
{
    return min_f(min_f(v[0], v[1]), min_f(v[2], v[3]));
}

static float max4(const float v[QZ_MOTOR_COUNT])
{
    return max_f(max_f(v[0], v[1]), max_f(v[2], v[3]));
}

/* Largest s in [0, 1] with every base + s*extra inside [lo, hi], given base inside it. */
static float fit_scale(const float base[QZ_MOTOR_COUNT], const float extra[QZ_MOTOR_COUNT], float lo,
                       float hi)
{
    float s = 1.0f;
    for (int i = 0; i < QZ_MOTOR_COUNT; i++) {
        float v = base[i] + extra[i];
        if (v > hi && extra[i] > 0.0f) {
            s = min_f(s, (hi - base[i]) / extra[i]);
        } else if (v < lo && extra[i] < 0.0f) {
            s = min_f(s, (lo - base[i]) / extra[i]);
        }
    }
    return max_f(s, 0.0f);
}

static void fill_output(const QzMixer *m, const float thrust[QZ_MOTOR_COUNT], uint8_t flags,
                        QzMixerOutput *out)
{
    QzVec3 torque = qz_vec3(0.0f, 0.0f, 0.0f);
    float total = 0.0f;
    for (int i = 0; i < QZ_MOTOR_COUNT; i++) {
        out->thrust_n[i] = thrust[i];
        out->fraction[i] = thrust[i] / m->settings.max_thrust_n;
        total += thrust[i];
        torque.x -= m->y_m[i] * thrust[i];
        torque.y += m->x_m[i] * thrust[i];
        torque.z -= (float)m->spin[i] * m->settings.torque_to_thrust_m * thrust[i];
    }
    out->collective_n = total;
    out->torque_nm = torque;
    out->flags = flags;
}

QzStatus qz_mixer_mix(const QzMixer *m, float collective_n, QzVec3 torque_nm, QzMixerOutput *out)
{
    float zero[QZ_MOTOR_COUNT] = {0.0f, 0.0f, 0.0f, 0.0f};
    if (!isfinite(collective_n) || !isfinite(torque_nm.x) || !isfinite(torque_nm.y) ||
        !isfinite(torque_nm.z)) {
        fill_output(m, zero, 0, out);
        return QZ_ERR_ARG;
    }
    float fmax = m->settings.max_thrust_n;
    float rp[QZ_MOTOR_COUNT], yaw[QZ_MOTOR_COUNT];
    torque_share(m, torque_nm, rp, yaw);
    uint8_t flags = 0;

    /* 1. Torque alone must fit in a band of width fmax: roll/pitch first, then yaw in what is left. */
    float half = 0.5f * fmax;
    float spread = max4(rp) - min4(rp);
    float s_rp = spread > fmax ? fmax / spread : 1.0f;
    float torque_part[QZ_MOTOR_COUNT];
    for (int i = 0; i < QZ_MOTOR_COUNT; i++) {
        torque_part[i] = s_rp * rp[i];
    }
    if (s_rp < 1.0f) {
        flags |= QZ_MIX_ROLL_PITCH_LIMITED;
    }
    /* Centre roll/pitch in the band so yaw gets the most room, then fit yaw. */
    float centre = half - 0.5f * (max4(torque_part) + min4(torque_part));
    float base[QZ_MOTOR_COUNT];
    for (int i = 0; i < QZ_MOTOR_COUNT; i++) {
        base[i] = torque_part[i] + centre;
    }
    float s_yaw = fit_scale(base, yaw, 0.0f, fmax);
    if (s_yaw < 1.0f) {
        flags |= QZ_MIX_YAW_LIMITED;
    }
    for (int i = 0; i < QZ_MOTOR_COUNT; i++) {
        torque_part[i] += s_yaw * yaw[i];
    }

    /* 2. Place the collective: as asked if it fits, else moved so the torque is kept. */
    float want = max_f(collective_n, 0.0f) / 4.0f;
    float lo = -min4(torque_part);       /* lowest per-motor collective with no motor below 0 */
    float hi = fmax - max4(torque_part); /* highest with no motor above full thrust */
    float each = want;
    if (each > hi) {
        each = hi;
        flags |= QZ_MIX_COLLECTIVE_CHANGED;
    }
    if (each < lo) {
        if (m->settings.allow_collective_raise) {
            each = lo;
            flags |= QZ_MIX_COLLECTIVE_CHANGED;
        } else {
            /* Without air mode, low throttle limits the torque instead of adding thrust. */
            float floor_[QZ_MOTOR_COUNT] = {each, each, each, each};
            float s = fit_scale(floor_, torque_part, 0.0f, fmax);
            for (int i = 0; i < QZ_MOTOR_COUNT; i++) {
                torque_part[i] *= s;
            }
            flags |= QZ_MIX_ROLL_PITCH_LIMITED | QZ_MIX_YAW_LIMITED;
        }
    }
    float thrust[QZ_MOTOR_COUNT];
    for (int i = 0; i < QZ_MOTOR_COUNT; i++) {
        /* Clamp only absorbs rounding: by construction every value is within [0, fmax]. */
        thrust[i] = min_f(max_f(each + torque_part[i], 0.0f), fmax);
    }
    fill_output(m, thrust, flags, out);
    return QZ_OK;
}

float qz_throttle_from_fraction(float fraction)
{
    if (!(fraction > 0.0f)) {
        return 0.0f;
    }
    return sqrtf(min_f(fraction, 1.0f));
}
