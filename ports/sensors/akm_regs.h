/* SPDX-License-Identifier: MIT */
/**
 * @file akm_regs.h
 * @brief Register maps of the AKM magnetometers inside two 9-axis parts: the AK8963 of the
 *        MPU-9250 and the AK09916 of the ICM-20948 (the subset the drivers and the emulated
 *        parts use).
 *
 * Sources:
 *   [AK8963] AK8963 datasheet, MS1356-E-02 (2013/10): section 6.3 (operation modes, 100 us
 *            in power-down before another mode), 6.4.3.2 (magnetic sensor overflow:
 *            |X| + |Y| + |Z| >= 4912 uT sets HOFL), 6.4.6 (fuse ROM access mode), 8.1-8.3
 *            (register map and descriptions; 8.3.11: sensitivity adjustment
 *            Hadj = H * ((ASA - 128) * 0.5 / 128 + 1)), table 8.3 (0.15 uT/LSB 16-bit,
 *            0.6 uT/LSB 14-bit; +-32760 / +-8190 counts).
 *   [DS20948] ICM-20948 datasheet DS-000189 rev 1.3, section 3.3 (magnetometer: 0.15 uT/LSB,
 *            16 bit, 100 Hz), 12-13 (AK09916 register map and descriptions: WIA2 0x09, ST1,
 *            HXL..HZH, ST2, CNTL2 modes, CNTL3 SRST). The AK09916 has no fuse ROM.
 * Both output little-endian two's complement; reading ST2 ends a data read (DRDY and DOR
 * clear), so a read always runs from ST1 to ST2.
 * The I2C address: the AK8963 in the MPU-9250 and the AK09916 are at 0x0C on the part's
 * auxiliary bus (PS-MPU-9250A-01 section 7.14; DS20948 section 12).
 */
#ifndef QIMU_AKM_REGS_H
#define QIMU_AKM_REGS_H

#define AKM_I2C_ADDR 0x0Cu

/* AK8963 */
#define AK8963_WIA         0x00 /**< device ID 0x48 */
#define AK8963_ST1         0x02 /**< DOR bit 1, DRDY bit 0 */
#define AK8963_HXL         0x03 /**< HXL, HXH, HYL, HYH, HZL, HZH */
#define AK8963_ST2         0x09 /**< BITM bit 4, HOFL bit 3 */
#define AK8963_CNTL1       0x0A /**< BIT bit 4 (1: 16-bit), MODE bits 3:0 */
#define AK8963_CNTL2       0x0B /**< SRST bit 0 */
#define AK8963_ASAX        0x10 /**< ASAX, ASAY, ASAZ: fuse ROM, read in fuse ROM access mode */
#define AK8963_WIA_VALUE   0x48u
#define AK8963_BLOCK_BYTES 8u /**< ST1 .. ST2 */

#define AK8963_MODE_POWER_DOWN 0x00u
#define AK8963_MODE_CONT2      0x06u /**< continuous measurement mode 2: 100 Hz */
#define AK8963_MODE_FUSE_ROM   0x0Fu
#define AK8963_MODE_MASK       0x0Fu
#define AK8963_BIT_16          0x10u

/* AK09916 */
#define AK09916_WIA2        0x01 /**< device ID 0x09 */
#define AK09916_ST1         0x10 /**< DOR bit 1, DRDY bit 0 */
#define AK09916_HXL         0x11 /**< HXL .. HZH, then TMPS (dummy) at 0x17 */
#define AK09916_ST2         0x18 /**< HOFL bit 3 */
#define AK09916_CNTL2       0x31 /**< MODE bits 4:0 */
#define AK09916_CNTL3       0x32 /**< SRST bit 0 */
#define AK09916_WIA2_VALUE  0x09u
#define AK09916_BLOCK_BYTES 9u /**< ST1 .. ST2 */

#define AK09916_MODE_POWER_DOWN 0x00u
#define AK09916_MODE_CONT4      0x08u /**< continuous measurement mode 4: 100 Hz */
#define AK09916_MODE_MASK       0x1Fu

/* Common bits */
#define AKM_ST1_DRDY 0x01u
#define AKM_ST1_DOR  0x02u
#define AKM_ST2_HOFL 0x08u
#define AKM_ST2_BITM 0x10u /**< AK8963: the output width (1: 16-bit) of this reading */
#define AKM_SRST     0x01u

#define AKM_UT_PER_LSB_16 0.15f  /**< [AK8963] table 8.3, [DS20948] table 3 */
#define AKM_RATE_HZ       100.0f /**< the continuous mode the drivers select */

#endif /* QIMU_AKM_REGS_H */
