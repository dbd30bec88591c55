"""The hot-path shortcuts (bench/codec.py) give exactly what the plain code gives."""

from __future__ import annotations

import dataclasses
import math

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from p2dx.convert import SipConverter
from p2dx.params import model_params
from p2dx.protocol import Framer, checksum
from p2dx.protocol.frozen import frozen_builder
from p2dx.protocol.packet import Packet
from p2dx.protocol.sip import _SIP_HEAD, Sip, _decode_sip_general, decode_sip, encode_sip
from p2dx.state import RobotState
from tests.protocol.proto_helpers import SIP_A, SIP_B
from tests.protocol.test_proto_properties import sips

FAST = settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def test_frozen_builder_builds_a_genuine_frozen_instance():
    build = frozen_builder(Packet)
    p = build(0x32, b"\x01", 7, 1.5)
    assert type(p) is Packet
    assert p == Packet(0x32, b"\x01", 7, 1.5)
    assert hash(p) == hash(Packet(0x32, b"\x01", 7, 1.5))
    with pytest.raises(dataclasses.FrozenInstanceError):
        p.offset = 3  # type: ignore[misc]
    assert dataclasses.replace(p, offset=3).offset == 3


def test_frozen_builder_refuses_classes_it_cannot_build():
    @dataclasses.dataclass(frozen=True)
    class NoSlots:
        a: int

    @dataclasses.dataclass(frozen=True, slots=True)
    class Post:
        a: int

        def __post_init__(self) -> None:
            pass

    for cls in (NoSlots, Post):
        with pytest.raises(TypeError):
            frozen_builder(cls)


@FAST
@given(sips(), st.binary(max_size=6))
def test_whole_payload_struct_path_equals_the_general_decoder(sip, extra):
    """decode_sip's one-struct path and the field-by-field path agree on every SIP
    (with ``extra`` bytes the fast path does not apply and the general one must run)."""
    pkt = Framer().feed(encode_sip(dataclasses.replace(sip, extra=extra)))[0]
    general = _decode_sip_general(pkt, _SIP_HEAD.unpack_from(pkt.payload, 0))
    assert decode_sip(pkt) == general
    if not extra:
        assert general == sip


@FAST
@given(st.binary(min_size=1, max_size=253))
def test_framer_inline_checksum_equals_checksum(body):
    c = checksum(body)
    wire = b"\xfa\xfb" + bytes((len(body) + 2,)) + body + bytes((c >> 8, c & 0xFF))
    bad = wire[:-1] + bytes((wire[-1] ^ 0x01,))
    f = Framer()
    assert [p.to_bytes() for p in f.feed(wire + bad)] == [wire]
    assert f.stats.checksum_errors == 1


def reference_states(params, sips_and_times):
    """SipConverter written the plain way (no inlining, no caches): the oracle."""
    ranges: list[float | None] = [None] * 16
    times: list[float | None] = [None] * 16
    x0 = None
    xu = yu = 0
    out = []
    for seq, (sip, t) in enumerate(sips_and_times, start=1):
        x15, y15 = sip.xpos & 0x7FFF, sip.ypos & 0x7FFF
        if x0 is None:  # the first reading is a signed 15-bit value (ARIA)
            xu = x15 - 0x8000 if x15 >= 0x4000 else x15
            yu = y15 - 0x8000 if y15 >= 0x4000 else y15
        else:
            for prev, now, acc in ((x0[0], x15, "x"), (x0[1], y15, "y")):
                d = now - prev
                d = d - 0x8000 if d > 0x1000 else d + 0x8000 if d < -0x1000 else d
                if acc == "x":
                    xu += d
                else:
                    yu += d
        x0 = (x15, y15)
        new = set()
        for num, raw in sip.sonar:
            if num < 16:
                ranges[num] = raw * params.range_conv_factor / 1000
                times[num] = t
                new.add(num)
        left = sip.lvel * params.vel_conv_factor / 1000
        right = sip.rvel * params.vel_conv_factor / 1000
        omega = (math.radians(sip.rotvel / 10) if sip.rotvel is not None
                 else (sip.rvel - sip.lvel) * params.diff_conv_factor / 2)
        th = math.atan2(math.sin(sip.thpos * params.angle_conv_factor),
                        math.cos(sip.thpos * params.angle_conv_factor))
        out.append((seq, xu * params.dist_conv_factor / 1000, yu * params.dist_conv_factor / 1000,
                    th, (left + right) / 2, omega, tuple(ranges), tuple(times), frozenset(new)))
    return out


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(sips(), min_size=1, max_size=12))
def test_converter_equals_a_plain_reference(seq):
    params = model_params("p3dx")
    conv = SipConverter(params)
    timed = [(s, 0.1 * i) for i, s in enumerate(seq)]
    for (sip, t), ref in zip(timed, reference_states(params, timed), strict=True):
        s = conv.update(sip, t)
        assert type(s) is RobotState
        assert s.seq == ref[0]
        assert (s.x, s.y, s.v, s.omega) == pytest.approx(ref[1:3] + ref[4:6], abs=1e-9)
        assert math.cos(s.theta - ref[3]) == pytest.approx(1.0)
        assert -math.pi < s.theta <= math.pi
        assert s.sonar_range == pytest.approx(ref[6])
        assert (s.sonar_time, s.sonar_new) == (ref[7], ref[8])


def test_fired_set_is_right_when_the_fired_transducers_change_every_sip():
    conv = SipConverter(model_params("p2dx"))
    base = Framer().feed(SIP_B + SIP_A)
    b, a = (decode_sip(p) for p in base)
    assert isinstance(a, Sip)
    assert isinstance(b, Sip)
    seen = []
    for i in range(2100):  # more distinct sets than the converter keeps
        nums = (i % 16, (i * 7 + 3) % 16, (i // 16) % 16)
        s = conv.update(dataclasses.replace(a, sonar=tuple((n, 100 + n) for n in nums)), i)
        assert s.sonar_new == frozenset(nums)
        seen.append(s)
    assert conv.update(b, 9999.0).sonar_new == frozenset()  # SIP_B has no sonar
    assert seen[5].sonar_new == frozenset((5, 38 % 16, 0))  # earlier states untouched


def test_layout_cache_is_bounded_on_a_stream_of_every_layout():
    """Every exact (size, sonar count) layout a 249-byte payload allows, twice: the cache
    never holds more than LAYOUT_CACHE_MAX and every SIP still decodes like the plain path."""
    from p2dx.protocol import sip as sipmod

    sipmod._LAYOUTS.clear()
    seen = 0
    for _ in range(2):
        for count in range(76):
            for trail in sorted(sipmod._TRAIL_EXACT):
                size = 24 + 3 * count + trail
                if size > 249:
                    continue
                payload = bytes(18) + bytes([count]) + bytes(size - 19)
                p = Packet(0x32, payload)
                assert decode_sip(p) == _decode_sip_general(p, _SIP_HEAD.unpack_from(payload))
                assert len(sipmod._LAYOUTS) <= sipmod.LAYOUT_CACHE_MAX
                seen += 1
    assert seen > 2 * sipmod.LAYOUT_CACHE_MAX


def test_sip_module_exports_only_its_own_names():
    from p2dx.protocol import sip as sipmod

    assert "replace" not in sipmod.__all__
    assert "field" not in sipmod.__all__
    for name in sipmod.__all__:  # classes and functions defined here (plus the type alias)
        obj = getattr(sipmod, name)
        assert getattr(obj, "__module__", sipmod.__name__) in (sipmod.__name__, "types"), name


def test_encode_command_kept_packets_are_the_built_ones_and_errors_stay_errors():
    """encode_command keeps int-argument packets (VEL and RVEL every cycle): a kept packet is
    the one built anew, for Cmd members and plain ints alike; a refused argument is refused
    again (nothing kept for it), and a float or bool command number is never served from it."""
    from p2dx.protocol import commands as c

    for cmd in (c.Cmd.VEL, c.Cmd.RVEL, c.Cmd.SETV, c.Cmd.SONAR, c.Cmd.ENABLE):
        lo, hi = c.arg_range(cmd)
        for arg in {lo, hi, 0, 1, -1 if lo < 0 else lo, 300 if hi >= 300 else hi}:
            first = c.encode_command(cmd, arg)
            assert first == c._encode_command(cmd, arg)
            assert c.encode_command(int(cmd), arg) is first  # kept: the same object
        for _ in range(2):
            with pytest.raises(ValueError, match="out of range"):
                c.encode_command(cmd, hi + 1)
    c.encode_command(c.Cmd.VEL, 5)
    with pytest.raises(ValueError, match="must be an int"):
        c.encode_command(float(c.Cmd.VEL), 5)
    with pytest.raises(ValueError, match="must be an int"):
        c.encode_command(True, 5)
    assert c.encode_command(c.Cmd.PULSE) == c._encode_command(c.Cmd.PULSE, None)


def test_command_names_from_the_table_are_the_enums():
    from p2dx.protocol.commands import Cmd, command_name

    for n in range(-2, 300):
        try:
            want = Cmd(n).name
        except ValueError:
            want = f"CMD_{n}"
        assert command_name(n) == want


@given(st.integers(0, 255), st.binary(max_size=12))
@FAST
def test_parse_command_builds_what_the_constructor_builds(cmd, payload):
    from p2dx.protocol.commands import CommandPacket, parse_command

    got = parse_command(Packet(cmd, payload))
    assert type(got) is CommandPacket
    # the same fields as the dataclass's own constructor gives (and equal, and hashable)
    fields = [getattr(got, f.name) for f in dataclasses.fields(CommandPacket)]
    assert got == CommandPacket(*fields)
    assert hash(got) == hash(CommandPacket(*fields))
    with pytest.raises(dataclasses.FrozenInstanceError):
        got.value = 1  # type: ignore[misc]
