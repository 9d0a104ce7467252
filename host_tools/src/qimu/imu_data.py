# SPDX-License-Identifier: MIT
"""An in-memory recording, as the evaluation sees it: IMU samples, optional truth, flags.

This is the common shape the evaluation works on, whatever file it came from (a trace file or a
BROAD trial). Every array has one row per sample; frames and units are fixed:

- t [s]; gyr [rad/s], acc [m/s^2], mag [uT] in the sensor frame; mag rows are NaN where the
  magnetometer had no new sample (or the whole array is None when there is no magnetometer),
- quat: truth, w x y z, orientation of the sensor frame relative to the ENU earth frame
  (v_earth = q v_sensor q*), NaN rows where the truth is invalid (None when there is no truth),
- evaluate: the samples where errors are measured; at_rest: samples known to be at rest,
- gyro_bias: true gyroscope bias [rad/s] per sample when the source knows it (else None),
- gyro_range_rad_s: the gyroscope's full scale [rad/s] when known (the trace key
  gyr_range_rad_s); deg/s only where a peer's API takes it so,
- est_quat, est_bias: an estimate the file carries (a version 2 trace's estimate columns),
  sensor -> ENU, with the mode it was made in (est_mode) and what made it (estimator).
"""
from dataclasses import dataclass, field
from typing import Any, Optional, cast

import numpy as np

from qimu.hints import Array


@dataclass
class Recording:
    name: str
    t: np.ndarray
    gyr: np.ndarray
    acc: np.ndarray
    mag: Optional[np.ndarray] = None
    quat: Optional[np.ndarray] = None
    evaluate: Optional[np.ndarray] = None
    at_rest: Optional[np.ndarray] = None
    gyro_bias: Optional[np.ndarray] = None
    groups: list = field(default_factory=list)
    rate_hz: Optional[float] = None
    source: str = ""  # the file it was read from
    dataset: str = ""  # the collection it belongs to (a data set name, "simulated", ...)
    gyro_range_rad_s: Optional[float] = None  # gyroscope full scale [rad/s], when known
    meta: dict = field(default_factory=dict)  # header keys of a trace file
    est_quat: Optional[np.ndarray] = None  # stored estimate, sensor -> ENU
    est_bias: Optional[np.ndarray] = None  # its gyro bias [rad/s] (NaN rows: none)
    est_mode: str = ""  # 6d or 9d
    estimator: str = ""

    def __post_init__(self):
        n = len(self.t)
        for key in ("gyr", "acc", "mag", "quat", "gyro_bias", "est_quat", "est_bias"):
            a = getattr(self, key)
            if a is not None:
                a = np.asarray(a, dtype=float)
                width = 4 if key in ("quat", "est_quat") else 3
                if a.shape != (n, width):
                    raise ValueError(f"{self.name}: {key} has shape {a.shape}, expected ({n}, {width})")
                setattr(self, key, a)
        for key in ("evaluate", "at_rest"):
            a = getattr(self, key)
            if a is not None:
                a = np.asarray(a, dtype=bool)
                if a.shape != (n,):
                    raise ValueError(f"{self.name}: {key} has shape {a.shape}, expected ({n},)")
                setattr(self, key, a)
        if self.mag is not None and not np.isfinite(self.mag).all(axis=1).any():
            self.mag = None
        if self.rate_hz is None and n > 1:
            self.rate_hz = float((n - 1) / (self.t[-1] - self.t[0]))

    def __len__(self):
        return len(self.t)

    @property
    def has_mag(self) -> bool:
        return self.mag is not None

    @property
    def has_truth(self) -> bool:
        return self.quat is not None and bool(np.isfinite(self.quat).all(axis=1).any())

    @property
    def truth_valid(self) -> Array:
        if self.quat is None:
            return np.zeros(len(self), dtype=bool)
        return np.isfinite(self.quat).all(axis=1)

    @property
    def eval_mask(self) -> Array:
        """Samples where errors are measured: flagged for evaluation and with valid truth."""
        m = self.truth_valid
        return m & self.evaluate if self.evaluate is not None else m

    @property
    def dt(self) -> Array:
        """Sample period per sample [s]: the time to the previous sample (nominal for the first)."""
        nominal = 1.0 / cast(float, self.rate_hz)
        return np.diff(self.t, prepend=self.t[0] - nominal)

    def mag_held(self) -> Optional[Array]:
        """Magnetometer with each missing row holding the last sample (zero-order hold); rows
        before the first sample are zero. None without a magnetometer."""
        if self.mag is None:
            return None
        ok = np.isfinite(self.mag).all(axis=1)
        idx = np.where(ok, np.arange(len(self)), -1)
        idx = np.maximum.accumulate(idx)
        out = np.zeros_like(self.mag)
        have = idx >= 0
        out[have] = self.mag[idx[have]]
        return out

    def crop(self, start_s: Optional[float] = None, stop_s: Optional[float] = None) -> "Recording":
        """The samples with start_s <= t - t[0] < stop_s (either bound may be None)."""
        rel = self.t - self.t[0]
        keep = np.ones(len(self), dtype=bool)
        if start_s is not None:
            keep &= rel >= start_s
        if stop_s is not None:
            keep &= rel < stop_s
        if keep.sum() < 2:
            raise ValueError(f"{self.name}: fewer than 2 samples {crop_range(start_s, stop_s)} "
                             f"(the recording lasts {rel[-1]:g} s)")
        kw: "dict[str, Any]" = {}
        for key in ("t", "gyr", "acc", "mag", "quat", "evaluate", "at_rest", "gyro_bias",
                    "est_quat", "est_bias"):
            a = getattr(self, key)
            kw[key] = a[keep] if a is not None else None
        return Recording(name=self.name, groups=list(self.groups), rate_hz=self.rate_hz,
                         source="", dataset=self.dataset, gyro_range_rad_s=self.gyro_range_rad_s,
                         meta=dict(self.meta), est_mode=self.est_mode,
                         estimator=self.estimator, **kw)


def crop_range(start_s: Optional[float], stop_s: Optional[float]) -> str:
    """Words for the range of crop(start_s, stop_s): 'from 10 s to the end' and the like."""
    start = "from the start" if start_s is None else f"from {start_s:g} s"
    stop = "to the end" if stop_s is None else f"to {stop_s:g} s"
    return f"{start} {stop}"
