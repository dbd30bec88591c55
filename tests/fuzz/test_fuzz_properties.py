"""Hypothesis over the fuzz targets: the framer, the decoders and the loaders keep their
contracts on random bytes, random text and the seeded hostile generator (tests/fuzz/gen.py)."""

from __future__ import annotations

import random

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from p2dx.yamlsource import YamlSourceError, load_yaml_text
from tests.fuzz.gen import mission_case, world_case
from tests.fuzz.targets import TARGETS

QUICK = settings(max_examples=200, deadline=None, database=None,
                 suppress_health_check=[HealthCheck.too_slow])
FILES = settings(max_examples=40, deadline=None, database=None,
                 suppress_health_check=[HealthCheck.too_slow])
SEEDS = st.integers(min_value=0, max_value=2**32 - 1)
WIRE = st.one_of(
    st.binary(max_size=600),
    # bytes that look like packets: the header, a length, a body, a checksum of chance
    st.lists(st.tuples(st.integers(0, 250), st.binary(max_size=40)), max_size=8).map(
        lambda parts: b"".join(b"\xfa\xfb" + bytes([n]) + body for n, body in parts)),
)


@QUICK
@given(WIRE)
def test_framer_and_decoders_never_raise(data):
    TARGETS["framer"](data)
    TARGETS["stream"](data)


@QUICK
@given(st.one_of(st.binary(max_size=400), st.binary(max_size=400).map(lambda b: b"P2W 1\n" + b),
                 st.binary(max_size=400).map(lambda b: b'{"type":"header"}\n' + b)))
def test_capture_reader_raises_only_its_own_error(data):
    TARGETS["capture"](data)


@QUICK
@given(st.text(alphabet=st.sampled_from(list(":-[]{}&*!|>'\"#\n x1.ab\t\x00\x01é")),
               max_size=200))
def test_yaml_text_ends_as_a_located_error_or_data(text):
    try:
        load_yaml_text(text, "f.yaml")
    except YamlSourceError as exc:
        for e in exc.errors:
            assert str(e).startswith("f.yaml:")
            assert e.line is not None or e.message.startswith("YAML")


@FILES
@given(SEEDS)
def test_generated_missions_are_loaded_or_refused_at_file_line(seed):
    TARGETS["mission"](mission_case(random.Random(seed)))


@FILES
@given(SEEDS)
def test_generated_worlds_are_loaded_or_refused_at_file_line_and_never_echoed(seed):
    data = world_case(random.Random(seed))
    TARGETS["world"](data)
    TARGETS["world-in-mission"](data)


@pytest.mark.slow
def test_a_thousand_generated_missions_and_worlds_keep_the_contract():
    """The bench (bench/fuzz_loaders.py) runs 5 000 and more; this keeps a share in the suite."""
    rng = random.Random(20261217)
    for _ in range(500):
        TARGETS["mission"](mission_case(rng))
        TARGETS["world-in-mission"](world_case(rng))


def test_the_generator_is_seeded():
    assert mission_case(random.Random(5)) == mission_case(random.Random(5))
    assert world_case(random.Random(5)) != world_case(random.Random(6))
