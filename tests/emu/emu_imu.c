/* SPDX-License-Identifier: MIT */
/* Register-level models of the MPU-6050, MPU-6500, MPU-9250, ICM-42688-P, ICM-20948 and
 * LSM6DSOX (see emu_imu.h). */
#include "emu_imu.h"

#include <math.h>
#include <string.h>

#include "akm_regs.h"
#include "icm20948_regs.h"
#include "icm42688_regs.h"
#include "lsm6dsox_regs.h"
#include "mpu6xxx_regs.h"

#define G_M_S2     9.80665
#define DEG_TO_RAD 0.017453292519943295

/* Datasheet sensitivities (the same tables as the drivers, from the product specifications). */
static const double mpu_gyro_lsb[4] = {131.0, 65.5, 32.8, 16.4};
static const double mpu_accel_lsb[4] = {16384.0, 8192.0, 4096.0, 2048.0};
static const double icm_gyro_lsb[8] = {16.4, 32.8, 65.5, 131.0, 262.0, 524.3, 1048.6, 2097.2};
static const double icm_accel_lsb[4] = {2048.0, 4096.0, 8192.0, 16384.0};

/* LSM6DSOX sensitivities (DSOX table 2): mdps/LSB per FS_G, mg/LSB per FS_XL (2, 16, 4, 8 g). */
static const double lsm_gyro_mdps[4] = {8.75, 17.5, 35.0, 70.0};
static const double lsm_accel_mg[4] = {0.061, 0.488, 0.122, 0.244};
static const double lsm_gyro_fs[4] = {250.0, 500.0, 1000.0, 2000.0};
/* LIS3MDL LSB/gauss per FS (DS3M table 3). */
static const double lis_lsb_gauss[4] = {6842.0, 3421.0, 2281.0, 1711.0};

static int is_icm(const emu_imu *m)
{
    return m->part == EMU_PART_ICM42688P;
}

static int is_lsm(const emu_imu *m)
{
    return m->part == EMU_PART_LSM6DSOX;
}

static int is_i20(const emu_imu *m)
{
    return m->part == EMU_PART_ICM20948;
}

/* The parts with register banks. */
static int banked(const emu_imu *m)
{
    return is_icm(m) || is_i20(m);
}

/* The MPU-6500's register map: the MPU-6500 itself and the MPU-9250. */
static int is_6500(const emu_imu *m)
{
    return m->part == EMU_PART_MPU6500 || m->part == EMU_PART_MPU9250;
}

/* The status register with the data-ready bit, and the last data register, per part. */
static uint8_t status_reg(const emu_imu *m)
{
    return is_icm(m)   ? ICM_INT_STATUS
           : is_lsm(m) ? LSM_STATUS_REG
           : is_i20(m) ? ICM20_INT_STATUS_1
                       : MPU_INT_STATUS;
}

static uint8_t drdy_bit(const emu_imu *m)
{
    return is_icm(m)   ? ICM_INT_DATA_RDY
           : is_lsm(m) ? LSM_STATUS_GDA
           : is_i20(m) ? ICM20_RAW_DATA_RDY
                       : MPU_INT_DATA_RDY;
}

static uint8_t *r0(emu_imu *m, uint8_t reg)
{
    return &m->regs[0][reg];
}

static uint8_t rd0(const emu_imu *m, uint8_t reg)
{
    return m->regs[0][reg];
}

emu_part emu_part_from_name(const char *name)
{
    if (name == NULL) {
        return 0;
    }
    if (strcmp(name, "mpu6050") == 0 || strcmp(name, "mpu6000") == 0) {
        return EMU_PART_MPU6050;
    }
    if (strcmp(name, "mpu6500") == 0) {
        return EMU_PART_MPU6500;
    }
    if (strcmp(name, "icm42688") == 0 || strcmp(name, "icm42688p") == 0) {
        return EMU_PART_ICM42688P;
    }
    if (strcmp(name, "lsm6dsox") == 0 || strcmp(name, "lsm6dsox+lis3mdl") == 0) {
        return EMU_PART_LSM6DSOX;
    }
    if (strcmp(name, "mpu9250") == 0) {
        return EMU_PART_MPU9250;
    }
    if (strcmp(name, "icm20948") == 0) {
        return EMU_PART_ICM20948;
    }
    return 0;
}

static void load_otp(emu_imu *m)
{
    unsigned k;
    if (m->part == EMU_PART_MPU6050) {
        /* XA_TEST[4:2] in bits 7:5 of 0x0D..0x0F, XG_TEST in bits 4:0, XA_TEST[1:0] in 0x10. */
        uint8_t a_low = 0;
        for (k = 0; k < 3; k++) {
            m->regs[0][MPU6050_SELF_TEST_X + k] =
                (uint8_t)(((m->st_code_accel[k] >> 2) & 0x07u) << 5 | (m->st_code_gyro[k] & 0x1Fu));
            a_low = (uint8_t)(a_low | (m->st_code_accel[k] & 0x03u) << (4u - 2u * k));
        }
        m->regs[0][MPU6050_SELF_TEST_A] = a_low;
    } else if (is_6500(m)) {
        for (k = 0; k < 3; k++) {
            m->regs[0][MPU6500_SELF_TEST_X_GYRO + k] = m->st_code_gyro[k];
            m->regs[0][MPU6500_SELF_TEST_X_ACCEL + k] = m->st_code_accel[k];
        }
    } else if (is_i20(m)) {
        for (k = 0; k < 3; k++) {
            m->regs[1][ICM20_B1_SELF_TEST_X_GYRO + k] = m->st_code_gyro[k];
            m->regs[1][ICM20_B1_SELF_TEST_X_ACCEL + k] = m->st_code_accel[k];
        }
    } else {
        for (k = 0; k < 3; k++) {
            m->regs[1][ICM_B1_XG_ST_DATA + k] = m->st_code_gyro[k];
            m->regs[2][ICM_B2_XA_ST_DATA + k] = m->st_code_accel[k];
        }
    }
}

/* LIS3MDL reset values (DS3M register mapping): 10 Hz, power-down. */
static void mag_reset(emu_imu *m)
{
    memset(m->mag_regs, 0, sizeof m->mag_regs);
    m->mag_regs[LIS3MDL_WHO_AM_I] = LIS3MDL_WHO_AM_I_VALUE;
    m->mag_regs[LIS3MDL_CTRL_REG1] = 0x10;
    m->mag_regs[LIS3MDL_CTRL_REG3] = 0x03;
    m->mag_ptr = 0;
    m->mag_inc = 0;
}

void emu_imu_reset(emu_imu *m)
{
    mag_reset(m);
    if (m->ak.type != EMU_AK_NONE) {
        emu_ak_reset(&m->ak);
    }
    memset(m->regs, 0, sizeof m->regs);
    m->bank = 0;
    m->ptr = 0;
    if (is_icm(m)) {
        /* Reset values (DS42688 register map, bank 0). */
        *r0(m, ICM_INTF_CONFIG0) = 0x30;
        *r0(m, ICM_GYRO_CONFIG0) = 0x06;
        *r0(m, ICM_ACCEL_CONFIG0) = 0x06;
        *r0(m, ICM_GYRO_ACCEL_CONFIG0) = 0x11;
        *r0(m, ICM_INT_CONFIG1) = 0x10;
        *r0(m, ICM_INT_SOURCE0) = 0x10;
        *r0(m, ICM_WHO_AM_I) = ICM_WHO_AM_I_VALUE;
        *r0(m, ICM_INT_STATUS) = ICM_INT_RESET_DONE;
    } else if (is_lsm(m)) {
        *r0(m, LSM_CTRL3_C) = LSM_CTRL3_IF_INC;
        *r0(m, LSM_WHO_AM_I) = LSM_WHO_AM_I_VALUE;
    } else if (is_i20(m)) {
        /* Reset values (DS-000189 section 7): asleep, LP_CONFIG with the master cycled. */
        *r0(m, ICM20_WHO_AM_I) = ICM20_WHO_AM_I_VALUE;
        *r0(m, ICM20_PWR_MGMT_1) = ICM20_PWR1_RESET_VALUE;
        *r0(m, ICM20_LP_CONFIG) = 0x40;
        m->regs[2][ICM20_B2_GYRO_CONFIG_1] = 0x01;
        m->regs[2][ICM20_B2_ACCEL_CONFIG] = 0x01;
    } else {
        *r0(m, MPU_PWR_MGMT_1) = MPU_PWR1_RESET_VALUE;
        *r0(m, MPU_WHO_AM_I) = m->part == EMU_PART_MPU6050   ? MPU6050_WHO_AM_I_VALUE
                               : m->part == EMU_PART_MPU9250 ? MPU9250_WHO_AM_I_VALUE
                                                             : MPU6500_WHO_AM_I_VALUE;
    }
    load_otp(m);
    m->have_cur = 0;
    m->cur_consumed = 0;
    m->cur_in_fifo = 0;
    m->measuring = 0;
    m->run_samples = 0;
    m->run_odr_hz = 0.0;
    m->fifo_head = 0;
    m->fifo_len = 0;
    m->fifo_timestamp = 0;
    m->n.resets++;
}

void emu_imu_init(emu_imu *m, emu_part part, emu_time_mode mode, emu_source_fn src, void *ctx)
{
    unsigned k;
    memset(m, 0, sizeof *m);
    m->part = part;
    m->time_mode = mode;
    m->src = src;
    m->src_ctx = ctx;
    m->st_gyro_scale = 1.0;
    m->st_accel_scale = 1.0;
    m->temp_c = 25.0;
    m->st_mag_scale = 1.0;
    m->drdy_force = -1;
    m->produce_before_byte = -1;
    emu_ak_init(&m->ak, part == EMU_PART_MPU9250    ? EMU_AK8963
                        : part == EMU_PART_ICM20948 ? EMU_AK09916
                                                    : EMU_AK_NONE);
    for (k = 0; k < 3; k++) {
        /* Mid-range codes, different per axis (MPU-6050 codes are 5 bits). */
        m->st_code_gyro[k] = (uint8_t)(part == EMU_PART_MPU6050 ? 14 + k : 150 + 10 * k);
        m->st_code_accel[k] = (uint8_t)(part == EMU_PART_MPU6050 ? 12 + 2 * k : 140 + 12 * k);
    }
    emu_imu_reset(m);
    m->n.resets = 0;
    m->ak.resets = 0;
}

/* ------------------------------------------------------------------------------------------ */
/* Configuration decoded from the registers                                                   */

static int icm_gyro_on(const emu_imu *m)
{
    return ((rd0(m, ICM_PWR_MGMT0) >> 2) & 3u) == 3u;
}

static int icm_accel_on(const emu_imu *m)
{
    return (rd0(m, ICM_PWR_MGMT0) & 3u) >= 2u;
}

static double icm_odr_code_hz(unsigned code)
{
    static const double hz[16] = {0,   32000, 16000, 8000, 4000, 2000,  1000,   200,
                                  100, 50,    25,    12.5, 6.25, 3.125, 1.5625, 500};
    return hz[code & 15u];
}

double emu_imu_odr_hz(const emu_imu *m)
{
    if (is_lsm(m)) {
        /* ODR codes 1..10: 12.5 Hz doubling (26, 52, ... 6667 Hz); the gyro's when on. */
        static const double hz[11] = {0, 12.5, 26, 52, 104, 208, 416, 833, 1666, 3332, 6667};
        unsigned g = rd0(m, LSM_CTRL2_G) >> 4, a = rd0(m, LSM_CTRL1_XL) >> 4;
        unsigned c = g != 0u ? g : a;
        return c <= 10u ? hz[c] : 0.0;
    }
    if (is_icm(m)) {
        if (icm_gyro_on(m)) {
            return icm_odr_code_hz(rd0(m, ICM_GYRO_CONFIG0));
        }
        return icm_accel_on(m) ? icm_odr_code_hz(rd0(m, ICM_ACCEL_CONFIG0)) : 0.0;
    }
    if (is_i20(m)) {
        /* Gyro on (PWR_MGMT_2 DISABLE_GYRO clear), awake: 1.1 kHz / (1 + GYRO_SMPLRT_DIV). */
        if ((rd0(m, ICM20_PWR_MGMT_1) & ICM20_PWR1_SLEEP) || (rd0(m, ICM20_PWR_MGMT_2) & 7u)) {
            return 0.0;
        }
        return 1100.0 / (1.0 + m->regs[2][ICM20_B2_GYRO_SMPLRT_DIV]);
    }
    if ((rd0(m, MPU_PWR_MGMT_1) & MPU_PWR1_SLEEP) != 0u) {
        return 0.0;
    }
    {
        unsigned dlpf = rd0(m, MPU_CONFIG) & 7u;
        double base = (dlpf == 0u || dlpf == 7u) ? 8000.0 : 1000.0;
        if (is_6500(m) && (rd0(m, MPU_GYRO_CONFIG) & MPU6500_FCHOICE_B_MASK)) {
            return 32000.0;
        }
        return base / (1.0 + rd0(m, MPU_SMPLRT_DIV));
    }
}

double emu_imu_gyro_scale(const emu_imu *m)
{
    if (is_lsm(m)) {
        uint8_t c = rd0(m, LSM_CTRL2_G);
        return ((c & 0x02u) ? 4.375 : lsm_gyro_mdps[(c >> 2) & 3u]) * 1e-3 * DEG_TO_RAD;
    }
    double lsb = is_icm(m)   ? icm_gyro_lsb[(rd0(m, ICM_GYRO_CONFIG0) >> 5) & 7u]
                 : is_i20(m) ? mpu_gyro_lsb[(m->regs[2][ICM20_B2_GYRO_CONFIG_1] >> 1) & 3u]
                             : mpu_gyro_lsb[(rd0(m, MPU_GYRO_CONFIG) >> 3) & 3u];
    return DEG_TO_RAD / lsb;
}

double emu_imu_accel_scale(const emu_imu *m)
{
    if (is_lsm(m)) {
        return lsm_accel_mg[(rd0(m, LSM_CTRL1_XL) >> 2) & 3u] * 1e-3 * G_M_S2;
    }
    double lsb = is_icm(m)   ? icm_accel_lsb[(rd0(m, ICM_ACCEL_CONFIG0) >> 5) & 3u]
                 : is_i20(m) ? mpu_accel_lsb[(m->regs[2][ICM20_B2_ACCEL_CONFIG] >> 1) & 3u]
                             : mpu_accel_lsb[(rd0(m, MPU_ACCEL_CONFIG) >> 3) & 3u];
    return G_M_S2 / lsb;
}

int emu_imu_to_counts(const emu_imu *m, double value, double units_per_lsb)
{
    double c = round(value / units_per_lsb);
    double lo = is_icm(m) ? -32767.0 : -32768.0;
    if (!(c >= lo)) {
        return (int)lo; /* also NaN */
    }
    return c > 32767.0 ? 32767 : (int)c;
}

/* Factory self-test responses (deg/s, g) from the OTP codes: MPU-6050 RM6050 reg 13-16
 * (FT at +-250 deg/s and +-8 g; Y gyro negative), MPU-6500 AN6500 and ICM-426xx eMD
 * (ST_OTP = 2620 * 1.01^(code - 1) LSB at +-250 deg/s and 2 g, the same 0.16 g at 4 g). */
static void st_response(const emu_imu *m, double gyro_dps[3], double accel_g[3])
{
    unsigned k;
    for (k = 0; k < 3; k++) {
        unsigned g = m->st_code_gyro[k], a = m->st_code_accel[k];
        if (m->part == EMU_PART_MPU6050) {
            gyro_dps[k] = g ? 25.0 * pow(1.046, g - 1.0) : 0.0;
            if (k == 1) {
                gyro_dps[k] = -gyro_dps[k];
            }
            accel_g[k] = a ? 0.34 * pow(0.92 / 0.34, (a - 1.0) / 30.0) : 0.0;
        } else {
            gyro_dps[k] = g ? 2620.0 * pow(1.01, g - 1.0) / 131.0 : 0.0;
            accel_g[k] = a ? 2620.0 * pow(1.01, a - 1.0) / 16384.0 : 0.0;
        }
        gyro_dps[k] *= m->st_gyro_scale;
        accel_g[k] *= m->st_accel_scale;
    }
}

/* The sample as the part measures it now: trace values plus any self-test response. */
static void measured(const emu_imu *m, double gyro[3], double accel[3])
{
    double st_g[3], st_a[3];
    unsigned gbits, abits, k;

    st_response(m, st_g, st_a);
    if (is_lsm(m)) {
        /* Positive self-test (CTRL5_C = 01): every axis moves by the same amount. */
        uint8_t c5 = rd0(m, LSM_CTRL5_C), c2 = rd0(m, LSM_CTRL2_G);
        double fs = (c2 & 0x02u) ? 125.0 : lsm_gyro_fs[(c2 >> 2) & 3u];
        for (k = 0; k < 3; k++) {
            gyro[k] = m->cur.gyro_rad_s[k] +
                      (((c5 >> 2) & 3u) == 1u ? 0.15 * fs * m->st_gyro_scale * DEG_TO_RAD : 0.0);
            accel[k] =
                m->cur.accel_m_s2[k] + ((c5 & 3u) == 1u ? 0.5 * m->st_accel_scale * G_M_S2 : 0.0);
        }
        return;
    }
    if (is_i20(m)) {
        /* GYRO_CONFIG_2 X/Y/ZGYRO_CTEN bits 5:3, ACCEL_CONFIG_2 AX/AY/AZ_ST_EN bits 4:2. */
        gbits = (m->regs[2][ICM20_B2_GYRO_CONFIG_2] >> 3) & 7u;
        abits = (m->regs[2][ICM20_B2_ACCEL_CONFIG_2] >> 2) & 7u;
    } else if (is_icm(m)) {
        uint8_t st = rd0(m, ICM_SELF_TEST_CONFIG);
        gbits = st & 7u;
        /* The accel self-test needs ACCEL_ST_POWER as well. */
        abits = (st & 0x40u) ? (st >> 3) & 7u : 0u;
    } else {
        gbits = rd0(m, MPU_GYRO_CONFIG) >> 5;
        abits = rd0(m, MPU_ACCEL_CONFIG) >> 5;
    }
    for (k = 0; k < 3; k++) {
        unsigned bit = 1u << (is_icm(m) ? k : 2u - k);
        gyro[k] = m->cur.gyro_rad_s[k] + ((gbits & bit) ? st_g[k] * DEG_TO_RAD : 0.0);
        accel[k] = m->cur.accel_m_s2[k] + ((abits & bit) ? st_a[k] * G_M_S2 : 0.0);
    }
}

static void put16(uint8_t *p, int v, int big_endian)
{
    uint16_t u = (uint16_t)(v & 0xFFFF);
    p[big_endian ? 0 : 1] = (uint8_t)(u >> 8);
    p[big_endian ? 1 : 0] = (uint8_t)(u & 0xFFu);
}

static int temp_counts(const emu_imu *m)
{
    switch (m->part) {
    case EMU_PART_MPU6050:
        return (int)lround((m->temp_c - 36.53) * 340.0);
    case EMU_PART_MPU6500:
    case EMU_PART_MPU9250:
    case EMU_PART_ICM20948:
        return (int)lround((m->temp_c - 21.0) * 333.87);
    case EMU_PART_LSM6DSOX:
        return (int)lround((m->temp_c - 25.0) * 256.0);
    default:
        return (int)lround((m->temp_c - 25.0) * 132.48);
    }
}

/* Writes the current sample into the data registers (before a read touching them). */
static void latch_data(emu_imu *m)
{
    double g[3], a[3];
    int gc[3], ac[3], k;
    double gs = emu_imu_gyro_scale(m), as = emu_imu_accel_scale(m);

    measured(m, g, a);
    for (k = 0; k < 3; k++) {
        gc[k] = emu_imu_to_counts(m, g[k], gs);
        ac[k] = emu_imu_to_counts(m, a[k], as);
        m->latched_gyro[k] = gc[k];
        m->latched_accel[k] = ac[k];
    }
    if (is_icm(m)) {
        int be = (rd0(m, ICM_INTF_CONFIG0) & 0x10u) != 0u;
        int gon = icm_gyro_on(m) && m->have_cur, aon = icm_accel_on(m) && m->have_cur;
        put16(r0(m, ICM_TEMP_DATA1), m->have_cur ? temp_counts(m) : -32768, be);
        for (k = 0; k < 3; k++) {
            put16(r0(m, (uint8_t)(ICM_ACCEL_DATA_X1 + 2 * k)), aon ? ac[k] : -32768, be);
            put16(r0(m, (uint8_t)(ICM_GYRO_DATA_X1 + 2 * k)), gon ? gc[k] : -32768, be);
        }
    } else if (is_i20(m)) {
        if (!m->have_cur) {
            return;
        }
        for (k = 0; k < 3; k++) {
            put16(r0(m, (uint8_t)(ICM20_ACCEL_XOUT_H + 2 * k)), ac[k], 1);
            put16(r0(m, (uint8_t)(ICM20_GYRO_XOUT_H + 2 * k)), gc[k], 1);
        }
        put16(r0(m, ICM20_TEMP_OUT_H), temp_counts(m), 1);
    } else if (is_lsm(m)) {
        if (!m->have_cur) {
            return;
        }
        put16(r0(m, LSM_OUT_TEMP_L), temp_counts(m), 0);
        for (k = 0; k < 3; k++) {
            put16(r0(m, (uint8_t)(LSM_OUTX_L_G + 2 * k)), gc[k], 0);
            put16(r0(m, (uint8_t)(LSM_OUTX_L_A + 2 * k)), ac[k], 0);
        }
    } else {
        if (!m->have_cur) {
            return; /* the registers keep their reset value 0 */
        }
        for (k = 0; k < 3; k++) {
            put16(r0(m, (uint8_t)(MPU_ACCEL_XOUT_H + 2 * k)), ac[k], 1);
            put16(r0(m, (uint8_t)(MPU_GYRO_XOUT_H + 2 * k)), gc[k], 1);
        }
        put16(r0(m, MPU_TEMP_OUT_H), temp_counts(m), 1);
    }
}

/* ------------------------------------------------------------------------------------------ */
/* Samples and the FIFO                                                                       */

/* MPU: USER_CTRL.FIFO_EN with sources in FIFO_EN; ICM: a FIFO mode with sources. */
static int fifo_on(const emu_imu *m)
{
    if (is_lsm(m)) {
        return (rd0(m, LSM_FIFO_CTRL4) & 7u) != 0u && rd0(m, LSM_FIFO_CTRL3) != 0u;
    }
    if (is_icm(m)) {
        return (rd0(m, ICM_FIFO_CONFIG) & 0xC0u) != 0u && (rd0(m, ICM_FIFO_CONFIG1) & 0x03u) != 0u;
    }
    if (is_i20(m)) {
        return 0; /* not modelled */
    }
    return (rd0(m, MPU_USER_CTRL) & MPU_USER_FIFO_EN) != 0u && (rd0(m, MPU_FIFO_EN) & 0xF8u) != 0u;
}

/* FIFO size: ICM-42688-P 2048 bytes (DS42688 section 6), MPU-6050 1024 bytes (PS6050 7.17),
 * MPU-6500 512 bytes (the MPU-6500 core's FIFO count as seen on the MPU-9250; the driver reads
 * the count and does not depend on it). */
static size_t fifo_cap(const emu_imu *m)
{
    if (is_lsm(m)) {
        return 256u * 2u * LSM_FIFO_WORD_BYTES; /* 512 words (not from the datasheet) */
    }
    return is_icm(m) ? 2048u : m->part == EMU_PART_MPU6050 ? 1024u : 512u;
}

/* One record: ICM packet 3, or the MPU's enabled data registers in register order. */
static size_t fifo_record(emu_imu *m, uint8_t *p)
{
    double g[3], a[3];
    double gs = emu_imu_gyro_scale(m), as = emu_imu_accel_scale(m);
    size_t n = 0;
    int k;

    measured(m, g, a);
    if (is_lsm(m)) {
        /* A gyro word, then an accel word; TAG_CNT counts the batches modulo 4. */
        uint8_t cnt = (uint8_t)((m->fifo_timestamp & 3u) << 1);
        m->fifo_timestamp = (uint16_t)(m->fifo_timestamp + 1u);
        p[0] = (uint8_t)(LSM_FIFO_TAG_GYRO << 3 | cnt);
        p[7] = (uint8_t)(LSM_FIFO_TAG_ACCEL << 3 | cnt);
        for (k = 0; k < 3; k++) {
            put16(&p[1 + 2 * k], emu_imu_to_counts(m, g[k], gs), 0);
            put16(&p[8 + 2 * k], emu_imu_to_counts(m, a[k], as), 0);
        }
        return 2u * LSM_FIFO_WORD_BYTES;
    }
    if (is_icm(m)) {
        int be = (rd0(m, ICM_INTF_CONFIG0) & 0x10u) != 0u;
        int t = (int)lround((m->temp_c - 25.0) * 2.07);
        p[0] = ICM_FIFO_HDR_ACCEL | ICM_FIFO_HDR_GYRO | ICM_FIFO_HDR_TMST_ODR;
        for (k = 0; k < 3; k++) {
            put16(&p[1 + 2 * k], icm_accel_on(m) ? emu_imu_to_counts(m, a[k], as) : -32768, be);
            put16(&p[7 + 2 * k], icm_gyro_on(m) ? emu_imu_to_counts(m, g[k], gs) : -32768, be);
        }
        p[13] = (uint8_t)(t < -128 ? -128 : t > 127 ? 127 : t);
        m->fifo_timestamp = (uint16_t)(m->fifo_timestamp + 1u);
        put16(&p[14], m->fifo_timestamp, 1);
        return ICM_FIFO_PACKET3_BYTES;
    }
    {
        /* RM6050 reg 116: written in order of register number, for the FIFO_EN bits: TEMP 7,
         * XG 6, YG 5, ZG 4, ACCEL 3. */
        uint8_t en = rd0(m, MPU_FIFO_EN);
        if (en & 0x08u) {
            for (k = 0; k < 3; k++, n += 2) {
                put16(&p[n], emu_imu_to_counts(m, a[k], as), 1);
            }
        }
        if (en & 0x80u) {
            put16(&p[n], temp_counts(m), 1);
            n += 2;
        }
        for (k = 0; k < 3; k++) {
            if (en & (0x40u >> k)) {
                put16(&p[n], emu_imu_to_counts(m, g[k], gs), 1);
                n += 2;
            }
        }
        return n;
    }
}

static void fifo_push(emu_imu *m)
{
    uint8_t p[ICM_FIFO_PACKET3_BYTES];
    size_t len = fifo_record(m, p), cap = fifo_cap(m), k;

    m->cur_in_fifo = 1;
    if (m->fifo_len + len > cap) {
        if (is_lsm(m)) {
            *r0(m, LSM_FIFO_STATUS2) |= LSM_FIFO_OVR_IA | LSM_FIFO_FULL_IA;
        } else if (is_icm(m)) {
            *r0(m, ICM_INT_STATUS) |= ICM_INT_FIFO_FULL;
        } else if (rd0(m, MPU_INT_ENABLE) & MPU_INT_FIFO_OFLOW) {
            *r0(m, MPU_INT_STATUS) |= MPU_INT_FIFO_OFLOW;
        }
        m->n.fifo_dropped++;
        if (is_lsm(m)   ? (rd0(m, LSM_FIFO_CTRL4) & 7u) == LSM_FIFO_MODE_FIFO
            : is_icm(m) ? (rd0(m, ICM_FIFO_CONFIG) & 0xC0u) != ICM_FIFO_MODE_STREAM
                        : is_6500(m) && (rd0(m, MPU_CONFIG) & 0x40u)) {
            return; /* stop-on-full (ICM) or FIFO_MODE = 1 (MPU-6500): the new record is lost */
        }
        /* Otherwise the oldest bytes make room (the MPU loses bytes, not whole records). */
        k = m->fifo_len + len - cap;
        m->fifo_head = (m->fifo_head + k) % EMU_FIFO_CAP;
        m->fifo_len -= k;
    }
    for (k = 0; k < len; k++) {
        m->fifo[(m->fifo_head + m->fifo_len + k) % EMU_FIFO_CAP] = p[k];
    }
    m->fifo_len += len;
    m->n.fifo_pushed++;
}

/* The magnetometer inside an MPU-9250 / ICM-20948: a new field of the source in its own axes,
 * then slave 0 of the part's I2C master fetches a reading into the external sensor data
 * registers (before data-ready, as WAIT_FOR_ES has it). */
static void aux_sample(emu_imu *m, const emu_sample *s)
{
    uint8_t *ext, *status;
    const uint8_t *slv;
    int nack;

    if (m->ak.type == EMU_AK_NONE) {
        return;
    }
    if (s->has_mag) {
        /* PS-MPU-9250A-01 9.1: AK8963 X = +Y, Y = +X, Z = -Z of the accelerometer;
         * DS-000189 10.1: AK09916 X = +X, Y = -Y, Z = -Z. */
        double f[3];
        f[0] = is_i20(m) ? s->mag_ut[0] : s->mag_ut[1];
        f[1] = is_i20(m) ? -s->mag_ut[1] : s->mag_ut[0];
        f[2] = -s->mag_ut[2];
        emu_ak_measure(&m->ak, f);
    }
    if (is_i20(m)) {
        if (!(rd0(m, ICM20_USER_CTRL) & ICM20_USER_I2C_MST_EN)) {
            return;
        }
        slv = &m->regs[3][ICM20_B3_I2C_SLV0_ADDR];
        ext = r0(m, ICM20_EXT_SLV_SENS_DATA_00);
        status = r0(m, ICM20_I2C_MST_STATUS);
    } else {
        if (!(rd0(m, MPU_USER_CTRL) & MPU_USER_I2C_MST_EN)) {
            return;
        }
        slv = r0(m, MPU_I2C_SLV0_ADDR);
        ext = r0(m, MPU_EXT_SENS_DATA_00);
        status = r0(m, MPU_I2C_MST_STATUS);
    }
    /* I2C_SLV0_ADDR, _REG, _CTRL are consecutive on both parts. */
    emu_ak_master_read(&m->ak, slv[0], slv[1], slv[2], ext, &nack);
    if (nack) {
        *status |= 0x01u; /* I2C_SLV0_NACK */
    }
}

/* Whether the part sets its data-ready status (the MPUs only for an enabled interrupt). */
static int mpu_drdy_enabled(const emu_imu *m)
{
    return is_i20(m) ? (rd0(m, ICM20_INT_ENABLE_1) & ICM20_RAW_DATA_RDY) != 0u
                     : (rd0(m, MPU_INT_ENABLE) & MPU_INT_DATA_RDY) != 0u;
}

static void produce(emu_imu *m)
{
    emu_sample s;

    if (m->src_ended || m->src == NULL || !m->src(m->src_ctx, &s)) {
        m->src_ended = 1;
        return;
    }
    if (m->have_cur && !m->cur_consumed && !m->cur_in_fifo) {
        m->n.overwritten++;
    }
    m->cur = s;
    m->have_cur = 1;
    m->cur_consumed = 0;
    m->cur_in_fifo = 0;
    m->cur_announced = is_icm(m) || is_lsm(m);
    m->sample_index++;
    m->n.produced++;
    aux_sample(m, &s);
    if (s.has_mag && (m->mag_regs[LIS3MDL_CTRL_REG3] & 3u) == 0u) {
        memcpy(m->mag_cur, s.mag_ut, sizeof m->mag_cur);
        m->mag_regs[LIS3MDL_STATUS_REG] |= LIS3MDL_ZYXDA;
    }
    if (is_lsm(m)) {
        *r0(m, LSM_STATUS_REG) |= LSM_STATUS_GDA | LSM_STATUS_XLDA | LSM_STATUS_TDA;
        if (rd0(m, LSM_INT1_CTRL) & LSM_STATUS_GDA) {
            m->n.int_pulses++;
        }
    } else if (is_icm(m)) {
        *r0(m, ICM_INT_STATUS) |= ICM_INT_DATA_RDY;
        if (rd0(m, ICM_INT_SOURCE0) & ICM_INT_DATA_RDY) {
            m->n.int_pulses++;
        }
    } else if (mpu_drdy_enabled(m)) {
        *r0(m, status_reg(m)) |= drdy_bit(m);
        m->cur_announced = 1;
        m->n.int_pulses++;
    }
    if (fifo_on(m)) {
        fifo_push(m);
    }
}

/* Starts a new run when measuring starts or the rate changes. */
static void check_run(emu_imu *m)
{
    double odr = emu_imu_odr_hz(m);
    int on = odr > 0.0;
    if (on && (!m->measuring || odr != m->run_odr_hz)) {
        m->run_start_s = m->now_s;
        m->run_samples = 0;
        m->run_odr_hz = odr;
    }
    m->measuring = on;
    if (!on) {
        m->run_odr_hz = 0.0;
    }
}

void emu_imu_advance(emu_imu *m, double now_s)
{
    m->now_s = now_s;
    check_run(m);
    if (!m->measuring) {
        return;
    }
    if (m->time_mode == EMU_TIME_LOCKSTEP) {
        int fifo = fifo_on(m);
        /* A sample produced before data-ready was enabled is announced once it is: in
         * lockstep no later sample would come to do it. */
        if (m->have_cur && !m->cur_consumed && !m->cur_announced && !is_icm(m) && !is_lsm(m) &&
            mpu_drdy_enabled(m)) {
            *r0(m, status_reg(m)) |= drdy_bit(m);
            m->cur_announced = 1;
        }
        if (!m->have_cur || m->cur_consumed || (fifo && m->fifo_len == 0 && m->cur_in_fifo)) {
            produce(m);
        } else if (fifo && m->fifo_len == 0 && !m->cur_in_fifo) {
            fifo_push(m);
        }
        return;
    }
    {
        double due = floor((now_s - m->run_start_s) * m->run_odr_hz + 1e-9);
        uint64_t n_due = due > 0.0 ? (uint64_t)due : 0u;
        while (m->run_samples < n_due && !m->src_ended) {
            produce(m);
            m->run_samples++;
        }
    }
}

/* ------------------------------------------------------------------------------------------ */
/* Register writes and reads                                                                  */

/* DEVICE_RESET: the part's registers to their reset values; its magnetometer is another die
 * and keeps its state. */
static void device_reset(emu_imu *m)
{
    emu_ak ak = m->ak;
    emu_imu_reset(m);
    ak.ptr = m->ak.ptr;
    m->ak = ak;
}

static void i20_write_reg(emu_imu *m, uint8_t reg, uint8_t v)
{
    if (reg == ICM20_REG_BANK_SEL) {
        m->bank = (uint8_t)((v >> 4) & 3u);
        m->regs[0][ICM20_REG_BANK_SEL] = (uint8_t)(m->bank << 4);
        return;
    }
    if (m->bank == 1 && ((reg >= ICM20_B1_SELF_TEST_X_GYRO && reg < ICM20_B1_SELF_TEST_X_GYRO + 3) ||
                         (reg >= ICM20_B1_SELF_TEST_X_ACCEL && reg < ICM20_B1_SELF_TEST_X_ACCEL + 3))) {
        return; /* factory trim */
    }
    if (m->bank != 0) {
        m->regs[m->bank][reg] = v;
        return;
    }
    if (reg == ICM20_PWR_MGMT_1 && (v & ICM20_PWR1_DEVICE_RESET)) {
        device_reset(m);
        return;
    }
    if (reg == ICM20_WHO_AM_I || reg == ICM20_INT_STATUS_1 || reg == ICM20_I2C_MST_STATUS ||
        (reg >= ICM20_ACCEL_XOUT_H && reg < ICM20_EXT_SLV_SENS_DATA_00 + 24)) {
        return; /* read-only */
    }
    m->regs[0][reg] = v;
}

static void write_reg(emu_imu *m, uint8_t reg, uint8_t v)
{
    if (is_i20(m)) {
        i20_write_reg(m, reg, v);
        return;
    }
    if (is_icm(m)) {
        if (reg == ICM_REG_BANK_SEL) {
            m->bank = (uint8_t)(v & 7u) < 5 ? (uint8_t)(v & 7u) : 0;
            m->regs[0][ICM_REG_BANK_SEL] = m->bank;
            return;
        }
        if (m->bank != 0) {
            if (!(m->bank == 1 && reg >= ICM_B1_XG_ST_DATA && reg < ICM_B1_XG_ST_DATA + 3) &&
                !(m->bank == 2 && reg >= ICM_B2_XA_ST_DATA && reg < ICM_B2_XA_ST_DATA + 3)) {
                m->regs[m->bank][reg] = v;
            }
            return;
        }
        switch (reg) {
        case ICM_DEVICE_CONFIG:
            if (v & 0x01u) {
                emu_imu_reset(m);
            }
            return;
        case ICM_SIGNAL_PATH_RESET:
            if (v & 0x02u) {
                m->fifo_head = 0;
                m->fifo_len = 0;
            }
            return; /* self-clearing */
        case ICM_WHO_AM_I:
        case ICM_INT_STATUS:
        case ICM_FIFO_COUNTH:
        case ICM_FIFO_COUNTH + 1:
        case ICM_FIFO_DATA:
            return; /* read-only */
        default:
            if (reg >= ICM_TEMP_DATA1 && reg <= ICM_GYRO_DATA_Z0) {
                return;
            }
            m->regs[0][reg] = v;
            return;
        }
    }
    if (is_lsm(m)) {
        if (reg == LSM_CTRL3_C && (v & LSM_CTRL3_SW_RESET)) {
            uint8_t mag[sizeof m->mag_regs];
            memcpy(mag, m->mag_regs, sizeof mag); /* the LIS3MDL is another chip */
            emu_imu_reset(m);
            memcpy(m->mag_regs, mag, sizeof mag);
            return;
        }
        if (reg == LSM_WHO_AM_I || reg == LSM_STATUS_REG ||
            (reg >= LSM_OUT_TEMP_L && reg <= LSM_OUTZ_H_A) || reg == LSM_FIFO_STATUS1 ||
            reg == LSM_FIFO_STATUS2 || reg >= LSM_FIFO_DATA_OUT_TAG) {
            return;
        }
        if (reg == LSM_FIFO_CTRL4 && (v & 7u) == 0u) {
            m->fifo_head = 0; /* bypass mode empties the FIFO */
            m->fifo_len = 0;
            *r0(m, LSM_FIFO_STATUS2) = 0;
        }
        m->regs[0][reg] = v;
        return;
    }
    if (reg == MPU_PWR_MGMT_1 && (v & MPU_PWR1_DEVICE_RESET)) {
        device_reset(m);
        return;
    }
    if (reg == MPU_USER_CTRL && (v & MPU_USER_FIFO_RESET)) {
        m->fifo_head = 0;
        m->fifo_len = 0;
        v = (uint8_t)(v & ~MPU_USER_FIFO_RESET); /* self-clearing */
    }
    if (reg == MPU_FIFO_COUNTH || reg == MPU_FIFO_COUNTH + 1 || reg == MPU_FIFO_R_W) {
        return; /* the count is read-only; writing FIFO data is not modelled */
    }
    if (reg == MPU_WHO_AM_I || reg == MPU_INT_STATUS ||
        (reg >= MPU_ACCEL_XOUT_H && reg <= MPU_GYRO_ZOUT_L) ||
        (m->part == EMU_PART_MPU6050 && reg >= MPU6050_SELF_TEST_X && reg <= MPU6050_SELF_TEST_A) ||
        (is_6500(m) && (reg <= MPU6500_SELF_TEST_X_GYRO + 2 ||
                        (reg >= MPU6500_SELF_TEST_X_ACCEL && reg <= 0x0F))) ||
        (m->part == EMU_PART_MPU9250 &&
         (reg == MPU_I2C_MST_STATUS ||
          (reg >= MPU_EXT_SENS_DATA_00 && reg < MPU_EXT_SENS_DATA_00 + 24)))) {
        return; /* read-only or factory trim */
    }
    m->regs[0][reg] = v;
}

void emu_imu_write(emu_imu *m, const uint8_t *data, size_t n)
{
    size_t i;
    if (n == 0) {
        return;
    }
    m->ptr = data[0];
    for (i = 1; i < n; i++) {
        write_reg(m, m->ptr, data[i]);
        m->ptr = (uint8_t)(m->ptr + 1u);
    }
    check_run(m);
}

/* The status register as read; a poll (poll = 1: not in a read of the data) is counted. */
static uint8_t read_status(emu_imu *m, uint8_t reg_val, uint8_t drdy_bit, int poll)
{
    uint8_t v = reg_val;
    if (m->drdy_force == 0) {
        v = (uint8_t)(v & ~drdy_bit);
    } else if (m->drdy_force == 1) {
        v = (uint8_t)(v | drdy_bit);
    }
    if (poll) {
        m->n.status_reads++;
        if (v & drdy_bit) {
            m->n.drdy_seen++;
        }
    }
    return v;
}

void emu_imu_read(emu_imu *m, uint8_t *buf, size_t n)
{
    size_t i;
    int icm = is_icm(m), lsm = is_lsm(m), i20 = is_i20(m);
    uint8_t last = icm   ? ICM_GYRO_DATA_Z0
                   : lsm ? LSM_OUTZ_H_A
                   : i20 ? ICM20_TEMP_OUT_L
                         : MPU_GYRO_ZOUT_L;
    uint8_t st_reg = status_reg(m), bit = drdy_bit(m);
    uint8_t who = lsm ? LSM_WHO_AM_I : icm ? ICM_WHO_AM_I : i20 ? ICM20_WHO_AM_I : MPU_WHO_AM_I;
    uint8_t lsm_clear = 0;
    int read_last = 0, read_status_reg = 0, icm_data_cleared = 0, mid_burst = 0;
    int read_mst_status = 0;
    /* ICM INT_CONFIG0.UI_DRDY_INT_CLEAR: 00, 01 status read; 10 sensor register read; 11 both. */
    uint8_t icm_clear = icm ? (uint8_t)(rd0(m, ICM_INT_CONFIG0) & ICM_DRDY_CLEAR_MASK) : 0u;
    /* A read that also covers the data registers is a sample read, not a status poll. */
    int with_data = (!banked(m) || m->bank == 0) && m->ptr <= last && (size_t)m->ptr + n > last;

    /* One snapshot for the whole burst, as the part's shadow registers give. */
    latch_data(m);
    {
        /* The count is latched when a read covers it (MPU: reading FIFO_COUNTH latches both). */
        uint8_t ch = icm ? ICM_FIFO_COUNTH : MPU_FIFO_COUNTH;
        if (lsm && m->ptr <= LSM_FIFO_STATUS2 && m->ptr + n > LSM_FIFO_STATUS1) {
            size_t words = m->fifo_len / LSM_FIFO_WORD_BYTES;
            *r0(m, LSM_FIFO_STATUS1) = (uint8_t)(words & 0xFFu);
            *r0(m, LSM_FIFO_STATUS2) =
                (uint8_t)((rd0(m, LSM_FIFO_STATUS2) & 0xFCu) | ((words >> 8) & 3u));
        }
        if (!lsm && !i20 && m->bank == 0 && m->ptr <= ch + 1 && m->ptr + n > ch) {
            int be = icm ? (rd0(m, ICM_INTF_CONFIG0) & 0x20u) != 0u : 1;
            put16(r0(m, ch), (int)m->fifo_len, be);
        }
    }
    for (i = 0; i < n; i++) {
        uint8_t reg = m->ptr;
        if (icm && m->produce_before_byte >= 0 && (size_t)m->produce_before_byte == i) {
            /* Ready during the burst: the data latched above stay those of the sample before. */
            m->produce_before_byte = -1;
            if (with_data && m->have_cur && !m->cur_consumed) {
                m->cur_consumed = 1;
                m->n.consumed++;
            }
            if (m->measuring) {
                produce(m);
            }
            mid_burst = 1;
        }
        if (icm && m->bank == 0 && !icm_data_cleared && reg >= ICM_TEMP_DATA1 &&
            reg <= ICM_GYRO_DATA_Z0 && (icm_clear & ICM_DRDY_CLEAR_ON_DATA) != 0u) {
            *r0(m, ICM_INT_STATUS) &= (uint8_t)~ICM_INT_DATA_RDY;
            icm_data_cleared = 1;
        }
        if (lsm && reg == LSM_FIFO_DATA_OUT_TAG) {
            /* Reading the tag loads the next word into FIFO_DATA_OUT_TAG .. Z_H. */
            size_t k;
            for (k = 0; k < LSM_FIFO_WORD_BYTES; k++) {
                uint8_t v = 0;
                if (m->fifo_len > 0) {
                    v = m->fifo[m->fifo_head];
                    m->fifo_head = (m->fifo_head + 1u) % EMU_FIFO_CAP;
                    m->fifo_len--;
                }
                *r0(m, (uint8_t)(LSM_FIFO_DATA_OUT_TAG + k)) = v;
            }
        }
        if (banked(m) && m->bank != 0 && reg != (icm ? ICM_REG_BANK_SEL : ICM20_REG_BANK_SEL)) {
            buf[i] = m->regs[m->bank][reg];
        } else if (!lsm && !i20 && reg == (icm ? ICM_FIFO_DATA : MPU_FIFO_R_W)) {
            if (m->fifo_len > 0) {
                m->fifo_last = m->fifo[m->fifo_head];
                m->fifo_head = (m->fifo_head + 1u) % EMU_FIFO_CAP;
                m->fifo_len--;
                buf[i] = m->fifo_last;
            } else {
                /* Empty: ICM 0xFF; MPU the last byte read again (RM6050 reg 116). */
                buf[i] = icm ? 0xFF : m->fifo_last;
            }
            continue; /* the FIFO port does not auto-increment */
        } else if (reg == st_reg) {
            /* Lockstep: polling finds the status clear although the sample was not read (the
             * caller read the status twice, or it was held low): time moves on to the next
             * sample, as it would on the part, and the unread one is lost. */
            if (m->time_mode == EMU_TIME_LOCKSTEP && m->measuring && m->drdy_force != 0 &&
                !with_data && !(rd0(m, reg) & bit) && m->have_cur && !m->cur_consumed &&
                !fifo_on(m)) {
                produce(m);
            }
            buf[i] = read_status(m, rd0(m, reg), bit, !with_data);
            read_status_reg = 1;
            if (icm) {
                /* Cleared as the byte is read: a sample that comes later in the burst stays. */
                *r0(m, reg) &=
                    (uint8_t)(icm_clear == ICM_DRDY_CLEAR_ON_DATA ? ICM_INT_DATA_RDY : 0u);
            }
        } else {
            buf[i] = rd0(m, reg);
            if (reg == who) {
                m->n.whoami_reads++;
            }
            /* LSM6DSOX: a status bit clears when its outputs have been read. */
            lsm_clear |= reg == LSM_OUT_TEMP_L + 1 ? LSM_STATUS_TDA
                         : reg == LSM_OUTX_L_G + 5 ? LSM_STATUS_GDA
                         : reg == LSM_OUTZ_H_A     ? LSM_STATUS_XLDA
                                                   : 0u;
        }
        read_last |= reg == last;
        read_mst_status |= !lsm && !banked(m) && reg == MPU_I2C_MST_STATUS;
        m->ptr = (uint8_t)(reg + 1u);
    }
    /* Clear-on-read (the ICM-42688-P above, byte by byte): MPU by reading INT_STATUS, or by any
     * read with INT_RD_CLEAR. */
    if (lsm) {
        *r0(m, LSM_STATUS_REG) &= (uint8_t)~lsm_clear;
    } else if (i20) {
        /* INT_ANYRD_2CLEAR: any read clears the status (DS-000189 INT_PIN_CFG). */
        if (read_status_reg || (rd0(m, ICM20_INT_PIN_CFG) & ICM20_INT_ANYRD_2CLEAR)) {
            *r0(m, ICM20_INT_STATUS_1) = 0;
        }
    } else if (!icm && (read_status_reg || (rd0(m, MPU_INT_PIN_CFG) & MPU_INT_RD_CLEAR))) {
        *r0(m, MPU_INT_STATUS) = 0;
    }
    if (m->part == EMU_PART_MPU9250 && read_mst_status) {
        *r0(m, MPU_I2C_MST_STATUS) = 0; /* cleared by reading it (RM-MPU-9250A-00 reg 54) */
    }
    if (read_last && !mid_burst && m->have_cur && !m->cur_consumed) {
        m->cur_consumed = 1;
        m->n.consumed++;
    }
}

/* ------------------------------------------------------------------------------------------ */
/* LIS3MDL                                                                                    */

int emu_imu_mag_visible(const emu_imu *m)
{
    if (m->ak.type == EMU_AK_NONE) {
        return is_lsm(m);
    }
    /* Pass-through: BYPASS_EN with the master off (RM-MPU-9250A-00 reg 55, DS-000189
     * INT_PIN_CFG). */
    if (is_i20(m)) {
        return (rd0(m, ICM20_INT_PIN_CFG) & ICM20_INT_BYPASS_EN) &&
               !(rd0(m, ICM20_USER_CTRL) & ICM20_USER_I2C_MST_EN);
    }
    return (rd0(m, MPU_INT_PIN_CFG) & MPU_INT_BYPASS_EN) &&
           !(rd0(m, MPU_USER_CTRL) & MPU_USER_I2C_MST_EN);
}

void emu_imu_mag_write(emu_imu *m, const uint8_t *data, size_t n)
{
    size_t i;
    if (m->ak.type != EMU_AK_NONE) {
        emu_ak_write(&m->ak, data, n);
        return;
    }
    if (n == 0) {
        return;
    }
    /* The sub-address: bit 7 asks for auto-increment (DS3M 6.1.1). */
    m->mag_ptr = (uint8_t)(data[0] & 0x3Fu);
    m->mag_inc = (data[0] & LIS3MDL_AUTO_INC) != 0u;
    for (i = 1; i < n; i++) {
        uint8_t reg = m->mag_ptr, v = data[i];
        if (reg == LIS3MDL_CTRL_REG2 && (v & 0x0Cu)) {
            mag_reset(m); /* SOFT_RST or REBOOT */
            return;
        }
        if (reg >= LIS3MDL_CTRL_REG1 && reg <= LIS3MDL_CTRL_REG5) {
            m->mag_regs[reg] = v;
        }
        if (m->mag_inc) {
            m->mag_ptr = (uint8_t)((reg + 1u) & 0x3Fu);
        }
    }
}

void emu_imu_mag_read(emu_imu *m, uint8_t *buf, size_t n)
{
    size_t i;
    unsigned fs = (m->mag_regs[LIS3MDL_CTRL_REG2] >> 5) & 3u, k;
    double ut_per_lsb = 100.0 / lis_lsb_gauss[fs];
    int st = (m->mag_regs[LIS3MDL_CTRL_REG1] & 0x01u) != 0u;
    /* Self-test: +2 gauss on X and Y, +0.5 on Z (inside DS3M table 3's limits). */
    static const double st_ut[3] = {200.0, 200.0, 50.0};
    int read_z = 0;

    if (m->ak.type != EMU_AK_NONE) {
        emu_ak_read(&m->ak, buf, n);
        return;
    }
    /* Lockstep: a status read alone that finds no new field moves the source on (the
     * LIS3MDL's clock is the source's magnetometer rate). */
    if (m->time_mode == EMU_TIME_LOCKSTEP && n == 1 && m->mag_ptr == LIS3MDL_STATUS_REG &&
        !(m->mag_regs[LIS3MDL_STATUS_REG] & LIS3MDL_ZYXDA) && m->measuring) {
        produce(m);
    }
    for (k = 0; k < 3; k++) {
        double v = m->mag_cur[k] + (st ? st_ut[k] * m->st_mag_scale : 0.0);
        put16(&m->mag_regs[LIS3MDL_OUT_X_L + 2 * k], emu_imu_to_counts(m, v, ut_per_lsb), 0);
    }
    for (i = 0; i < n; i++) {
        uint8_t reg = m->mag_ptr;
        buf[i] = m->mag_regs[reg];
        read_z |= reg == LIS3MDL_OUT_X_L + 5;
        if (m->mag_inc) {
            m->mag_ptr = (uint8_t)((reg + 1u) & 0x3Fu);
        }
    }
    if (read_z) {
        m->mag_regs[LIS3MDL_STATUS_REG] &= (uint8_t)~LIS3MDL_ZYXDA;
    }
}
