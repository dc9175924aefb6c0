"""A minimal ULog writer for tests (PX4 ULog file format, docs "ULog File Format"): header,
flag bits, formats, info, parameters, subscriptions, data, logged strings, parameter changes
and dropouts. Independent of pyulog, which the decoder uses to read the files back."""

from __future__ import annotations

import struct
from pathlib import Path

import numpy as np

MAGIC = b"ULog\x01\x12\x35"
_CODES = {"uint64_t": "Q", "int64_t": "q", "uint32_t": "I", "int32_t": "i", "uint16_t": "H", "int16_t": "h",
          "uint8_t": "B", "int8_t": "b", "float": "f", "double": "d", "bool": "?", "char": "c"}


def _msg(kind: bytes, payload: bytes) -> bytes:
    return struct.pack("<HB", len(payload), kind[0]) + payload


def _kv(type_name: str, key: str, value) -> bytes:
    k = f"{type_name} {key}".encode()
    if type_name.startswith("char["):
        v = value.encode()
    else:
        v = struct.pack("<" + _CODES[type_name], value)
    return struct.pack("<B", len(k)) + k + v


class UlogWriter:
    """Collects topics and records; :meth:`write` sorts the data records by time."""

    def __init__(self, start_us: int = 0):
        self.start_us = start_us
        self.formats: dict[str, list[tuple[str, str, int]]] = {}  # name -> (type, field, count)
        self.info: list[tuple[str, str, object]] = []
        self.params: list[tuple[str, str, float]] = []
        self.subs: list[tuple[int, str, int]] = []  # (msg_id, topic, multi_id)
        self.records: list[tuple[int, int, bytes]] = []  # (t_us, order, bytes)

    def format(self, name: str, fields: list[tuple[str, str, int]]) -> None:
        """``fields``: (type, name, count) after the implicit ``uint64_t timestamp``; count 1 = scalar."""
        self.formats[name] = fields

    def add_info(self, type_name: str, key: str, value) -> None:
        self.info.append((type_name, key, value))

    def add_param(self, type_name: str, key: str, value) -> None:
        self.params.append((type_name, key, value))

    def subscribe(self, topic: str, multi_id: int = 0) -> int:
        msg_id = len(self.subs)
        self.subs.append((msg_id, topic, multi_id))
        return msg_id

    def data(self, msg_id: int, t_us: int, values: dict[str, object]) -> None:
        topic = self.subs[msg_id][1]
        body = struct.pack("<HQ", msg_id, t_us)
        for typ, name, count in self.formats[topic]:
            v = values.get(name, 0 if count == 1 else [0] * count)
            vs = [v] if count == 1 else list(v)
            body += struct.pack("<" + _CODES[typ] * count, *vs)
        self.records.append((t_us, 1, _msg(b"D", body)))

    def log(self, t_us: int, level: int, text: str) -> None:
        self.records.append((t_us, 0, _msg(b"L", struct.pack("<BQ", ord("0") + level, t_us) + text.encode())))

    def change_param(self, t_us: int, type_name: str, key: str, value) -> None:
        self.records.append((t_us, 0, _msg(b"P", _kv(type_name, key, value))))

    def dropout(self, t_us: int, duration_ms: int) -> None:
        self.records.append((t_us, 2, _msg(b"O", struct.pack("<H", duration_ms))))

    def to_bytes(self) -> bytes:
        out = bytearray(MAGIC + b"\x01" + struct.pack("<Q", self.start_us))
        out += _msg(b"B", bytes(8) + bytes(8) + bytes(24))
        for name, fields in self.formats.items():
            text = f"{name}:uint64_t timestamp;" + "".join(
                f"{typ}{'' if n == 1 else f'[{n}]'} {f};" for typ, f, n in fields)
            out += _msg(b"F", text.encode())
        for typ, k, v in self.info:
            out += _msg(b"I", _kv(typ, k, v))
        for typ, k, v in self.params:
            out += _msg(b"P", _kv(typ, k, v))
        for msg_id, topic, multi in self.subs:
            out += _msg(b"A", struct.pack("<BH", multi, msg_id) + topic.encode())
        for _, _, rec in sorted(self.records, key=lambda r: (r[0], r[1])):
            out += rec
        return bytes(out)

    def write(self, path: str | Path) -> Path:
        path = Path(path)
        path.write_bytes(self.to_bytes())
        return path


def quaternion_wxyz(roll: np.ndarray, pitch: np.ndarray, yaw: np.ndarray) -> np.ndarray:
    """Body(FRD) -> world(NED) quaternion [w, x, y, z] of ZYX Euler angles."""
    cr, sr = np.cos(roll / 2), np.sin(roll / 2)
    cp, sp = np.cos(pitch / 2), np.sin(pitch / 2)
    cy, sy = np.cos(yaw / 2), np.sin(yaw / 2)
    return np.stack([cr * cp * cy + sr * sp * sy, sr * cp * cy - cr * sp * sy,
                     cr * sp * cy + sr * cp * sy, cr * cp * sy - sr * sp * cy], axis=-1)
