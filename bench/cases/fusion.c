/* SPDX-License-Identifier: MIT */
/* Bench cases for x-io Fusion (sources fetched at bench time from the imufusion sdist). One
 * update is what Fusion's README prescribes per sample: FusionBiasUpdate on the gyro, then the
 * AHRS update. Settings: the README example (gain 0.5, 2000 deg/s range, 10 deg acceleration and
 * magnetic rejection, 5 s timeout) at the bench rate; NWU (z up, as the bench's ENU input). 9D
 * without a new magnetometer sample (bench_sample.mag_new) is the update without one. */
#include "Fusion.h"
#include "bench.h"

typedef struct {
    FusionAhrs ahrs;
    FusionBias bias;
} fusion_state;

static void fusion_init(void *st)
{
    fusion_state *f = st;
    const FusionAhrsSettings ahrs = {
        .sampleRate = (float)BENCH_RATE_HZ,
        .convention = FusionConventionNwu,
        .gain = 0.5f,
        .gyroscopeRange = 2000.0f,
        .accelerationRejection = 10.0f,
        .magneticRejection = 10.0f,
        .rejectionTimeout = 5.0f,
    };
    const FusionBiasSettings bias = {
        .sampleRate = (float)BENCH_RATE_HZ,
        .stationaryThreshold = fusionBiasDefaultSettings.stationaryThreshold,
        .stationaryPeriod = fusionBiasDefaultSettings.stationaryPeriod,
    };
    FusionAhrsInitialise(&f->ahrs);
    FusionAhrsSetSettings(&f->ahrs, &ahrs);
    FusionBiasInitialise(&f->bias);
    FusionBiasSetSettings(&f->bias, &bias);
}

static FusionVector vec(const float v[3])
{
    FusionVector r = {.array = {v[0], v[1], v[2]}};
    return r;
}

static void fusion_6d(void *st, const bench_sample *s)
{
    fusion_state *f = st;
    FusionVector gyro = FusionBiasUpdate(&f->bias, vec(s->gyro_dps));
    FusionAhrsUpdateNoMagnetometer(&f->ahrs, gyro, vec(s->accel_g));
}

static void fusion_9d(void *st, const bench_sample *s)
{
    fusion_state *f = st;
    FusionVector gyro = FusionBiasUpdate(&f->bias, vec(s->gyro_dps));
    if (s->mag_new) {
        FusionAhrsUpdate(&f->ahrs, gyro, vec(s->accel_g), vec(s->mag_ut));
    } else {
        FusionAhrsUpdateNoMagnetometer(&f->ahrs, gyro, vec(s->accel_g));
    }
}

static void fusion_quat(const void *st, uint32_t out[4])
{
    FusionQuaternion q = FusionAhrsGetQuaternion(&((const fusion_state *)st)->ahrs);
    for (int i = 0; i < 4; i++) {
        out[i] = bench_f32_bits(q.array[i]);
    }
}

const bench_case bench_cases_fusion[] = {
    {"fusion", "6d", "f32", sizeof(fusion_state), fusion_init, fusion_6d, fusion_quat},
    {"fusion", "9d", "f32", sizeof(fusion_state), fusion_init, fusion_9d, fusion_quat},
    {0},
};
