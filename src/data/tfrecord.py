"""TFRecord files of ``tf.train.Example`` records, read (and, for tests, written) without TensorFlow.

Framing, per record, little-endian: uint64 payload length, uint32 masked CRC32C of those 8 bytes,
the payload, uint32 masked CRC32C of the payload. The payload is a protobuf ``Example`` (field 1:
``Features``) whose ``Features`` (field 1) is a map<string, Feature>; a ``Feature`` is one of
``BytesList`` (1), ``FloatList`` (2) or ``Int64List`` (3), each a repeated field 1. Only this subset
of protobuf is decoded; fields outside it are skipped, as protobuf readers must.

The CRC32C runs in numpy over many blocks at once and folds the block CRCs together: a byte-wise
Python loop would take seconds per MeshGraphNets record (7.6 MB for FLAGSIMPLE) and hours per file.
"""

from __future__ import annotations

import functools
import struct
from pathlib import Path
from typing import Iterable, Iterator, Literal, Mapping, NamedTuple, Sequence

import numpy as np

from src.errors import DataError

# --- CRC32C (Castagnoli), bit-reflected, init and final xor 0xFFFFFFFF ---

_POLY = 0x82F63B78
_BLOCK = 4096  # bytes per block of the parallel CRC (a multiple of 4)


def _slicing_tables() -> list[np.ndarray]:
    """T[k][b]: the register after byte b followed by k zero bytes, from register 0 (slicing by 4)."""
    t = np.arange(256, dtype=np.uint32)
    for _ in range(8):
        t = np.where(t & 1, (t >> 1) ^ np.uint32(_POLY), t >> 1).astype(np.uint32)
    tables = [t]
    for _ in range(3):
        tables.append((tables[-1] >> 8) ^ t[tables[-1] & 0xFF])
    return tables


_T = _slicing_tables()
_T0_LIST = _T[0].tolist()


def _words(registers: np.ndarray, words: np.ndarray) -> np.ndarray:
    """Advance every register by the 4-byte little-endian words of its column, one row at a time."""
    t0, t1, t2, t3 = _T
    for w in words:
        x = registers ^ w
        registers = t3[x & 0xFF] ^ t2[(x >> 8) & 0xFF] ^ t1[(x >> 16) & 0xFF] ^ t0[x >> 24]
    return registers


@functools.cache
def _block_shift() -> tuple[list[int], ...]:
    """Byte tables of the linear map 'append _BLOCK zero bytes' on a register."""
    inputs = (np.arange(256, dtype=np.uint32)[None, :] << (8 * np.arange(4, dtype=np.uint32))[:, None]).ravel()
    out = _words(inputs, np.zeros((_BLOCK // 4, 1), dtype=np.uint32))
    return tuple(out.reshape(4, 256)[k].tolist() for k in range(4))


def crc32c(data: bytes | memoryview) -> int:
    data = memoryview(data).cast("B")
    if len(data) < _BLOCK:
        crc = 0xFFFFFFFF
        for b in data:
            crc = _T0_LIST[(crc ^ b) & 0xFF] ^ (crc >> 8)
        return crc ^ 0xFFFFFFFF
    # The initial 0xFFFFFFFF register equals complementing the first 4 bytes from a zero register,
    # and zero bytes in front of a zero register change nothing: so pad in front to whole blocks,
    # run all blocks from zero in parallel, then fold: crc(A B) = shift(crc(A), |B|) ^ crc(B).
    pad = -len(data) % _BLOCK
    buf = np.zeros(pad + len(data), dtype=np.uint8)
    buf[pad:] = np.frombuffer(data, dtype=np.uint8)
    buf[pad : pad + 4] ^= 0xFF
    blocks = buf.view("<u4").reshape(-1, _BLOCK // 4)
    crcs = _words(np.zeros(blocks.shape[0], dtype=np.uint32), np.ascontiguousarray(blocks.T)).tolist()
    z0, z1, z2, z3 = _block_shift()
    crc = 0
    for c in crcs:
        crc = z0[crc & 0xFF] ^ z1[(crc >> 8) & 0xFF] ^ z2[(crc >> 16) & 0xFF] ^ z3[crc >> 24] ^ c
    return crc ^ 0xFFFFFFFF


def masked_crc32c(data: bytes | memoryview) -> int:
    """TFRecord's masked CRC: rotated right by 15 bits plus a constant (so CRCs of CRCs stay strong)."""
    crc = crc32c(data)
    return (((crc >> 15) | (crc << 17)) + 0xA282EAD8) & 0xFFFFFFFF


# --- framing ---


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


def frame(payload: bytes) -> bytes:
    header = struct.pack("<Q", len(payload))
    return header + struct.pack("<I", masked_crc32c(header)) + payload + struct.pack("<I", masked_crc32c(payload))


def write_records(path: Path, payloads: Iterable[bytes]) -> None:
    with open(path, "wb") as fh:
        for payload in payloads:
            fh.write(frame(payload))


# --- the tf.train.Example subset of protobuf ---


class Feature(NamedTuple):
    kind: Literal["bytes", "float", "int64"]
    value: list[bytes] | np.ndarray  # bytes entries, or float32 / int64 values


_KINDS = {1: "bytes", 2: "float", 3: "int64"}


def _varint(buf: memoryview, pos: int) -> tuple[int, int]:
    result = shift = 0
    while True:
        if pos >= len(buf):
            raise ValueError("truncated varint")
        b = buf[pos]
        pos += 1
        result |= (b & 0x7F) << shift
        if b < 0x80:
            return result, pos
        shift += 7
        if shift > 63:
            raise ValueError("varint longer than 10 bytes")


def _fields(buf: memoryview) -> Iterator[tuple[int, int, int | memoryview]]:
    """(field number, wire type, value) of one message; length-delimited values as views, no copy."""
    pos = 0
    while pos < len(buf):
        key, pos = _varint(buf, pos)
        wire = key & 7
        if wire == 0:
            value, pos = _varint(buf, pos)
            yield key >> 3, wire, value
            continue
        if wire == 2:
            size, pos = _varint(buf, pos)
        elif wire in (1, 5):  # fixed64, fixed32
            size = 8 if wire == 1 else 4
        else:
            raise ValueError(f"wire type {wire} (groups) is not used by tf.train.Example")
        if pos + size > len(buf):
            raise ValueError("a field runs past the end of its message")
        yield key >> 3, wire, buf[pos : pos + size]
        pos += size


def _signed(v: int) -> int:
    return v - (1 << 64) if v >= 1 << 63 else v


def _feature(buf: memoryview) -> Feature | None:
    kind = None
    for number, wire, value in _fields(buf):
        if number in _KINDS and wire == 2:
            kind = number, value  # a oneof: the last one present wins
    if kind is None:
        return None
    number, body = kind
    entries = [(w, v) for n, w, v in _fields(body) if n == 1]
    if number == 1:
        return Feature("bytes", [bytes(v) for w, v in entries if w == 2])
    if number == 2:  # packed (wire 2) or one fixed32 per value (wire 5)
        parts = [np.frombuffer(v, dtype="<f4") for w, v in entries if w in (2, 5)]
        return Feature("float", np.concatenate(parts) if parts else np.zeros(0, np.float32))
    values: list[int] = []
    for w, v in entries:  # packed varints (wire 2) or one varint per value (wire 0)
        if w == 0:
            values.append(_signed(v))
        elif w == 2:
            pos = 0
            while pos < len(v):
                x, pos = _varint(v, pos)
                values.append(_signed(x))
    return Feature("int64", np.array(values, dtype=np.int64))


def parse_example(payload: bytes) -> dict[str, Feature | None]:
    """name -> Feature of one serialised ``tf.train.Example`` (None for a feature with no kind set).
    Raises ValueError when the bytes are not a well-formed protobuf message."""
    out: dict[str, Feature | None] = {}
    for number, wire, features in _fields(memoryview(payload)):
        if number != 1 or wire != 2:
            continue
        for n, w, entry in _fields(features):
            if n != 1 or w != 2:
                continue
            key, value = b"", memoryview(b"")
            for en, ew, ev in _fields(entry):  # map entry: key = 1, value = 2
                if en == 1 and ew == 2:
                    key = bytes(ev)
                elif en == 2 and ew == 2:
                    value = ev
            out[key.decode("utf-8", errors="replace")] = _feature(value)
    return out


def decode(path: Path, index: int, payload: bytes) -> dict[str, Feature | None]:
    """``parse_example`` with a failure as a DataError naming the file and the record."""
    try:
        return parse_example(payload)
    except ValueError as exc:
        raise DataError(f"{path}: record {index}: not a tf.train.Example ({exc})") from None


def _key(number: int, wire: int) -> bytes:
    return _encode_varint(number << 3 | wire)


def _encode_varint(v: int) -> bytes:
    v &= (1 << 64) - 1  # negative int64 as two's complement, 10 bytes
    out = bytearray()
    while v >= 0x80:
        out.append(v & 0x7F | 0x80)
        v >>= 7
    out.append(v)
    return bytes(out)


def _delimited(number: int, body: bytes) -> bytes:
    return _key(number, 2) + _encode_varint(len(body)) + body


def encode_example(features: Mapping[str, bytes | Sequence[bytes] | np.ndarray]) -> bytes:
    """Serialise a ``tf.train.Example``: bytes (or a list of bytes) -> BytesList, a float array ->
    FloatList, an integer array -> Int64List (both packed, as TensorFlow writes them)."""
    entries = []
    for name, value in features.items():
        if isinstance(value, np.ndarray) and value.dtype.kind == "f":
            feature = _delimited(2, _delimited(1, value.astype("<f4").tobytes()))
        elif isinstance(value, np.ndarray):
            feature = _delimited(3, _delimited(1, b"".join(_encode_varint(int(v)) for v in value.ravel())))
        else:
            items = [value] if isinstance(value, (bytes, bytearray)) else value
            feature = _delimited(1, b"".join(_delimited(1, bytes(v)) for v in items))
        entries.append(_delimited(1, _delimited(1, name.encode()) + _delimited(2, feature)))
    return _delimited(1, b"".join(entries))
