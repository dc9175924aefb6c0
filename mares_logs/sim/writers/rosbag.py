"""ROS 1 bag writer of simulated logs (written with ``rosbags``, read back by
:mod:`mares_logs.ingest.rosbag`).

The same topics, fields and values as the MCAP file (:mod:`.mcap`, layout "mares-mcap"), as
ROS 1 messages of types ``mares_msgs/<Name>`` declared from
:data:`~mares_logs.sim.writers.messages.MESSAGES` (``float64`` numbers, ``string`` text; the
definitions travel in the bag's connection records, so any ROS 1 tool can read them); the
bag's receive time of each message is its sample time. The ``mares-mcap`` preset maps it as
it maps the MCAP file. The mission and the injected faults are not in the bag (they are in
the MCAP file's metadata).

Uncompressed 1 MiB chunks, messages sorted by (time, topic order): the same mission and seed
give byte-identical files.
"""

from __future__ import annotations

from pathlib import Path

from ...outputs import atomic_path
from ..closed_loop import SimResult
from .mcap import _message_rows
from .messages import MESSAGES

ROS_TYPES = {"number": "float64", "string": "string"}


def msgtype(schema_name: str) -> str:
    """``mares.Depth`` -> ``mares_msgs/msg/Depth`` (rosbags' name of ROS 1 ``mares_msgs/Depth``)."""
    return f"mares_msgs/msg/{schema_name.split('.', 1)[1]}"


def typestore():
    """A typestore with the ``mares_msgs`` types of :data:`MESSAGES`."""
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    ts = get_typestore(Stores.EMPTY)
    for mt in MESSAGES:
        text = "\n".join(f"{ROS_TYPES[f.type]} {f.name}" for f in mt.fields) + "\n"
        ts.register(get_types_from_msg(text, msgtype(mt.schema_name)))
    return ts


def write_rosbag1(result: SimResult, path: str | Path) -> Path:
    from rosbags.rosbag1 import Writer

    path = Path(path)
    ts = typestore()
    with atomic_path(path, what="sample log") as tmp:
        tmp.unlink()  # rosbags creates the file itself and refuses an existing one
        w = Writer(tmp)
        w.open()
        try:
            conns, types = {}, {}
            for mt in MESSAGES:
                types[mt.key] = (ts.types[msgtype(mt.schema_name)], msgtype(mt.schema_name))
                conns[mt.key] = w.add_connection(mt.topic, msgtype(mt.schema_name), typestore=ts,
                                                 callerid="/mares_sim")
            for t_ns, _, _, key, payload in _message_rows(result):
                cls, name = types[key]
                msg = cls(**{k: ("" if v is None else v) for k, v in payload.items()})
                w.write(conns[key], t_ns, ts.serialize_ros1(msg, name))
        finally:
            w.close()
    return path
