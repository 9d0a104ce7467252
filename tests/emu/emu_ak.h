/* SPDX-License-Identifier: MIT */
/**
 * @file emu_ak.h
 * @brief Register-level model of the AKM magnetometers inside the MPU-9250 (AK8963) and the
 *        ICM-20948 (AK09916), as they answer on the part's auxiliary bus: to the host in
 *        pass-through, or to the part's I2C master (emu_ak_master_read()).
 *
 * Host test code. Register map: ports/sensors/akm_regs.h (which cites the datasheets).
 * Modelled: WIA (AK8963 0x48; AK09916 WIA1 0x48, WIA2 0x09), the mode register (AK8963 CNTL1
 * with BIT, AK09916 CNTL2), SRST (registers to their reset values, power-down; the fuse ROM
 * stays), the AK8963 fuse ROM ASAX..ASAZ (readable in fuse ROM access mode only, 0 otherwise),
 * a measurement per new field in a continuous mode: counts = round(H / (LSB * adj)) per axis
 * (adj = (ASA - 128) / 256 + 1 on the AK8963, 1 on the AK09916: the part's raw output is the
 * field before the adjustment the driver applies), saturated at +-32760 (AK8963 16-bit),
 * +-8190 (14-bit) or +-32752 (AK09916); ST1.DRDY set, ST1.DOR when the previous reading was
 * not read; ST2.HOFL when |X| + |Y| + |Z| >= 4912 uT; AK8963 ST2.BITM = CNTL1.BIT; reading
 * any of HXL .. ST2 clears DRDY and DOR. Mode changes that do not go through power-down are
 * counted (the datasheets require it).
 * Not modelled: self-test, single and external-trigger measurement, the measurement time,
 * TMPS, the AK09916 FIFO.
 */
#ifndef QIMU_EMU_AK_H
#define QIMU_EMU_AK_H

#include <stddef.h>
#include <stdint.h>

typedef enum { EMU_AK_NONE = 0, EMU_AK8963, EMU_AK09916 } emu_ak_type;

typedef struct {
    emu_ak_type type;
    uint8_t regs[64];
    uint8_t ptr;
    uint8_t asa[3];     /**< AK8963 fuse ROM (default 176, 177, 165: adj 1.1875, 1.1914, 1.1445) */
    double field_ut[3]; /**< the last field measured, in the magnetometer's axes */
    int silent;         /**< 1: it does not answer the part's I2C master (a NACK) */
    uint64_t measurements, overruns, overflows, resets, mode_violations, master_reads;
} emu_ak;

/** @brief A magnetometer of type t in its power-on state. */
void emu_ak_init(emu_ak *a, emu_ak_type t);

/** @brief Power-on / soft reset: registers to reset values, power-down (fuse ROM kept). */
void emu_ak_reset(emu_ak *a);

/** @brief A new field [uT] in the magnetometer's own axes: measured in a continuous mode,
 *         ignored otherwise. */
void emu_ak_measure(emu_ak *a, const double field_ut[3]);

/** @brief 1 in a continuous measurement mode. */
int emu_ak_continuous(const emu_ak *a);

/** @brief The sensitivity adjustment of axis k (1 on the AK09916). */
double emu_ak_adjust(const emu_ak *a, int k);

/** @brief Transfers on its bus (data[0] sets the register pointer; reads auto-increment). */
void emu_ak_write(emu_ak *a, const uint8_t *data, size_t n);
void emu_ak_read(emu_ak *a, uint8_t *buf, size_t n);

/**
 * @brief What slave 0 of the host part's I2C master does at a sample: with I2C_SLV0_EN and
 *        RNW set in ctrl / addr, LENG bytes read from register reg of 7-bit address addr into
 *        ext; *nack set to 1 when no magnetometer is at that address or it is silent (ext
 *        unchanged: it keeps the last reading).
 */
void emu_ak_master_read(emu_ak *a, uint8_t slv_addr, uint8_t slv_reg, uint8_t slv_ctrl,
                        uint8_t *ext, int *nack);

#endif /* QIMU_EMU_AK_H */
