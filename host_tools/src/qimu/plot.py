# SPDX-License-Identifier: MIT
"""`qimu plot FILE -o PNG`: orientation, Euler angles and flags over time.

FILE is a trace (docs/trace-format.md; its quaternion columns, and the truth/eval/rest flags) or
a stream capture written by `qimu record --wire` (the orientation frames and their flags). A
capture with filter internals frames (docs/wire-protocol.md, 0x05) gets three more panels: the
tilt and heading innovation, the rejection timers and the rest timer.
"""
import argparse
import math
import sys
from typing import Optional

import numpy as np

from qimu import extras, stream_record, trace, wire
from qimu.errors import CliError
from qimu.hints import Array, PathLike, SubParsers
from qimu.outputs import check_output_file

FORMATS = (".png", ".svg", ".pdf")  # what the output name may end in: the figure's format
FIRST_FRAME_WITHIN = 1 << 20  # bytes of a stream capture in which a good frame must come
DPI_RANGE = (20, 600)  # 600 dpi is a 6000 x 4800 pixel figure, about 115 MB to draw


def add_parser(subparsers: SubParsers) -> None:
    p = subparsers.add_parser(
        "plot", help="plot orientation, Euler angles and flags of a recording to PNG",
        description="Plot a trace or a stream capture: quaternion components, yaw/pitch/roll "
                    "(ZYX, degrees) and flags over time, to a PNG file.",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="examples:\n  qimu plot walk.csv.gz -o walk.png\n  qimu plot walk.qwire -o walk.png")
    p.add_argument("file", metavar="FILE", help="trace (.csv, .csv.gz) or stream capture")
    group = p.add_argument_group("output")
    group.add_argument("-o", "--output", required=True, metavar="PNG",
                       help="image to write: .png, or .svg or .pdf for a vector figure")
    group.add_argument("--title", default=None, help="figure title (default: the file name)")
    group.add_argument("--dpi", type=_dpi, default=110,
                       help=f"resolution, {DPI_RANGE[0]} to {DPI_RANGE[1]} dots per inch of the "
                            "10 x 8 inch figure, 10 x 13 with filter internals (default: "
                            "%(default)s)")
    p.set_defaults(func=run)


def _dpi(text):
    try:
        v = int(text)
    except ValueError:
        v = None
    if v is None or not DPI_RANGE[0] <= v <= DPI_RANGE[1]:
        raise argparse.ArgumentTypeError(f"expected a whole number from {DPI_RANGE[0]} to "
                                         f"{DPI_RANGE[1]}, got {text!r}")
    return v


def _read_capture(path: PathLike) -> "Optional[tuple[Array, Array, list, list[float]]]":
    """The orientation and internals frames of a stream capture in arrival order: (frame types,
    t [s] on one time axis, messages, times [s] where the device restarted), or None when it
    has no orientation frame. A file with no good frame in its first FIRST_FRAME_WITHIN bytes
    is no capture (a stream has frames from its start): reading stops there."""
    dec = wire.Decoder()
    types, t_us, msgs = [], [], []
    done = 0
    with open(path, "rb") as f:
        while True:
            data = f.read(1 << 16)
            if not data or (done >= FIRST_FRAME_WITHIN and not dec.counters.frames):
                break
            done += len(data)
            for fr in dec.feed(data):
                if fr.type in (wire.TYPE_ORIENTATION, wire.TYPE_INTERNALS):
                    types.append(fr.type)
                    t_us.append(fr.timestamp_us)
                    msgs.append(wire.parse(fr))
    if wire.TYPE_ORIENTATION not in types:
        return None
    t = np.array(t_us, dtype=np.int64)
    # Unwrap 2^32 us; a step back that is not the wrap is a restart of the device (as qimu
    # record tells them apart): its next run is drawn after the last, one sample period later.
    d = np.diff(t)
    wrap = (d < -(1 << 31)) & (d + (1 << 32) <= stream_record.WRAP_GAP_MAX_US)
    restart = (d < 0) & ~wrap
    period = int(np.median(d[d > 0])) if np.any(d > 0) else 1
    shift = np.where(wrap, 1 << 32, 0) + np.where(restart, period - d, 0)
    t = t + np.concatenate([[0], np.cumsum(shift)])
    t_s = (t - t[0]) * 1e-6
    return np.array(types), t_s, msgs, list(t_s[1:][restart])


def load_capture(path: PathLike) -> "Optional[tuple[Array, Array, dict[str, Array], list[float]]]":
    """Orientation frames of a stream capture: (t [s], quaternions (n, 4), {flag: (n,) bool},
    times [s] where the device restarted), or None when it has none (see _read_capture)."""
    got = _read_capture(path)
    if got is None:
        return None
    types, t_s, msgs, restarts = got
    sel = types == wire.TYPE_ORIENTATION
    orient = [m for m, k in zip(msgs, sel) if k]
    bits = np.array([m.flags for m in orient])
    named = {name: (bits & bit) != 0 for bit, name in wire.OFLAG_NAMES.items()}
    return t_s[sel], np.array([m.q for m in orient]), named, restarts


def load_internals(path: PathLike) -> "Optional[dict[str, Array]]":
    """Filter internals frames of a stream capture, on the time axis of load_capture(): t [s],
    tilt_deg, heading_deg (NaN without HEADING_VALID), accel_reject_s, mag_reject_s, rest_s;
    None when the file has none (or is no capture)."""
    got = _read_capture(path)
    if got is None:
        return None
    types, t_s, msgs, _ = got
    sel = types == wire.TYPE_INTERNALS
    ins = [m for m, k in zip(msgs, sel) if k]
    if not ins:
        return None
    return {
        "t": t_s[sel],
        "tilt_deg": np.array([m.tilt_innovation_cdeg / 100 for m in ins]),
        "heading_deg": np.array([m.heading_innovation_cdeg / 100 if m.heading_valid else np.nan
                                 for m in ins]),
        "accel_reject_s": np.array([m.accel_reject_s for m in ins]),
        "mag_reject_s": np.array([m.mag_reject_s for m in ins]),
        "rest_s": np.array([m.rest_s for m in ins]),
    }


def _is_text(head: bytes) -> bool:
    return head == b"\x1f\x8b" or head.startswith(b"#")


def _is_trace(path: PathLike) -> bool:
    with open(path, "rb") as f:
        return _is_text(f.read(2))


def load(path: PathLike) -> "tuple[Array, Array, dict[str, Array], list[float]]":
    try:
        with open(path, "rb") as f:
            head = f.read(2)
    except OSError as e:
        raise CliError(f"cannot read {path}: {e.strerror}") from None
    if _is_text(head):
        try:
            tr = trace.read(path)
        except trace.TraceError as e:
            raise CliError(str(e)) from None
        return tr.t, tr.quat, {"truth": tr.truth_valid, "eval": tr.evaluate, "rest": tr.at_rest}, []
    got = load_capture(path)
    if got is None:
        raise CliError(f"{path}: neither a trace nor a stream capture with orientation frames")
    return got


def _plot_internals(axes, v: "dict[str, Array]") -> None:
    """The three internals panels: innovation angles, rejection timers, rest timer."""
    t = v["t"]
    axes[0].plot(t, v["tilt_deg"], lw=0.8, label="tilt")
    # (only the frames of updates with a magnetometer sample have one: drawn through those)
    ok = np.isfinite(v["heading_deg"])
    axes[0].plot(t[ok], v["heading_deg"][ok], lw=0.8, label="heading")
    axes[0].set_ylabel("innovation [deg]")
    axes[0].legend(loc="upper right", ncol=2, fontsize="small")
    axes[1].plot(t, v["accel_reject_s"], lw=0.8, label="accel")
    axes[1].plot(t, v["mag_reject_s"], lw=0.8, label="mag")
    axes[1].set_ylabel("rejected [s]")
    axes[1].legend(loc="upper right", ncol=2, fontsize="small")
    axes[2].plot(t, v["rest_s"], lw=0.8, color="C2")
    axes[2].set_ylabel("rest [s]")


def run(args: argparse.Namespace) -> int:
    check_output_file(args.output, FORMATS)
    t, q, flags, restarts = load(args.file)
    internals = None if _is_trace(args.file) else load_internals(args.file)
    matplotlib = extras.need("matplotlib", "qimu plot")
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    euler = np.array([wire.euler_zyx_deg(row) if np.all(np.isfinite(row)) else (math.nan,) * 3
                      for row in q]) if len(q) else np.zeros((0, 3))
    rows, ratios = (6, [3, 3, 2, 2, 2, 2]) if internals is not None else (3, [3, 3, 2])
    fig, axes = plt.subplots(rows, 1, figsize=(10, 8 if internals is None else 13), sharex=True,
                             gridspec_kw={"height_ratios": ratios})
    for k, name in enumerate("wxyz"):
        axes[0].plot(t, q[:, k], lw=0.8, label=name)
    axes[0].set_ylabel("quaternion")
    axes[0].set_ylim(-1.05, 1.05)
    axes[0].legend(loc="upper right", ncol=4, fontsize="small")
    for k, name in enumerate(("yaw", "pitch", "roll")):
        axes[1].plot(t, euler[:, k], lw=0.8, label=name)
    axes[1].set_ylabel("angle [deg]")
    axes[1].set_ylim(-185, 185)
    axes[1].legend(loc="upper right", ncol=3, fontsize="small")
    names = list(flags)
    for row, name in enumerate(names):
        on = np.asarray(flags[name], bool)
        axes[2].fill_between(t, row + 0.1, row + 0.1 + 0.8 * on, step="post", lw=0)
    axes[2].set_yticks(np.arange(len(names)) + 0.5)
    axes[2].set_yticklabels(names, fontsize="small")
    axes[2].set_ylim(0, max(1, len(names)))
    axes[2].set_ylabel("flags")
    if internals is not None:
        _plot_internals(axes[3:], internals)
    axes[-1].set_xlabel("time [s]")
    for ax in axes:
        ax.grid(True, alpha=0.3)
        for x in restarts:
            ax.axvline(x, color="k", ls="--", lw=0.8)
    fig.suptitle(args.title or str(args.file))
    fig.tight_layout()
    try:
        fig.savefig(args.output, dpi=args.dpi)
    except OSError as e:
        raise CliError(f"cannot write {args.output}: {e.strerror}") from None
    finally:
        plt.close(fig)
    if restarts:
        print(f"qimu plot: {args.file} holds {len(restarts) + 1} runs of the device (it "
              "restarted): drawn one after another, a dashed line at each restart",
              file=sys.stderr)
    extra = f", {len(internals['t'])} filter internals" if internals is not None else ""
    print(f"wrote {args.output} ({len(t)} samples{extra})")
    return 0
