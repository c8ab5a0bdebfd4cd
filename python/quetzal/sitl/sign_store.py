"""The SITL's store of MAVLink 2 signing's replay floor: the newest signed timestamp the firmware
accepted, kept in a small JSON file beside the parameter file so that it survives a restart.

The signing specification expects it to persist: without it, a signed ARM captured from one run
arms a fresh run started with the same key within the minute a new stream's timestamp is allowed.
The firmware decides when to save (qz_node.h: after the first frame, then at most once a second
after a signed command); this file only keeps the number, written atomically (temporary file,
fsync, ``os.replace``) so a kill mid-write leaves the previous one.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

__all__ = ["SignTimeFile", "sign_time_path"]

_KIND = "quetzal_sitl_signing"
_MAX_10US = (1 << 48) - 1  # the signature's timestamp field is 48 bits


def sign_time_path(params_path: Path) -> Path:
    """Where the floor lives for a parameter file: ``params.json`` -> ``params.signing.json``."""
    return params_path.with_name(params_path.stem + ".signing.json")


class SignTimeFile:
    """``load() -> (status, timestamp_10us)`` and ``save(timestamp_10us) -> status`` (0: ok, -1:
    the store failed), as the firmware's QzParamStore callbacks want them; never raises."""

    def __init__(self, path: Path | None):
        self.path = path
        self.saves = 0

    def load(self) -> tuple[int, int]:
        if self.path is None or not self.path.exists():
            return 0, 0
        try:
            doc = json.loads(self.path.read_text(encoding="utf-8"))
            value = doc["timestamp_10us"] if isinstance(doc, dict) and doc.get("kind") == _KIND else None
        except (OSError, ValueError, RecursionError, KeyError):
            return -1, 0
        if type(value) is not int or not 0 <= value <= _MAX_10US:
            return -1, 0
        return 0, value

    def save(self, timestamp_10us: int) -> int:
        if self.path is None:
            return 0
        # One fixed temporary name: one SITL writes this file, and a kill mid-write leaves at most
        # this one file, which the next save overwrites (no litter of random names).
        tmp = self.path.with_name("." + self.path.name + ".tmp")
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o666)  # the umask decides, as for any file
        except OSError:
            return -1
        try:
            with os.fdopen(fd, "w", encoding="utf-8") as f:
                json.dump({"kind": _KIND, "timestamp_10us": int(timestamp_10us)}, f)
                f.write("\n")
                f.flush()
                os.fsync(f.fileno())
            os.replace(tmp, self.path)
        except OSError:
            Path(tmp).unlink(missing_ok=True)
            return -1
        self.saves += 1
        return 0
