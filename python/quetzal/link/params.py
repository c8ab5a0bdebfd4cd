"""The MAVLink parameter protocol from the ground: fetch all, get, verified set.

PARAM_REQUEST_LIST streams every PARAM_VALUE with its index and the total count; indices that
never arrived are asked for one by one with PARAM_REQUEST_READ. A PARAM_SET is answered by a
PARAM_VALUE; the spec's way to refuse a value is to echo the one kept, so a set counts only when
the echo equals what was sent (compared as float32, the wire type).

Integer parameters travel in the float ``param_value`` either "C-cast" (the number converted,
ArduPilot) or "bytewise" (its bytes, PX4); the vehicle says which in AUTOPILOT_VERSION's
capabilities, asked once when an integer parameter first needs it.
"""

from __future__ import annotations

import math
import struct
from dataclasses import dataclass

from quetzal.link.commands import command_long
from quetzal.link.errors import LinkError, ParamError
from quetzal.link.mav import mavlink

__all__ = ["Param", "ParamClient", "encode_value", "decode_value", "INTEGER_TYPES"]

# MAV_PARAM_TYPE -> struct code of its bytes (little-endian) for the bytewise encoding.
_STRUCT = {1: "B", 2: "b", 3: "H", 4: "h", 5: "I", 6: "i"}
INTEGER_TYPES = frozenset(_STRUCT)


@dataclass(frozen=True)
class Param:
    name: str
    value: float                  # decoded: the number itself for integer types
    type: int                     # MAV_PARAM_TYPE
    index: int = -1

    @property
    def is_integer(self) -> bool:
        """Whether the parameter has an integer MAV_PARAM_TYPE (UINT8 to INT32).

        Returns
        -------
        bool
            True for an integer type, False for REAL32.
        """
        return self.type in INTEGER_TYPES

    def text(self) -> str:
        """The value as a parameter file writes it.

        Returns
        -------
        str
            The whole number of an integer parameter, else the value to 7 significant digits.
        """
        return str(int(self.value)) if self.is_integer else f"{self.value:.7g}"


def _f32(x: float) -> float:
    return struct.unpack("<f", struct.pack("<f", x))[0]


def encode_value(value: float, ptype: int, encoding: str) -> float:
    """The float to put in param_value for ``value`` of MAV_PARAM_TYPE ``ptype``.

    Parameters
    ----------
    value : float
        The parameter's value.
    ptype : int
        Its MAV_PARAM_TYPE.
    encoding : str
        How the vehicle carries integers in the float: 'c_cast' (the value converted) or 'bytewise'
        (its bytes reinterpreted).

    Returns
    -------
    float
        The float32 value to send in PARAM_SET's param_value.
    """
    if ptype not in INTEGER_TYPES:
        return _f32(value)
    if encoding == "bytewise":
        raw = struct.pack("<" + _STRUCT[ptype], int(value)).ljust(4, b"\0")
        return struct.unpack("<f", raw)[0]
    return float(int(value))


def decode_value(wire: float, ptype: int, encoding: str) -> float:
    """The value of a received param_value of MAV_PARAM_TYPE ``ptype``: the inverse of :func:`encode_value`.

    Parameters
    ----------
    wire : float
        The param_value as received.
    ptype : int
        The parameter's MAV_PARAM_TYPE.
    encoding : str
        'c_cast' or 'bytewise', as for :func:`encode_value`.

    Returns
    -------
    float
        The parameter's value.
    """
    if ptype in INTEGER_TYPES and encoding == "bytewise":
        size = struct.calcsize(_STRUCT[ptype])
        return float(struct.unpack("<" + _STRUCT[ptype], struct.pack("<f", wire)[:size])[0])
    return wire


def _check_name(name: str) -> bytes:
    raw = name.encode("ascii", "replace") if isinstance(name, str) else b""
    if not raw or len(raw) > 16 or b"?" in raw:
        raise ParamError(f"{name!r} is not a parameter name (1-16 ASCII characters)")
    return raw


class ParamClient:
    """Parameters of the link's vehicle; ``encoding`` 'auto', 'c_cast' or 'bytewise'.

    Parameters
    ----------
    link : Link
        A started link that has heard the vehicle's heartbeat.
    timeout : float, optional
        How long to wait for each reply, s (default 1).
    tries : int, optional
        How many times a request is sent before giving up (default 3).
    encoding : str, optional
        How the vehicle carries integer values in the float: 'c_cast', 'bytewise', or 'auto'
        (the default: asked from AUTOPILOT_VERSION's capabilities when first needed).

    Raises
    ------
    LinkError
        (one line) For an unknown ``encoding``.
    """

    def __init__(self, link, *, timeout: float = 1.0, tries: int = 3, encoding: str = "auto"):
        if encoding not in ("auto", "c_cast", "bytewise"):
            raise LinkError(f"unknown parameter encoding {encoding!r}")
        self.link = link
        self.timeout = timeout
        self.tries = tries
        self.encoding = encoding
        self.params: dict[str, Param] = {}
        self.count: int | None = None

    def _encoding(self) -> str:
        if self.encoding == "auto":
            self.encoding = self._detect_encoding()
        return self.encoding

    def _detect_encoding(self) -> str:
        ml = mavlink()
        with self.link.subscribe("AUTOPILOT_VERSION") as sub:
            try:
                command_long(self.link, ml.MAV_CMD_REQUEST_MESSAGE, (ml.MAVLINK_MSG_ID_AUTOPILOT_VERSION,),
                             timeout=self.timeout, tries=1)
            except LinkError:
                return "c_cast"   # no AUTOPILOT_VERSION: the older, commoner convention
            msg = sub.get(self.timeout)
        if msg is not None and msg.capabilities & ml.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE:
            return "bytewise"
        return "c_cast"

    def _param(self, msg) -> Param:
        enc = self._encoding() if msg.param_type in INTEGER_TYPES else "c_cast"
        index = msg.param_index if msg.param_index != 65535 else -1
        return Param(msg.param_id, decode_value(msg.param_value, msg.param_type, enc), msg.param_type, index)

    def fetch_all(self, progress=None) -> dict[str, Param]:
        """Every parameter, by name; missing indices re-requested up to ``tries`` rounds.

        Parameters
        ----------
        progress : callable or None, optional
            ``progress(received, count)``, called after each PARAM_VALUE (for a progress bar).

        Returns
        -------
        dict of str to Param
            Every parameter of the vehicle, by name (also kept in ``params``).

        Raises
        ------
        LinkError
            (one line) When no PARAM_VALUE comes, or some indices never arrive.
        """
        sysid, compid = self.link.target()
        raw: dict[int, object] = {}
        with self.link.subscribe("PARAM_VALUE") as sub:
            for _ in range(self.tries):
                self.link.send(self.link.mav.param_request_list_encode(sysid, compid))
                if self._collect(sub, raw, progress):
                    break
            if self.count is None:
                raise LinkError(f"no PARAM_VALUE after {self.tries} PARAM_REQUEST_LIST "
                                f"{self.timeout:g} s apart")
            for _ in range(self.tries):
                missing = [i for i in range(self.count) if i not in raw]
                if not missing:
                    break
                for i in missing:
                    self.link.send(self.link.mav.param_request_read_encode(sysid, compid, b"", i))
                self._collect(sub, raw, progress)
            missing = [i for i in range(self.count) if i not in raw]
            if missing:
                raise LinkError(f"{len(missing)} of {self.count} parameters never arrived "
                                f"(indices {', '.join(map(str, missing[:8]))}{' ...' if len(missing) > 8 else ''})")
        for msg in raw.values():
            p = self._param(msg)
            self.params[p.name] = p
        return dict(self.params)

    def _collect(self, sub, raw: dict, progress) -> bool:
        """Takes PARAM_VALUEs until ``timeout`` s pass without one; True once any has come."""
        got = False
        while True:
            msg = sub.get(self.timeout)
            if msg is None:
                return got
            got = True
            self.count = msg.param_count
            if 0 <= msg.param_index < msg.param_count:
                raw[msg.param_index] = msg
            if progress:
                progress(len(raw), self.count)
            if len(raw) >= self.count:
                return True

    def _request(self, name: bytes, send) -> object:
        with self.link.subscribe("PARAM_VALUE") as sub:
            for _ in range(self.tries):
                send()
                msg = sub.get(self.timeout, lambda m: m.param_id == name.decode())
                if msg is not None:
                    return msg
        return None

    def get(self, name: str) -> Param:
        """One parameter by name, read from the vehicle.

        Parameters
        ----------
        name : str
            The parameter's name, 1-16 ASCII characters.

        Returns
        -------
        Param
            Its value as the vehicle has it now (also kept in ``params``).

        Raises
        ------
        ParamError
            (one line) For a malformed name or one the vehicle does not answer.
        """
        raw = _check_name(name)
        sysid, compid = self.link.target()
        msg = self._request(raw, lambda: self.link.send(
            self.link.mav.param_request_read_encode(sysid, compid, raw, -1)))
        if msg is None:
            raise ParamError(f"{name}: no such parameter (no PARAM_VALUE after {self.tries} requests)")
        p = self._param(msg)
        self.params[p.name] = p
        return p

    def set(self, name: str, value: float) -> Param:
        """Sets and verifies; :class:`ParamError` naming the kept value when the vehicle refuses.

        Parameters
        ----------
        name : str
            The parameter's name, 1-16 ASCII characters.
        value : float
            The new value, finite; a whole number for an integer parameter.

        Returns
        -------
        Param
            The parameter as the vehicle echoed it, equal to ``value`` (to float32 for REAL32).

        Raises
        ------
        ParamError
            (one line) For a bad name or value, no answer, or a value the vehicle rejected.
        """
        raw = _check_name(name)
        if not (isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)):
            raise ParamError(f"{name}: {value!r} is not a finite number")
        known = self.params.get(name) or self.get(name)
        if known.is_integer and value != int(value):
            raise ParamError(f"{name} is an integer parameter; {value:g} is not a whole number")
        enc = self._encoding() if known.is_integer else "c_cast"
        wire = encode_value(value, known.type, enc)
        sysid, compid = self.link.target()
        msg = self._request(raw, lambda: self.link.send(
            self.link.mav.param_set_encode(sysid, compid, raw, wire, known.type)))
        if msg is None:
            raise ParamError(f"{name}: no PARAM_VALUE after {self.tries} PARAM_SET")
        p = self._param(msg)
        self.params[p.name] = p
        wanted = float(int(value)) if known.is_integer else _f32(value)
        if p.value != wanted:
            raise ParamError(f"{name}: the vehicle rejected {value:g} and kept {p.text()}")
        return p
