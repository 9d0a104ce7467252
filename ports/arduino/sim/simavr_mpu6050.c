/* SPDX-License-Identifier: MIT */
/*
 * Runs an Arduino sketch built for the Uno (ATmega328P, 16 MHz) in simavr with an emulated
 * MPU-6050 on its TWI bus (7-bit address 0x68) and keeps what it sends over UART0.
 *
 * The part: WHO_AM_I (0x75) reads 0x68; INT_STATUS (0x3A) reads DATA_RDY_INT (bit 0) while a
 * sample is waiting; a burst read from ACCEL_XOUT_H (0x3B) returns the waiting sample's 14
 * register bytes and, once GYRO_ZOUT_L (0x48) has been read, the next sample is waiting
 * (lockstep: the sketch never waits, none is overwritten unread). Writes are logged.
 * Register addresses: RM-MPU-6000A-00 rev. 4.2, section 3. The register pointer is set by the
 * first byte written after the address and advances with every byte read, as on the part.
 *
 * SAMPLES is a file of 14-byte register images (ACCEL_XOUT_H .. GYRO_ZOUT_L). When all have
 * been read, the run goes on for FLUSH_CYCLES so that the UART drains, then ends.
 * Output: UART bytes to OUT; one "w REG VALUE" line per register write and a summary on stdout.
 * usage: simavr_mpu6050 SKETCH.elf SAMPLES OUT
 */
#include <inttypes.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <simavr/avr_twi.h>
#include <simavr/avr_uart.h>
#include <simavr/sim_avr.h>
#include <simavr/sim_elf.h>
#include <simavr/sim_io.h>
#include <simavr/sim_irq.h>

#define F_CPU_HZ     16000000u
#define MPU_ADDR8    (0x68u << 1) /* address byte, R/W bit clear */
#define REG_INT_STATUS 0x3au
#define REG_DATA_FIRST 0x3bu
#define REG_DATA_LAST  0x48u
#define REG_WHO_AM_I   0x75u
#define SAMPLE_BYTES 14u
#define FLUSH_CYCLES (F_CPU_HZ / 5u)
#define MAX_CYCLES   (F_CPU_HZ * 600ull)

typedef struct {
    avr_irq_t *irq;
    uint8_t regs[128];
    int selected, writing, written;
    uint8_t ptr;
    const uint8_t *samples;
    size_t n, next;
    unsigned long reads, writes;
} mpu;

static FILE *uart_out;
static unsigned long uart_bytes;

static uint8_t mpu_read(mpu *p)
{
    uint8_t r = p->ptr & 0x7fu, v;
    if (r == REG_INT_STATUS) {
        v = p->next < p->n ? 0x01u : 0x00u;
    } else if (r >= REG_DATA_FIRST && r <= REG_DATA_LAST) {
        v = p->next < p->n ? p->samples[p->next * SAMPLE_BYTES + (r - REG_DATA_FIRST)] : 0u;
        if (r == REG_DATA_LAST && p->next < p->n) {
            p->next++;
            p->reads++;
        }
    } else if (r == REG_WHO_AM_I) {
        v = 0x68u;
    } else {
        v = p->regs[r];
    }
    p->ptr++;
    return v;
}

/* Messages from the TWI master (simavr's avr_twi: START with the address byte, WRITE, READ,
 * STOP); the slave answers with ACK or the byte read. */
static void on_twi(struct avr_irq_t *irq, uint32_t value, void *param)
{
    (void)irq;
    mpu *p = param;
    avr_twi_msg_irq_t v;
    v.u.v = value;
    if (v.u.twi.msg & TWI_COND_STOP) {
        p->selected = 0;
    }
    if (v.u.twi.msg & TWI_COND_START) {
        p->selected = (v.u.twi.addr & 0xfeu) == MPU_ADDR8;
        p->writing = (v.u.twi.addr & 1u) == 0u;
        p->written = 0;
        if (p->selected) {
            avr_raise_irq(p->irq + TWI_IRQ_INPUT, avr_twi_irq_msg(TWI_COND_ACK, v.u.twi.addr, 1));
        }
    }
    if (!p->selected) {
        return;
    }
    if (v.u.twi.msg & TWI_COND_WRITE) {
        avr_raise_irq(p->irq + TWI_IRQ_INPUT, avr_twi_irq_msg(TWI_COND_ACK, v.u.twi.addr, 1));
        if (p->written++ == 0) {
            p->ptr = v.u.twi.data;
        } else {
            p->regs[p->ptr & 0x7fu] = v.u.twi.data;
            printf("w %02x %02x\n", p->ptr & 0x7fu, v.u.twi.data);
            p->writes++;
            p->ptr++;
        }
    }
    if (v.u.twi.msg & TWI_COND_READ) {
        avr_raise_irq(p->irq + TWI_IRQ_INPUT, avr_twi_irq_msg(TWI_COND_READ, v.u.twi.addr, mpu_read(p)));
    }
}

static void on_uart(struct avr_irq_t *irq, uint32_t value, void *param)
{
    (void)irq;
    (void)param;
    fputc((int)(value & 0xffu), uart_out);
    uart_bytes++;
}

static uint8_t *read_file(const char *path, size_t *len)
{
    FILE *f = fopen(path, "rb");
    if (f == NULL) {
        return NULL;
    }
    static uint8_t buf[1u << 20];
    *len = fread(buf, 1, sizeof buf, f);
    int bad = ferror(f) || !feof(f);
    fclose(f);
    return bad ? NULL : buf;
}

int main(int argc, char **argv)
{
    if (argc != 4) {
        fprintf(stderr, "usage: simavr_mpu6050 SKETCH.elf SAMPLES OUT\n");
        return 2;
    }
    static mpu part;
    size_t len = 0;
    part.samples = read_file(argv[2], &len);
    if (part.samples == NULL || len == 0 || len % SAMPLE_BYTES != 0) {
        fprintf(stderr, "simavr_mpu6050: %s: not a file of %u-byte samples\n", argv[2],
                SAMPLE_BYTES);
        return 1;
    }
    part.n = len / SAMPLE_BYTES;
    uart_out = fopen(argv[3], "wb");
    elf_firmware_t fw;
    memset(&fw, 0, sizeof fw);
    if (uart_out == NULL || elf_read_firmware(argv[1], &fw) != 0) {
        fprintf(stderr, "simavr_mpu6050: cannot read %s or write %s\n", argv[1], argv[3]);
        return 1;
    }
    avr_t *avr = avr_make_mcu_by_name("atmega328p");
    if (avr == NULL || avr_init(avr) != 0) {
        fprintf(stderr, "simavr_mpu6050: simavr has no atmega328p\n");
        return 1;
    }
    avr->log = LOG_ERROR;
    avr_load_firmware(avr, &fw);
    avr->frequency = F_CPU_HZ;

    static const char *names[TWI_IRQ_COUNT] = {"8<mpu6050.in", "8>mpu6050.out", "8>mpu6050.status"};
    part.irq = avr_alloc_irq(&avr->irq_pool, 0, TWI_IRQ_COUNT, names);
    avr_irq_register_notify(part.irq + TWI_IRQ_OUTPUT, on_twi, &part);
    avr_connect_irq(part.irq + TWI_IRQ_INPUT, avr_io_getirq(avr, AVR_IOCTL_TWI_GETIRQ(0), TWI_IRQ_INPUT));
    avr_connect_irq(avr_io_getirq(avr, AVR_IOCTL_TWI_GETIRQ(0), TWI_IRQ_OUTPUT), part.irq + TWI_IRQ_OUTPUT);

    uint32_t flags = 0;
    avr_ioctl(avr, AVR_IOCTL_UART_GET_FLAGS('0'), &flags);
    flags &= ~(uint32_t)AVR_UART_FLAG_STDIO;
    avr_ioctl(avr, AVR_IOCTL_UART_SET_FLAGS('0'), &flags);
    avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUTPUT), on_uart,
                            NULL);

    int state = cpu_Running;
    avr_cycle_count_t done_at = 0;
    while (state != cpu_Done && state != cpu_Crashed && avr->cycle < MAX_CYCLES) {
        state = avr_run(avr);
        if (part.next == part.n && done_at == 0) {
            done_at = avr->cycle;
        }
        if (done_at != 0 && avr->cycle - done_at > FLUSH_CYCLES) {
            break;
        }
    }
    fclose(uart_out);
    printf("# samples %zu of %zu read, %lu register writes, %lu UART bytes, %.3f s simulated\n",
           part.next, part.n, part.writes, uart_bytes, (double)avr->cycle / F_CPU_HZ);
    if (state == cpu_Crashed || part.next != part.n) {
        fprintf(stderr, "simavr_mpu6050: %s: %s after %zu of %zu samples\n", argv[1],
                state == cpu_Crashed ? "crashed" : "stopped", part.next, part.n);
        return 1;
    }
    return 0;
}
