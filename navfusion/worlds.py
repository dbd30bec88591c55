"""World references of a mission, checked without the simulator.

The world format belongs to the mock (:mod:`firmware_mock.world`); a mission only names a
world. Validation must not import the simulator, so:

* the built-in world names are the ``data/worlds/*.yaml`` files of the ``firmware_mock``
  package, found with :func:`importlib.util.find_spec` (which locates a package without
  running it): a mission with a built-in world, or none, imports nothing of ``firmware_mock``;
* a world *file* is checked with :func:`firmware_mock.world.world_from_doc`, imported only then
  (the world module itself is plain YAML + numpy; today ``firmware_mock/__init__`` also loads
  the rest of the package, which stays idle).

:mod:`navfusion.sim` is still the only module that builds a mock.
"""

from __future__ import annotations

from functools import cache
from importlib.util import find_spec
from pathlib import Path


@cache
def builtin_worlds() -> tuple[str, ...]:
    """Names of the worlds shipped with the mock, sorted (empty if it is not installed)."""
    spec = find_spec("firmware_mock")
    if spec is None or not spec.submodule_search_locations:
        return ()
    names: set[str] = set()
    for loc in spec.submodule_search_locations:
        names.update(p.stem for p in (Path(loc) / "data" / "worlds").glob("*.yaml"))
    return tuple(sorted(names))


def check_world_file(path: Path) -> None:
    """Load and check the world file ``path``; raises
    :class:`~p2dx.yamlsource.YamlSourceError` with ``file:line`` problems."""
    from firmware_mock.world import world_from_doc
    from p2dx.yamlsource import load_yaml

    world_from_doc(load_yaml(path))
