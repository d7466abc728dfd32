"""Connection URLs of the ground-station link (TCP ones too, as pymavlink and MAVProxy spell them)."""
from __future__ import annotations

import pytest

from groundstation.link import LinkError, check_url, parse_url


@pytest.mark.parametrize("url", ["udpin:0.0.0.0:14550", "udpout:127.0.0.1:14550", "udp:127.0.0.1:14540",
                                 "udpin:127.0.0.1:0", "tcp:127.0.0.1:5760", "tcpin:0.0.0.0:5760",
                                 "tcpin:127.0.0.1:0"])
def test_good_urls(url):
    assert check_url(url) == url


@pytest.mark.parametrize("url,parsed", [("udpin:0.0.0.0:14550", ("udpin", "0.0.0.0", 14550)),
                                        ("udp:127.0.0.1:0", ("udpin", "127.0.0.1", 0)),
                                        ("udpout:localhost:14540", ("udpout", "localhost", 14540)),
                                        ("tcp:127.0.0.1:5760", ("tcp", "127.0.0.1", 5760)),
                                        ("tcpin:0.0.0.0:5762", ("tcpin", "0.0.0.0", 5762))])
def test_parsed_urls(url, parsed):
    assert parse_url(url) == parsed


@pytest.mark.parametrize("url,part", [("serial:/dev/ttyUSB0:57600", "expected udpin"),
                                      ("tcp:127.0.0.1:0", "out of range"), ("udpin:14550", "expected"),
                                      ("udpin:0.0.0.0:x", "not a number"),
                                      ("udpout:1.2.3.4:0", "out of range"),
                                      ("udpin:0.0.0.0:70000", "out of range"), ("", "expected")])
def test_bad_urls(url, part):
    with pytest.raises(LinkError, match=part) as err:
        check_url(url)
    assert "\n" not in str(err.value)
