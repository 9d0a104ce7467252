/* SPDX-License-Identifier: MIT */
/**
 * @file mpu6xxx_regs.h
 * @brief Register map of the InvenSense MPU-6050 / MPU-6000 and MPU-6500 (the subset the
 *        driver and the emulated part use).
 *
 * Sources:
 *   [RM6050] MPU-6000/MPU-6050 Register Map and Descriptions, RM-MPU-6000A-00 rev 4.2.
 *   [PS6050] MPU-6000/MPU-6050 Product Specification, PS-MPU-6000A-00 rev 3.4.
 *   [RM6500] MPU-6500 Register Map and Descriptions, RM-MPU-6500A-00 rev 2.1.
 *   [PS6500] MPU-6500 Product Specification, PS-MPU-6500A-01 rev 1.1.
 *   [AN6500] MPU-6500 Accelerometer and Gyroscope Self-Test Implementation, AN-MPU-6500A-02.
 *   [RM9250] MPU-9250 Register Map and Descriptions, RM-MPU-9250A-00 rev 1.6: the MPU-6500's
 *            map plus the auxiliary I2C master (reg 36-54, 73-96, 99-103) and WHO_AM_I 0x71.
 *   [PS9250] MPU-9250 Product Specification, PS-MPU-9250A-01 rev 1.1: 7.13-7.14 (auxiliary
 *            I2C: master mode and pass-through), 9.1 (axes of the magnetometer).
 * Citations name the register description by its decimal register number, as the register maps
 * head them ("RM6050 reg 27" = GYRO_CONFIG, 0x1B, in section 4 of RM6050).
 * Multi-byte outputs are big-endian (high byte at the lower address), two's complement.
 */
#ifndef QIMU_MPU6XXX_REGS_H
#define QIMU_MPU6XXX_REGS_H

/* Self-test codes. MPU-6050 (RM6050 reg 13-16): 0x0D..0x0F hold XA_TEST[4:2] in bits 7:5 and
 * XG_TEST[4:0] in bits 4:0 per axis; 0x10 holds XA/YA/ZA_TEST[1:0] in bits 5:4, 3:2, 1:0.
 * MPU-6500 (RM6500 reg 0-2, 13-15): 0x00..0x02 gyro codes, 0x0D..0x0F accel codes, 8 bits each. */
#define MPU6500_SELF_TEST_X_GYRO  0x00
#define MPU6050_SELF_TEST_X       0x0D
#define MPU6050_SELF_TEST_A       0x10
#define MPU6500_SELF_TEST_X_ACCEL 0x0D

#define MPU_SMPLRT_DIV   0x19 /**< sample rate = internal rate / (1 + SMPLRT_DIV) (RM6050 reg 25) */
#define MPU_CONFIG       0x1A /**< DLPF_CFG bits 2:0 (RM6050 reg 26, RM6500 reg 26) */
#define MPU_GYRO_CONFIG  0x1B /**< XG/YG/ZG_ST bits 7:5, FS_SEL bits 4:3 (RM6050 reg 27) */
#define MPU_ACCEL_CONFIG 0x1C /**< XA/YA/ZA_ST bits 7:5, AFS_SEL bits 4:3 (RM6050 reg 28) */
#define MPU6500_ACCEL_CONFIG2                                                                      \
    0x1D                      /**< ACCEL_FCHOICE_B bit 3, A_DLPF_CFG bits 2:0 (RM6500 reg 29) */
#define MPU_FIFO_EN      0x23 /**< TEMP bit 7, XG 6, YG 5, ZG 4, ACCEL 3 (RM6050 reg 35) */
/* The MPU-9250's auxiliary I2C master (RM9250 reg 36-39, 54, 73). */
#define MPU_I2C_MST_CTRL     0x24 /**< WAIT_FOR_ES bit 6, I2C_MST_CLK bits 3:0 */
#define MPU_I2C_SLV0_ADDR    0x25 /**< I2C_SLV0_RNW bit 7 (1: read), I2C_ID_0 bits 6:0 */
#define MPU_I2C_SLV0_REG     0x26 /**< the slave register the transfer starts at */
#define MPU_I2C_SLV0_CTRL    0x27 /**< I2C_SLV0_EN bit 7, I2C_SLV0_LENG bits 3:0 */
#define MPU_I2C_MST_STATUS   0x36 /**< I2C_SLV0_NACK bit 0 */
#define MPU_EXT_SENS_DATA_00 0x49 /**< what slaves 0-3 read, in slave order (24 bytes) */
#define MPU_INT_PIN_CFG  0x37 /**< RM6050 reg 55 */
#define MPU_INT_ENABLE   0x38 /**< DATA_RDY_EN bit 0 (RM6050 reg 56) */
#define MPU_INT_STATUS   0x3A /**< DATA_RDY_INT bit 0, cleared by reading (RM6050 reg 58) */
#define MPU_ACCEL_XOUT_H 0x3B /**< accel X,Y,Z, temp, gyro X,Y,Z: 14 bytes (RM6050 reg 59-72) */
#define MPU_TEMP_OUT_H   0x41
#define MPU_GYRO_XOUT_H  0x43
#define MPU_GYRO_ZOUT_L  0x48 /**< last data register */
#define MPU_USER_CTRL    0x6A /**< FIFO_EN bit 6, FIFO_RESET bit 2 (RM6050 reg 106) */
#define MPU_PWR_MGMT_1   0x6B /**< DEVICE_RESET bit 7, SLEEP bit 6, CLKSEL 2:0 (RM6050 reg 107) */
#define MPU_PWR_MGMT_2   0x6C
#define MPU_FIFO_COUNTH  0x72 /**< bytes in the FIFO, reading it latches both (RM6050 reg 114) */
#define MPU_FIFO_R_W     0x74 /**< FIFO read port, no auto-increment (RM6050 reg 116) */
#define MPU_WHO_AM_I     0x75 /**< RM6050 reg 117, RM6500 reg 117 */

#define MPU_DATA_BYTES 14u

/* INT_PIN_CFG bits (RM6050 reg 55) */
#define MPU_INT_LEVEL_LOW  0x80u /**< 1: active low */
#define MPU_INT_OPEN_DRAIN 0x40u /**< 1: open drain */
#define MPU_INT_LATCH      0x20u /**< 1: held until cleared; 0: 50 us pulse */
#define MPU_INT_RD_CLEAR   0x10u /**< 1: any read clears the status; 0: only reading INT_STATUS */
#define MPU_INT_BYPASS_EN  0x02u /**< MPU-9250: the auxiliary bus joined to the host bus while
                                      the I2C master is off (RM9250 reg 55) */
#define MPU_INT_DATA_RDY   0x01u /**< INT_ENABLE.DATA_RDY_EN and INT_STATUS.DATA_RDY_INT */
#define MPU_INT_FIFO_OFLOW 0x10u /**< INT_ENABLE.FIFO_OFLOW_EN and INT_STATUS.FIFO_OFLOW_INT */

#define MPU_USER_FIFO_EN    0x40u
#define MPU_USER_FIFO_RESET 0x04u
#define MPU_USER_I2C_MST_EN 0x20u /**< MPU-9250: the auxiliary I2C master on (RM9250 reg 106) */

/* The master's settings (RM9250 reg 36, 37, 39) */
#define MPU_I2C_MST_WAIT_FOR_ES 0x40u /**< data-ready waits for the slaves' data */
#define MPU_I2C_MST_CLK_400KHZ  13u   /**< I2C_MST_CLK 13: 400 kHz */
#define MPU_I2C_SLV_READ        0x80u /**< I2C_SLVx_RNW */
#define MPU_I2C_SLV_EN          0x80u /**< I2C_SLVx_EN */
#define MPU_I2C_SLV0_NACK       0x01u /**< I2C_MST_STATUS: slave 0 got no answer (reg 54) */
/** FIFO_EN for temperature, gyro X Y Z and accel: 14-byte records laid out as the data
 *  registers 59-72 (written in register order, RM6050 reg 116). */
#define MPU_FIFO_EN_ALL 0xF8u

/* PWR_MGMT_1 bits (RM6050 reg 107) */
#define MPU_PWR1_DEVICE_RESET 0x80u
#define MPU_PWR1_SLEEP        0x40u
#define MPU_PWR1_CLKSEL_PLL_X                                                                      \
    0x01u /**< PLL with the X gyro as reference (recommended, PS6050 6.4) */
#define MPU_PWR1_RESET_VALUE 0x40u /**< asleep after power-up and after DEVICE_RESET */

#define MPU6050_WHO_AM_I_VALUE 0x68u /**< RM6050 reg 117 */
#define MPU6500_WHO_AM_I_VALUE 0x70u /**< RM6500 reg 117 */
#define MPU9250_WHO_AM_I_VALUE 0x71u /**< RM9250 reg 117 */

/** MPU-6500 GYRO_CONFIG FCHOICE_B bits 1:0: non-zero bypasses the DLPF (RM6500 reg 27). */
#define MPU6500_FCHOICE_B_MASK 0x03u

#endif /* QIMU_MPU6XXX_REGS_H */
