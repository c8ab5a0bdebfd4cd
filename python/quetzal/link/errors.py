"""The link's exceptions: each message is one line, ready for the command line."""

from __future__ import annotations

__all__ = ["LinkError", "LinkTimeout", "CommandFailed", "ParamError"]


class LinkError(RuntimeError):
    """The link cannot be opened or used (bad URL, port busy, signing key unreadable)."""


class LinkTimeout(LinkError):
    """No answer from the vehicle in time."""


class CommandFailed(LinkError):
    """A COMMAND_LONG answered with a result other than MAV_RESULT_ACCEPTED.

    ``result`` is the MAV_RESULT value, ``result_name`` its name (e.g. 'MAV_RESULT_DENIED').

    Parameters
    ----------
    message : str
        The one-line message.
    result : int
        The MAV_RESULT of the COMMAND_ACK.
    result_name : str
        Its name, e.g. 'MAV_RESULT_DENIED'.
    """

    def __init__(self, message: str, result: int, result_name: str):
        super().__init__(message)
        self.result = result
        self.result_name = result_name


class ParamError(LinkError):
    """A parameter is unknown, was rejected (the vehicle echoed its unchanged value) or a file is wrong."""
