"""Link URLs: the three forms, and one-line errors for everything else."""

import pytest

from quetzal.link import LinkError, open_link, parse_url


@pytest.mark.parametrize("url, kind, device", [
    ("udp:127.0.0.1:14550", "udp", "udpin:127.0.0.1:14550"),
    ("udp:0.0.0.0:14550", "udp", "udpin:0.0.0.0:14550"),
    ("udpout:10.0.0.2:14555", "udpout", "udpout:10.0.0.2:14555"),
    ("serial:/dev/ttyUSB0:57600", "serial", "/dev/ttyUSB0"),
])
def test_each_form_parses_to_its_mavutil_device(url, kind, device):
    parsed = parse_url(url)
    assert parsed.kind == kind
    assert parsed.mavutil_device() == device
    assert str(parsed) == url


def test_serial_url_keeps_the_baud():
    assert parse_url("serial:/dev/ttyUSB0:57600").baud == 57600


@pytest.mark.parametrize("url, words", [
    ("tcp:127.0.0.1:5760", "unknown link type"),
    ("127.0.0.1", "not a link URL"),
    ("udp:14550", "udp:HOST:PORT"),
    ("udp:127.0.0.1:port", "not a number"),
    ("udp:127.0.0.1:70000", "[1, 65535]"),
    ("serial:/dev/ttyUSB0", "serial:DEVICE:BAUD"),
    ("serial:/dev/ttyUSB0:57601", "not a standard baud rate"),
])
def test_bad_urls_are_one_line_errors(url, words):
    with pytest.raises(LinkError) as err:
        parse_url(url)
    assert words in str(err.value)
    assert "\n" not in str(err.value)


def test_a_missing_serial_device_is_a_one_line_error(tmp_path):
    with pytest.raises(LinkError, match="cannot open"):
        open_link(f"serial:{tmp_path}/no-such-tty:57600")


def test_a_busy_udp_port_is_a_one_line_error():
    import socket

    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
        # mavutil sets SO_REUSEADDR, which UDP honours only when both sockets do: this one did not.
        with pytest.raises(LinkError, match="cannot listen on"):
            open_link(f"udp:127.0.0.1:{port}")
