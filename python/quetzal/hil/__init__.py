"""Hardware in the loop: the flight firmware on a board (QEMU's emulated Cortex-M4F here) flies the
simulated plant in lockstep, one sensor frame and one actuator frame per tick (frames.py), while a
scripted ground station talks MAVLink to it on its other UART (lockstep.py)."""

from quetzal.hil.frames import FrameError, FrameReader, actuator_frame, sensor_frame
from quetzal.hil.lockstep import HilError, HilLog, run_hil

__all__ = ["FrameError", "FrameReader", "HilError", "HilLog", "actuator_frame", "run_hil", "sensor_frame"]
