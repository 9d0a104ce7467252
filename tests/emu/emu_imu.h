/* SPDX-License-Identifier: MIT */
/**
 * @file emu_imu.h
 * @brief Register-level models of the MPU-6050, MPU-6500 and ICM-42688-P for the tests: a
 *        register file where writes take effect, fed with samples (SI units) by a source.
 *
 * Host test code. What is modelled (register map: ports/sensors/mpu6xxx_regs.h and
 * icm42688_regs.h, which cite the datasheets):
 *   - power-on state and soft reset (MPU: PWR_MGMT_1.DEVICE_RESET, asleep after reset;
 *     ICM: DEVICE_CONFIG.SOFT_RESET_CONFIG, sensors off after reset, RESET_DONE status);
 *     factory self-test codes survive resets;
 *   - sample rate: MPU 1 kHz (DLPF_CFG 1..6) or 8 kHz (DLPF_CFG 0, 7) / (1 + SMPLRT_DIV),
 *     MPU-6500 FCHOICE_B bypass at 32 kHz; ICM GYRO_ODR (or ACCEL_ODR with the gyro off);
 *   - full scales: every read of the data registers converts the current sample with the
 *     current full scale (round to nearest, saturate: MPU at -32768 ... 32767, ICM at +-32767
 *     since -32768 marks invalid data), big-endian (ICM: INTF_CONFIG0.SENSOR_DATA_ENDIAN);
 *     an ICM sensor that is off reads -32768;
 *   - data-ready: MPU INT_STATUS.DATA_RDY_INT when INT_ENABLE.DATA_RDY_EN (cleared by reading
 *     INT_STATUS, or by any read with INT_PIN_CFG.INT_RD_CLEAR); ICM INT_STATUS.DATA_RDY_INT
 *     whatever the routing, cleared as INT_CONFIG0.UI_DRDY_INT_CLEAR selects (00 and 01, the
 *     reset value: when the INT_STATUS byte is read; 10: by a read of the sensor data
 *     registers, TEMP_DATA1 .. GYRO_DATA_Z0, at its first such byte, so it clears the flag of
 *     the sample the burst latched and not that of one that becomes ready during the burst
 *     (produce_before_byte); 11: either); its other bits cleared when INT_STATUS is read;
 *     pulses of the INT pin are counted when routed;
 *   - the ICM-42688-P FIFO: packet 3 (16 bytes) per sample, FIFO_COUNT in bytes, FIFO_DATA
 *     without auto-increment (0xFF when empty), stream (oldest overwritten) or stop-on-full
 *     mode, FIFO_FULL status, SIGNAL_PATH_RESET.FIFO_FLUSH;
 *   - the MPU FIFO: the data registers enabled in FIFO_EN in register order, USER_CTRL FIFO_EN
 *     and FIFO_RESET, FIFO_COUNT latched by reading FIFO_COUNTH, FIFO_R_W (the last byte again
 *     when empty), overflow losing the oldest bytes (MPU-6500 CONFIG.FIFO_MODE = 1: the new
 *     ones) with FIFO_OFLOW_INT when enabled;
 *   - self-test: with a self-test bit set, that axis adds the factory response computed from
 *     the part's OTP codes (the datasheet formulas) times st_gyro_scale / st_accel_scale.
 *   - the LSM6DSOX: CTRL1_XL / CTRL2_G rates and full scales, SW_RESET, little-endian outputs,
 *     STATUS_REG XLDA / GDA / TDA cleared when those outputs are read (not by the status
 *     read), INT1 routing, CTRL5_C self-test (+0.5 g per accel axis, +0.15 full scale per
 *     gyro axis, times the scales), its FIFO (a gyro word and an accel word of 7 bytes per
 *     sample, loaded by reading FIFO_DATA_OUT_TAG, DIFF_FIFO, stop-when-full or continuous,
 *     FIFO_OVR_IA, bypass mode empties it); a LIS3MDL beside it (CTRL_REG3 continuous mode, FS,
 *     SOFT_RST, ZYXDA, self-test +2, +2, +0.5 gauss);
 *   - the MPU-9250: an MPU-6500 (WHO_AM_I 0x71) with an AK8963 (emu_ak.h) on its auxiliary
 *     bus at 0x0C: on the host bus in pass-through (INT_PIN_CFG.BYPASS_EN with
 *     USER_CTRL.I2C_MST_EN clear), else not there (NACK); with I2C_MST_EN, slave 0 of the
 *     master (I2C_SLV0_ADDR/REG/CTRL) reads the magnetometer into EXT_SENS_DATA_00.. at every
 *     sample, before data-ready is set (as with I2C_MST_CTRL.WAIT_FOR_ES), I2C_MST_STATUS
 *     SLV0_NACK when nothing answers; DEVICE_RESET leaves the AK8963 as it is (another die);
 *   - the ICM-20948: four register banks (REG_BANK_SEL), WHO_AM_I 0xEA at 0x00, PWR_MGMT_1
 *     (DEVICE_RESET, SLEEP; reset value 0x41), PWR_MGMT_2, gyro rate 1.1 kHz /
 *     (1 + GYRO_SMPLRT_DIV), full scales of GYRO_CONFIG_1 / ACCEL_CONFIG, big-endian accel,
 *     gyro, temperature at 0x2D; INT_STATUS_1.RAW_DATA_0_RDY_INT when INT_ENABLE_1 enables
 *     it, cleared by reading INT_STATUS_1 or, with INT_PIN_CFG.INT_ANYRD_2CLEAR, by any read;
 *     its AK09916 with bypass and master as for the MPU-9250 (bank 3 slave 0, bank 0
 *     EXT_SLV_SENS_DATA_00..); self-test (GYRO_CONFIG_2 / ACCEL_CONFIG_2 bits) with the
 *     factory codes of bank 1 and the MPU-6500's formula. The accelerometer's own rate
 *     (ACCEL_SMPLRT_DIV) is not modelled: each sample has a new accel value.
 *   The magnetometer of the source's samples (sensor axes) is given to the AK in its own
 *   axes: AK8963 (x, y, z) = sensor (y, x, -z), AK09916 (x, y, z) = sensor (x, -y, -z)
 *   (PS-MPU-9250A-01 9.1, DS-000189 10.1).
 * Not modelled: noise, bias, filters, the DMP, the auxiliary I2C master's slaves 1-4 and
 * writes, writing the FIFO; the ICM-20948's FIFO and low-power modes.
 *
 * Time: in EMU_TIME_CLOCKED a sample k >= 1 of a run is due at t_start + k / ODR, where the
 * run starts when the part starts measuring or its rate changes; emu_imu_advance() gives the
 * time. In EMU_TIME_LOCKSTEP a new sample is produced as soon as the previous one has been
 * consumed: its data registers read up to the last one (GYRO_ZOUT_L / GYRO_DATA_Z0), or, with
 * the FIFO on, the FIFO read empty (a LIS3MDL status read alone that finds no new field does
 * the same). A status poll (a read of the status register that does not also cover the data
 * registers) that finds data-ready clear while the current
 * sample is unread (read twice, or held low by a fault) moves on to the next sample, as time
 * would on the part (the unread one counts as overwritten). Each sample takes the next sample
 * of the source.
 */
#ifndef QIMU_EMU_IMU_H
#define QIMU_EMU_IMU_H

#include <stddef.h>
#include <stdint.h>

#include "emu_ak.h"

typedef enum {
    EMU_PART_MPU6050 = 1,
    EMU_PART_MPU6500,
    EMU_PART_ICM42688P,
    EMU_PART_LSM6DSOX,
    EMU_PART_MPU9250,
    EMU_PART_ICM20948
} emu_part;
typedef enum { EMU_TIME_CLOCKED = 0, EMU_TIME_LOCKSTEP } emu_time_mode;

/** One sample the part measures (sensor axes, SI units). */
typedef struct {
    double gyro_rad_s[3];
    double accel_m_s2[3];
    long row;         /**< the source's index of the sample (a trace row), -1 when it has none */
    double mag_ut[3]; /**< a new magnetometer sample when has_mag */
    int has_mag;
} emu_sample;

/** A source of samples: fills out and returns 1, or returns 0 when there are no more. */
typedef int (*emu_source_fn)(void *ctx, emu_sample *out);

/** Counters of what the part saw (never reset by a device reset). */
typedef struct {
    uint64_t produced;     /**< samples taken from the source */
    uint64_t consumed;     /**< samples whose data registers were read (first read) */
    uint64_t overwritten;  /**< samples replaced before being read or queued in the FIFO */
    uint64_t fifo_pushed;  /**< FIFO packets queued */
    uint64_t fifo_dropped; /**< FIFO packets lost to a full FIFO */
    uint64_t status_reads; /**< status polls: reads of the status register (INT_STATUS,
                                STATUS_REG) that do not also read the data registers */
    uint64_t drdy_seen;    /**< status polls that returned data-ready set */
    uint64_t int_pulses;   /**< data-ready pulses on the INT pin (when routed to it) */
    uint64_t resets;       /**< soft resets and power-on resets */
    uint64_t whoami_reads; /**< reads of WHO_AM_I */
} emu_imu_counters;

#define EMU_FIFO_CAP 4096u

typedef struct {
    emu_part part;
    emu_time_mode time_mode;
    emu_source_fn src;
    void *src_ctx;
    int src_ended;           /**< 1 once the source returned 0 */
    uint8_t regs[5][256];    /**< register file per bank (MPU: bank 0 only) */
    uint8_t bank;            /**< ICM REG_BANK_SEL */
    uint8_t ptr;             /**< register pointer (auto-increments) */
    uint8_t st_code_gyro[3]; /**< factory self-test codes (OTP) */
    uint8_t st_code_accel[3];
    double st_gyro_scale; /**< self-test response / factory response (default 1) */
    double st_accel_scale;
    double temp_c;  /**< die temperature reported (default 25) */
    int drdy_force; /**< -1 normal, 0 status reads data-ready clear, 1 set */
    /** ICM-42688-P: -1 (default) nothing; k >= 1: the next read produces one extra sample just
     *  before its byte k (a sample that becomes ready during the burst, after the burst latched
     *  its data and, in mode 10 or 11, its first data byte cleared the flag), then it is -1
     *  again. */
    int produce_before_byte;
    /* sample state */
    emu_sample cur;
    int have_cur, cur_consumed, cur_in_fifo, cur_announced;
    int measuring;
    double now_s, run_start_s, run_odr_hz;
    uint64_t run_samples;
    uint64_t sample_index; /**< 1-based index of cur in the source */
    int latched_gyro[3];   /**< counts of the last read of the data registers */
    int latched_accel[3];
    /* FIFO ring */
    uint8_t fifo[EMU_FIFO_CAP];
    size_t fifo_head, fifo_len;
    uint16_t fifo_timestamp;
    uint8_t fifo_last; /**< last byte read from the FIFO */
    /* LIS3MDL beside an LSM6DSOX (emu_imu_mag_read/write): its own register file; it takes
     * the magnetometer values of the source's samples (at the source's magnetometer rate). */
    uint8_t mag_regs[64];
    uint8_t mag_ptr;
    int mag_inc;
    double mag_cur[3];
    double st_mag_scale; /**< LIS3MDL self-test response / nominal (default 1) */
    emu_ak ak;           /**< the MPU-9250's AK8963 or the ICM-20948's AK09916 */
    emu_imu_counters n;
} emu_imu;

/**
 * @brief Power-on state of part, fed by src. Self-test codes default to mid values; the
 *        caller may change st_code_* and st_*_scale afterwards.
 */
void emu_imu_init(emu_imu *m, emu_part part, emu_time_mode mode, emu_source_fn src, void *ctx);

/** @brief Power-on reset (registers, FIFO, sample state); keeps source, codes, counters. */
void emu_imu_reset(emu_imu *m);

/** @brief Sets the time [s] (EMU_TIME_CLOCKED: produces the samples due) and, in lockstep,
 *         produces the next sample if the current one was consumed. Call before a transfer. */
void emu_imu_advance(emu_imu *m, double now_s);

/** @brief An I2C write: data[0] sets the register pointer, the rest are written from there. */
void emu_imu_write(emu_imu *m, const uint8_t *data, size_t n);

/** @brief An I2C read of n bytes from the register pointer. */
void emu_imu_read(emu_imu *m, uint8_t *buf, size_t n);

/** @brief The sample rate the registers select [Hz] (0 when not measuring). */
double emu_imu_odr_hz(const emu_imu *m);

/** @brief The raw count the part reports for value at scale units_per_lsb (rounding and
 *         saturation of the part). */
int emu_imu_to_counts(const emu_imu *m, double value, double units_per_lsb);

/** @brief Gyro / accel scale of the current configuration [rad/s per LSB], [m/s^2 per LSB]. */
double emu_imu_gyro_scale(const emu_imu *m);
double emu_imu_accel_scale(const emu_imu *m);

/** @brief LIS3MDL transfers (the same semantics as emu_imu_write/read; bit 7 of the register
 *         address asks for auto-increment, as on the part). */
void emu_imu_mag_write(emu_imu *m, const uint8_t *data, size_t n);
void emu_imu_mag_read(emu_imu *m, uint8_t *buf, size_t n);

/** @brief 1 when the host bus reaches the magnetometer beside or inside the part (the LIS3MDL
 *         always; an AK only in pass-through). */
int emu_imu_mag_visible(const emu_imu *m);

/** @brief The part for a name ("mpu6050", "mpu6500", "icm42688", "lsm6dsox", "mpu9250",
 *         "icm20948"), 0 when unknown. */
emu_part emu_part_from_name(const char *name);

#endif /* QIMU_EMU_IMU_H */
