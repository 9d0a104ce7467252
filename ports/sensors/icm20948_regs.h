/* SPDX-License-Identifier: MIT */
/**
 * @file icm20948_regs.h
 * @brief Register map of the TDK InvenSense ICM-20948 (the subset the driver and the emulated
 *        part use). Its AK09916 magnetometer: akm_regs.h.
 *
 * Source: [DS20948] ICM-20948 datasheet DS-000189 rev 1.3: section 3.1-3.2 (sensitivities,
 * start-up times), 7 (register map per user bank), 8-11 (register descriptions of banks 0-3,
 * cited by name), 12-13 (the magnetometer).
 * Registers are in four user banks chosen by REG_BANK_SEL (0x7F in every bank). Multi-byte
 * outputs are big-endian, two's complement. Data: accel X Y Z, gyro X Y Z, temperature, then
 * the auxiliary master's EXT_SLV_SENS_DATA_00..23 (bank 0, 0x2D .. 0x52).
 */
#ifndef QIMU_ICM20948_REGS_H
#define QIMU_ICM20948_REGS_H

#define ICM20_REG_BANK_SEL 0x7F /**< USER_BANK bits 5:4 */

/* Bank 0 */
#define ICM20_WHO_AM_I   0x00
#define ICM20_USER_CTRL  0x03 /**< I2C_MST_EN bit 5 */
#define ICM20_LP_CONFIG  0x05 /**< I2C_MST_CYCLE 6, ACCEL_CYCLE 5, GYRO_CYCLE 4 (reset 0x40) */
#define ICM20_PWR_MGMT_1 0x06 /**< DEVICE_RESET 7, SLEEP 6, CLKSEL 2:0 (reset 0x41) */
#define ICM20_PWR_MGMT_2 0x07 /**< DISABLE_ACCEL 5:3, DISABLE_GYRO 2:0 */
#define ICM20_INT_PIN_CFG                                                                          \
    0x0F                                /**< INT1_ACTL 7, INT1_OPEN 6, INT1_LATCH_EN 5,            \
                                             INT_ANYRD_2CLEAR 4, BYPASS_EN 1 */
#define ICM20_INT_ENABLE_1         0x11 /**< RAW_DATA_0_RDY_EN bit 0 */
#define ICM20_I2C_MST_STATUS       0x17 /**< I2C_SLV0_NACK bit 0 */
#define ICM20_INT_STATUS_1         0x1A /**< RAW_DATA_0_RDY_INT bit 0 */
#define ICM20_ACCEL_XOUT_H         0x2D
#define ICM20_GYRO_XOUT_H          0x33
#define ICM20_TEMP_OUT_H           0x39
#define ICM20_TEMP_OUT_L           0x3A /**< last data register */
#define ICM20_EXT_SLV_SENS_DATA_00 0x3B

/* Bank 1: factory self-test codes */
#define ICM20_B1_SELF_TEST_X_GYRO  0x02 /**< X, Y, Z gyro at 0x02 .. 0x04 */
#define ICM20_B1_SELF_TEST_X_ACCEL 0x0E /**< X, Y, Z accel at 0x0E .. 0x10 */

/* Bank 2 */
#define ICM20_B2_GYRO_SMPLRT_DIV    0x00 /**< gyro ODR = 1.1 kHz / (1 + GYRO_SMPLRT_DIV) */
#define ICM20_B2_GYRO_CONFIG_1      0x01 /**< GYRO_DLPFCFG 5:3, GYRO_FS_SEL 2:1, FCHOICE 0 */
#define ICM20_B2_GYRO_CONFIG_2      0x02 /**< XGYRO_CTEN 5, YGYRO_CTEN 4, ZGYRO_CTEN 3 (self-test) */
#define ICM20_B2_ODR_ALIGN_EN       0x09 /**< ODR_ALIGN_EN bit 0 */
#define ICM20_B2_ACCEL_SMPLRT_DIV_1 0x10 /**< ACCEL_SMPLRT_DIV[11:8] */
#define ICM20_B2_ACCEL_SMPLRT_DIV_2 0x11 /**< ACCEL_SMPLRT_DIV[7:0]: 1.125 kHz / (1 + div) */
#define ICM20_B2_ACCEL_CONFIG_2     0x15 /**< AX_ST_EN 4, AY_ST_EN 3, AZ_ST_EN 2 (self-test) */
#define ICM20_B2_ACCEL_CONFIG       0x14 /**< ACCEL_DLPFCFG 5:3, ACCEL_FS_SEL 2:1, FCHOICE 0 */

/* Bank 3: the auxiliary I2C master */
#define ICM20_B3_I2C_MST_CTRL  0x01 /**< I2C_MST_P_NSR 4, I2C_MST_CLK 3:0 */
#define ICM20_B3_I2C_SLV0_ADDR 0x03 /**< I2C_SLV0_RNW bit 7, I2C_ID_0 6:0 */
#define ICM20_B3_I2C_SLV0_REG  0x04
#define ICM20_B3_I2C_SLV0_CTRL 0x05 /**< I2C_SLV0_EN 7, I2C_SLV0_LENG 3:0 */

#define ICM20_WHO_AM_I_VALUE    0xEAu
#define ICM20_PWR1_DEVICE_RESET 0x80u
#define ICM20_PWR1_SLEEP        0x40u
#define ICM20_PWR1_CLKSEL_AUTO  0x01u /**< the best available clock (PLL when ready) */
#define ICM20_PWR1_RESET_VALUE  0x41u
#define ICM20_USER_I2C_MST_EN   0x20u
#define ICM20_INT_ACTL_LOW      0x80u
#define ICM20_INT_OPEN_DRAIN    0x40u
#define ICM20_INT_ANYRD_2CLEAR  0x10u
#define ICM20_INT_BYPASS_EN     0x02u
#define ICM20_RAW_DATA_RDY      0x01u
#define ICM20_FCHOICE           0x01u /**< GYRO_FCHOICE / ACCEL_FCHOICE: the DLPF in use */
#define ICM20_I2C_MST_CLK_345K  0x07u /**< the value DS20948 recommends (345.6 kHz, max 400) */
#define ICM20_I2C_SLV_READ      0x80u
#define ICM20_I2C_SLV_EN        0x80u
#define ICM20_DATA_BYTES        14u /**< accel, gyro, temperature */

#define ICM20_GYRO_RATE_HZ  1100.0f /**< internal rates with the DLPF on (GYRO_SMPLRT_DIV, */
#define ICM20_ACCEL_RATE_HZ 1125.0f /**< ACCEL_SMPLRT_DIV register descriptions) */

#endif /* QIMU_ICM20948_REGS_H */
