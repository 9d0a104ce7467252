#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
"""Host throughput of the tools around the library (reported by `make bench`, never asserted):

  decoder   frames per second of the Python decoder (qimu.wire.Decoder.feed in 4096-byte reads,
            then qimu.wire.parse of every frame) over a stream written by the C encoder
            (qimu-wire-emit --raw: per sample a raw and an orientation frame, as qimu-replay
            --stream sends them);
  replay    samples per second of qimu-replay over a committed trace, the whole process (read
            the gzip CSV, filter, write the CSV to /dev/null), qimu-f32 and qimu-q30, 6D and 9D;
  harness   samples per second of the Fusion harness (bench/host/fusion_replay.c: the same job,
            gzip CSV in, x-io Fusion, CSV out, written the plain way with fgets, strtod and
            printf), run interleaved with qimu-replay on the same trace: the peer of
            qimu-replay as a whole program;
  peers     samples per second of the peers' Python packages (imufusion, vqf, as `qimu eval`
            runs them) over the same trace, in memory (the trace read once before timing). They
            are the closest thing to a peer of qimu-replay; the ratio compares a whole program
            with a library call on arrays, so it favours the peers.

Every figure is the median of --runs repetitions of wall-clock time. Writes records
({impl, target: host, mode, metric, value}) as JSON. Runs in the project's venv (numpy, qimu).
"""
import argparse
import gzip
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time


def median_time(fn, runs):
    times = []
    for _ in range(runs):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def decoder_rate(emit, samples, runs):
    from qimu import wire

    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "stream.bin")
        subprocess.run([emit, "--raw", "-r", "0", "-n", str(samples), path], check=True,
                       capture_output=True)
        with open(path, "rb") as fh:
            data = fh.read()
    chunk = 4096
    frames = 2 * samples  # a raw and an orientation frame per sample

    def decode(parse):
        dec = wire.Decoder()
        got = 0
        for i in range(0, len(data), chunk):
            for f in dec.feed(data[i:i + chunk]):
                got += 1
                if parse:
                    wire.parse(f)
        if got != frames:
            raise RuntimeError(f"decoded {got} of {frames} frames")

    out = []
    for parse, mode in ((False, "decode"), (True, "decode+parse")):
        t = median_time(lambda: decode(parse), runs)
        out.append({"impl": "qimu-py-decoder", "target": "host", "mode": mode,
                    "metric": "frames_per_s", "value": frames / t, "frames": frames,
                    "bytes": len(data), "runs": runs})
    return out


def trace_samples(path):
    with gzip.open(path, "rt") if path.endswith(".gz") else open(path) as fh:
        return sum(1 for line in fh if line[:1].isdigit())


def replay_rates(replay, trace, runs, harness=None):
    """qimu-replay (both filters, 6D and 9D) and the Fusion harness, every program once per
    round, so that a change of the machine's load during the runs hits all of them alike."""
    n = trace_samples(trace)
    progs = []
    for filt in ("f32", "q30"):
        for mode in ("6d", "9d"):
            progs.append((f"qimu-{filt}", mode, [replay, "--filter", filt, "--mode", mode,
                                                 "-o", os.devnull, trace],
                          "qimu-replay process: gzip CSV in, CSV out"))
    if harness:
        for mode in ("6d", "9d"):
            progs.append(("fusion-harness", mode, [harness, mode, trace],
                          "bench/host/fusion_replay.c process: gzip CSV in, Fusion, CSV out"))
    times = {i: [] for i in range(len(progs))}
    with open(os.devnull, "w") as null:
        for _ in range(runs):
            for i, (_, _, cmd, _) in enumerate(progs):
                t0 = time.perf_counter()
                subprocess.run(cmd, check=True, stdout=null, stderr=subprocess.PIPE)
                times[i].append(time.perf_counter() - t0)
    out = []
    for i, (impl, mode, _, what) in enumerate(progs):
        out.append({"impl": impl, "target": "host", "mode": mode,
                    "metric": "replay_samples_per_s", "value": n / statistics.median(times[i]),
                    "samples": n, "trace": os.path.basename(trace), "runs": runs, "what": what})
    return out, n


def peer_rates(trace, runs):
    from qimu import estimators, inputs

    rec = inputs.load(trace)
    out, notes = [], []
    for name in ("fusion", "vqf"):
        est = estimators.get(name)
        for mode in ("6d", "9d"):
            try:
                t = median_time(lambda: est.run(rec, mode), runs)
            except Exception as e:  # a missing package: reported, the rest still measured
                notes.append(f"{name} {mode}: {e}")
                continue
            out.append({"impl": name, "target": "host", "mode": mode,
                        "metric": "replay_samples_per_s", "value": len(rec) / t,
                        "samples": len(rec), "trace": os.path.basename(trace), "runs": runs,
                        "what": f"Python package via qimu eval's estimator '{name}', in memory"})
    return out, notes


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--emit", required=True, help="qimu-wire-emit program")
    ap.add_argument("--replay", required=True, help="qimu-replay program")
    ap.add_argument("--trace", required=True, help="trace to replay")
    ap.add_argument("--fusion-harness", help="bench/host/fusion_replay program")
    ap.add_argument("--samples", type=int, default=25000,
                    help="samples in the decoder stream, 2 frames each (default: %(default)s)")
    ap.add_argument("--runs", type=int, default=11, help="repetitions (default: %(default)s)")
    ap.add_argument("--json", required=True, help="write the records here")
    args = ap.parse_args()
    if args.runs < 1 or args.samples < 1:
        ap.error("--runs and --samples must be positive")
    for p in (args.emit, args.replay, args.trace):
        if not os.path.exists(p):
            ap.error(f"{p} does not exist")
    records = decoder_rate(args.emit, args.samples, args.runs)
    rep, _ = replay_rates(args.replay, args.trace, args.runs, args.fusion_harness)
    harness = [r for r in rep if r["impl"] == "fusion-harness"]
    rep = [r for r in rep if r["impl"] != "fusion-harness"]
    peers, notes = peer_rates(args.trace, args.runs)
    records += rep + harness + peers
    for r in rep:
        for p in harness + peers:
            if p["mode"] == r["mode"]:
                records.append({"impl": r["impl"], "target": "host", "mode": r["mode"],
                                "metric": "replay_rate_ratio", "value": r["value"] / p["value"],
                                "peer": p["impl"], "peer_mode": p["mode"]})
    with open(args.json, "w") as fh:
        json.dump({"records": records, "notes": notes}, fh, indent=1)
    for r in records:
        print(f"{r['impl']:16} {r['mode']:13} {r['metric']:22} {r['value']:,.2f}"
              + (f"  (/ {r['peer']})" if "peer" in r else ""))
    for n in notes:
        print(f"note: {n}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
