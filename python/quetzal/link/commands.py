"""Commands (COMMAND_LONG, each answered by COMMAND_ACK) and MANUAL_CONTROL.

The command protocol: send COMMAND_LONG, wait for the COMMAND_ACK of that command; with no
ACK in time, send again with ``confirmation`` counted up (so the vehicle can tell a retry from
a new command); MAV_RESULT_IN_PROGRESS means wait on without resending.
"""

from __future__ import annotations

from dataclasses import dataclass

from quetzal.link.errors import CommandFailed, LinkError, LinkTimeout
from quetzal.link.mav import enum_name, mavlink

__all__ = ["command_long", "arm", "disarm", "kill", "motor_test", "duty_to_throttle_pct",
           "manual_control", "Throttle", "KILL_MAGIC", "ESC_STOP_DUTY_PCT", "ESC_FULL_DUTY_PCT"]

KILL_MAGIC = 21196.0              # MAV_CMD_COMPONENT_ARM_DISARM param2: disarm even in flight
# The nominal ESC range: 1.0 ms (stop) to 2.0 ms (full) at 50 Hz, the paper's 5 % and 10 % duty.
ESC_STOP_DUTY_PCT = 5.0
ESC_FULL_DUTY_PCT = 10.0


@dataclass(frozen=True)
class Ack:
    command: str                  # e.g. 'MAV_CMD_COMPONENT_ARM_DISARM'
    result: int
    result_name: str              # e.g. 'MAV_RESULT_ACCEPTED'
    tries: int


def command_long(link, command: int, params=(), *, timeout: float = 1.0, tries: int = 3) -> Ack:
    """Sends COMMAND_LONG ``command`` with up to 7 ``params`` and waits for its COMMAND_ACK.

    :class:`LinkTimeout` when no ACK comes after ``tries`` sends ``timeout`` s apart,
    :class:`CommandFailed` when the result is not MAV_RESULT_ACCEPTED.

    Parameters
    ----------
    link : Link
        An open link with a target vehicle.
    command : int
        The MAV_CMD value.
    params : sequence of float, optional
        param1..param7, in the command's units; missing ones are 0.
    timeout : float, optional
        Time to wait for the ACK after each send, s.
    tries : int, optional
        How many times to send before giving up.

    Returns
    -------
    Ack
        The command's name, the result code and name (MAV_RESULT_ACCEPTED) and the sends it took.

    Raises
    ------
    LinkError
        With more than 7 params.
    LinkTimeout
        When no COMMAND_ACK came.
    CommandFailed
        When the vehicle refused, with its STATUSTEXT reason if it sent one.
    """
    ml = mavlink()
    if len(params) > 7:
        raise LinkError("COMMAND_LONG takes at most 7 parameters")
    values = [float(v) for v in params] + [0.0] * (7 - len(params))
    sysid, compid = link.target()
    name = enum_name("MAV_CMD", command)

    def ours(msg) -> bool:
        return msg.command == command and msg.get_srcSystem() == sysid

    with link.subscribe("COMMAND_ACK") as sub, link.subscribe("STATUSTEXT") as texts:
        ack = None
        for attempt in range(tries):
            link.send(link.mav.command_long_encode(sysid, compid, command, min(attempt, 255), *values))
            ack = sub.get(timeout, ours)
            # In progress: the vehicle has it; keep waiting for the final result, do not resend.
            while ack is not None and ack.result == ml.MAV_RESULT_IN_PROGRESS:
                ack = sub.get(timeout, ours)
            if ack is not None:
                break
        if ack is None:
            raise LinkTimeout(f"{name}: no COMMAND_ACK after {tries} tries {timeout:g} s apart")
        said = [t.text for t in texts.drain() if t.get_srcSystem() == sysid]
    result_name = enum_name("MAV_RESULT", ack.result)
    if ack.result != ml.MAV_RESULT_ACCEPTED:
        # A vehicle usually says why in a STATUSTEXT sent with the refusal.
        why = f" ({said[-1]})" if said else ""
        raise CommandFailed(f"{name}: the vehicle answered {result_name}{why}", ack.result, result_name)
    return Ack(name, ack.result, result_name, attempt + 1)


def arm(link, **kw) -> Ack:
    """Arms the vehicle (MAV_CMD_COMPONENT_ARM_DISARM, param1 = 1).

    Parameters
    ----------
    link : Link
        An open link with a target vehicle.
    **kw
        ``timeout`` (s) and ``tries``, as :func:`command_long` takes them.

    Returns
    -------
    Ack
        The vehicle's acceptance.
    """
    return command_long(link, mavlink().MAV_CMD_COMPONENT_ARM_DISARM, (1,), **kw)


def disarm(link, **kw) -> Ack:
    """Disarms the vehicle (MAV_CMD_COMPONENT_ARM_DISARM, param1 = 0); the vehicle may refuse in flight.

    Parameters
    ----------
    link : Link
        An open link with a target vehicle.
    **kw
        ``timeout`` (s) and ``tries``, as :func:`command_long` takes them.

    Returns
    -------
    Ack
        The vehicle's acceptance.
    """
    return command_long(link, mavlink().MAV_CMD_COMPONENT_ARM_DISARM, (0,), **kw)


def kill(link, **kw) -> Ack:
    """Disarm with the force code: the motors stop at once, whatever the vehicle's state.

    Parameters
    ----------
    link : Link
        An open link with a target vehicle.
    **kw
        ``timeout`` (s) and ``tries``, as :func:`command_long` takes them.

    Returns
    -------
    Ack
        The vehicle's acceptance.
    """
    return command_long(link, mavlink().MAV_CMD_COMPONENT_ARM_DISARM, (0, KILL_MAGIC), **kw)


def duty_to_throttle_pct(duty_pct: float) -> float:
    """An ESC duty in % of the 20 ms period -> DO_MOTOR_TEST throttle %.

    The nominal ESC range maps linearly: 5 % duty (1.0 ms, stop) is 0 % throttle, 10 % (2.0 ms,
    full) is 100 %. The vehicle then applies its own per-motor limits and motor-test cap.

    Parameters
    ----------
    duty_pct : float
        ESC duty, % of the 20 ms (50 Hz) period, in [5, 10].

    Returns
    -------
    float
        Throttle for DO_MOTOR_TEST, %, in [0, 100].

    Raises
    ------
    LinkError
        When ``duty_pct`` is outside [5, 10] %.
    """
    if not ESC_STOP_DUTY_PCT <= duty_pct <= ESC_FULL_DUTY_PCT:
        raise LinkError(f"the duty must be in [{ESC_STOP_DUTY_PCT:g}, {ESC_FULL_DUTY_PCT:g}] % "
                        f"(1.0-2.0 ms at 50 Hz), got {duty_pct:g}")
    return 100.0 * (duty_pct - ESC_STOP_DUTY_PCT) / (ESC_FULL_DUTY_PCT - ESC_STOP_DUTY_PCT)


def motor_test(link, motor: int, throttle_pct: float, seconds: float, **kw) -> Ack:
    """MAV_CMD_DO_MOTOR_TEST: one motor (1..4) at ``throttle_pct`` % for ``seconds``.

    Parameters
    ----------
    link : Link
        An open link with a target vehicle.
    motor : int
        The motor, 1..4.
    throttle_pct : float
        Throttle, % in [0, 100] (see :func:`duty_to_throttle_pct`).
    seconds : float
        How long the motor runs, s, in (0, 60].
    **kw
        ``timeout`` (s) and ``tries``, as :func:`command_long` takes them.

    Returns
    -------
    Ack
        The vehicle's acceptance.

    Raises
    ------
    LinkError
        For a motor, throttle or time out of range (before anything is sent).
    """
    ml = mavlink()
    if not 1 <= motor <= 4:
        raise LinkError(f"the motor must be 1, 2, 3 or 4, got {motor}")
    if not 0.0 <= throttle_pct <= 100.0:
        raise LinkError(f"the throttle must be in [0, 100] %, got {throttle_pct:g}")
    if not 0.0 < seconds <= 60.0:
        raise LinkError(f"the test time must be in (0, 60] s, got {seconds:g}")
    return command_long(link, ml.MAV_CMD_DO_MOTOR_TEST,
                        (motor, ml.MOTOR_TEST_THROTTLE_PERCENT, throttle_pct, seconds, 0,
                         ml.MOTOR_TEST_ORDER_DEFAULT), **kw)


def manual_control(link, throttle: float) -> None:
    """MANUAL_CONTROL with the sticks centred and ``throttle`` in [0, 1] as z = 0..1000
    (the paper's speed command: the same throttle for every motor).

    Parameters
    ----------
    link : Link
        An open link with a target vehicle.
    throttle : float
        Throttle, a fraction in [0, 1]; values outside are clipped.
    """
    sysid, _ = link.target()
    z = int(round(1000.0 * min(max(throttle, 0.0), 1.0)))
    link.send(link.mav.manual_control_encode(sysid, 0, 0, z, 0, 0))


class Throttle:
    """The throttle the ground station holds, in [0, 1], moved in steps (the paper's speed keys).

    Parameters
    ----------
    step : float, optional
        The change per key press, as a fraction of full throttle, in (0, 0.5] (default 0.05).

    Raises
    ------
    LinkError
        (one line) When ``step`` is outside (0, 0.5].
    """

    def __init__(self, step: float = 0.05):
        if not 0.0 < step <= 0.5:
            raise LinkError(f"the throttle step must be in (0, 0.5], got {step:g}")
        self.step = step
        self.value = 0.0

    def up(self) -> float:
        """Raises the throttle by one step, at most to 1.

        Returns
        -------
        float
            The new throttle, in [0, 1].
        """
        self.value = min(1.0, round(self.value + self.step, 6))
        return self.value

    def down(self) -> float:
        """Lowers the throttle by one step, at least to 0.

        Returns
        -------
        float
            The new throttle, in [0, 1].
        """
        self.value = max(0.0, round(self.value - self.step, 6))
        return self.value

    def zero(self) -> float:
        """Cuts the throttle to 0.

        Returns
        -------
        float
            The new throttle, 0.0.
        """
        self.value = 0.0
        return self.value
