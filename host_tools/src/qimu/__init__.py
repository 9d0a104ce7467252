# SPDX-License-Identifier: MIT
"""qimu host tools, and the qimu C library for Python.

    import qimu
    f = qimu.Filter(sample_rate_hz=100)            # float; arithmetic="q30": fixed point
    out = f.update_batch(gyr_rad_s, acc_m_s2, mag_ut)
    out.quat                                       # N x 4, w x y z, sensor -> ENU

`qimu.Filter` (qimu.filter) and `qimu.core` (the quaternion functions) load the compiled
extension on first use, so that the command-line tools start without it.
"""
from typing import TYPE_CHECKING, Any

__version__ = "0.1.0"

if TYPE_CHECKING:
    from qimu import core
    from qimu.filter import Batch, Filter, Sample

__all__ = ["Batch", "Filter", "Sample", "core", "__version__"]


def __getattr__(name: str) -> Any:
    if name in ("Filter", "Sample", "Batch"):
        from qimu import filter as _filter
        return getattr(_filter, name)
    if name == "core":
        import importlib
        return importlib.import_module("qimu.core")
    raise AttributeError(f"module 'qimu' has no attribute {name!r}")
