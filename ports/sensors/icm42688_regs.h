/* SPDX-License-Identifier: MIT */
/**
 * @file icm42688_regs.h
 * @brief Register map of the TDK InvenSense ICM-42688-P (the subset the driver and the
 *        emulated part use).
 *
 * Source: [DS42688] ICM-42688-P Datasheet, DS-000347 rev 1.6: section 6 (FIFO), 12 (power
 * modes), 13-14 (register map and descriptions, user banks 0-2; cited by register name). Self-test
 * limits: TDK InvenSense eMD self-test procedure for the ICM-426xx family (no numeric limits in the
 * datasheet). Sensor data are big-endian after reset (INTF_CONFIG0 SENSOR_DATA_ENDIAN = 1).
 */
#ifndef QIMU_ICM42688_REGS_H
#define QIMU_ICM42688_REGS_H

/* User bank 0 */
#define ICM_DEVICE_CONFIG      0x11 /**< SOFT_RESET_CONFIG bit 0; wait 1 ms after */
#define ICM_INT_CONFIG         0x14 /**< INT1_MODE bit 2, INT1_DRIVE bit 1, INT1_POLARITY bit 0 */
#define ICM_FIFO_CONFIG        0x16 /**< FIFO_MODE bits 7:6: 0 bypass, 1 stream, 2/3 stop-on-full */
#define ICM_TEMP_DATA1         0x1D /**< temp, accel X,Y,Z, gyro X,Y,Z: 14 bytes */
#define ICM_ACCEL_DATA_X1      0x1F
#define ICM_GYRO_DATA_X1       0x25
#define ICM_GYRO_DATA_Z0       0x2A /**< last data register */
#define ICM_INT_STATUS         0x2D /**< bits cleared on reading, as INT_CONFIG0 selects */
#define ICM_FIFO_COUNTH        0x2E /**< bytes in the FIFO, big-endian (FIFO_COUNT_REC = 0) */
#define ICM_FIFO_DATA          0x30 /**< FIFO read port (does not auto-increment) */
#define ICM_SIGNAL_PATH_RESET  0x4B /**< FIFO_FLUSH bit 1 */
#define ICM_INTF_CONFIG0       0x4C
#define ICM_PWR_MGMT0          0x4E /**< GYRO_MODE bits 3:2, ACCEL_MODE bits 1:0; 3 = low noise */
#define ICM_GYRO_CONFIG0       0x4F /**< GYRO_FS_SEL bits 7:5, GYRO_ODR bits 3:0 */
#define ICM_ACCEL_CONFIG0      0x50 /**< ACCEL_FS_SEL bits 7:5, ACCEL_ODR bits 3:0 */
#define ICM_GYRO_ACCEL_CONFIG0 0x52 /**< UI filter bandwidths; reset 0x11 = ODR/4 */
#define ICM_FIFO_CONFIG1       0x5F /**< FIFO_TEMP_EN bit 2, FIFO_GYRO_EN bit 1, FIFO_ACCEL_EN bit 0 */
#define ICM_INT_CONFIG0        0x63 /**< UI_DRDY_INT_CLEAR bits 5:4 (ICM_DRDY_CLEAR_*); reset 0 */
#define ICM_INT_CONFIG1        0x64 /**< INT_ASYNC_RESET bit 4: must be 0 for the INT pins */
#define ICM_INT_SOURCE0        0x65 /**< UI_DRDY_INT1_EN bit 3, RESET_DONE_INT1_EN bit 4 */
#define ICM_SELF_TEST_CONFIG                                                                       \
    0x70                      /**< ACCEL_ST_POWER bit 6, EN_AZ..EN_AX bits 5:3, EN_GZ..GX 2:0      \
                               */
#define ICM_WHO_AM_I     0x75 /**< DS42688 WHO_AM_I */
#define ICM_REG_BANK_SEL 0x76 /**< in every bank */

/* User bank 1 and 2: factory self-test codes, 8 bits per axis (DS42688 register map, banks 1 and 2)
 */
#define ICM_B1_XG_ST_DATA 0x5F
#define ICM_B2_XA_ST_DATA 0x3B

#define ICM_WHO_AM_I_VALUE 0x47u
#define ICM_DATA_BYTES     14u

/* INT_STATUS bits */
#define ICM_INT_RESET_DONE 0x10u
#define ICM_INT_DATA_RDY   0x08u
#define ICM_INT_FIFO_THS   0x04u
#define ICM_INT_FIFO_FULL  0x02u

/* INT_CONFIG0 UI_DRDY_INT_CLEAR (bits 5:4): when DATA_RDY_INT clears. 00 and 01: on the status
 * bit read (INT_STATUS); 10: on a sensor register read; 11: on either. */
#define ICM_DRDY_CLEAR_SHIFT     4u
#define ICM_DRDY_CLEAR_MASK      0x30u
#define ICM_DRDY_CLEAR_ON_STATUS 0x00u
#define ICM_DRDY_CLEAR_ON_DATA   0x20u
#define ICM_DRDY_CLEAR_ON_BOTH   0x30u

/* FIFO (DS42688 section 6): 2048 bytes; packet 3 = header, accel (6), gyro (6), temp (1 byte,
 * degC = raw / 2.07 + 25), timestamp (2) = 16 bytes. Header: bit 7 FIFO empty, bit 6 accel,
 * bit 5 gyro, bit 4 20-bit data, bits 3:2 timestamp (2 = ODR timestamp), bits 1:0 ODR changed. */
#define ICM_FIFO_SIZE          2048u
#define ICM_FIFO_PACKET3_BYTES 16u
#define ICM_FIFO_HDR_EMPTY     0x80u
#define ICM_FIFO_HDR_ACCEL     0x40u
#define ICM_FIFO_HDR_GYRO      0x20u
#define ICM_FIFO_HDR_20BIT     0x10u
#define ICM_FIFO_HDR_TMST_ODR  0x08u

#define ICM_FIFO_MODE_STREAM       0x40u
#define ICM_FIFO_MODE_STOP_ON_FULL 0x80u

#endif /* QIMU_ICM42688_REGS_H */
