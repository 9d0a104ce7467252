/* SPDX-License-Identifier: MIT */
/**
 * @file emu_bus.h
 * @brief An I2C bus segment with one emulated part (emu_imu.h) at one address, with fault
 *        injection and counters. Used in-process by the driver tests (as a qimu_bus) and by
 *        the LD_PRELOAD i2c-dev emulator (i2cemu_preload.c).
 *
 * A transfer is one bus operation of the caller: one read_regs/write_reg of a qimu_bus, one
 * ioctl(I2C_RDWR) (all its messages), one ioctl(I2C_SMBUS), one read() or write(). Transfers
 * are numbered from 1. Faults (emu_bus_add_faults()):
 *
 *     KIND@START[xCOUNT][/EVERY]   transfers START ... START+COUNT-1 (COUNT default 1),
 *                                  repeated every EVERY transfers when given
 *     nack      the transfer fails with ENXIO (no ACK)
 *     eio       the transfer fails with EIO
 *     timeout   the transfer fails with ETIMEDOUT
 *     again     the transfer fails with EAGAIN (what an adapter returns when it lost
 *               arbitration: the kernel's Documentation/i2c/fault-codes.rst)
 *     short     a read of 2 bytes or more returns only half of them (first half; transfers
 *               without such a read are not affected and not counted)
 *     drdy_low  data-ready status reads as clear (a stuck data-ready line)
 *     drdy_high data-ready status reads as set (stuck high); both counted per status poll
 *               in the window
 *     vanish    the device is gone (every transfer ENXIO); on the first transfer after the
 *               window it is back in its power-on state, so the caller must re-probe and
 *               re-configure it
 *
 * A failed transfer has no effect on the part. Messages to another address fail with ENXIO.
 */
#ifndef QIMU_EMU_BUS_H
#define QIMU_EMU_BUS_H

#include <stddef.h>
#include <stdint.h>
#include <stdio.h>

#include "emu_imu.h"
#include "sensor.h"

typedef enum {
    EMU_FAULT_NACK = 0,
    EMU_FAULT_EIO,
    EMU_FAULT_TIMEOUT,
    EMU_FAULT_AGAIN,
    EMU_FAULT_SHORT,
    EMU_FAULT_DRDY_LOW,
    EMU_FAULT_DRDY_HIGH,
    EMU_FAULT_VANISH,
    EMU_FAULT_KINDS
} emu_fault_kind;

/** What happens when the source has no more samples. */
typedef enum {
    EMU_END_HOLD = 0, /**< the part keeps its last sample; no new data-ready */
    EMU_END_NACK      /**< the device stops answering (every transfer ENXIO) */
} emu_end_mode;

typedef struct {
    emu_fault_kind kind;
    uint64_t start, count, every;
} emu_fault;

#define EMU_MAX_FAULTS 32

typedef struct {
    uint64_t transfers;                 /**< every transfer attempted */
    uint64_t failed;                    /**< transfers that returned an error */
    uint64_t shorted;                   /**< transfers cut short */
    uint64_t injected[EMU_FAULT_KINDS]; /**< transfers a fault of each kind was applied to
                                            (drdy_*: status reads changed) */
    uint64_t wrong_addr;                /**< messages to an address with no device */
    uint64_t vanish_episodes;           /**< times the device disappeared */
    uint64_t returns;                   /**< times it came back in power-on state */
    uint64_t end_nacks;                 /**< transfers refused after the end of the source */
    uint64_t bytes_read, bytes_written;
} emu_bus_counters;

typedef struct {
    uint8_t addr; /**< the part's 7-bit address */
    int read;     /**< 1: read into buf */
    uint8_t *buf;
    size_t len;
    size_t done; /**< bytes transferred (set by emu_bus_transfer) */
} emu_msg;

typedef struct {
    emu_imu *dev;
    uint8_t addr;
    uint8_t mag_addr; /**< address of the LIS3MDL beside an LSM6DSOX, or of the AK inside an
                           MPU-9250 / ICM-20948 (set by emu_bus_init; 0: none) */
    emu_end_mode end_mode;
    emu_fault faults[EMU_MAX_FAULTS];
    size_t n_faults;
    int vanished;
    double sim_now_s; /**< the clock of the qimu_bus adapter (advanced by its delay_us) */
    emu_bus_counters n;
} emu_bus;

/** Name of a fault kind ("nack", ...). */
const char *emu_fault_name(emu_fault_kind k);

/** @brief A bus with dev at addr, no faults. */
void emu_bus_init(emu_bus *b, emu_imu *dev, uint8_t addr);

/**
 * @brief Adds the faults of spec (comma-separated items, see the file comment).
 * @return 0, or -1 with a one-line message in err
 */
int emu_bus_add_faults(emu_bus *b, const char *spec, char *err, size_t err_len);

/**
 * @brief One transfer of n messages at time now_s (the part's clock).
 * @return 0 with every message done, 1 when the transfer was cut short (see done), or
 *         -ENXIO, -EIO, -ETIMEDOUT, -EAGAIN.
 */
int emu_bus_transfer(emu_bus *b, double now_s, emu_msg *msgs, size_t n);

/** @brief A qimu_bus over b: the time is b->sim_now_s, which delay_us advances. */
void emu_bus_as_qimu(emu_bus *b, qimu_bus *out);

/** @brief Writes the counters of the bus and of the part as `key=value` lines. */
void emu_bus_dump(const emu_bus *b, FILE *f);

#endif /* QIMU_EMU_BUS_H */
