"""The layer picture, enforced: cli -> navfusion -> p2dx <- firmware_mock.

Every module of the four packages is parsed (never imported) and every ``import`` in it,
at the top or inside a function (a lazy import is still an arrow), is checked against
:data:`RULES`. ``import p2dx`` is also run in a fresh interpreter to prove it loads no
firmware_mock, navfusion or yaml.
"""

from __future__ import annotations

import ast
import subprocess
import sys
from collections.abc import Iterable, Mapping
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("p2dx", "firmware_mock", "navfusion", "cli")

FORBIDDEN: dict[str, frozenset[str]] = {
    "p2dx": frozenset({"firmware_mock", "navfusion", "cli"}),
    "firmware_mock": frozenset({"navfusion", "cli"}),
    "navfusion": frozenset({"cli", "firmware_mock"}),
    "cli": frozenset(),
}
"""Package -> the project packages its modules may not import."""

EXCEPTIONS: frozenset[tuple[str, str]] = frozenset({("navfusion.sim", "firmware_mock")})
"""(module, package) arrows allowed despite :data:`FORBIDDEN`: the simulator wires the mock in."""

SHARED_FORMATS: frozenset[tuple[str, str]] = frozenset({
    ("navfusion", "firmware_mock.world"), ("navfusion", "firmware_mock.aria_map"),
})
"""(package, module) arrows allowed despite :data:`FORBIDDEN`: the world file formats (YAML
worlds, ARIA maps) belong to the mock, and navfusion reads them (validation, world families,
sweeps, the global planner) without the simulator."""


def module_name(path: Path, root: Path) -> str:
    """``root/a/b/c.py`` -> ``a.b.c``; ``root/a/b/__init__.py`` -> ``a.b``."""
    parts = list(path.relative_to(root).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def imports_of(source: str, module: str, is_package: bool) -> set[str]:
    """Every module ``source`` imports, anywhere in it, with relative imports resolved."""
    out: set[str] = set()
    base = module.split(".") if is_package else module.split(".")[:-1]
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                pkg = base[: len(base) - (node.level - 1)]
                target = ".".join([*pkg, node.module] if node.module else pkg)
            else:
                target = node.module or ""
            out.add(target)
    return out


def scan(root: Path, packages: Iterable[str]) -> dict[str, set[str]]:
    """Module name -> imported module names, for every ``.py`` under ``root/<package>``."""
    graph: dict[str, set[str]] = {}
    for pkg in packages:
        for path in sorted((root / pkg).rglob("*.py")):
            name = module_name(path, root)
            graph[name] = imports_of(path.read_text(encoding="utf-8"), name,
                                     path.name == "__init__.py")
    return graph


def violations(graph: Mapping[str, Iterable[str]]) -> list[str]:
    """Each import that goes the wrong way, as ``module -> imported``."""
    bad = []
    for mod, targets in sorted(graph.items()):
        top = mod.split(".")[0]
        for t in sorted(targets):
            other = t.split(".")[0]
            if (
                other in FORBIDDEN.get(top, ())
                and (mod, other) not in EXCEPTIONS
                and (top, t) not in SHARED_FORMATS
            ):
                bad.append(f"{mod} -> {t}")
    return bad


def test_the_tree_keeps_its_layers() -> None:
    graph = scan(ROOT, PACKAGES)
    assert len(graph) > 40  # the scan found the product, not an empty directory
    assert violations(graph) == []


@pytest.mark.parametrize(
    ("module", "target"),
    [
        ("p2dx.transport", "firmware_mock"),
        ("p2dx.robot", "navfusion.runner"),
        ("p2dx", "cli.main"),
        ("firmware_mock.controller", "navfusion.loop"),
        ("firmware_mock.simlink", "cli"),
        ("navfusion.runner", "firmware_mock.simlink"),
        ("navfusion.loop", "cli.common"),
        ("navfusion.worlds", "firmware_mock.physics"),
        ("navfusion.worldgen.families", "firmware_mock"),
    ],
)
def test_a_wrong_arrow_is_reported(module: str, target: str) -> None:
    assert violations({module: {target, "numpy", "p2dx.state"}}) == [f"{module} -> {target}"]


@pytest.mark.parametrize(
    ("module", "target"),
    [
        ("cli.main", "firmware_mock"),
        ("cli.main", "navfusion.sim"),
        ("navfusion.sim", "firmware_mock.transport"),
        ("navfusion.worlds", "firmware_mock.world"),
        ("navfusion.loop", "p2dx.state"),
        ("firmware_mock.controller", "p2dx.protocol.sip"),
    ],
)
def test_a_right_arrow_is_allowed(module: str, target: str) -> None:
    assert violations({module: {target}}) == []


def test_scanner_sees_lazy_and_relative_imports(tmp_path: Path) -> None:
    (tmp_path / "p2dx" / "sub").mkdir(parents=True)
    (tmp_path / "p2dx" / "__init__.py").write_text("from . import sub\n")
    (tmp_path / "p2dx" / "sub" / "__init__.py").write_text("")
    (tmp_path / "p2dx" / "sub" / "lazy.py").write_text(
        "def f():\n    from firmware_mock import MockRobot\n    return MockRobot\n"
    )
    (tmp_path / "p2dx" / "sub" / "rel.py").write_text("from ..state import RobotState\n")
    (tmp_path / "navfusion").mkdir()
    (tmp_path / "navfusion" / "runner.py").write_text("import firmware_mock.simlink as s\n")
    graph = scan(tmp_path, ("p2dx", "navfusion"))
    assert graph["p2dx.sub.rel"] == {"p2dx.state"}
    assert graph["p2dx"] == {"p2dx"}
    assert violations(graph) == [
        "navfusion.runner -> firmware_mock.simlink",
        "p2dx.sub.lazy -> firmware_mock",
    ]


def _modules_loaded_by(imports: str, unwanted: str) -> str:
    """The modules a fresh interpreter has loaded after ``import {imports}`` that satisfy the
    Python expression ``unwanted`` (over the module name ``m``), comma-separated."""
    code = (f"import sys, {imports}\n"
            f"print(','.join(sorted(m for m in sys.modules if {unwanted})))\n")
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True,
                         text=True, timeout=60, check=True)
    return out.stdout.strip()


def test_import_p2dx_loads_no_upper_layer_and_no_yaml() -> None:
    assert _modules_loaded_by(
        "p2dx, p2dx.robot, p2dx.transport",
        "m.split('.')[0] in ('firmware_mock', 'navfusion', 'cli', 'yaml')",
    ) == ""


def test_reading_the_world_format_loads_no_simulator() -> None:
    assert _modules_loaded_by(
        "firmware_mock.world",
        "m.startswith('firmware_mock.') and m != 'firmware_mock.world'",
    ) == ""


def test_reading_the_map_format_loads_no_simulator() -> None:
    assert _modules_loaded_by(
        "firmware_mock.aria_map",
        "m.startswith('firmware_mock.') and m.split('.')[1] != 'aria_map'",
    ) == ""


def test_the_mock_package_still_exports_its_names() -> None:
    import firmware_mock

    assert set(firmware_mock.__all__) <= set(dir(firmware_mock))
    for name in firmware_mock.__all__:
        assert getattr(firmware_mock, name) is not None
