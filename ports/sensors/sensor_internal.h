/* SPDX-License-Identifier: MIT */
/**
 * @file sensor_internal.h
 * @brief Helpers shared by the drivers in ports/sensors (not part of the public API).
 */
#ifndef QIMU_SENSOR_INTERNAL_H
#define QIMU_SENSOR_INTERNAL_H

#include "qimu/conventions.h"
#include "sensor.h"

#define QIMU_DEG_TO_RAD 0.017453292519943295f

/** Samples averaged per self-test phase (AN6500 section 2: 200 samples at 1 kHz). */
#define QIMU_SELFTEST_SAMPLES 200u

/** The drivers (listed in qimu_sensor_drivers). */
extern const qimu_sensor_driver qimu_sensor_mpu6050;
extern const qimu_sensor_driver qimu_sensor_mpu6500;
extern const qimu_sensor_driver qimu_sensor_icm42688;
extern const qimu_sensor_driver qimu_sensor_lsm6dsox;
extern const qimu_sensor_driver qimu_sensor_lsm6dsox_lis3mdl;

/** @brief Reads len bytes from register reg of the device. */
int qimu_sensor_rd_(const qimu_sensor *dev, uint8_t reg, uint8_t *buf, size_t len);

/**
 * @brief Data ready from a status register: reads reg and tests mask.
 * @return QIMU_SENSOR_OK when a bit of mask is set, QIMU_SENSOR_ERR_NO_DATA when none is, or
 *         the bus error of the read.
 */
int qimu_sensor_status_ready_(const qimu_sensor *dev, uint8_t reg, uint8_t mask);

/** @brief Writes one register of the device. */
int qimu_sensor_wr_(const qimu_sensor *dev, uint8_t reg, uint8_t value);

/** @brief Waits us microseconds through the bus. */
void qimu_sensor_delay_(const qimu_sensor *dev, uint32_t us);

/** @brief The big-endian two's complement 16-bit value at p. */
int16_t qimu_sensor_be16_(const uint8_t *p);

/** @brief base^n for n >= 0 by repeated multiplication (no libm). */
float qimu_sensor_powi_(float base, unsigned n);

/**
 * @brief Index of the entry of table (n rates [Hz]) nearest to hz, or -1 when the nearest is
 *        more than 5 % away.
 */
int qimu_sensor_pick_rate_(const float *table, size_t n, float hz);

/**
 * @brief Averages n samples (waiting for each with qimu_sensor_data_ready()), as deg/s and g.
 * @return QIMU_SENSOR_OK, QIMU_BUS_ERR_TIMEOUT when no sample came for 100 sample periods,
 *         or a bus error.
 */
int qimu_sensor_average_(qimu_sensor *dev, unsigned n, float gyro_dps[3], float accel_g[3]);

/** @brief Index of value in table (n full scales), exactly (within 1e-3), or -1. */
int qimu_sensor_fs_index_(const float *table, int n, float value);

/** @brief Writes regs[i][1] to register regs[i][0] of the device at addr, in order; stops at
 *         the first bus error and returns it. */
int qimu_sensor_write_regs_(const qimu_sensor *dev, uint8_t addr, const uint8_t (*regs)[2],
                            size_t n);

/** @brief 1 when x is not zero (factory values are 0 exactly when the part has none). */
int qimu_sensor_nonzero_(float x);

/**
 * @brief The verdict of the TDK InvenSense self-test criteria (AN6500 section 3, and the same
 *        for the ICM-426xx family): |on - off| per axis against the factory values already in
 *        r; gyro ratio > 0.5 (>= 60 deg/s without a factory value) and |offset| <= 20 deg/s;
 *        accel 0.5 < ratio < 1.5 (accel_min_g ... accel_max_g without a factory value).
 *        Fills the responses, ratios and pass flags of r.
 */
void qimu_sensor_st_ratio_(qimu_sensor_selftest *r, const float g_off[3], const float g_on[3],
                           const float a_off[3], const float a_on[3], float accel_min_g,
                           float accel_max_g);

#endif /* QIMU_SENSOR_INTERNAL_H */
