/* SPDX-License-Identifier: MIT */
/* The AKM magnetometers behind the auxiliary bus of a 9-axis part (register map: akm_regs.h):
 * set up over the host bus with the part's I2C bypass open, read by the part's I2C master. */
#include "akm_regs.h"
#include "sensor_internal.h"

/* Power-down for at least 100 us before another mode ([AK8963] section 6.3; the AK09916 the
 * same, [DS20948] section 13). The datasheets give no time for SRST: 1 ms is a margin. */
#define AKM_MODE_WAIT_US  100u
#define AKM_RESET_WAIT_US 1000u

/* Axes. The MPU-9250's magnetometer has X along the accelerometer's +Y, Y along its +X and Z
 * along its -Z (PS-MPU-9250A-01 section 9.1, "Orientation of Axes of Sensitivity and Polarity
 * of Rotation", the accel/gyro and the magnetometer figures); so sensor x = +mag Y, sensor
 * y = +mag X, sensor z = -mag Z. The ICM-20948's has X along +X, Y along -Y and Z along -Z
 * (DS-000189 section 10.1, the same pair of figures): sensor x = +mag X, y = -mag Y,
 * z = -mag Z. */
const qimu_akm_chip qimu_akm_ak8963 = {
    AK8963_WIA,         AK8963_WIA_VALUE, AK8963_ST1,
    AK8963_BLOCK_BYTES, AK8963_CNTL1,     (uint8_t)(AK8963_BIT_16 | AK8963_MODE_CONT2),
    AK8963_CNTL2,       AK8963_ASAX,      {2, 1, -3},
};

const qimu_akm_chip qimu_akm_ak09916 = {
    AK09916_WIA2,       AK09916_WIA2_VALUE, AK09916_ST1, AK09916_BLOCK_BYTES, AK09916_CNTL2,
    AK09916_MODE_CONT4, AK09916_CNTL3,      0u,          {1, -2, -3},
};

static int akm_wr(const qimu_sensor *dev, uint8_t reg, uint8_t v, uint32_t wait_us)
{
    int rc = dev->bus.write_reg(dev->bus.ctx, dev->mag_addr, reg, v);
    if (rc == QIMU_SENSOR_OK) {
        qimu_sensor_delay_(dev, wait_us);
    }
    return rc;
}

/* The fuse ROM's sensitivity adjustment: Hadj = H * ((ASA - 128) * 0.5 / 128 + 1) ([AK8963]
 * section 8.3.11); readable in fuse ROM access mode only (section 6.4.6). */
static int akm_read_asa(qimu_sensor *dev, const qimu_akm_chip *c)
{
    uint8_t asa[3];
    unsigned k;
    int rc = akm_wr(dev, c->mode_reg, AK8963_MODE_FUSE_ROM, AKM_MODE_WAIT_US);
    if (rc == QIMU_SENSOR_OK) {
        rc = dev->bus.read_regs(dev->bus.ctx, dev->mag_addr, c->asa_reg, asa, 3);
    }
    if (rc == QIMU_SENSOR_OK) {
        rc = akm_wr(dev, c->mode_reg, AK8963_MODE_POWER_DOWN, AKM_MODE_WAIT_US);
    }
    if (rc != QIMU_SENSOR_OK) {
        return rc;
    }
    for (k = 0; k < 3; k++) {
        dev->mag_adjust[k] = ((float)asa[k] - 128.0f) * 0.5f / 128.0f + 1.0f;
    }
    return QIMU_SENSOR_OK;
}

int qimu_akm_setup_(qimu_sensor *dev, const qimu_akm_chip *c)
{
    uint8_t id;
    int rc = dev->bus.read_regs(dev->bus.ctx, dev->mag_addr, c->id_reg, &id, 1);

    if (rc != QIMU_SENSOR_OK) {
        return rc;
    }
    if (id != c->id) {
        return QIMU_SENSOR_ERR_ID;
    }
    rc = akm_wr(dev, c->srst_reg, AKM_SRST, AKM_RESET_WAIT_US); /* then in power-down */
    dev->mag_adjust[0] = dev->mag_adjust[1] = dev->mag_adjust[2] = 1.0f;
    if (rc == QIMU_SENSOR_OK && c->asa_reg != 0u) {
        rc = akm_read_asa(dev, c);
    }
    if (rc == QIMU_SENSOR_OK) {
        rc = akm_wr(dev, c->mode_reg, c->mode_run, AKM_MODE_WAIT_US);
    }
    dev->mag_ut_per_lsb = AKM_UT_PER_LSB_16;
    return rc;
}

void qimu_akm_convert_(qimu_sensor *dev, const qimu_akm_chip *c, const uint8_t *block,
                       qimu_sensor_sample *out)
{
    uint8_t st2 = block[c->block_len - 1u];
    float h[3], scale = dev->mag_ut_per_lsb;
    unsigned k;

    out->has_mag = 0;
    for (k = 0; k < 3; k++) {
        out->mag_ut[k] = 0.0f;
    }
    if ((block[0] & AKM_ST1_DRDY) == 0u) {
        return; /* no new reading since the last one the master fetched */
    }
    if ((st2 & AKM_ST2_HOFL) != 0u) {
        dev->mag_overflows++; /* "measurement data is not correct" ([AK8963] 8.3.5) */
        return;
    }
    if (c->asa_reg != 0u && (st2 & AKM_ST2_BITM) == 0u) {
        scale *= 4.0f; /* a 14-bit reading (0.6 uT/LSB): the AK8963 was reset behind our back */
    }
    for (k = 0; k < 3; k++) {
        h[k] = (float)qimu_sensor_le16_(&block[1u + 2u * k]) * scale * dev->mag_adjust[k];
    }
    for (k = 0; k < 3; k++) {
        int a = c->axis[k];
        float v = h[(a < 0 ? -a : a) - 1];
        out->mag_ut[k] = a < 0 ? -v : v;
    }
    out->has_mag = 1;
}
