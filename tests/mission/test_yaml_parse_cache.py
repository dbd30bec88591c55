"""p2dx.yamlsource remembers problem-free parses: same documents, private containers, an edited
file parsed again, a file with problems never remembered."""

import os

import pytest

from p2dx import yamlsource
from p2dx.yamlsource import YamlSourceError, load_yaml, load_yaml_text

TEXT = """\
robot:
  port: mock
goal: {x: 3.0, y: -1.5, tolerance_m: 0.2}
waypoints:
  - [1, 2]
  - {x: 2.5, y: 0.5}
name: "on"
when: 2026-12-18
"""


def _uncached(text, file):
    yamlsource._parsed.clear()
    return load_yaml_text(text, file)


def test_a_remembered_parse_equals_a_fresh_one():
    fresh = _uncached(TEXT, "m.yaml")
    again = load_yaml_text(TEXT, "m.yaml")  # from the cache
    assert (TEXT, "m.yaml") in yamlsource._parsed
    assert again.data == fresh.data
    assert again.lines == fresh.lines
    assert again.file == "m.yaml"
    assert again.problems == []
    assert again.line_of(("waypoints", 1, "y")) == 6


def test_callers_cannot_change_each_others_documents():
    a = _uncached(TEXT, "m.yaml")
    a.data["goal"]["x"] = 99.0
    a.data["waypoints"][0].append(7)
    a.lines[("goal",)] = 42
    b = load_yaml_text(TEXT, "m.yaml")
    b.data["waypoints"].clear()
    c = load_yaml_text(TEXT, "m.yaml")
    assert c.data["goal"]["x"] == 3.0
    assert c.data["waypoints"] == [[1, 2], {"x": 2.5, "y": 0.5}]
    assert c.lines[("goal",)] == 3
    assert c.data is not b.data
    assert c.data["goal"] is not a.data["goal"]


def test_an_edited_file_is_parsed_again(tmp_path):
    p = tmp_path / "m.yaml"
    p.write_text(TEXT)
    assert load_yaml(p).data["goal"]["x"] == 3.0
    st = os.stat(p)
    p.write_text(TEXT.replace("x: 3.0", "x: 4.0"))  # same size, maybe the same mtime
    os.utime(p, ns=(st.st_atime_ns, st.st_mtime_ns))
    assert load_yaml(p).data["goal"]["x"] == 4.0


def test_the_same_text_under_another_name_keeps_its_name_in_errors():
    _uncached(TEXT, "a.yaml")
    doc = load_yaml_text(TEXT, "b.yaml")
    assert str(doc.error(("goal", "x"), "bad")) == "b.yaml:3: bad"


def test_problems_are_raised_every_time_and_never_remembered():
    yamlsource._parsed.clear()
    bad = TEXT + "enabled: yes\n"
    for _ in range(2):
        with pytest.raises(YamlSourceError, match=r"m.yaml:9: 'yes' is read by YAML 1.1"):
            load_yaml_text(bad, "m.yaml")
    kept = load_yaml_text(bad, "m.yaml", keep_going=True)
    assert [e.line for e in kept.problems] == [9]
    assert kept.data["enabled"] is True
    assert yamlsource._parsed == {}


def test_the_cache_is_bounded():
    yamlsource._parsed.clear()
    for k in range(yamlsource.PARSED_CACHE_SIZE + 5):
        load_yaml_text(f"k: {k}\n", "m.yaml")
    assert len(yamlsource._parsed) == yamlsource.PARSED_CACHE_SIZE
    assert ("k: 0\n", "m.yaml") not in yamlsource._parsed
    assert load_yaml_text("k: 0\n", "m.yaml").data == {"k": 0}


def test_threads_sharing_the_cache_each_get_their_own_right_document():
    """A Dask worker runs tasks in threads: evictions from several at once must not fail."""
    from concurrent.futures import ThreadPoolExecutor

    yamlsource._parsed.clear()
    texts = [f"k: {k}\nv: [{k}, {k + 1}]\n" for k in range(3 * yamlsource.PARSED_CACHE_SIZE)]

    def load(k: int) -> bool:
        doc = load_yaml_text(texts[k % len(texts)], "m.yaml")
        doc.data["v"].append(-1)  # a caller changing its copy
        return doc.data == {"k": k % len(texts), "v": [k % len(texts), k % len(texts) + 1, -1]}

    with ThreadPoolExecutor(8) as ex:
        assert all(ex.map(load, range(4000)))
    assert len(yamlsource._parsed) <= yamlsource.PARSED_CACHE_SIZE
