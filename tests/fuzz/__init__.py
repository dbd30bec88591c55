"""Fuzzing that keeps finding (issue 13): targets with a contract (:mod:`tests.fuzz.targets`),
a seeded generator of hostile missions and worlds (:mod:`tests.fuzz.gen`), the entry point
``python -m tests.fuzz TARGET --seconds N`` (atheris when installed: ``pip install
'.[fuzz]'``, else Hypothesis), and a corpus of every input that ever failed under
``tests/data/fuzz/TARGET/``, run by the suite (``test_fuzz_corpus.py``)."""
