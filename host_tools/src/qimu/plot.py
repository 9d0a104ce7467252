# SPDX-License-Identifier: MIT
"""`qimu plot FILE -o PNG`: orientation, Euler angles and flags over time.

FILE is a trace (docs/trace-format.md: its truth quaternion and truth/eval/rest flags; a
version 2 trace, such as qimu-replay's or `qimu replay`'s output, also its estimate and the
estimator's flags: estimate and truth are overlaid, with their error angle in a panel of its
own) or a stream capture written by `qimu record --wire` (the orientation frames and their
flags). A capture with filter internals frames (docs/wire-protocol.md, 0x05) gets three more
panels: the tilt and heading innovation, the rejection timers and the rest timer.

Quaternions are drawn sign-continuous (q and -q are one rotation: no jumps between them), Euler
angles without a vertical stroke where they wrap at +-180 deg, and every legend beside its
panel, outside the data.
"""
import argparse
import math
import sys
from dataclasses import dataclass, field
from typing import Any, Optional, cast

import numpy as np

from qimu import extras, inputs, metrics, stream_record, trace, wire
from qimu.quaternion import quat_conj, quat_mul
from qimu.errors import CliError
from qimu.hints import Array, PathLike, SubParsers
from qimu.outputs import check_output_file

FORMATS = (".png", ".svg", ".pdf")
# QIMU_CF_FLAG_* (lib/include/qimu/cf_config.h) by the names the panel shows.
CF_FLAGS = {"init": 0x0001, "at rest": 0x0002, "acc-rej": 0x0004, "mag-rej": 0x0008,
            "bias valid": 0x0010, "gyro over": 0x0020, "dt invalid": 0x0040, "gap": 0x0080,
            "bad gyro": 0x0100, "bad acc": 0x0200, "bad mag": 0x0400, "mag relearned": 0x0800}  # what the output name may end in: the figure's format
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
                            "10 x 8 inch figure (10 x 9.5 with an estimate and its truth), "
                            "10 x 13 with filter internals (default: "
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


@dataclass
class Series:
    """What a figure draws: t [s], the quaternion(s) w x y z (the estimate, the truth; either
    may be None, not both), flags by name, restart times [s]. Quaternions of a trace are in
    its earth frame (an estimate in another frame is converted)."""

    t: Array
    est: Optional[Array]
    truth: Optional[Array]
    flags: "dict[str, Array]"
    restarts: "list[float]" = field(default_factory=list)


def from_trace(tr: trace.Trace) -> Series:
    """A trace's truth (NaN rows where it has none) and, for version 2, its estimate with the
    estimator's flags (qimu's QIMU_CF_FLAG_* by name, or none for an estimator without)."""
    truth = np.where(tr.truth_valid[:, None], tr.quat, np.nan) if tr.has_truth else None
    flags = {"truth": tr.truth_valid, "eval": tr.evaluate, "rest": tr.at_rest}
    est = None
    if tr.estimate is not None:
        est = np.asarray(tr.estimate.quat, dtype=float)
        frame, est_frame = tr.meta["earth_frame"], tr.meta.get("estimate_earth_frame", "ENU")
        if est_frame != frame:  # q_frame = conj(q_ENU_frame) * q_ENU_est * q_est
            est = quat_mul(quat_conj(inputs.TO_ENU[frame]), quat_mul(inputs.TO_ENU[est_frame], est))
        bits = np.asarray(tr.estimate.flags)
        if np.all(bits >= 0):
            flags = {name: (bits & bit) != 0 for name, bit in CF_FLAGS.items()
                     if np.any(bits & bit)} | {"rest (truth)": tr.at_rest}
    return Series(tr.t, est, truth, flags)


def load(path: PathLike) -> Series:
    try:
        with open(path, "rb") as f:
            head = f.read(2)
    except OSError as e:
        raise CliError(f"cannot read {path}: {e.strerror}") from None
    if _is_text(head):
        try:
            return from_trace(trace.read(path))
        except trace.TraceError as e:
            raise CliError(str(e)) from None
    got = load_capture(path)
    if got is None:
        raise CliError(f"{path}: neither a trace nor a stream capture with orientation frames")
    t, q, flags, restarts = got
    return Series(t, q, None, flags, restarts)


def sign_continuous(q: Array, ref: Optional[Array] = None) -> Array:
    """q (N x 4) with each row's sign chosen so that the curve has no jumps: q and -q are the
    same rotation, and a row is flipped where it points away from the previous valid row (NaN
    rows are kept and skipped). With ref (N x 4), each row takes the sign nearest ref's row
    instead, where ref has one, so that a truth is drawn over its estimate."""
    out = np.array(q, dtype=float)
    ok = np.flatnonzero(np.all(np.isfinite(out), axis=1))
    if ok.size:
        v = out[ok]
        flip = np.sum(v[1:] * v[:-1], axis=1) < 0
        sign = np.concatenate([[1.0], np.where(np.cumprod(np.where(flip, -1.0, 1.0)) < 0, -1.0, 1.0)])
        out[ok] = v * sign[:, None]
    if ref is not None:
        away = np.sum(np.nan_to_num(out) * np.nan_to_num(ref), axis=1) < 0
        out[away] = -out[away]
    return out


# A step of an Euler angle from one sample to the next beyond this is no motion (9000 deg/s at
# 100 Hz) but a jump of the representation: the wrap at +-180 deg, or yaw and roll flipping by
# 180 deg as the pitch passes +-90 deg.
EULER_JUMP_DEG = 90.0


def break_wraps(t: Array, angle_deg: Array,
                jump_deg: float = EULER_JUMP_DEG) -> "tuple[Array, Array]":
    """t and an angle with a NaN point inserted wherever it jumps by more than jump_deg from
    one sample to the next (EULER_JUMP_DEG): the line stops there instead of drawing a
    vertical stroke across the panel."""
    jumps = np.flatnonzero(np.abs(np.diff(angle_deg)) > jump_deg) + 1
    return (np.insert(np.asarray(t, dtype=float), jumps, np.nan),
            np.insert(np.asarray(angle_deg, dtype=float), jumps, np.nan))


def _legend(ax, **kw) -> None:
    """The legend beside the panel, outside its data area: it never covers a curve."""
    ax.legend(loc="upper left", bbox_to_anchor=(1.005, 1.0), borderaxespad=0.0,
              fontsize="small", **kw)


def _euler_deg(q: Array) -> Array:
    return np.array([wire.euler_zyx_deg(row) if np.all(np.isfinite(row)) else (math.nan,) * 3
                     for row in q]) if len(q) else np.zeros((0, 3))


def _plot_internals(axes, v: "dict[str, Array]") -> None:
    """The three internals panels: innovation angles, rejection timers, rest timer."""
    t = v["t"]
    axes[0].plot(t, v["tilt_deg"], lw=0.8, label="tilt")
    # (only the frames of updates with a magnetometer sample have one: drawn through those)
    ok = np.isfinite(v["heading_deg"])
    axes[0].plot(t[ok], v["heading_deg"][ok], lw=0.8, label="heading")
    axes[0].set_ylabel("innovation [deg]")
    _legend(axes[0])
    axes[1].plot(t, v["accel_reject_s"], lw=0.8, label="accel")
    axes[1].plot(t, v["mag_reject_s"], lw=0.8, label="mag")
    axes[1].set_ylabel("rejected [s]")
    _legend(axes[1])
    axes[2].plot(t, v["rest_s"], lw=0.8, color="C2")
    axes[2].set_ylabel("rest [s]")


def figure(data: Series, internals: "Optional[dict[str, Array]]" = None,
           title: str = "") -> Any:
    """The matplotlib figure of a Series: quaternion, yaw/pitch/roll, with both an estimate
    and a truth the error angle between them, flags, and the internals panels if given. The
    estimate is drawn solid, the truth dashed in the same colour."""
    plt = _pyplot()
    both = data.est is not None and data.truth is not None
    panels = [("quat", 3), ("euler", 3)] + ([("error", 2)] if both else []) + [("flags", 2)]
    if internals is not None:
        panels += [("internals", 2)] * 3
    height = 13 if internals is not None else (9.5 if both else 8)  # inches, 10 wide
    fig, axes = plt.subplots(len(panels), 1, figsize=(10, height), sharex=True,
                             gridspec_kw={"height_ratios": [h for _, h in panels]},
                             layout="constrained")
    ax = dict(zip([n for n, _ in panels], axes))
    t = data.t
    est = sign_continuous(data.est) if data.est is not None else None
    truth = None
    if data.truth is not None:
        truth = sign_continuous(data.truth, est)
    curves = [(q, style, what) for q, style, what in
              ((est, "-", "estimate"), (truth, "--", "truth")) if q is not None]
    for q, style, what in curves:
        suffix = f" {what}" if both else ""
        for k, name in enumerate("wxyz"):
            ax["quat"].plot(t, q[:, k], style, lw=0.8, color=f"C{k}", label=name + suffix)
        euler = _euler_deg(q)
        for k, name in enumerate(("yaw", "pitch", "roll")):
            ax["euler"].plot(*break_wraps(t, euler[:, k]), style, lw=0.8, color=f"C{k}",
                             label=name + suffix)
    ax["quat"].set_ylabel("quaternion")
    ax["quat"].set_ylim(-1.05, 1.05)
    _legend(ax["quat"], ncol=2 if both else 1)
    ax["euler"].set_ylabel("angle [deg]")
    ax["euler"].set_ylim(-185, 185)
    ax["euler"].set_yticks([-180, -90, 0, 90, 180])
    _legend(ax["euler"], ncol=2 if both else 1)
    if both:
        err = metrics.error_quat(cast(Array, est), cast(Array, truth))
        total, heading, incl = (np.degrees(a) for a in metrics.error_angles(err))
        ax["error"].plot(t, total, lw=0.8, color="k", label="total")
        ax["error"].plot(t, incl, lw=0.8, color="C3", label="inclination")
        ax["error"].plot(t, heading, lw=0.8, color="C4", label="heading")
        ax["error"].set_ylabel("error [deg]")
        _legend(ax["error"])
    names = list(data.flags)
    for row, name in enumerate(names):
        on = np.asarray(data.flags[name], bool)
        ax["flags"].fill_between(t, row + 0.1, row + 0.1 + 0.8 * on, step="post", lw=0)
    ax["flags"].set_yticks(np.arange(len(names)) + 0.5)
    ax["flags"].set_yticklabels(names, fontsize="small")
    ax["flags"].set_ylim(0, max(1, len(names)))
    ax["flags"].set_ylabel("flags")
    if internals is not None:
        _plot_internals(axes[-3:], internals)
    axes[-1].set_xlabel("time [s]")
    for a in axes:
        a.grid(True, alpha=0.3)
        for x in data.restarts:
            a.axvline(x, color="k", ls="--", lw=0.8)
    fig.suptitle(title)
    return fig


def _pyplot() -> Any:
    matplotlib = extras.need("matplotlib", "qimu plot")
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def run(args: argparse.Namespace) -> int:
    check_output_file(args.output, FORMATS)
    data = load(args.file)
    internals = None if _is_trace(args.file) else load_internals(args.file)
    plt = _pyplot()
    fig = figure(data, internals, args.title or str(args.file))
    try:
        fig.savefig(args.output, dpi=args.dpi)
    except OSError as e:
        raise CliError(f"cannot write {args.output}: {e.strerror}") from None
    finally:
        plt.close(fig)
    if data.restarts:
        print(f"qimu plot: {args.file} holds {len(data.restarts) + 1} runs of the device (it "
              "restarted): drawn one after another, a dashed line at each restart",
              file=sys.stderr)
    extra = f", {len(internals['t'])} filter internals" if internals is not None else ""
    what = " (estimate and truth)" if data.est is not None and data.truth is not None else ""
    print(f"wrote {args.output} ({len(data.t)} samples{what}{extra})")
    return 0
