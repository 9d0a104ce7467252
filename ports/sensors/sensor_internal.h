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
extern const qimu_sensor_driver qimu_sensor_mpu9250;
extern const qimu_sensor_driver qimu_sensor_icm20948;

/**
 * An AKM magnetometer behind a 9-axis part's auxiliary I2C bus (akm.c, akm_regs.h): how to
 * identify, reset and run it, and how its axes map to the part's accelerometer frame.
 */
typedef struct {
    uint8_t id_reg, id;         /**< identity register and value */
    uint8_t st1_reg, block_len; /**< a reading: block_len bytes from ST1 to ST2 */
    uint8_t mode_reg, mode_run; /**< mode register; 16-bit continuous at AKM_RATE_HZ */
    uint8_t srst_reg;           /**< soft reset register (SRST bit 0) */
    uint8_t asa_reg;            /**< first fuse-ROM sensitivity adjustment register, 0: none */
    /** Sensor axis k is the magnetometer's axis |axis[k]| - 1 (0 X, 1 Y, 2 Z), negated when
     *  axis[k] < 0. */
    int8_t axis[3];
} qimu_akm_chip;

extern const qimu_akm_chip qimu_akm_ak8963;  /**< in the MPU-9250 */
extern const qimu_akm_chip qimu_akm_ak09916; /**< in the ICM-20948 */

/**
 * @brief Sets the magnetometer up over the host bus at dev->mag_addr (the part's I2C bypass
 *        must be open): identity, soft reset, the fuse-ROM adjustment into dev->mag_adjust
 *        (1 without one), 16-bit continuous measurement at AKM_RATE_HZ; dev->mag_ut_per_lsb.
 * @return QIMU_SENSOR_OK, QIMU_SENSOR_ERR_ID when the identity does not match, a bus error
 */
int qimu_akm_setup_(qimu_sensor *dev, const qimu_akm_chip *c);

/**
 * @brief One reading (block: ST1 .. ST2 as the part's I2C master fetched them) into out:
 *        has_mag when ST1.DRDY is set and ST2.HOFL is not (an overflow is counted in
 *        dev->mag_overflows), scaled, adjusted and mapped to the accelerometer's axes.
 */
void qimu_akm_convert_(qimu_sensor *dev, const qimu_akm_chip *c, const uint8_t *block,
                       qimu_sensor_sample *out);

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

/** @brief The little-endian two's complement 16-bit value at p. */
int16_t qimu_sensor_le16_(const uint8_t *p);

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
