# SPDX-License-Identifier: MIT
"""`qimu plot FILE -o PNG`: orientation, Euler angles and flags over time.

FILE is a trace (docs/trace-format.md; its quaternion columns, and the truth/eval/rest flags) or
a stream capture written by `qimu record --wire` (the orientation frames and their flags).
"""
import argparse
import math
import sys
from typing import Optional

import numpy as np

from qimu import stream_record, trace, wire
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
                            "10 x 8 inch figure (default: %(default)s)")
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


def load_capture(path: PathLike) -> "Optional[tuple[Array, Array, dict[str, Array], list[float]]]":
    """Orientation frames of a stream capture: (t [s], quaternions (n, 4), {flag: (n,) bool},
    times [s] where the device restarted), or None when it has none. A file with no good frame
    in its first FIRST_FRAME_WITHIN bytes is no capture (a stream has frames from its start):
    reading stops there."""
    dec = wire.Decoder()
    t_us, quats, flags = [], [], []
    done = 0
    with open(path, "rb") as f:
        while True:
            data = f.read(1 << 16)
            if not data or (done >= FIRST_FRAME_WITHIN and not dec.counters.frames):
                break
            done += len(data)
            for fr in dec.feed(data):
                if fr.type == wire.TYPE_ORIENTATION:
                    m = wire.Orientation.unpack(fr.body)
                    t_us.append(fr.timestamp_us)
                    quats.append(m.q)
                    flags.append(m.flags)
    if not t_us:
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
    bits = np.array(flags)
    named = {name: (bits & bit) != 0 for bit, name in wire.OFLAG_NAMES.items()}
    t_s = (t - t[0]) * 1e-6
    return t_s, np.array(quats), named, list(t_s[1:][restart])


def load(path: PathLike) -> "tuple[Array, Array, dict[str, Array], list[float]]":
    try:
        with open(path, "rb") as f:
            head = f.read(2)
    except OSError as e:
        raise CliError(f"cannot read {path}: {e.strerror}") from None
    is_text = head == b"\x1f\x8b" or head.startswith(b"#")
    if is_text:
        try:
            tr = trace.read(path)
        except trace.TraceError as e:
            raise CliError(str(e)) from None
        return tr.t, tr.quat, {"truth": tr.truth_valid, "eval": tr.evaluate, "rest": tr.at_rest}, []
    got = load_capture(path)
    if got is None:
        raise CliError(f"{path}: neither a trace nor a stream capture with orientation frames")
    return got


def run(args: argparse.Namespace) -> int:
    check_output_file(args.output, FORMATS)
    t, q, flags, restarts = load(args.file)
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    euler = np.array([wire.euler_zyx_deg(row) if np.all(np.isfinite(row)) else (math.nan,) * 3
                      for row in q]) if len(q) else np.zeros((0, 3))
    fig, axes = plt.subplots(3, 1, figsize=(10, 8), sharex=True,
                             gridspec_kw={"height_ratios": [3, 3, 2]})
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
    axes[2].set_xlabel("time [s]")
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
    print(f"wrote {args.output} ({len(t)} samples)")
    return 0
