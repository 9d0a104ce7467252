/* SPDX-License-Identifier: MIT */
/**
 * @file sensor.h
 * @brief Register-level IMU drivers over a tiny bus interface: no OS, no heap, no stdio.
 *
 * A driver talks to its part only through a qimu_bus (read a run of registers, write one
 * register, wait). A port supplies the bus: ports/linux wraps i2c-dev, firmware wraps its I2C
 * peripheral, the tests wrap an emulated part. Retries, back-off and error counting belong to
 * the bus implementation; a driver passes a bus error up unchanged.
 *
 * Samples come out in SI units in the sensor's own axes (conventions.h): gyro rad/s, accel
 * m/s^2 (specific force), mag uT, temperature degC.
 */
#ifndef QIMU_SENSOR_H
#define QIMU_SENSOR_H

#include <stddef.h>
#include <stdint.h>

/** @name Status codes (0 = success; bus errors are negative and passed through as is). */
/**@{*/
#define QIMU_SENSOR_OK              0
#define QIMU_BUS_ERR_IO             -1  /**< transfer failed (EIO, arbitration lost, ...) */
#define QIMU_BUS_ERR_NACK           -2  /**< no device answered at the address (ENXIO) */
#define QIMU_BUS_ERR_TIMEOUT        -3  /**< the transfer timed out (ETIMEDOUT) */
#define QIMU_BUS_ERR_SHORT          -4  /**< fewer bytes than asked for */
#define QIMU_SENSOR_ERR_ID          -10 /**< WHO_AM_I does not match the part */
#define QIMU_SENSOR_ERR_CONFIG      -11 /**< rate or full scale not supported by the part */
#define QIMU_SENSOR_ERR_NO_DATA     -12 /**< no new sample is ready */
#define QIMU_SENSOR_ERR_SELFTEST    -13 /**< self-test response outside the datasheet limits */
#define QIMU_SENSOR_ERR_OVERFLOW    -14 /**< the FIFO overflowed: samples were lost, FIFO reset */
#define QIMU_SENSOR_ERR_UNSUPPORTED -15 /**< the part has no such feature (e.g. no FIFO) */
#define QIMU_SENSOR_ERR_ARG         -16 /**< bad argument (NULL, not probed, not configured) */
/**@}*/

/** Longest read a driver asks for in one read_regs call: the SMBus I2C-block limit, so that a
 *  bus that can only do SMBus never has to split a read (a FIFO data register does not
 *  auto-increment, so a split at reg + 32 would read the wrong register). */
#define QIMU_BUS_MAX_READ 32

/** The bus a driver uses. All functions return QIMU_SENSOR_OK or a negative QIMU_BUS_ERR_*. */
typedef struct {
    /** Read len bytes (1 ... QIMU_BUS_MAX_READ) starting at register reg of the 7-bit address
     *  addr in one transfer (the part auto-increments the register address). */
    int (*read_regs)(void *ctx, uint8_t addr, uint8_t reg, uint8_t *buf, size_t len);
    /** Write one register. */
    int (*write_reg)(void *ctx, uint8_t addr, uint8_t reg, uint8_t value);
    /** Wait at least us microseconds (reset and self-test settling times). */
    void (*delay_us)(void *ctx, uint32_t us);
    void *ctx; /**< passed to every call */
} qimu_bus;

/* ------------------------------------------------------------------------------------------ */
/* Driver API                                                                                  */
/* ------------------------------------------------------------------------------------------ */

/*
 * Usage (every call returns QIMU_SENSOR_OK or a negative status code):
 *
 *     qimu_sensor dev;
 *     qimu_sensor_config cfg;
 *     qimu_sensor_sample s;
 *     qimu_sensor_init(&dev, &bus, 0x68, qimu_sensor_driver_find("mpu6050")); // NULL: detect
 *     rc = qimu_sensor_probe(&dev);                // WHO_AM_I (detects the part if no driver)
 *     qimu_sensor_config_default(&cfg);
 *     cfg.odr_hz = 200.0f;
 *     rc = qimu_sensor_configure(&dev, &cfg);      // reset, full scales, rate, interrupt, FIFO
 *     for (;;) {
 *         rc = qimu_sensor_data_ready(&dev);       // polling; or wait for the INT pin
 *         if (rc == QIMU_SENSOR_ERR_NO_DATA) continue;
 *         rc = qimu_sensor_read(&dev, &s);         // burst read + conversion to SI
 *     }
 *
 * The handle is caller-owned; drivers keep no state anywhere else (reentrant, one handle per
 * device). Members of qimu_sensor are readable (scale factors, the applied configuration);
 * only the functions below change them.
 */

/** Parts a driver exists for (qimu_sensor_driver.part). */
typedef enum {
    QIMU_PART_NONE = 0,
    QIMU_PART_MPU6050,   /**< InvenSense MPU-6050 / MPU-6000 (WHO_AM_I 0x68) */
    QIMU_PART_MPU6500,   /**< InvenSense MPU-6500 (WHO_AM_I 0x70) */
    QIMU_PART_ICM42688P, /**< TDK InvenSense ICM-42688-P (WHO_AM_I 0x47) */
    QIMU_PART_LSM6DSOX,  /**< ST LSM6DSOX (WHO_AM_I 0x6C at 0x0F), optionally with a LIS3MDL */
    QIMU_PART_MPU9250,   /**< InvenSense MPU-9250 (WHO_AM_I 0x71) with its AK8963 magnetometer */
    QIMU_PART_ICM20948   /**< TDK InvenSense ICM-20948 (WHO_AM_I 0xEA at 0x00, bank 0) with its
                              AK09916 magnetometer */
} qimu_sensor_part;

/** What a program asks the part to do (qimu_sensor_config_default() gives the defaults). */
typedef struct {
    /** Output data rate [Hz]. The driver runs the part at the nearest rate it supports and
     *  fails with QIMU_SENSOR_ERR_CONFIG when that is more than 5 % away; the rate actually
     *  used is in qimu_sensor.config.odr_hz after qimu_sensor_configure(). The driver also
     *  chooses the digital low-pass filter (bandwidth at most half the rate). Default: 100. */
    float odr_hz;
    /** Gyro full scale [deg/s], one the part has exactly (250, 500, 1000, 2000; ICM-42688-P
     *  also 15.625 ... 125, LSM6DSOX also 125). Default: 2000. */
    float gyro_range_dps;
    /** Accelerometer full scale [g]: 2, 4, 8 or 16. Default: 16. */
    float accel_range_g;
    /** 1: each new sample pulses the INT (INT1) pin, active high, push-pull; 0: data-ready is
     *  not routed to the pin and the program polls qimu_sensor_data_ready(). The MPU parts set
     *  their status bit only for an enabled interrupt, which also drives the pin: with 0 it is
     *  made open-drain active-low, so an unconnected or pulled-up pin stays quiet. Default: 1. */
    int drdy_int;
    /** 1: gyro + accel (+ temperature) samples go into the FIFO, read with
     *  qimu_sensor_fifo_read(); QIMU_SENSOR_ERR_UNSUPPORTED on a part without a FIFO driver.
     *  Default: 0. */
    int fifo;
} qimu_sensor_config;

/** One sample in SI units, sensor axes (conventions.h). */
typedef struct {
    float gyro_rad_s[3]; /**< angular rate [rad/s] */
    float accel_m_s2[3]; /**< specific force [m/s^2] (+1 g up at rest) */
    float mag_ut[3];     /**< magnetic field [uT]; 0 when has_mag is 0 */
    int has_mag;         /**< 1 when mag_ut holds a new magnetometer sample */
    float temp_c;        /**< die temperature [degC] */
} qimu_sensor_sample;

/** What qimu_sensor_self_test() measured (for logs and tests). */
typedef struct {
    float gyro_response_dps[3]; /**< output with self-test on minus off [deg/s] */
    float accel_response_g[3];  /**< output with self-test on minus off [g] */
    float gyro_factory_dps[3];  /**< factory (OTP) response [deg/s]; 0 when the part has none */
    float accel_factory_g[3];   /**< factory (OTP) response [g]; 0 when the part has none */
    float gyro_ratio[3];        /**< response / factory (0 when there is no factory value) */
    float accel_ratio[3];       /**< response / factory (0 when there is no factory value) */
    int gyro_pass;              /**< 1 when every gyro axis is within the datasheet limits */
    int accel_pass;             /**< 1 when every accel axis is within the datasheet limits */
    float mag_response_ut[3];   /**< magnetometer output with self-test on minus off [uT] */
    int mag_tested;             /**< 1 when a magnetometer was tested */
    int mag_pass;               /**< 1 when every mag axis is within the limits (or untested) */
} qimu_sensor_selftest;

typedef struct qimu_sensor qimu_sensor;

/** A driver: the part's identity and its verbs (called through the qimu_sensor_* wrappers). */
typedef struct {
    const char *name;        /**< "mpu6050", "mpu6500", "icm42688", "lsm6dsox",
                                  "lsm6dsox+lis3mdl", "mpu9250", "icm20948" (for --sensor
                                  options) */
    const char *description; /**< e.g. "InvenSense MPU-6050" */
    qimu_sensor_part part;
    uint8_t whoami_reg; /**< register holding the identity */
    uint8_t whoami;     /**< its value */
    uint8_t addr[2];    /**< 7-bit I2C addresses the part answers at (AD0 low, high) */
    int has_fifo;       /**< 1 when fifo_read is implemented */
    int (*configure)(qimu_sensor *dev, const qimu_sensor_config *cfg);
    int (*data_ready)(qimu_sensor *dev);
    int (*read)(qimu_sensor *dev, qimu_sensor_sample *out);
    int (*fifo_read)(qimu_sensor *dev, qimu_sensor_sample *out, size_t max, size_t *n);
    int (*self_test)(qimu_sensor *dev, qimu_sensor_selftest *result);
    uint8_t mag_addr; /**< default address of the companion magnetometer (0: none) */
    /** Called before the identity is read, in probe and in detection, or NULL: puts a part
     *  with register banks in the bank of its identity (a configuration cut short, or a
     *  program stopped in the middle of one, can leave it in another). */
    int (*prepare)(qimu_sensor *dev);
} qimu_sensor_driver;

/** Device handle (caller-owned; fill with qimu_sensor_init()). */
struct qimu_sensor {
    qimu_bus bus;                  /**< copy of the bus given to qimu_sensor_init() */
    uint8_t addr;                  /**< 7-bit I2C address */
    const qimu_sensor_driver *drv; /**< the part's driver (set by probe when detecting) */
    int probed;                    /**< 1 after a successful qimu_sensor_probe() */
    int configured;                /**< 1 after a successful qimu_sensor_configure() */
    qimu_sensor_config config;     /**< as applied (odr_hz: the rate the part runs at) */
    float gyro_rad_s_per_lsb;      /**< gyro scale factor at the configured full scale */
    float accel_m_s2_per_lsb;      /**< accel scale factor at the configured full scale */
    float temp_c_per_lsb;          /**< temperature = raw * temp_c_per_lsb + temp_offset_c */
    float temp_offset_c;
    uint8_t fifo_packet_bytes; /**< bytes per FIFO record (0: FIFO off) */
    uint8_t mag_addr;          /**< companion magnetometer's address (0: none; from the driver,
                                    may be changed between qimu_sensor_init() and probe) */
    float mag_ut_per_lsb;      /**< magnetometer scale factor (nominal, before mag_adjust) */
    /** Per-axis sensitivity adjustment of the magnetometer, in its own axes, already applied
     *  to mag_ut (the AK8963's fuse-ROM ASA: (ASA - 128) * 0.5 / 128 + 1); 1 when the part
     *  has none. Set by qimu_sensor_configure(). */
    float mag_adjust[3];
    /** Magnetometer readings dropped because the part flagged a magnetic sensor overflow
     *  (AK8963 / AK09916 ST2.HOFL: the reading is not correct); since qimu_sensor_init(). */
    uint32_t mag_overflows;
    /** Magnetometer readings dropped because the part's I2C master got no answer from the
     *  magnetometer (MPU-9250 I2C_MST_STATUS.I2C_SLV0_NACK: the data is an old copy). */
    uint32_t mag_read_errors;
    /** Rate of new magnetometer readings as configured [Hz] when it is below the sample rate
     *  (has_mag set on some samples only): what qimu_cf_config_f32.mag_rate_hz wants. 0 when
     *  there is no magnetometer, the FIFO is on (no magnetometer readings), or it has a new
     *  reading for every sample (its rate at or above config.odr_hz). Set by
     *  qimu_sensor_configure(). */
    float mag_rate_hz;
};

/** Drivers compiled in, NULL-terminated, in detection order. */
extern const qimu_sensor_driver *const qimu_sensor_drivers[];

/**
 * @brief The driver named name ("mpu6050", "mpu6500", "icm42688", "lsm6dsox",
 *        "lsm6dsox+lis3mdl", "mpu9250", "icm20948"; "icm42688p" also works).
 * @return the driver, or NULL when there is none by that name (or name is NULL)
 */
const qimu_sensor_driver *qimu_sensor_driver_find(const char *name);

/** @brief Fills cfg with the defaults documented in qimu_sensor_config. */
void qimu_sensor_config_default(qimu_sensor_config *cfg);

/**
 * @brief Prepares a handle (no bus traffic).
 * @param[out] dev  handle
 * @param[in]  bus  the bus (copied)
 * @param[in]  addr 7-bit I2C address (InvenSense parts 0x68 or 0x69, LSM6DSOX 0x6A or 0x6B)
 * @param[in]  drv  the part's driver, or NULL to detect it in qimu_sensor_probe()
 * @return QIMU_SENSOR_OK, QIMU_SENSOR_ERR_ARG when dev or bus or a bus function is NULL
 */
int qimu_sensor_init(qimu_sensor *dev, const qimu_bus *bus, uint8_t addr,
                     const qimu_sensor_driver *drv);

/**
 * @brief Reads WHO_AM_I and checks it against the driver; without a driver, tries every
 *        driver of qimu_sensor_drivers in order and keeps the first that matches.
 * @return QIMU_SENSOR_OK; QIMU_SENSOR_ERR_ID when the identity does not match (no driver
 *         matches); a bus error as returned by the bus (NACK: nothing at the address).
 *         Clears dev->configured: a re-probed part must be configured again.
 */
int qimu_sensor_probe(qimu_sensor *dev);

/**
 * @brief Resets the part and applies cfg: wakes it, sets full scales (and the scale factors
 *        of dev), output data rate and low-pass filter, the data-ready interrupt and the FIFO.
 *        Safe to call again after the part was reset or power-cycled.
 * @return QIMU_SENSOR_OK; QIMU_SENSOR_ERR_ARG when not probed; QIMU_SENSOR_ERR_CONFIG when a
 *         full scale or the rate is not supported (nothing is written then);
 *         QIMU_SENSOR_ERR_UNSUPPORTED for cfg->fifo on a part without FIFO support;
 *         QIMU_SENSOR_ERR_ID when the part no longer identifies itself after the reset;
 *         a bus error.
 */
int qimu_sensor_configure(qimu_sensor *dev, const qimu_sensor_config *cfg);

/**
 * @brief Whether a new sample is ready, from the part's data-ready status bit (for polling).
 *        Reading the status clears it on these parts: call once per sample, then
 *        qimu_sensor_read().
 * @return QIMU_SENSOR_OK when a new sample is ready, QIMU_SENSOR_ERR_NO_DATA when not,
 *         QIMU_SENSOR_ERR_ARG when not configured, or a bus error.
 */
int qimu_sensor_data_ready(qimu_sensor *dev);

/**
 * @brief Burst-reads the data registers (one transfer, so the sample is consistent) and
 *        converts them: gyro [rad/s], accel [m/s^2], temperature [degC]. The read clears the
 *        part's data-ready status (the InvenSense parts without the FIFO: INT_STATUS is read
 *        in the same burst; the LSM6DSOX: reading the outputs clears it), so that after a
 *        read on the INT pin a qimu_sensor_data_ready() announces only a newer sample.
 * @param[out] out the sample (unchanged on error)
 * @return QIMU_SENSOR_OK, QIMU_SENSOR_ERR_ARG when not configured, or a bus error.
 */
int qimu_sensor_read(qimu_sensor *dev, qimu_sensor_sample *out);

/**
 * @brief Reads up to max samples from the FIFO (configured with cfg.fifo = 1), oldest first.
 * @param[out] out array of max samples
 * @param[out] n   number of samples stored in out (0 on error)
 * @return QIMU_SENSOR_OK (n >= 1); QIMU_SENSOR_ERR_NO_DATA when the FIFO is empty;
 *         QIMU_SENSOR_ERR_OVERFLOW when the FIFO had overflowed (it is reset, n is 0, the next
 *         call reads new samples); QIMU_SENSOR_ERR_UNSUPPORTED when the part has no FIFO or it
 *         is not enabled; QIMU_SENSOR_ERR_ARG; a bus error (when it comes after some records
 *         were read, QIMU_SENSOR_OK with those; the records of the failed read are lost).
 *         Reads at most two records per bus transfer (QIMU_BUS_MAX_READ).
 */
int qimu_sensor_fifo_read(qimu_sensor *dev, qimu_sensor_sample *out, size_t max, size_t *n);

/**
 * @brief Runs the part's datasheet self-test (the part must be at rest), then restores the
 *        configuration of the last qimu_sensor_configure() (or the defaults if none).
 *        Takes a few hundred milliseconds of dev->bus.delay_us.
 * @param[out] result what was measured (may be NULL)
 * @return QIMU_SENSOR_OK when gyro and accel (and a magnetometer, if any) pass;
 *         QIMU_SENSOR_ERR_SELFTEST when an axis is outside the limits; QIMU_SENSOR_ERR_ARG when
 *         not probed; a bus error (of the test, else of restoring the configuration).
 */
int qimu_sensor_self_test(qimu_sensor *dev, qimu_sensor_selftest *result);

/** @brief A short English name of a status code ("ok", "bus: no ACK", ...), never NULL. */
const char *qimu_sensor_strerror(int rc);

#endif /* QIMU_SENSOR_H */
