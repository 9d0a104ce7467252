/* SPDX-License-Identifier: MIT */
/* The AK8963 and AK09916 magnetometer models (see emu_ak.h). */
#include "emu_ak.h"

#include <math.h>
#include <string.h>

#include "akm_regs.h"

static int is_8963(const emu_ak *a)
{
    return a->type == EMU_AK8963;
}

static uint8_t mode_reg(const emu_ak *a)
{
    return is_8963(a) ? AK8963_CNTL1 : AK09916_CNTL2;
}

static uint8_t mode(const emu_ak *a)
{
    return (uint8_t)(a->regs[mode_reg(a)] & (is_8963(a) ? AK8963_MODE_MASK : AK09916_MODE_MASK));
}

void emu_ak_reset(emu_ak *a)
{
    memset(a->regs, 0, sizeof a->regs);
    a->ptr = 0;
    if (is_8963(a)) {
        a->regs[AK8963_WIA] = AK8963_WIA_VALUE;
    } else {
        a->regs[0x00] = 0x48; /* WIA1: AKM's company ID */
        a->regs[AK09916_WIA2] = AK09916_WIA2_VALUE;
    }
    a->resets++;
}

void emu_ak_init(emu_ak *a, emu_ak_type t)
{
    memset(a, 0, sizeof *a);
    a->type = t;
    a->asa[0] = 176;
    a->asa[1] = 177;
    a->asa[2] = 165;
    emu_ak_reset(a);
    a->resets = 0;
}

int emu_ak_continuous(const emu_ak *a)
{
    uint8_t m = mode(a);
    if (a->type == EMU_AK_NONE) {
        return 0;
    }
    /* AK8963: 0010 (8 Hz), 0110 (100 Hz); AK09916: 00010, 00100, 00110, 01000. */
    return is_8963(a) ? m == 0x02u || m == 0x06u
                      : m == 0x02u || m == 0x04u || m == 0x06u || m == 0x08u;
}

double emu_ak_adjust(const emu_ak *a, int k)
{
    return is_8963(a) ? ((double)a->asa[k] - 128.0) * 0.5 / 128.0 + 1.0 : 1.0;
}

static void put_le16(uint8_t *p, int v)
{
    uint16_t u = (uint16_t)(v & 0xFFFF);
    p[0] = (uint8_t)(u & 0xFFu);
    p[1] = (uint8_t)(u >> 8);
}

void emu_ak_measure(emu_ak *a, const double field_ut[3])
{
    int bit16 = !is_8963(a) || (a->regs[AK8963_CNTL1] & AK8963_BIT_16) != 0u;
    double lsb = bit16 ? 0.15 : 0.6, sum = 0.0;
    double lim = !is_8963(a) ? 32752.0 : bit16 ? 32760.0 : 8190.0;
    uint8_t st1 = is_8963(a) ? AK8963_ST1 : AK09916_ST1;
    uint8_t hxl = is_8963(a) ? AK8963_HXL : AK09916_HXL;
    uint8_t st2 = is_8963(a) ? AK8963_ST2 : AK09916_ST2;
    int k;

    if (!emu_ak_continuous(a)) {
        return;
    }
    for (k = 0; k < 3; k++) {
        double c = round(field_ut[k] / (lsb * emu_ak_adjust(a, k)));
        c = c > lim ? lim : c < -lim ? -lim : c;
        put_le16(&a->regs[hxl + 2 * k], (int)c);
        a->field_ut[k] = field_ut[k];
        sum += fabs(field_ut[k]);
    }
    if (a->regs[st1] & AKM_ST1_DRDY) {
        a->regs[st1] |= AKM_ST1_DOR; /* the previous reading was skipped */
        a->overruns++;
    }
    a->regs[st1] |= AKM_ST1_DRDY;
    /* [AK8963] 6.4.3.2: the sum of the axes' magnitudes must stay below 4912 uT. */
    a->regs[st2] =
        (uint8_t)((sum >= 4912.0 ? AKM_ST2_HOFL : 0u) | (is_8963(a) && bit16 ? AKM_ST2_BITM : 0u));
    a->overflows += sum >= 4912.0;
    a->measurements++;
}

void emu_ak_write(emu_ak *a, const uint8_t *data, size_t n)
{
    size_t i;
    if (n == 0) {
        return;
    }
    a->ptr = (uint8_t)(data[0] & 0x3Fu);
    for (i = 1; i < n; i++) {
        uint8_t reg = a->ptr, v = data[i];
        if (reg == (is_8963(a) ? AK8963_CNTL2 : AK09916_CNTL3)) {
            if (v & AKM_SRST) {
                emu_ak_reset(a);
                return;
            }
        } else if (reg == mode_reg(a) || (is_8963(a) && reg == 0x0C)) { /* + ASTC */
            if (reg == mode_reg(a) && mode(a) != 0u &&
                (v & (is_8963(a) ? AK8963_MODE_MASK : AK09916_MODE_MASK)) != 0u) {
                a->mode_violations++; /* a mode to another without power-down between */
            }
            a->regs[reg] = v;
        }
        a->ptr = (uint8_t)((reg + 1u) & 0x3Fu);
    }
}

void emu_ak_read(emu_ak *a, uint8_t *buf, size_t n)
{
    uint8_t st1 = is_8963(a) ? AK8963_ST1 : AK09916_ST1;
    uint8_t first = is_8963(a) ? AK8963_HXL : AK09916_HXL;
    uint8_t last = is_8963(a) ? AK8963_ST2 : AK09916_ST2;
    int fuse = is_8963(a) && mode(a) == AK8963_MODE_FUSE_ROM, clear = 0;
    size_t i;

    for (i = 0; i < n; i++) {
        uint8_t reg = a->ptr;
        if (is_8963(a) && reg >= AK8963_ASAX && reg < AK8963_ASAX + 3) {
            buf[i] = fuse ? a->asa[reg - AK8963_ASAX] : 0u;
        } else {
            buf[i] = a->regs[reg];
        }
        clear |= reg >= first && reg <= last;
        a->ptr = (uint8_t)((reg + 1u) & 0x3Fu);
    }
    if (clear) {
        a->regs[st1] &= (uint8_t) ~(AKM_ST1_DRDY | AKM_ST1_DOR);
    }
}

void emu_ak_master_read(emu_ak *a, uint8_t slv_addr, uint8_t slv_reg, uint8_t slv_ctrl,
                        uint8_t *ext, int *nack)
{
    *nack = 0;
    if (!(slv_ctrl & 0x80u) || !(slv_addr & 0x80u)) {
        return; /* slave 0 off, or a write (not used by the drivers, not modelled) */
    }
    if (a->type == EMU_AK_NONE || a->silent || (slv_addr & 0x7Fu) != AKM_I2C_ADDR) {
        *nack = 1;
        return;
    }
    a->ptr = (uint8_t)(slv_reg & 0x3Fu);
    emu_ak_read(a, ext, slv_ctrl & 0x0Fu);
    a->master_reads++;
}
