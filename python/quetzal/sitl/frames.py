"""MAVLink 2 frame boundaries in a byte stream: enough to cut the firmware's output into
datagrams or radio packets without splitting a message (the firmware only emits whole frames)."""

from __future__ import annotations

__all__ = ["split_frames"]

_MAGIC_V2, _MAGIC_V1 = 0xFD, 0xFE
_SIGNED = 0x01


def _frame_len(data: bytes, i: int) -> int:
    if data[i] == _MAGIC_V2:
        if i + 3 > len(data):
            return len(data) - i
        return 12 + data[i + 1] + (13 if data[i + 2] & _SIGNED else 0)
    if data[i] == _MAGIC_V1:
        return 8 + data[i + 1] if i + 2 <= len(data) else len(data) - i
    return 1  # not a frame start: pass the byte on alone (never happens with the firmware)


def split_frames(data: bytes, max_len: int) -> list[bytes]:
    """Chunks of at most max_len bytes (a frame longer than max_len gets a chunk of its own,
    cut at max_len), each cut at a frame boundary."""
    chunks, start, i = [], 0, 0
    while i < len(data):
        n = min(_frame_len(data, i), len(data) - i)
        if i + n - start > max_len and i > start:
            chunks.append(data[start:i])
            start = i
        i += n
        while i - start > max_len:  # one frame longer than a packet: cut it
            chunks.append(data[start:start + max_len])
            start += max_len
    if start < len(data):
        chunks.append(data[start:])
    return chunks
