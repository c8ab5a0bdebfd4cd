"""XBee radios: AT command-mode set-up (at.py, `quetzal xbee setup`, quetzal.cli.xbee) and an
emulated radio on a pseudo-terminal (emulator.py) for the tests and the SITL's serial link."""

from quetzal.xbee.at import BAUD_CODES, XBeeError, XBeeSettings, configure, open_port

__all__ = ["BAUD_CODES", "XBeeError", "XBeeSettings", "configure", "open_port"]
