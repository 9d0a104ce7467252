# SPDX-License-Identifier: MIT
"""The implementations measured: ours, the peers, the wire encoder, and the peers' fetch
status (bench/fetch_peers.sh)."""
import sys

LIST_IMPLS = {"qimu_f32": "qimu-f32", "qimu_q30": "qimu-q30", "qimu_cf_q30": "qimu-q30-cf",
              "qimu_wire": "qimu-wire", "qimu_magcal": "qimu-magcal",
              "madgwick": "madgwick",
              "mahony": "mahony", "fusion": "fusion", "vqf": "vqf", "basicvqf": "basicvqf"}
# Objects (basename) that make up each implementation, for the per-module size table.
IMPL_MODULES = {"madgwick": ["madgwick"], "mahony": ["mahony"],
                "fusion": ["FusionAhrs", "FusionBias"], "vqf": ["vqf"], "basicvqf": ["basicvqf"]}
PEERS = ["fusion", "vqf", "basicvqf", "madgwick", "mahony"]
# The case lists of each fetched peer (bench/fetch_peers.sh names them by their PyPI package).
PEER_STATUS_LISTS = {"imufusion": ["fusion"], "vqf": ["vqf", "basicvqf"]}
# Cases whose "update" encodes one wire frame: their counts are per frame.
WIRE_IMPL = "qimu-wire"
# Bytes on the wire per frame type (wire.h: body + header + CRC + COBS byte + delimiter).
WIRE_FRAME_BYTES = {"orientation": 18 + 14, "raw": 32 + 14, "status": 36 + 14, "info": 28 + 14}


def per(impl):
    """The unit of one call of a case's update: a filter update or a wire frame."""
    return "frame" if impl == WIRE_IMPL else "update"


def peer_status(path, lists):
    """The lines of the report on each peer, from the fetch status file; a peer that is missing
    is also said on stderr, and one fetched whose case lists were not built (lists: those
    measured) is said so."""
    lines = []
    with open(path) as fh:
        for line in fh:
            name, state, rest = (line.rstrip("\n").split(" ", 2) + ["", ""])[:3]
            unmeasured = [l for l in PEER_STATUS_LISTS.get(name, []) if l not in lists]
            if state == "ok" and unmeasured:
                lines.append(f"{name} {rest}: fetched from PyPI (sdist); "
                             f"{', '.join(unmeasured)} NOT built or measured in this run "
                             "(see below)")
            elif state == "ok":
                lines.append(f"{name} {rest}: fetched from PyPI (sdist) and measured")
            else:
                lines.append(f"{name}: NOT MEASURED: {rest}")
                print(f"bench: peer {name} missing: {rest}", file=sys.stderr)
    return lines
