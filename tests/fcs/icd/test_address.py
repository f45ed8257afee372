"""Addresses beyond loopback, by explicit choice (fcs.icd.address and both processes' options): IPv4
ADDR:PORT, the old port options unchanged, refusals in one line naming the option, and no key off
loopback refused before anything else is looked at."""
import re

import pytest

from fcs.app.options import parse_options as parse_fcs
from fcs.icd.address import AddressError, UdpAddress, address_option, local_address_for, parse_address, signing_refusal
from fcs.runtime.process.options import StartupError
from sim_bridge.app.options import parse_options as parse_plant


@pytest.mark.parametrize("text, host, port", [("10.200.0.1:14600", "10.200.0.1", 14600), ("14601", "127.0.0.1", 14601),
                                              (":14602", "127.0.0.1", 14602), (" 192.168.1.20:5 ", "192.168.1.20", 5)])
def test_addresses_parse_as_ipv4_addr_port(text, host, port):
    assert parse_address(text, "--x") == UdpAddress(host, port)


@pytest.mark.parametrize("text, why", [("board.local:14600", "not an IPv4 address"), ("10.200.0.1", "has no port"),
                                       ("10.200.0.1:70000", "not in [0, 65535]"), ("10.200.0.1:x", "not a number"),
                                       ("::1:14600", "not an IPv4 address"), ("10.200.0.256:1", "not an IPv4")])
def test_anything_else_is_refused_naming_the_option(text, why):
    with pytest.raises(AddressError, match=re.escape(why)) as e:
        parse_address(text, "--plant")
    assert str(e.value).startswith("--plant")


def test_the_old_port_option_alone_is_loopback_and_both_forms_must_agree():
    assert address_option(None, 14700, "--plant", "--plant-port", 14600, peer=True) == UdpAddress("127.0.0.1", 14700)
    assert address_option("10.0.0.9", 14700, "--plant", "--plant-port", 14600, peer=True) == UdpAddress("10.0.0.9", 14700)
    with pytest.raises(AddressError, match="different ports"):
        address_option("10.0.0.9:1", 2, "--plant", "--plant-port", 14600, peer=True)
    with pytest.raises(AddressError, match="0.0.0.0 is not an address to send to"):
        address_option("0.0.0.0:5", None, "--plant", "--plant-port", 14600, peer=True)


def test_a_key_is_always_needed_and_off_loopback_the_reason_names_the_address():
    lo, net = UdpAddress("127.0.0.1", 1), UdpAddress("10.200.0.1", 14600)
    assert signing_refusal("k", {"--plant": net}) is None
    assert "--key-file is required" in signing_refusal("", {"--plant": lo})
    why = signing_refusal("", {"--bind": lo, "--plant": net})
    assert why.startswith("--plant 10.200.0.1:14600 is not a loopback address: signing is mandatory off loopback")
    assert "\n" not in why


def test_the_local_address_for_a_loopback_peer_is_loopback():
    assert local_address_for(UdpAddress("127.0.0.1", 14600)) == "127.0.0.1"


def test_the_flight_computers_options_resolve_every_address():
    o = parse_fcs(["--scenario", "s", "--key-file", "k"])
    assert (o.plant, o.bind, o.cross_channel, o.cross_channel_bind) == ("127.0.0.1:14600", "127.0.0.1:0", "",
                                                                        "127.0.0.1:0")
    o = parse_fcs(["--scenario", "s", "--key-file", "k", "--plant-port", "14650", "--port", "14651",
                   "--cross-channel-port", "14700", "--cross-channel-bind-port", "14701"])
    assert (o.plant, o.bind, o.cross_channel, o.cross_channel_bind) == ("127.0.0.1:14650", "127.0.0.1:14651",
                                                                        "127.0.0.1:14700", "127.0.0.1:14701")
    assert o.in_pair and o.plant_address.pair() == ("127.0.0.1", 14650)
    o = parse_fcs(["--scenario", "s", "--key-file", "k", "--plant", "10.200.0.1:14600", "--bind", "10.200.0.2",
                   "--cross-channel", "10.200.0.3:14700", "--cross-channel-bind", "10.200.0.2:14701"], here=False)
    assert (o.plant, o.bind, o.cross_channel, o.cross_channel_bind) == ("10.200.0.1:14600", "10.200.0.2:0",
                                                                        "10.200.0.3:14700", "10.200.0.2:14701")


@pytest.mark.parametrize("argv, why", [
    (["--plant", "10.200.0.1:14600"], "--plant 10.200.0.1:14600 is not a loopback address"),
    (["--cross-channel", "10.200.0.3:1"], "--cross-channel 10.200.0.3:1 is not a loopback address"),
    (["--key-file", "k", "--plant", "10.200.0.1:1", "--plant-port", "2"], "name different ports"),
    (["--key-file", "k", "--plant", "fcs-board:1"], "not an IPv4 address")])
def test_the_flight_computer_refuses_in_one_line(argv, why):
    with pytest.raises(StartupError, match=why):
        parse_fcs(["--scenario", "s", *argv])


def test_the_plants_bind_option_and_its_old_port_form():
    assert parse_plant(["--scenario", "s", "--key-file", "k"]).bind == "127.0.0.1:14600"
    assert parse_plant(["--scenario", "s", "--key-file", "k", "--port", "0"]).bind == "127.0.0.1:0"
    assert parse_plant(["--scenario", "s", "--key-file", "k", "--bind", "10.200.0.1"]).bind == "10.200.0.1:14600"
    with pytest.raises(StartupError, match="--bind 0.0.0.0:14600 is not a loopback address"):
        parse_plant(["--scenario", "s", "--bind", "0.0.0.0"])
