"""Connection strings as both processes' command lines give them (GIVEN / WHEN / THEN)."""
from __future__ import annotations

import pytest

from mavwire.url import BAUDS, DEFAULT_BAUD, Endpoint, LinkError, parse_url


@pytest.mark.parametrize("url, expected", [
    ("udpin:127.0.0.1:14560", Endpoint("udpin", "127.0.0.1", 14560)),
    ("udp:127.0.0.1:14560", Endpoint("udpin", "127.0.0.1", 14560)),  # udp: is udpin, as before
    ("udpin::14560", Endpoint("udpin", "0.0.0.0", 14560)),  # empty host: all interfaces
    ("udpout:127.0.0.1:14550", Endpoint("udpout", "127.0.0.1", 14550)),
    ("udpout:localhost:1", Endpoint("udpout", "localhost", 1)),
    ("udpout:10.0.0.2:65535", Endpoint("udpout", "10.0.0.2", 65535)),
    ("udpin:127.0.0.1:0", Endpoint("udpin", "127.0.0.1", 0)),  # a free port, picked when bound
    ("serial:/dev/ttyUSB0:57600", Endpoint("serial", device="/dev/ttyUSB0", baud=57600)),
    ("serial:/dev/ttyUSB0", Endpoint("serial", device="/dev/ttyUSB0", baud=DEFAULT_BAUD)),
    ("/dev/ttyACM0:115200", Endpoint("serial", device="/dev/ttyACM0", baud=115200)),
    ("/dev/pts/7", Endpoint("serial", device="/dev/pts/7", baud=921600)),
])
def test_valid_connection_strings_parse_to_their_endpoint(url, expected):
    # GIVEN a well-formed connection string
    # WHEN it is parsed
    ep = parse_url(url)
    # THEN it names the expected endpoint, and only serial lines are streams
    assert ep == expected
    assert ep.is_stream == (ep.kind == "serial")


@pytest.mark.parametrize("url, message", [
    ("udpin:127.0.0.1", "'udpin:127.0.0.1': expected udpin:HOST:PORT with a port in 0..65535"),
    ("udpout:127.0.0.1:0", "'udpout:127.0.0.1:0': expected udpout:HOST:PORT with a port in 1..65535"),
    ("udp:127.0.0.1:65536", "'udp:127.0.0.1:65536': expected udp:HOST:PORT with a port in 0..65535"),
    ("udpin:127.0.0.1:port", "'udpin:127.0.0.1:port': expected udpin:HOST:PORT with a port in 0..65535"),
    ("udpout:127.0.0.1:-5", "'udpout:127.0.0.1:-5': expected udpout:HOST:PORT with a port in 1..65535"),
    ("serial:/dev/ttyUSB0:12345", f"'serial:/dev/ttyUSB0:12345': baud 12345 not one of {sorted(BAUDS)}"),
    ("/dev/ttyS0:300", f"'/dev/ttyS0:300': baud 300 not one of {sorted(BAUDS)}"),
    ("tcp:127.0.0.1:5760", "'tcp:127.0.0.1:5760': unknown connection string (udpin:HOST:PORT, "
                           "udpout:HOST:PORT, serial:/dev/X[:BAUD])"),
    ("serial:ttyUSB0", "'serial:ttyUSB0': unknown connection string (udpin:HOST:PORT, udpout:HOST:PORT, "
                       "serial:/dev/X[:BAUD])"),
    ("", "'': unknown connection string (udpin:HOST:PORT, udpout:HOST:PORT, serial:/dev/X[:BAUD])"),
])
def test_malformed_connection_strings_are_refused_saying_why(url, message):
    # GIVEN a connection string that cannot name a link
    # WHEN it is parsed
    with pytest.raises(LinkError) as err:
        parse_url(url)
    # THEN a LinkError (a ValueError, as argparse-level code catches) quotes it and says what was expected
    assert str(err.value) == message
    assert isinstance(err.value, ValueError)


def test_a_non_numeric_baud_falls_back_to_the_default_as_before():
    # GIVEN a serial string whose baud part is not a number (accepted before the move; kept so)
    # WHEN it is parsed
    ep = parse_url("serial:/dev/ttyUSB0:fast")
    # THEN the default rate is used
    assert ep == Endpoint("serial", device="/dev/ttyUSB0", baud=DEFAULT_BAUD)


@pytest.mark.parametrize("url", ["udpin:127.0.0.1:14560", "udpout:0.0.0.0:14550",
                                 "serial:/dev/ttyUSB0:57600"])
def test_an_endpoint_prints_as_a_connection_string_that_parses_back_to_it(url):
    # GIVEN a parsed endpoint
    ep = parse_url(url)
    # WHEN it is printed and parsed again
    # THEN the same endpoint comes back
    assert parse_url(str(ep)) == ep
