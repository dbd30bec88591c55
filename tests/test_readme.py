"""The README's command lines say what a newcomer needs and it links every doc (issue 14,
items 6, 8 and 9)."""

from __future__ import annotations

import re
import shlex
from pathlib import Path

from click.testing import CliRunner

from cli.main import cli

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text(encoding="utf-8")


def _commands(prefix: str) -> list[str]:
    return [ln.split("#", 1)[0].strip() for ln in README.splitlines()
            if ln.startswith(f"navfusion {prefix}")]


def test_the_tcp_mock_line_tells_mobilesim_users_which_profile():
    (line,) = [ln for ln in README.splitlines() if ln.startswith("navfusion mock --tcp")]
    assert "--profile mobilesim" in line.split("#", 1)[0]
    assert "MobileSim" in line.split("#", 1)[1]


def test_the_readme_points_at_the_real_captures_and_its_decode_line_runs(monkeypatch):
    monkeypatch.chdir(ROOT)  # the README's paths are relative to the source tree
    named = set(re.findall(r"tests/data/captures/[\w.-]+", README))
    assert named, "the README names no capture"
    for rel in named:
        assert (ROOT / rel).is_file(), rel
    for cmd in _commands("decode tests/data/captures/"):
        res = CliRunner().invoke(cli, shlex.split(cmd)[1:], catch_exceptions=False)
        assert res.exit_code == 0, (cmd, res.output)
        assert res.stdout.startswith("    t (s)  dir   offset  packet")


def test_the_documented_shell_completion_works():
    for shell in ("bash", "zsh", "fish"):
        assert f"_NAVFUSION_COMPLETE={shell}_source navfusion" in README
        res = CliRunner().invoke(cli, [], prog_name="navfusion",
                                 env={"_NAVFUSION_COMPLETE": f"{shell}_source"})
        assert res.exit_code == 0
        assert "_NAVFUSION_COMPLETE" in res.output  # the script calls back into navfusion
    res = CliRunner().invoke(cli, [], prog_name="navfusion", env={
        "_NAVFUSION_COMPLETE": "bash_complete", "COMP_WORDS": "navfusion mock --profile ",
        "COMP_CWORD": "3"})
    assert res.output.split() == ["plain,p2os", "plain,mobilesim"]


def test_every_doc_is_linked_from_the_readme():
    docs = sorted(p.relative_to(ROOT).as_posix() for p in (ROOT / "docs").glob("*.md"))
    assert docs
    unlinked = [d for d in docs if f"]({d})" not in README]
    assert not unlinked, f"docs not linked from the README: {unlinked}"


def test_every_readme_link_names_a_file_of_the_repository():
    for target in re.findall(r"\]\(([^)#\s]+)\)", README):
        if "://" not in target:
            assert (ROOT / target).exists(), target
