// SPDX-License-Identifier: MIT
// qimu on an Arduino Uno (ATmega328P) with an InvenSense MPU-6050 on I2C (SDA A4, SCL A5,
// AD0 low: address 0x68). The float filter runs at the part's 100 Hz in 6D (the MPU-6050 has
// no magnetometer, so heading drifts; tilt does not). With STREAM_WIRE false the sketch prints
// yaw, pitch and roll ten times a second; with true it sends the qimu wire protocol instead
// (device info, then a raw and an orientation frame per sample and a status frame every
// second), for `qimu monitor PORT --baud 115200` or `qimu record PORT --baud 115200 -o F.csv.gz`.
//
// Registers: MPU-6000/MPU-6050 Register Map and Descriptions, RM-MPU-6000A-00 rev. 4.2.
#include <Wire.h>
#include <qimu.h>

// false: text; true: wire frames. (The build can choose with -DQIMU_STREAM_WIRE=true.)
#ifndef QIMU_STREAM_WIRE
#define QIMU_STREAM_WIRE false
#endif
static const bool STREAM_WIRE = QIMU_STREAM_WIRE;
static const unsigned long BAUD = 115200;
static const uint8_t MPU_ADDR = 0x68;
static const float RATE_HZ = 100.0f;

// Register addresses (RM-MPU-6000A-00 section 3, register map).
static const uint8_t REG_SMPLRT_DIV = 0x19, REG_CONFIG = 0x1A, REG_GYRO_CONFIG = 0x1B,
                     REG_ACCEL_CONFIG = 0x1C, REG_INT_ENABLE = 0x38, REG_INT_STATUS = 0x3A,
                     REG_ACCEL_XOUT_H = 0x3B, REG_PWR_MGMT_1 = 0x6B, REG_WHO_AM_I = 0x75;

// Full scales: FS_SEL 3 = +-2000 deg/s at 16.4 LSB per deg/s (4.19), AFS_SEL 1 = +-4 g at
// 8192 LSB per g (4.17).
static const float GYRO_RAD_S_PER_LSB = 3.14159265f / 180.0f / 16.4f;
static const float ACCEL_M_S2_PER_LSB = 9.80665f / 8192.0f;
static const float GYRO_RANGE_RAD_S = 2000.0f * 3.14159265f / 180.0f;

static qimu_cf_f32 filter;
static qimu_wire_encoder encoder;
static uint8_t frame[QIMU_WIRE_MAX_FRAME];
static uint32_t samples, accel_rejected;

static bool write_reg(uint8_t reg, uint8_t value)
{
    Wire.beginTransmission(MPU_ADDR);
    Wire.write(reg);
    Wire.write(value);
    return Wire.endTransmission() == 0;
}

static bool read_regs(uint8_t reg, uint8_t *buf, uint8_t len)
{
    Wire.beginTransmission(MPU_ADDR);
    Wire.write(reg);
    if (Wire.endTransmission(false) != 0 || Wire.requestFrom(MPU_ADDR, len) != len) {
        return false;
    }
    for (uint8_t i = 0; i < len; i++) {
        buf[i] = (uint8_t)Wire.read();
    }
    return true;
}

// Wake the part on the X gyro's PLL (4.28), DLPF_CFG 3 (44 Hz, 1 kHz internal rate, 4.3),
// 1 kHz / (1 + 9) = 100 Hz (4.2), the full scales above, and the data-ready status (4.14).
static bool mpu_start()
{
    uint8_t id = 0;
    return read_regs(REG_WHO_AM_I, &id, 1) && id == 0x68 && write_reg(REG_PWR_MGMT_1, 0x01) &&
           write_reg(REG_CONFIG, 0x03) && write_reg(REG_SMPLRT_DIV, 9) &&
           write_reg(REG_GYRO_CONFIG, 3 << 3) && write_reg(REG_ACCEL_CONFIG, 1 << 3) &&
           write_reg(REG_INT_ENABLE, 0x01);
}

static int16_t be16(const uint8_t *p)
{
    return (int16_t)((uint16_t)p[0] << 8 | p[1]);
}

static void send_frame(size_t n)
{
    Serial.write(frame, n);
}

static uint16_t wire_flags(uint16_t f)
{
    uint16_t w = 0;
    w |= (f & QIMU_CF_FLAG_INITIALIZING) ? QIMU_WIRE_OFLAG_INITIALISING : 0u;
    w |= (f & QIMU_CF_FLAG_ACCEL_REJECTED) ? QIMU_WIRE_OFLAG_ACCEL_REJECTED : 0u;
    w |= (f & QIMU_CF_FLAG_AT_REST) ? QIMU_WIRE_OFLAG_REST : 0u;
    w |= (f & QIMU_CF_FLAG_GYRO_OVERRANGE) ? QIMU_WIRE_OFLAG_GYRO_SATURATED : 0u;
    return w;
}

static int32_t to_q30(float v)
{
    return (int32_t)lround(v * 1073741824.0f);
}

static void stream(uint32_t t_us, const int16_t gyro[3], const int16_t accel[3])
{
    qimu_wire_raw raw = {};
    for (int i = 0; i < 3; i++) {
        raw.gyro[i] = gyro[i];
        raw.accel[i] = accel[i];
    }
    raw.gyro_scale_rad_s = GYRO_RAD_S_PER_LSB;
    raw.accel_scale_m_s2 = ACCEL_M_S2_PER_LSB;
    send_frame(qimu_wire_encode_raw(&encoder, t_us, &raw, frame, sizeof frame));

    qimu_quat_f32 q = qimu_cf_quat_f32(&filter);
    qimu_wire_orientation o;
    o.q.w = to_q30(q.w);
    o.q.x = to_q30(q.x);
    o.q.y = to_q30(q.y);
    o.q.z = to_q30(q.z);
    o.flags = wire_flags(qimu_cf_flags_f32(&filter));
    send_frame(qimu_wire_encode_orientation(&encoder, t_us, &o, frame, sizeof frame));

    if (samples % 100u == 0u) {
        qimu_vec3_f32 b = qimu_cf_bias_f32(&filter);
        qimu_wire_status s = {};
        s.sample_rate_mhz = (uint32_t)(RATE_HZ * 1000.0f);
        s.gyro_bias_urad_s[0] = (int32_t)lround(b.x * 1e6f);
        s.gyro_bias_urad_s[1] = (int32_t)lround(b.y * 1e6f);
        s.gyro_bias_urad_s[2] = (int32_t)lround(b.z * 1e6f);
        s.accel_rejected = accel_rejected;
        send_frame(qimu_wire_encode_status(&encoder, t_us, &s, frame, sizeof frame));
    }
}

static void print(void)
{
    float yaw, pitch, roll;
    qimu_cf_euler_f32(&filter, &yaw, &pitch, &roll);
    Serial.print(F("yaw "));
    Serial.print(yaw * 57.29578f, 1);
    Serial.print(F(" pitch "));
    Serial.print(pitch * 57.29578f, 1);
    Serial.print(F(" roll "));
    Serial.print(roll * 57.29578f, 1);
    Serial.print(F(" deg  flags 0x"));
    Serial.println(qimu_cf_flags_f32(&filter), HEX);
}

void setup()
{
    Serial.begin(BAUD);
    Wire.begin();
    Wire.setClock(400000);
    qimu_cf_config_f32 cfg;
    qimu_cf_config_default_f32(&cfg);
    cfg.sample_rate_hz = RATE_HZ;
    cfg.gyro_range_rad_s = GYRO_RANGE_RAD_S;
    while (!mpu_start() || qimu_cf_init_f32(&filter, &cfg) != QIMU_CF_OK) {
        if (!STREAM_WIRE) {
            Serial.println(F("no MPU-6050 at 0x68 (or the filter refused its configuration)"));
        }
        delay(1000);
    }
    if (STREAM_WIRE) {
        qimu_wire_encoder_init(&encoder);
        qimu_wire_device_info info = {};
        info.library_version = qimu_version();
        info.sample_rate_mhz = (uint32_t)(RATE_HZ * 1000.0f);
        info.earth_frame = (uint8_t)cfg.earth_frame;
        info.core = QIMU_WIRE_CORE_F32;
        memcpy(info.sensor, "mpu6050", 7);
        send_frame(qimu_wire_encode_device_info(&encoder, 0, &info, frame, sizeof frame));
    }
}

void loop()
{
    uint8_t st = 0, b[14];
    // Poll DATA_RDY_INT (4.16); reading INT_STATUS clears it.
    if (!read_regs(REG_INT_STATUS, &st, 1) || (st & 0x01) == 0 || !read_regs(REG_ACCEL_XOUT_H, b, 14)) {
        return;
    }
    uint32_t t_us = micros();
    // ACCEL_XOUT_H .. GYRO_ZOUT_L: accel x y z, temperature, gyro x y z, big-endian (4.17-4.19).
    int16_t accel[3] = {be16(b), be16(b + 2), be16(b + 4)};
    int16_t gyro[3] = {be16(b + 8), be16(b + 10), be16(b + 12)};
    qimu_vec3_f32 g = {gyro[0] * GYRO_RAD_S_PER_LSB, gyro[1] * GYRO_RAD_S_PER_LSB,
                       gyro[2] * GYRO_RAD_S_PER_LSB};
    qimu_vec3_f32 a = {accel[0] * ACCEL_M_S2_PER_LSB, accel[1] * ACCEL_M_S2_PER_LSB,
                       accel[2] * ACCEL_M_S2_PER_LSB};
    qimu_cf_update_f32(&filter, &g, &a, NULL);
    samples++;
    accel_rejected += (qimu_cf_flags_f32(&filter) & QIMU_CF_FLAG_ACCEL_REJECTED) != 0;
    if (STREAM_WIRE) {
        stream(t_us, gyro, accel);
    } else if (samples % 10u == 0u) {
        print();
    }
}
