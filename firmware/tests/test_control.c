/* The cascaded controller against analytic results: rotation vectors built independently with
 * qz_quat_from_rotvec, the PID's terms from their definitions, PX4's thrust model. */
#include "qz_test.h"
#include "quetzal/qz_control.h"

static const float kPi = 3.14159265f;

static QzControl make(float dt_s)
{
    QzControlSettings s = qz_control_default_settings();
    QzControl c;
    QZ_CHECK(qz_control_init(&c, &s, dt_s) == QZ_OK);
    return c;
}

static QzQuat random_attitude(unsigned *seed)
{
    QzVec3 v = {qz_test_uniform(seed, -2.0f, 2.0f), qz_test_uniform(seed, -2.0f, 2.0f),
                qz_test_uniform(seed, -2.0f, 2.0f)};
    return qz_quat_from_rotvec(v);
}

static QzQuat neg(QzQuat q) { return (QzQuat){-q.w, -q.x, -q.y, -q.z}; }

static void zero_error_gives_zero_output(void)
{
    QzControl c = make(0.001f);
    unsigned seed = 1u;
    for (int n = 0; n < 20; n++) {
        QzQuat q = random_attitude(&seed);
        QzVec3 r = qz_control_attitude(&c, q, q, qz_vec3(0.0f, 0.0f, 0.0f));
        QZ_CHECK(qz_vec3_norm(r) < 1e-4f);
    }
    QzRateOutput out;
    QzVec3 w = {0.3f, -0.2f, 0.1f};
    for (int k = 0; k < 100; k++) {
        qz_control_rate(&c, w, w, 0u, &out); /* rate on its setpoint, steady: no torque */
    }
    QZ_CHECK(qz_vec3_norm(out.torque_nm) < 1e-7f);
}

/* From any attitude, a setpoint turned about one body axis by a gives gain * a on that axis. */
static void a_pure_axis_error_gives_gain_times_angle(void)
{
    QzControl c = make(0.001f);
    c.settings.rate_max_rad_s[0] = c.settings.rate_max_rad_s[1] = c.settings.rate_max_rad_s[2] = 100.0f;
    unsigned seed = 2u;
    const float angles[4] = {0.01f, 0.3f, 1.5f, 3.0f};
    for (int axis = 0; axis < 3; axis++) {
        for (int n = 0; n < 4; n++) {
            QzQuat q = random_attitude(&seed);
            QzVec3 rv = {axis == 0 ? angles[n] : 0.0f, axis == 1 ? -angles[n] : 0.0f,
                         axis == 2 ? angles[n] : 0.0f};
            QzQuat q_sp = qz_quat_mul(q, qz_quat_from_rotvec(rv)); /* turned in body axes */
            QzVec3 r = qz_control_attitude(&c, q, q_sp, qz_vec3(0.0f, 0.0f, 0.0f));
            QZ_CHECK_NEAR(r.x, c.settings.att_p[0] * rv.x, 2e-4 * c.settings.att_p[0] * 3.0);
            QZ_CHECK_NEAR(r.y, c.settings.att_p[1] * rv.y, 2e-4 * c.settings.att_p[1] * 3.0);
            QZ_CHECK_NEAR(r.z, c.settings.att_p[2] * rv.z, 2e-4 * c.settings.att_p[2] * 3.0);
        }
    }
}

/* q_sp = q * tilt(about an x-y axis) * yaw: the error is exactly the two rotation vectors. */
static void tilt_and_yaw_separate_whatever_the_signs(void)
{
    unsigned seed = 3u;
    for (int n = 0; n < 20; n++) {
        QzQuat q = random_attitude(&seed);
        QzVec3 tilt = {qz_test_uniform(&seed, -1.5f, 1.5f), qz_test_uniform(&seed, -1.5f, 1.5f), 0.0f};
        float yaw = qz_test_uniform(&seed, -3.0f, 3.0f);
        QzQuat turned = qz_quat_mul(q, qz_quat_from_rotvec(tilt));
        QzQuat q_sp = qz_quat_mul(turned, qz_quat_from_rotvec(qz_vec3(0.0f, 0.0f, yaw)));
        QzVec3 e[3] = {qz_control_attitude_error(q, q_sp), qz_control_attitude_error(neg(q), q_sp),
                       qz_control_attitude_error(q, neg(q_sp))};
        for (int k = 0; k < 3; k++) {
            QZ_CHECK_NEAR(e[k].x, tilt.x, 5e-4);
            QZ_CHECK_NEAR(e[k].y, tilt.y, 5e-4);
            QZ_CHECK_NEAR(e[k].z, yaw, 5e-4);
        }
    }
}

static void half_a_turn_picks_a_finite_axis(void)
{
    QzControl c = make(0.001f);
    QzQuat level = qz_quat_identity();
    QzQuat upside_down = {0.0f, 1.0f, 0.0f, 0.0f}; /* 180 deg about x */
    QzVec3 e = qz_control_attitude_error(level, upside_down);
    QZ_CHECK(qz_vec3_is_finite(e));
    QZ_CHECK_NEAR(qz_vec3_norm(e), kPi, 1e-5);
    QZ_CHECK_NEAR(e.x, kPi, 1e-5);
    QzVec3 r = qz_control_attitude(&c, level, upside_down, qz_vec3(0.0f, 0.0f, 0.0f));
    QZ_CHECK_NEAR(r.x, c.settings.rate_max_rad_s[0], 1e-6); /* clamped */
    QzQuat about = {0.0f, 0.0f, 0.0f, -1.0f}; /* 180 deg of yaw, either sign: turn right */
    QZ_CHECK_NEAR(qz_control_attitude_error(level, about).z, kPi, 1e-5);
    QZ_CHECK_NEAR(qz_control_attitude_error(level, neg(about)).z, kPi, 1e-5);
    QzQuat nan_q = {NAN, 0.0f, 0.0f, 0.0f};
    QZ_CHECK(qz_vec3_norm(qz_control_attitude(&c, nan_q, level, qz_vec3(0.0f, 0.0f, 0.0f))) == 0.0f);
}

/* D acts on the measurement: a setpoint step moves P only, a measured step kicks D. */
static void the_derivative_does_not_kick_on_setpoint_steps(void)
{
    QzControl c = make(0.001f);
    QzRateOutput out;
    QzVec3 zero = {0.0f, 0.0f, 0.0f}, step = {1.0f, -1.0f, 0.5f};
    qz_control_rate(&c, zero, zero, 0u, &out);
    qz_control_rate(&c, step, zero, 0u, &out);
    QZ_CHECK(out.d_nm.x == 0.0f && out.d_nm.y == 0.0f && out.d_nm.z == 0.0f);
    QZ_CHECK_NEAR(out.p_nm.x, c.settings.rate_p[0] * 1.0f, 1e-7);
    QZ_CHECK_NEAR(out.p_nm.y, -c.settings.rate_p[1] * 1.0f, 1e-7);
    qz_control_rate(&c, step, step, 0u, &out);
    /* the low-pass moved alpha of the step in one period: D = -kd * alpha * 1 rad/s / dt */
    float alpha = 1.0f - expf(-2.0f * kPi * c.settings.d_cutoff_hz * 0.001f);
    QZ_CHECK_NEAR(out.d_nm.x, -c.settings.rate_d[0] * alpha / 0.001f, 1e-5);
    QZ_CHECK(out.d_nm.x < 0.0f);
}

static void anti_windup_bounds_and_holds_the_integrator(void)
{
    QzControl c = make(0.001f);
    QzRateOutput out;
    QzVec3 sp = {2.0f, -2.0f, 2.0f}, zero = {0.0f, 0.0f, 0.0f};
    for (int k = 0; k < 5000; k++) {
        qz_control_rate(&c, sp, zero, 0u, &out);
    }
    QZ_CHECK_NEAR(c.integral_nm.x, c.settings.i_max_nm[0], 1e-7);
    QZ_CHECK_NEAR(c.integral_nm.y, -c.settings.i_max_nm[1], 1e-7);
    qz_control_reset(&c);
    /* while the mixer limits roll, the roll integrator is held; pitch still integrates */
    for (int k = 0; k < 100; k++) {
        qz_control_rate(&c, sp, zero, QZ_CONTROL_SAT_ROLL, &out);
    }
    QZ_CHECK(c.integral_nm.x == 0.0f);
    QZ_CHECK_NEAR(c.integral_nm.y, -c.settings.rate_i[1] * 2.0f * 0.1f, 1e-6);
    /* ... but may unwind */
    c.integral_nm.x = 0.02f;
    qz_control_rate(&c, qz_vec3(-1.0f, 0.0f, 0.0f), zero, QZ_CONTROL_SAT_ROLL, &out);
    QZ_CHECK(c.integral_nm.x < 0.02f);
    QZ_CHECK(qz_control_saturation(QZ_MIX_ROLL_PITCH_LIMITED) ==
             (QZ_CONTROL_SAT_ROLL | QZ_CONTROL_SAT_PITCH));
    QZ_CHECK(qz_control_saturation(QZ_MIX_YAW_LIMITED | QZ_MIX_COLLECTIVE_CHANGED) == QZ_CONTROL_SAT_YAW);
    /* non-finite input: no torque, no change */
    QzVec3 before = c.integral_nm;
    qz_control_rate(&c, qz_vec3(NAN, 0.0f, 0.0f), zero, 0u, &out);
    QZ_CHECK(qz_vec3_norm(out.torque_nm) == 0.0f && c.integral_nm.x == before.x);
}

/* PX4's model f = (1 - k) u + k u^2, evaluated here independently of the core. */
static void linearisation_inverts_the_thrust_model(void)
{
    const float ks[4] = {0.0f, 0.3f, 0.6f, 1.0f};
    for (int i = 0; i < 4; i++) {
        for (int n = 0; n <= 20; n++) {
            float f = (float)n / 20.0f;
            float u = qz_throttle_for_thrust(f, ks[i]);
            QZ_CHECK(u >= 0.0f && u <= 1.0f);
            QZ_CHECK_NEAR((1.0f - ks[i]) * u + ks[i] * u * u, f, 2e-6);
            QZ_CHECK_NEAR(qz_thrust_for_throttle(u, ks[i]), f, 2e-6);
        }
    }
    QZ_CHECK_NEAR(qz_throttle_for_thrust(0.25f, 1.0f), 0.5, 1e-6); /* the square-root law */
    QZ_CHECK_NEAR(qz_throttle_for_thrust(0.25f, 0.0f), 0.25, 1e-7); /* linear */
    QZ_CHECK(qz_throttle_for_thrust(NAN, 0.5f) == 0.0f && qz_throttle_for_thrust(2.0f, 0.5f) == 1.0f);
    QzMixerOutput mix = {{0}, {0.0f, 0.2f, 0.5f, 1.0f}, 0.0f, {0.0f, 0.0f, 0.0f}, 0};
    float t[QZ_MOTOR_COUNT];
    qz_control_motor_throttle(&mix, 0.6f, t);
    QZ_CHECK(t[0] == 0.0f && t[3] == 1.0f);
    QZ_CHECK_NEAR(t[1], qz_throttle_for_thrust(0.2f, 0.6f), 0.0);
}

/* A rate ramp a*t through the D path: the continuous filter gives D = -kd a (1 - e^(-t / tau)).
 * The same settings at 250 Hz, 1 kHz and 8 kHz agree with it, and the integrator with k e t. */
static void filters_do_not_depend_on_the_sample_rate(void)
{
    const float rates[3] = {250.0f, 1000.0f, 8000.0f};
    for (int r = 0; r < 3; r++) {
        float dt = 1.0f / rates[r];
        QzControl c = make(dt);
        QzRateOutput out;
        const float a = 10.0f, t_end = 0.012f; /* 1.5 filter time constants */
        int n = (int)(t_end / dt + 0.5f);
        for (int k = 0; k <= n; k++) {
            float w = a * (float)k * dt;
            qz_control_rate(&c, qz_vec3(w, 0.0f, 0.0f), qz_vec3(w, 0.0f, 0.0f), 0u, &out);
        }
        float tau = 1.0f / (2.0f * kPi * c.settings.d_cutoff_hz);
        /* exact at every rate: the step 1 - alpha = e^(-dt / tau) makes the sampled response
         * the continuous one at the sample times */
        float expect = -c.settings.rate_d[0] * a * (1.0f - expf(-t_end / tau));
        QZ_CHECK_NEAR(out.d_nm.x, expect, 2e-3 * fabs(expect));
        QzControl ci = make(dt);
        for (int k = 0; k < (int)(0.1f / dt + 0.5f); k++) {
            qz_control_rate(&ci, qz_vec3(0.5f, 0.0f, 0.0f), qz_vec3(0.0f, 0.0f, 0.0f), 0u, &out);
        }
        QZ_CHECK_NEAR(ci.integral_nm.x, ci.settings.rate_i[0] * 0.5 * 0.1, 1e-6);
    }
}

static void sticks_map_to_setpoints(void)
{
    QzControl c = make(0.001f);
    const QzControlSettings *s = &c.settings;
    QzQuat level = qz_quat_identity();
    QzVec3 r = qz_control_stabilized(&c, level, 0.0f, 0.0f, 0.0f);
    QZ_CHECK(qz_vec3_norm(r) < 1e-6f);
    /* heading 90 deg and a level body: stick roll is still a body roll */
    QzQuat east = qz_quat_from_rotvec(qz_vec3(0.0f, 0.0f, 0.5f * kPi));
    r = qz_control_stabilized(&c, east, 0.2f, 0.0f, -0.5f);
    QZ_CHECK_NEAR(r.x, s->att_p[0] * 0.2f * s->max_tilt_rad, 1e-4);
    QZ_CHECK_NEAR(r.y, 0.0, 1e-4);
    QZ_CHECK_NEAR(r.z, -0.5f * s->stab_yaw_rate_rad_s, 1e-6);
    /* full stick is the maximum tilt; beyond and NaN are clamped and centred */
    QzQuat q_sp = qz_control_tilt_setpoint(east, 0.0f, s->max_tilt_rad);
    QzQuat expect = qz_quat_mul(east, qz_quat_from_rotvec(qz_vec3(0.0f, s->max_tilt_rad, 0.0f)));
    float dot = q_sp.w * expect.w + q_sp.x * expect.x + q_sp.y * expect.y + q_sp.z * expect.z;
    QZ_CHECK_NEAR(fabsf(dot), 1.0, 1e-6); /* the same rotation */
    QzVec3 a = qz_control_stabilized(&c, level, 5.0f, NAN, NAN);
    QzVec3 b = qz_control_stabilized(&c, level, 1.0f, 0.0f, 0.0f);
    QZ_CHECK(a.x == b.x && a.y == b.y && a.z == 0.0f);
    r = qz_control_rate_setpoint(s, 1.0f, -0.5f, NAN);
    QZ_CHECK_NEAR(r.x, s->acro_rate_rad_s[0], 1e-6);
    QZ_CHECK_NEAR(r.y, -0.5f * s->acro_rate_rad_s[1], 1e-6);
    QZ_CHECK(r.z == 0.0f);
}

static void bad_settings_are_refused(void)
{
    QzControlSettings s = qz_control_default_settings();
    QzControl c;
    QZ_CHECK(qz_control_check_settings(&s) == QZ_OK);
    QZ_CHECK(qz_control_init(&c, &s, 0.0f) == QZ_ERR_ARG);
    QZ_CHECK(qz_control_init(&c, &s, 1.0f / 30.0f) == QZ_ERR_ARG); /* 20 Hz cut-off above Nyquist */
    s.rate_p[0] = NAN;
    QZ_CHECK(qz_control_init(&c, &s, 0.001f) == QZ_ERR_ARG);
    s = qz_control_default_settings();
    s.att_p[1] = 0.0f;
    QZ_CHECK(qz_control_check_settings(&s) == QZ_ERR_ARG);
    s = qz_control_default_settings();
    s.thrust_model_factor = 1.5f;
    QZ_CHECK(qz_control_check_settings(&s) == QZ_ERR_ARG);
    s = qz_control_default_settings();
    s.max_tilt_rad = 2.0f;
    QZ_CHECK(qz_control_check_settings(&s) == QZ_ERR_ARG);
}

int main(void)
{
    QZ_RUN(zero_error_gives_zero_output);
    QZ_RUN(a_pure_axis_error_gives_gain_times_angle);
    QZ_RUN(tilt_and_yaw_separate_whatever_the_signs);
    QZ_RUN(half_a_turn_picks_a_finite_axis);
    QZ_RUN(the_derivative_does_not_kick_on_setpoint_steps);
    QZ_RUN(anti_windup_bounds_and_holds_the_integrator);
    QZ_RUN(linearisation_inverts_the_thrust_model);
    QZ_RUN(filters_do_not_depend_on_the_sample_rate);
    QZ_RUN(sticks_map_to_setpoints);
    QZ_RUN(bad_settings_are_refused);
    QZ_TEST_EXIT();
}
