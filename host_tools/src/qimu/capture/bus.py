# SPDX-License-Identifier: MIT
"""The bus of `qimu capture`: one device on /dev/i2c-N through smbus2, every transfer retried
with exponential back-off and counted, SensorLost when nothing good comes back in time."""
import errno
import fcntl
import os
import time
from dataclasses import dataclass, field
from typing import Optional

from qimu import extras
from qimu.errors import CliError

BACKOFF_FIRST_S = 0.001    # the first retry waits this long, each further one twice as long
BACKOFF_MAX_S = 0.064

# errno -> counter name. ENXIO and EREMOTEIO are what i2c adapters return for a missing ACK.
ERROR_KINDS = {errno.EIO: "io", errno.ENXIO: "nack", errno.EREMOTEIO: "nack",
               errno.ETIMEDOUT: "timeout", errno.EAGAIN: "arbitration"}
COUNTER_ORDER = ("nack", "io", "timeout", "short", "arbitration")


class SensorLost(Exception):
    """No good transfer (or no new sample) for --lost-after seconds."""


@dataclass
class Counters:
    errors: "dict[str, int]" = field(default_factory=lambda: {k: 0 for k in COUNTER_ORDER})
    retries: int = 0        # transfers repeated after an error
    recoveries: int = 0     # error runs that ended in a good transfer
    reprobes: int = 0       # WHO_AM_I read again after the device stopped answering
    reconfigures: int = 0   # setup written again because the registers had lost it
    gaps: int = 0           # samples missing by their timestamps (late reads)
    gpio_misses: int = 0    # data-ready seen in the status register without a GPIO edge
    invalid: int = 0        # samples the part marked invalid (a sensor not running)
    repeats: int = 0        # a sample read twice (a new one came between status and data)

    def total_errors(self) -> int:
        return sum(self.errors.values())

    def error_text(self) -> str:
        parts = [f"{k} {v}" for k, v in self.errors.items() if v]
        return ", ".join(parts) if parts else "none"


class Bus:
    """One device on /dev/i2c-N. read()/write() retry failed transfers with back-off and raise
    SensorLost when nothing good has come back for lost_after seconds."""

    def __init__(self, number, lost_after_s, counters, stop):
        smbus2 = extras.need("smbus2", "qimu capture")
        self.smbus2 = smbus2
        self.path = f"/dev/i2c-{number}"
        try:
            self.smbus = smbus2.SMBus(number)
        except FileNotFoundError:
            raise CliError(f"{self.path} does not exist (is i2c-dev loaded and the bus "
                           "enabled?)") from None
        except PermissionError:
            raise CliError(f"{self.path}: permission denied (join the group that owns it, "
                           "often i2c)") from None
        except OSError as e:
            raise CliError(f"cannot open {self.path}: {e.strerror}") from None
        try:
            funcs = self.smbus.funcs
        except OSError as e:
            self.smbus.close()
            raise CliError(f"{self.path}: I2C_FUNCS failed: {e.strerror}") from None
        # A combined write-register + read transfer where the adapter can do plain I2C, else
        # the SMBus I2C-block read (at most 32 bytes: every burst here is 14).
        self.plain_i2c = bool(funcs & smbus2.I2cFunc.I2C)
        if not self.plain_i2c and not funcs & smbus2.I2cFunc.SMBUS_READ_I2C_BLOCK:
            self.smbus.close()
            raise CliError(f"{self.path}: the adapter has neither plain I2C nor SMBus "
                           "I2C-block reads")
        self.address = None
        self.lost_after_s = lost_after_s
        self.counters = counters
        self.stop = stop
        self.last_error = None
        self.in_error = False
        self.nacked = False   # the current error run had a missing ACK: the part may be new

    def close(self) -> None:
        self.smbus.close()

    def _read_once(self, reg, n, address):
        s2 = self.smbus2.smbus2
        if self.plain_i2c:
            # Register pointer write and read in one combined transfer (repeated start).
            msg_w = self.smbus2.i2c_msg.write(address, [reg])
            msg_r = self.smbus2.i2c_msg.read(address, n)
            done = fcntl.ioctl(self.smbus.fd, s2.I2C_RDWR,
                               s2.i2c_rdwr_ioctl_data.create(msg_w, msg_r))
            if done != 2:
                raise _Short(f"{done} of 2 messages")
            return bytes(msg_r)
        # smbus2's read_i2c_block_data hides how many bytes came back (block[0]): the same
        # ioctl with its structures, looking at that count.
        self.smbus._set_address(address)
        msg = s2.i2c_smbus_ioctl_data.create(read_write=s2.I2C_SMBUS_READ, command=reg,
                                             size=s2.I2C_SMBUS_I2C_BLOCK_DATA)
        msg.data.contents.byte = n
        fcntl.ioctl(self.smbus.fd, s2.I2C_SMBUS, msg)
        got = msg.data.contents.block[0]
        if got != n:
            raise _Short(f"{got} of {n} bytes")
        return bytes(msg.data.contents.block[1:n + 1])

    def _write_once(self, reg, value, address):
        self.smbus.write_byte_data(address, reg, value)

    def _transfer(self, fn, *args, attempts=None):
        """fn(*args) with retries; attempts=None retries until lost_after_s has passed."""
        start = None
        delay = BACKOFF_FIRST_S
        tries = 0
        while True:
            try:
                result = fn(*args)
            except (OSError, _Short) as e:
                kind = "short" if isinstance(e, _Short) else ERROR_KINDS.get(e.errno)
                if kind is None and e.errno == errno.EBUSY:
                    raise CliError(f"{self.path} address 0x{self.address:02x} is in use by a "
                                   "kernel driver (unbind it first)") from None
                if kind is None:
                    raise CliError(f"{self.path} address 0x{self.address:02x}: "
                                   f"{os.strerror(e.errno)}") from None
                self.counters.errors[kind] += 1
                self.last_error = f"{kind}: {e}"
                self.in_error = True
                self.nacked |= kind == "nack"
                tries += 1
                now = time.monotonic()
                start = now if start is None else start
                if self.stop.requested:
                    raise Stopped() from None
                if (attempts is not None and tries >= attempts) or \
                        now - start >= self.lost_after_s:
                    raise SensorLost(f"no good transfer for {now - start:.2f} s "
                                     f"(last error {self.last_error})") from None
                self.counters.retries += 1
                time.sleep(delay)
                delay = min(2 * delay, BACKOFF_MAX_S)
                continue
            if self.in_error:
                self.counters.recoveries += 1
                self.in_error = False
            return result

    def read(self, reg: int, n: int, attempts: Optional[int] = None,
             address: Optional[int] = None) -> bytes:
        """n bytes from reg of the part (or of the chip at address)."""
        return self._transfer(self._read_once, reg, n, address or self.address,
                              attempts=attempts)

    def write(self, reg: int, value: int, address: Optional[int] = None) -> None:
        return self._transfer(self._write_once, reg, value, address or self.address)


class Stopped(Exception):
    """Ctrl-C or SIGTERM while a transfer was being retried."""


class _Short(Exception):
    """A transfer that moved fewer bytes or messages than asked."""
