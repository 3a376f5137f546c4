"""TFRecord files of ``tf.train.Example`` records, read without TensorFlow.

Framing, per record, little-endian: uint64 payload length, uint32 masked CRC32C of those
8 bytes, the payload, uint32 masked CRC32C of the payload. The records are indexed from
their length fields first (a truncated or corrupt file fails before any conversion), then
read one at a time with their CRCs checked (``crc32c``, in C) and decoded by protobuf
with the ``tfrecord`` package's ``Example`` message. (The ``tfrecord`` package's own
reader skips the CRCs and reads whole files in order, so the framing is read here.)
"""

from __future__ import annotations

import struct
from pathlib import Path
from typing import Literal, NamedTuple

import crc32c
import numpy as np
from google.protobuf.message import DecodeError
from tfrecord import example_pb2

from src.common.errors import DataError

_MASK_DELTA = 0xA282EAD8  # TFRecord's CRC mask


def masked_crc32c(data: bytes | memoryview) -> int:
    """TFRecord's masked CRC: rotated right by 15 bits plus a constant (so CRCs of CRCs stay strong)."""
    crc = crc32c.crc32c(data)
    return (((crc >> 15) | (crc << 17)) + _MASK_DELTA) & 0xFFFFFFFF


class Span(NamedTuple):
    start: int  # byte offset of the record's length field
    length: int  # payload bytes


def index_records(path: Path) -> list[Span]:
    """Where each record lies, from the length fields alone (their CRCs checked, payloads not read):
    a truncated or corrupt file fails here, before any conversion starts."""
    spans: list[Span] = []
    try:
        size = path.stat().st_size
        with open(path, "rb") as fh:
            pos = 0
            while pos < size:
                where = f"{path}: record {len(spans)} at byte {pos}"
                header = fh.read(12)
                if len(header) < 12:
                    raise DataError(f"{where}: truncated (a {len(header)}-byte header; the file ends there)")
                length, crc = struct.unpack("<QI", header)
                if masked_crc32c(header[:8]) != crc:
                    raise DataError(f"{where}: length CRC mismatch (corrupt file, or not a TFRecord file)")
                end = pos + 12 + length + 4
                if end > size:
                    raise DataError(f"{where}: truncated ({length}-byte payload, {size - pos - 12} bytes left)")
                spans.append(Span(pos, length))
                pos = fh.seek(end)
    except OSError as exc:
        raise DataError(f"{path}: cannot read ({exc.strerror})") from None
    return spans


def read_payload(path: Path, index: int, span: Span) -> bytes:
    """One record's payload, its CRC checked."""
    try:
        with open(path, "rb") as fh:
            fh.seek(span.start + 12)
            data = fh.read(span.length + 4)
    except OSError as exc:
        raise DataError(f"{path}: cannot read ({exc.strerror})") from None
    if len(data) != span.length + 4:
        raise DataError(f"{path}: record {index} at byte {span.start}: truncated (the file shrank while read)")
    payload = data[: span.length]
    if masked_crc32c(payload) != struct.unpack("<I", data[span.length :])[0]:
        raise DataError(f"{path}: record {index} at byte {span.start}: payload CRC mismatch (corrupt file)")
    return payload


class Feature(NamedTuple):
    kind: Literal["bytes", "float", "int64"]
    value: list[bytes] | np.ndarray  # bytes entries, or float32 / int64 values


def decode(path: Path, index: int, payload: bytes) -> dict[str, Feature | None]:
    """name -> Feature of one serialised ``tf.train.Example`` (None for a feature with no
    kind set); a payload that is not one is a DataError naming the file and the record."""
    try:
        example = example_pb2.Example.FromString(payload)
    except DecodeError as exc:
        raise DataError(f"{path}: record {index}: not a tf.train.Example ({exc})") from None
    out: dict[str, Feature | None] = {}
    for name, feature in example.features.feature.items():
        kind = feature.WhichOneof("kind")
        if kind == "bytes_list":
            out[name] = Feature("bytes", list(feature.bytes_list.value))
        elif kind == "float_list":
            out[name] = Feature("float", np.array(feature.float_list.value, dtype=np.float32))
        elif kind == "int64_list":
            out[name] = Feature("int64", np.array(feature.int64_list.value, dtype=np.int64))
        else:
            out[name] = None
    return out
