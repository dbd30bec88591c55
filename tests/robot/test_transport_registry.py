"""Transports by URL scheme: the registry, the mock's ``mock://`` URL, pyserial for the rest."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import pytest

from p2dx.errors import TransportError
from p2dx.robot import Robot
from p2dx.transport import open_transport
from p2dx.transport_base import SimulatedTransport, Transport
from p2dx.transport_registry import (
    register_transport,
    scheme_of,
    transport_schemes,
    unregister_transport,
)


# -- the worked example of docs/architecture.md: a tiny transport in one file ---------------
class CountingTransport:
    """Wraps any other port and counts the bytes each way (a wire meter)."""

    def __init__(self, inner: Transport) -> None:
        self.inner = inner
        self.description = f"count:{inner.description}"
        self.bytes_in = 0
        self.bytes_out = 0

    def read(self, max_bytes: int, timeout_s: float) -> bytes:
        data = self.inner.read(max_bytes, timeout_s)
        self.bytes_in += len(data)
        return data

    def write(self, data: bytes) -> None:
        self.inner.write(data)
        self.bytes_out += len(data)

    def set_baud(self, baud: int) -> None:
        self.inner.set_baud(baud)

    @property
    def baud(self) -> int:
        return self.inner.baud

    @property
    def is_serial(self) -> bool:
        return self.inner.is_serial

    def close(self) -> None:
        self.inner.close()


def open_counting(port: str, baud: int, options: Mapping[str, Any]) -> CountingTransport:
    """``count://INNER``: INNER is any other port string."""
    return CountingTransport(open_transport(port.split("://", 1)[1], baud, options=options))


@pytest.fixture
def counting():
    register_transport("count", open_counting)  # the one registration line
    yield
    unregister_transport("count")


def test_a_transport_registered_from_a_test_carries_a_whole_session(counting) -> None:
    assert "count" in transport_schemes()
    with Robot.connect("count://mock:mobilesim", deadman_s=None, reconnect=False) as robot:
        st = robot.wait_sip(2.0)
        link = robot.transport
        assert isinstance(link, CountingTransport)
        assert robot.description == "count:mock (mobilesim)"
        assert st.battery_v > 0
        assert link.bytes_in > 0
        assert link.bytes_out > 0


def test_unregistered_scheme_is_unknown_again(counting) -> None:
    unregister_transport("count")
    assert scheme_of("count://mock") is None
    with pytest.raises(TransportError):
        open_transport("count://mock")


def test_a_taken_scheme_is_refused_unless_replaced(counting) -> None:
    with pytest.raises(ValueError, match="already registered"):
        register_transport("count", lambda port, baud, options: open_counting(port, baud, options))
    register_transport("count", open_counting)  # the same factory again is harmless


@pytest.mark.parametrize("bad", ["", "1abc", "a b", "x/y"])
def test_a_scheme_must_be_a_url_scheme(bad: str) -> None:
    with pytest.raises(ValueError, match="not a URL scheme"):
        register_transport(bad, open_counting)


# -- which ports go where ---------------------------------------------------------------------
@pytest.mark.parametrize(
    ("port", "scheme"),
    [
        ("mock", "mock"),
        ("mock:mobilesim", "mock"),
        ("mock://?profile=mobilesim&world=corridor", "mock"),
        ("MOCK://", "mock"),
        ("/dev/ttyUSB0", None),
        ("COM3", None),
        ("C:\\ports\\x", None),
        ("socket://127.0.0.1:8101", None),
        ("rfc2217://127.0.0.1:2217", None),
        ("loop://", None),
    ],
)
def test_scheme_of_sends_only_registered_schemes_away_from_pyserial(port, scheme) -> None:
    assert scheme_of(port) == scheme


def test_pyserial_urls_still_open() -> None:
    t = open_transport("loop://")
    try:
        t.write(b"\xfa\xfb")
        assert t.read(2, 1.0) == b"\xfa\xfb"
    finally:
        t.close()


# -- the mock by URL ---------------------------------------------------------------------------
def test_mock_url_sets_profile_world_seed_and_start_pose() -> None:
    t = open_transport("mock://?profile=mobilesim&world=corridor&seed=7&x=1.5&y=-0.5&theta=0.25")
    try:
        assert isinstance(t, SimulatedTransport)
        info = t.simulation_info()
        assert info["profile"] == "mobilesim"
        assert info["seed"] == 7
        assert info["clock"] == "real time"
        assert info["world_geometry"]["name"] == "corridor"
        assert t.ground_truth()["true_pose"] == pytest.approx([1.5, -0.5, 0.25])
    finally:
        t.close()


def test_url_values_win_over_caller_options() -> None:
    t = open_transport("mock://?x=2", options={"start": (5.0, 1.0, 0.0), "seed": 3})
    try:
        assert t.ground_truth()["true_pose"] == pytest.approx([2.0, 0.0, 0.0])
        assert t.simulation_info()["seed"] == 3
    finally:
        t.close()


@pytest.mark.parametrize("port", ["mock", "mock:mobilesim"])
def test_short_forms_keep_working(port: str) -> None:
    t = open_transport(port)
    try:
        want = "mobilesim" if port.endswith("mobilesim") else "p2os"
        assert t.simulation_info()["profile"] == want
    finally:
        t.close()


@pytest.mark.parametrize(
    ("port", "says"),
    [
        ("mock://?colour=red", "unknown key(s) colour"),
        ("mock://?x=one", "could not convert"),
        ("mock://?seed=1&seed=2", "seed given 2 times"),
        ("mock://host/path", "only a query"),
        ("mock:", "empty profile"),
        ("mock:nosuchprofile", "nosuchprofile"),
    ],
)
def test_bad_mock_urls_say_what_is_wrong(port: str, says: str) -> None:
    with pytest.raises(TransportError, match="cannot open") as err:
        open_transport(port)
    assert says in str(err.value)
