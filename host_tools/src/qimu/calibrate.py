# SPDX-License-Identifier: MIT
"""`qimu calibrate`: magnetometer hard- and soft-iron calibration on the host (docs/magcal.md).

Fits m_cal = S (m_raw - h) to the magnetometer samples of a trace, of a text file of samples, or
live from the stream (the raw frames carry the magnetometer), showing the coverage of the sphere
of directions as it goes; prints the result and writes it as JSON, as a C initializer for the
on-device calibrator (qimu_magcal_restore_f32), and in Fusion's, MotionCal's and Magneto's
conventions. With --from it converts a calibration from one of those instead of fitting.
"""
import argparse
import sys
import time
from typing import Callable, Optional

import numpy as np

from qimu import magfit, stream, trace, wire
from qimu.errors import CliError
from qimu.hints import SubParsers
from qimu.outputs import check_output_file

FORMATS = ("json", "fusion", "motioncal", "magneto")
PROGRESS_STEPS = 10  # progress lines over a file
LIVE_FIT_S = 1.0     # live: refit and report this often [s]


def add_parser(sub: SubParsers) -> None:
    p = sub.add_parser(
        "calibrate", help="magnetometer hard/soft-iron calibration from a trace or the stream",
        description="Fit the magnetometer calibration m_cal = S (m_raw - h) (hard-iron offset "
                    "h, soft-iron matrix S; docs/magcal.md) to the samples of a trace, of a "
                    "text file of 'mx my mz' lines [uT], or live from the stream's raw frames "
                    "(--port). Shows the coverage of the sphere of directions as it goes, "
                    "prints the result and writes it in the formats asked for. A fit covering "
                    "less than --min-coverage of the directions is refused.",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="examples:\n"
               "  qimu sim mag-dance --mag-iron board -o dance.csv.gz\n"
               "  qimu calibrate dance.csv.gz --json cal.json --c magcal_saved.c --plot cal.png\n"
               "  qimu calibrate --port /dev/ttyACM0 --duration 60 --json cal.json\n"
               "  qimu calibrate samples.txt --fusion fusion.json --motioncal motioncal.txt\n"
               "  qimu calibrate --from motioncal motioncal.txt --json cal.json --field 50\n")
    p.add_argument("input", nargs="?", metavar="INPUT",
                   help="a trace (.csv, .csv.gz) or a text file of 'mx my mz' lines [uT]")
    g = p.add_argument_group("live")
    g.add_argument("--port", metavar="PORT", help="fit live from the stream on " +
                   stream.PORT_HELP + " instead of INPUT")
    stream.add_port_arguments(p, positional=False)
    run_group = stream.add_run_arguments(p)
    run_group.add_argument("--until-coverage", type=float, metavar="F",
                           help="live: stop once a fit covers this fraction of the directions")
    g = p.add_argument_group("fit")
    g.add_argument("--field", type=float, default=0.0, metavar="UT",
                   help="scale S so that |m_cal| is this field [uT] (default: det S = 1, the "
                        "field as the sensor reads it on average)")
    g.add_argument("--min-coverage", type=float, default=magfit.MIN_COVERAGE, metavar="F",
                   help="refuse a fit covering less of the directions (default: %(default)s)")
    g.add_argument("--no-align", action="store_true",
                   help="keep S symmetric: do not turn it by the rotation the accelerometer of "
                        "a trace shows (docs/magcal.md, \"Alignment\")")
    g.add_argument("--from", dest="from_format", choices=FORMATS,
                   help="convert the calibration in file INPUT from this format instead of "
                        "fitting")
    g = p.add_argument_group("output")
    g.add_argument("--json", metavar="FILE", help="qimu's JSON (model, offset, matrix, figures)")
    g.add_argument("--c", dest="c_file", metavar="FILE",
                   help="a C initializer of qimu_magcal_saved_f32 (qimu/magcal.h)")
    g.add_argument("--c-name", default="qimu_magcal_saved", metavar="NAME",
                   help="the C variable's name (default: %(default)s)")
    g.add_argument("--fusion", metavar="FILE", help="Fusion's softIronMatrix and hardIronOffset "
                   "(JSON)")
    g.add_argument("--motioncal", metavar="FILE", help="MotionCal's offset + matrix block")
    g.add_argument("--magneto", metavar="FILE", help="Magneto's bias b and matrix A^-1")
    g.add_argument("--plot", metavar="FILE.png",
                   help="the sphere of directions seen and the bins covered (live: redrawn "
                        "as it goes)")
    p.set_defaults(func=run)


def _outputs(a) -> "list[tuple[str, str, Callable[[magfit.Calibration], str]]]":
    outs = [("--json", a.json, magfit.to_json),
            ("--c", a.c_file, lambda c: magfit.to_c(c, a.c_name)),
            ("--fusion", a.fusion, magfit.to_fusion),
            ("--motioncal", a.motioncal, magfit.to_motioncal),
            ("--magneto", a.magneto, magfit.to_magneto)]
    return [(o, path, fn) for o, path, fn in outs if path]


def _check_args(a) -> None:
    if (a.input is None) == (a.port is None):
        raise CliError("give INPUT (a trace or a text file of samples) or --port PORT")
    if a.from_format and a.input is None:
        raise CliError("--from converts the calibration in file INPUT: give INPUT")
    if not 0.0 <= a.min_coverage <= 1.0:
        raise CliError(f"--min-coverage must be in [0, 1], got {a.min_coverage:g}")
    if not 0.0 <= a.field < 1000.0:
        raise CliError(f"--field must be in [0, 1000) uT, got {a.field:g}")
    if a.until_coverage is not None and not 0.0 < a.until_coverage <= 1.0:
        raise CliError(f"--until-coverage must be in (0, 1], got {a.until_coverage:g}")
    if not a.c_name.isidentifier():
        raise CliError(f"--c-name must be a C identifier, got '{a.c_name}'")
    for option, path, _ in _outputs(a):
        check_output_file(path, (), option)
    if a.plot:
        check_output_file(a.plot, (".png",), "--plot")


def read_accel(path: str) -> Optional[np.ndarray]:
    """The accelerometer samples beside the magnetometer's of a trace (None for a text file)."""
    if not path.endswith((".csv", ".csv.gz")):
        return None
    tr = trace.read(path)
    return tr.acc[np.isfinite(tr.mag[:, 0])]


def read_samples(path: str) -> np.ndarray:
    """The magnetometer samples [uT] of a trace, or of a text file of 'mx my mz' lines
    ('#' comments; commas or white space between the values)."""
    if path.endswith((".csv", ".csv.gz")):
        try:
            tr = trace.read(path)
        except OSError as e:
            raise CliError(f"cannot read {path}: {e.strerror}") from None
        except trace.TraceError as e:
            raise CliError(str(e)) from None
        if not tr.has_mag:
            raise CliError(f"{path}: the trace has no magnetometer samples")
        return tr.mag[np.isfinite(tr.mag[:, 0])]
    try:
        with open(path, encoding="utf-8") as f:
            lines = f.readlines()
    except OSError as e:
        raise CliError(f"cannot read {path}: {e.strerror}") from None
    except UnicodeDecodeError:
        raise CliError(f"{path}: not a text file of 'mx my mz' lines") from None
    rows = []
    for k, line in enumerate(lines, 1):
        text = line.split("#", 1)[0].replace(",", " ").split()
        if not text:
            continue
        try:
            values = [float(v) for v in text]
        except ValueError:
            raise CliError(f"{path}:{k}: expected 'mx my mz' numbers, got '{line.strip()}'") from None
        if len(values) != 3:
            raise CliError(f"{path}:{k}: expected 3 values, got {len(values)}")
        rows.append(values)
    return np.array(rows, float).reshape(-1, 3)


def progress_line(m: np.ndarray, field_ut: float, where: str) -> str:
    """Coverage so far: from a fit of the samples so far, or from the extremes' midpoint while
    they give none."""
    try:
        cal = magfit.fit(m, field_ut)
        return (f"{where}: {len(m)} samples, coverage {cal.coverage:.0%}, offset "
                + " ".join(f"{v:+.1f}" for v in cal.hard_iron_ut) + f" uT, residual "
                f"{cal.residual:.2%}")
    except magfit.FitError:
        centre = 0.5 * (m.max(axis=0) + m.min(axis=0)) if len(m) else np.zeros(3)
        return f"{where}: {len(m)} samples, coverage {magfit.coverage(m - centre):.0%} (no fit yet)"


def report(cal: magfit.Calibration) -> str:
    s = cal.soft_iron
    return "\n".join([
        f"magnetometer calibration: m_cal = S (m_raw - h), from {cal.samples} samples "
        f"({cal.used} used)",
        "  h [uT] " + " ".join(f"{v:+9.3f}" for v in cal.hard_iron_ut),
        *(("  S      " if i == 0 else "         ") + " ".join(f"{v:+9.5f}" for v in s[i])
          for i in range(3)),
        f"  field {cal.field_ut:.3f} uT, coverage {cal.coverage:.0%} of the directions, "
        f"residual {cal.residual:.2%} RMS, axis ratio {cal.axis_ratio:.3f}"])


def plot_sphere(m: np.ndarray, cal: Optional[magfit.Calibration], path: str) -> None:
    """The directions seen (calibrated when there is a fit) on the unit sphere, and the map of
    the direction bins covered."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    centre = cal.hard_iron_ut if cal is not None else 0.5 * (m.max(axis=0) + m.min(axis=0))
    v = cal.apply(m) if cal is not None else m - centre
    u = v / np.maximum(np.linalg.norm(v, axis=1, keepdims=True), 1e-9)
    fig = plt.figure(figsize=(10, 4.6))
    ax = fig.add_subplot(1, 2, 1, projection="3d")
    ax.scatter(u[:, 0], u[:, 1], u[:, 2], s=2, c=np.arange(len(u)), cmap="viridis")
    ax.set_box_aspect((1, 1, 1))
    ax.set_title("directions seen (colour: time)")
    b = magfit.bin_index(m - centre)
    seen = np.zeros(magfit.BINS, dtype=bool)
    seen[b[b >= 0]] = True
    ax2 = fig.add_subplot(1, 2, 2)
    ax2.imshow(seen.reshape(magfit.BANDS, magfit.SECTORS), origin="lower", cmap="Greens",
               vmin=0, vmax=1.3, extent=(0, 360, -1, 1), aspect="auto")
    ax2.set_xlabel("azimuth [deg]")
    ax2.set_ylabel("z of the direction (equal-area bands)")
    ax2.set_title(f"bins covered: {seen.mean():.0%}")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def from_file(a: argparse.Namespace) -> "tuple[np.ndarray, magfit.Calibration]":
    m = read_samples(a.input)
    try:
        magfit.check_samples(m)
    except magfit.FitError as e:
        raise CliError(f"{a.input}: {e}") from None
    step = max(len(m) // PROGRESS_STEPS, magfit.MIN_SAMPLES)
    for end in range(step, len(m), step):
        print(progress_line(m[:end], a.field, f"{end / len(m):4.0%} of {a.input}"),
              file=sys.stderr)
    try:
        cal = magfit.fit(m, a.field)
    except magfit.FitError as e:
        raise CliError(f"{a.input}: {e}") from None
    acc = None if a.no_align else read_accel(a.input)
    if acc is not None:
        deg = magfit.align(cal, m, acc)
        print(f"aligned to the accelerometer: S turned by {deg:.2f} deg", file=sys.stderr)
    return m, cal


def live(a: argparse.Namespace) -> "tuple[np.ndarray, magfit.Calibration]":
    limit = stream.RunLimit(a)
    reader = stream.Reader(a.port, stream.port_settings(a), line=a.line, reopen=not a.no_reopen)
    rows: "list[tuple[float, float, float]]" = []
    next_fit = time.monotonic() + LIVE_FIT_S
    try:
        while True:
            for f in reader.poll():
                msg = wire.parse(f)
                if isinstance(msg, wire.Raw) and msg.flags & wire.RFLAG_MAG_VALID:
                    rows.append(tuple(c * msg.mag_scale_ut for c in msg.mag))
            now = time.monotonic()
            if limit.reached(reader.decoder.counters.frames, now):
                break
            if now >= next_fit and len(rows) >= magfit.MIN_SAMPLES:
                next_fit = now + LIVE_FIT_S
                m = np.array(rows)
                line = progress_line(m, a.field, "live")
                print(line, file=sys.stderr, flush=True)
                if a.plot:
                    plot_sphere(m, None, a.plot)
                if a.until_coverage is not None and "no fit" not in line:
                    if magfit.fit(m, a.field).coverage >= a.until_coverage:
                        break
    except KeyboardInterrupt:
        pass
    except EOFError as e:
        print(f"qimu calibrate: the port went away: {e}", file=sys.stderr)
    finally:
        reader.close()
    m = np.array(rows, float).reshape(-1, 3)
    try:
        return m, magfit.fit(m, a.field)
    except magfit.FitError as e:
        raise CliError(f"{a.port}: {e}") from None


def run(a: argparse.Namespace) -> int:
    _check_args(a)
    m = None
    if a.from_format:
        try:
            with open(a.input, encoding="utf-8") as f:
                text = f.read()
        except OSError as e:
            raise CliError(f"cannot read {a.input}: {e.strerror}") from None
        try:
            cal = magfit.from_text(text, a.from_format, a.input)
        except magfit.FitError as e:
            raise CliError(str(e)) from None
        if a.field > 0:
            cal.field_ut = a.field
    else:
        m, cal = from_file(a) if a.input is not None else live(a)
        if cal.coverage < a.min_coverage:
            raise CliError(f"the samples cover {cal.coverage:.0%} of the directions, less than "
                           f"--min-coverage {a.min_coverage:.0%}: turn the device through "
                           "every orientation (a slow figure-eight while rolling it)")
    print(report(cal))
    for option, path, fn in _outputs(a):
        try:
            text = fn(cal)
        except magfit.FitError as e:
            raise CliError(f"{option}: {e}") from None
        with open(path, "w", encoding="utf-8") as f:
            f.write(text)
        print(f"wrote {path}", file=sys.stderr)
    if a.plot and m is not None:
        plot_sphere(m, cal, a.plot)
        print(f"wrote {a.plot}", file=sys.stderr)
    return 0
