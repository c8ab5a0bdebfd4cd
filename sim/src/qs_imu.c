/* The IMU's sensor chain (see qs_imu.h): error model -> volts -> ADC counts. */
#include "qzsim/qs_imu.h"
#include "qs_error.h"
#include "qs_rng_priv.h"

#include <math.h>
#include <string.h>

static const double kPi = 3.14159265358979323846;
static const double kStdG = 9.80665; /* m/s^2 per g: the datasheets' "g" */

/* ---- Parameters --------------------------------------------------------------------- */

void qs_imu_default_params(QsImuParams *p)
{
    if (p == NULL) {
        return;
    }
    memset(p, 0, sizeof *p);
    /* Reasons and sources for every number: docs/sensors.md. */
    p->gyro = (QsSensorParams){
        .unit_per_si = 180.0 / kPi,
        .scale = {0.64, 0.63, 0.627},   /* the paper's fits (1.10)-(1.12) */
        .misalignment = {{0.0, 0.005, -0.004}, {-0.003, 0.0, 0.006}, {0.004, -0.005, 0.0}},
        .bias = {0.273, -0.090, 9.045}, /* deg/s, the paper's fits */
        .noise_density = {0.05, 0.05, 0.05},
        .bias_rw_density = {0.005, 0.005, 0.005},
        .temp_coeff = {0.03, -0.02, 0.04},
        .zero_v = {1.35, 1.35, 1.35},
        .sensitivity_v = {0.002, 0.002, 0.002},
        .adc_vref_v = 3.3,
        .adc_full_scale = 1023,
    };
    p->acc = (QsSensorParams){
        .unit_per_si = 1.0,
        .scale = {1.012, 0.991, 1.006},
        .misalignment = {{0.0, 0.006, -0.008}, {0.005, 0.0, 0.007}, {-0.006, 0.004, 0.0}},
        .bias = {0.12, -0.09, 0.20},
        .noise_density = {150e-6 * kStdG, 150e-6 * kStdG, 300e-6 * kStdG},
        .bias_rw_density = {2e-4, 2e-4, 2e-4},
        .temp_coeff = {0.5e-3 * kStdG, -0.5e-3 * kStdG, 1.0e-3 * kStdG},
        .zero_v = {1.65, 1.65, 1.65},
        .sensitivity_v = {0.300 / kStdG, 0.300 / kStdG, 0.300 / kStdG},
        .adc_vref_v = 3.3,
        .adc_full_scale = 1023,
    };
    p->temperature_c = 25.0;
    p->sample_rate_hz = 10.0;
}


static bool finite_pos(double v) { return isfinite(v) && v > 0.0; }
static bool finite_nonneg(double v) { return isfinite(v) && v >= 0.0; }

static int check_sensor(const QsSensorParams *s, const char *n, char *err, size_t err_len)
{
    if (!finite_pos(s->unit_per_si)) {
        return qs_fail(err, err_len, "imu: %s.unit_per_si must be finite and > 0", n);
    }
    if (!finite_pos(s->adc_vref_v)) {
        return qs_fail(err, err_len, "imu: %s.adc_vref_v must be finite and > 0", n);
    }
    if (s->adc_full_scale < 3) {
        return qs_fail(err, err_len, "imu: %s.adc_full_scale must be >= 3", n);
    }
    for (int i = 0; i < 3; i++) {
        for (int j = 0; j < 3; j++) {
            if (!isfinite(s->misalignment[i][j])) {
                return qs_fail(err, err_len, "imu: %s.misalignment[%d][%d] must be finite", n, i, j);
            }
        }
        const char *bad = !isfinite(s->scale[i])                  ? "scale"
                          : !isfinite(s->bias[i])                 ? "bias"
                          : !isfinite(s->temp_coeff[i])           ? "temp_coeff"
                          : !isfinite(s->zero_v[i])               ? "zero_v"
                          : !finite_pos(s->sensitivity_v[i])      ? "sensitivity_v"
                          : !finite_nonneg(s->noise_density[i])   ? "noise_density"
                          : !finite_nonneg(s->bias_rw_density[i]) ? "bias_rw_density"
                                                                  : NULL;
        if (bad != NULL) {
            const char *need = strcmp(bad, "sensitivity_v") == 0   ? "finite and > 0"
                               : strstr(bad, "density") != NULL ? "finite and >= 0"
                                                                : "finite";
            return qs_fail(err, err_len, "imu: %s.%s[%d] must be %s", n, bad, i, need);
        }
    }
    return 0;
}

int qs_imu_init(QsImu *imu, const QsImuParams *p, uint64_t seed, char *err, size_t err_len)
{
    if (err != NULL && err_len > 0) {
        err[0] = '\0';
    }
    if (imu == NULL || p == NULL) {
        return qs_fail(err, err_len, "imu: null imu or params");
    }
    if (check_sensor(&p->gyro, "gyro", err, err_len) != 0 ||
        check_sensor(&p->acc, "acc", err, err_len) != 0) {
        return -1;
    }
    for (int i = 0; i < 3; i++) {
        if (!isfinite(p->imu_pos_body_m[i])) {
            return qs_fail(err, err_len, "imu: imu_pos_body_m[%d] must be finite", i);
        }
    }
    if (!isfinite(p->temperature_c)) {
        return qs_fail(err, err_len, "imu: temperature_c must be finite");
    }
    if (!finite_pos(p->sample_rate_hz)) {
        return qs_fail(err, err_len, "imu: sample_rate_hz must be finite and > 0");
    }
    const QsSensorParams *named[2] = {&p->gyro, &p->acc};
    for (int k = 0; k < 2; k++) {
        const double f = named[k]->bandwidth_hz;
        /* At or past Nyquist the samples cannot represent what the filter passes. */
        if (!finite_nonneg(f) || f >= 0.5 * p->sample_rate_hz) {
            return qs_fail(err, err_len, "imu: %s.bandwidth_hz must be finite, >= 0 and below half the "
                           "sample rate (%g Hz), got %g", k == 0 ? "gyro" : "acc", 0.5 * p->sample_rate_hz, f);
        }
    }
    memset(imu, 0, sizeof *imu); /* random walks at 0, no faults (QS_FAULT_NONE is 0), no last, no lp */
    imu->params = *p;
    const double sqrt_rate = sqrt(p->sample_rate_hz);
    const QsSensorParams *sensor[2] = {&p->gyro, &p->acc};
    for (int k = 0; k < 2; k++) {
        const QsSensorParams *sp = sensor[k];
        imu->counts_per_v[k] = (double)sp->adc_full_scale / sp->adc_vref_v;
        imu->v_per_count[k] = sp->adc_vref_v / (double)sp->adc_full_scale;
        for (int i = 0; i < 3; i++) {
            imu->gain[k][i] = sp->scale[i] * sp->unit_per_si;
            imu->noise_std[k][i] = sp->noise_density[i] * sqrt_rate;
            imu->si_per_v[k][i] = 1.0 / (sp->sensitivity_v[i] * sp->unit_per_si);
        }
    }
    qs_rng_seed(imu->rng, seed);
    return 0;
}

/* ---- Sampling ----------------------------------------------------------------------- */

/* counts = round(volts / vref * full_scale), clamped to the rails before rounding so that it
 * holds there (never wraps); NaN, which no ADC can read, lands on the low rail. */
static uint16_t adc_convert(double c, uint16_t full_scale)
{
    if (!(c > 0.0)) {
        return 0;
    }
    if (c >= (double)full_scale) {
        return full_scale;
    }
    /* Half away from zero, as lround, without the call: c - floor(c) is exact below 2^52. */
    const uint16_t k = (uint16_t)c;
    return (uint16_t)(c - (double)k >= 0.5 ? k + 1 : k);
}

typedef struct {
    uint16_t *counts;
    double *reading, *si;
} AxisOut;

/* One sensor's three axes (k: 0 gyro, 1 accelerometer). The noise is drawn whatever the
 * faults, so a fault on one axis leaves the random stream, and so every other axis, exactly
 * as it would have been. */
static void sense(QsImu *imu, int k, const QsSensorParams *s, const double u[3],
                  const QsFault fault[3], const uint16_t *held, double sqrt_dt, double rw[3],
                  AxisOut out)
{
    const double counts_per_v = imu->counts_per_v[k], v_per_count = imu->v_per_count[k];
    const double dtemp = imu->params.temperature_c - 25.0;
    for (int i = 0; i < 3; i++) {
        double mu = u[i];
        for (int j = 0; j < 3; j++) {
            /* Skipping exact zeros keeps an infinite input on another axis (0 * inf = NaN)
             * out of an ideal sensor's axis. */
            if (j != i && s->misalignment[i][j] != 0.0) {
                mu += s->misalignment[i][j] * u[j];
            }
        }
        if (sqrt_dt > 0.0 && s->bias_rw_density[i] > 0.0) {
            rw[i] += s->bias_rw_density[i] * sqrt_dt * qs_zig_normal(imu->rng);
        }
        double r = imu->gain[k][i] * mu + s->bias[i] + rw[i] + s->temp_coeff[i] * dtemp;
        if (s->noise_density[i] > 0.0) {
            r += imu->noise_std[k][i] * qs_zig_normal(imu->rng);
        }
        out.reading[i] = r;
        uint16_t c = adc_convert((s->zero_v[i] + s->sensitivity_v[i] * r) * counts_per_v,
                                 s->adc_full_scale);
        if (fault[i] != QS_FAULT_NONE) {
            c = fault[i] == QS_FAULT_STUCK       ? (held != NULL ? held[i] : c)
                : fault[i] == QS_FAULT_RAIL_HIGH ? s->adc_full_scale
                                                 : 0; /* rail low, and NaN's garbage reads 0 */
        }
        out.counts[i] = c;
        /* What a driver that trusts the datasheet's nominal chain would compute. */
        out.si[i] = fault[i] == QS_FAULT_NAN
                        ? (double)NAN
                        : ((double)c * v_per_count - s->zero_v[i]) * imu->si_per_v[k][i];
    }
}

/* The sensor's own low-pass (k: 0 gyro, 1 accelerometer): u itself when it has none, so that
 * bandwidth_hz = 0 is the unfiltered sensor bit for bit. A MEMS part filters at its own internal
 * rate, far above the rate it is read at, so this is the continuous one-pole sampled: its exact
 * output for an input linear between the samples (qs_imu.h). Taking the input as held at its new
 * value instead would make the filter half a sample quicker, and so its delay depend on the rate
 * the firmware reads it at. */
static const double *low_pass(QsImu *imu, int k, double f_hz, const double u[3], double dt_s, double buf[3])
{
    if (!(f_hz > 0.0)) {
        return u;
    }
    double *y = imu->lp[k], *u_prev = imu->lp_in[k];
    if (!imu->lp_started) {
        for (int i = 0; i < 3; i++) {
            y[i] = u[i];
        }
    } else if (dt_s > 0.0 && isfinite(dt_s)) {
        const double x = 2.0 * kPi * f_hz * dt_s;  /* dt / tau */
        const double decay = -expm1(-x);           /* 1 - exp(-dt / tau), to full precision */
        const double ramp = 1.0 - decay / x;       /* the share of the input's change over dt */
        for (int i = 0; i < 3; i++) {
            y[i] += decay * (u_prev[i] - y[i]) + ramp * (u[i] - u_prev[i]);
        }
    }
    for (int i = 0; i < 3; i++) {
        u_prev[i] = u[i];
        buf[i] = y[i];
    }
    return buf;
}

void qs_imu_sample(QsImu *imu, const double omega_body[3], const double specific_force_body[3],
                   double dt_s, QsImuSample *out)
{
    const QsImuParams *p = &imu->params;
    const double sqrt_dt = (dt_s > 0.0 && isfinite(dt_s)) ? sqrt(dt_s) : 0.0;
    const QsImuSample *last = imu->has_last ? &imu->last : NULL;
    double w_buf[3], f_buf[3];
    const double *w = low_pass(imu, 0, p->gyro.bandwidth_hz, omega_body, dt_s, w_buf);
    const double *f = low_pass(imu, 1, p->acc.bandwidth_hz, specific_force_body, dt_s, f_buf);
    imu->lp_started = true;
    QsImuSample s;
    sense(imu, 0, &p->gyro, w, imu->gyro_fault, last ? last->gyro_counts : NULL, sqrt_dt,
          imu->gyro_rw, (AxisOut){s.gyro_counts, s.gyro_reading, s.gyro_si});
    sense(imu, 1, &p->acc, f, imu->acc_fault, last ? last->acc_counts : NULL,
          sqrt_dt, imu->acc_rw, (AxisOut){s.acc_counts, s.acc_reading, s.acc_si});
    imu->last = s;
    imu->has_last = true;
    if (out != NULL) {
        *out = s;
    }
}

void qs_imu_set_fault(QsImu *imu, int sensor, int axis, QsFault fault)
{
    if (imu == NULL || axis < 0 || axis > 2 || (int)fault < (int)QS_FAULT_NONE ||
        (int)fault > (int)QS_FAULT_NAN) {
        return;
    }
    if (sensor == 0) {
        imu->gyro_fault[axis] = fault;
    } else if (sensor == 1) {
        imu->acc_fault[axis] = fault;
    }
}
