"""MCAP writer of simulated logs (layout: notes/mapping-spec.md, "mares-mcap").

One channel per topic of :data:`~mares_logs.sim.writers.messages.MESSAGES`, JSON messages
(message encoding ``json``) with JSON Schemas (schema encoding ``jsonschema``), log_time =
publish_time = Unix time [ns]. The mission and the ground truth are MCAP metadata records
``mares.mission`` and ``mares.truth`` (key ``json``: canonical JSON); nothing about the
injected faults is in any measurement topic.

Byte-identical output: messages sorted by (time, topic order), fixed JSON formatting, fixed
library string, zstd chunks, no wall clock.
"""

from __future__ import annotations

import json
from pathlib import Path

from mcap.writer import CompressionType, IndexType, Writer

from ...outputs import atomic_open
from ..closed_loop import SimResult
from .canonical import dumps
from .messages import MESSAGE_BY_KEY, MESSAGES

LIBRARY = "mares-logs simulator (mcap json v1)"
PROFILE = ""  # no standard profile applies to JSON messages
CHUNK_SIZE = 1 << 20
#: Chunk, metadata and attachment indexes; per-message indexes are left out (they are
#: optional in the MCAP spec and would be ~40 % of a small file, stored uncompressed).
INDEXES = IndexType.CHUNK | IndexType.METADATA | IndexType.ATTACHMENT


def _message_rows(result: SimResult):
    """(t_ns, topic order, sequence, channel key, payload dict) for every message."""
    rows = []
    order = {m.key: i for i, m in enumerate(MESSAGES)}
    for key, arrays in result.samples.items():
        mt = MESSAGE_BY_KEY[key]
        t_ns = arrays["t_ns"]
        cols = [(f.name, arrays.get(f.name)) for f in mt.fields]
        for i in range(t_ns.size):
            payload = {}
            for name, values in cols:
                if values is None:  # constant fields
                    payload[name] = "estimated" if (key, name) == ("surge", "source") else None
                else:
                    v = values[i]
                    payload[name] = v if isinstance(v, str) else float(v)
            rows.append((int(t_ns[i]), order[key], i, key, payload))
    for i, (t_ns, kind, text) in enumerate(result.events):
        rows.append((int(t_ns), order["event"], i, "event", {"kind": kind, "text": text}))
    rows.sort(key=lambda r: (r[0], r[1], r[2]))
    return rows


def mission_metadata(result: SimResult) -> dict[str, str]:
    m = result.mission
    md = {"name": m.name, "description": m.description, "seed": str(m.seed), "json": dumps(m.to_dict())}
    if m.source and Path(m.source).is_file():
        md["toml"] = Path(m.source).read_text(encoding="utf-8")
    return md


def truth_metadata(result: SimResult) -> dict[str, str]:
    gt = result.ground_truth
    return {"json": dumps(gt), "faults": dumps(gt["faults"]), "model_errors": dumps(gt["model_errors"])}


def write_mcap(result: SimResult, path: str | Path) -> Path:
    path = Path(path)
    with atomic_open(path, "wb", what="sample log") as fh:
        w = Writer(fh, chunk_size=CHUNK_SIZE, compression=CompressionType.ZSTD, index_types=INDEXES)
        w.start(profile=PROFILE, library=LIBRARY)
        channels = {}
        for mt in MESSAGES:
            sid = w.register_schema(name=mt.schema_name, encoding="jsonschema", data=mt.schema_bytes())
            channels[mt.key] = w.register_channel(topic=mt.topic, message_encoding="json", schema_id=sid)
        seq = dict.fromkeys(channels, 0)
        for t_ns, _, _, key, payload in _message_rows(result):
            data = json.dumps(payload, separators=(",", ":"), ensure_ascii=False, allow_nan=False).encode()
            w.add_message(channel_id=channels[key], log_time=t_ns, data=data, publish_time=t_ns,
                          sequence=seq[key])
            seq[key] += 1
        w.add_metadata("mares.mission", mission_metadata(result))
        w.add_metadata("mares.truth", truth_metadata(result))
        w.finish()
    return path
