"""The one switch between compiled and numpy kernels (navfusion/kernels.py)."""

import pytest

from navfusion import kernels


def test_the_environment_picks_and_an_explicit_choice_wins(monkeypatch):
    monkeypatch.delenv(kernels.ENV, raising=False)
    assert kernels.use_compiled() is kernels.numba_installed()  # auto by default
    monkeypatch.setenv(kernels.ENV, "numpy")
    assert kernels.use_compiled() is False
    assert kernels.use_compiled(False) is False
    monkeypatch.setenv(kernels.ENV, "auto")
    assert kernels.use_compiled() is kernels.numba_installed()
    monkeypatch.setenv(kernels.ENV, "fortran")
    with pytest.raises(RuntimeError, match="NAVFUSION_KERNELS='fortran'"):
        kernels.use_compiled()


def test_compiled_without_numba_is_a_clear_error(monkeypatch):
    monkeypatch.setattr(kernels, "numba_installed", lambda: False)
    monkeypatch.setenv(kernels.ENV, "numba")
    with pytest.raises(RuntimeError, match=r"navfusion\[fast\]"):
        kernels.use_compiled()
    with pytest.raises(RuntimeError, match="numba"):
        kernels.use_compiled(True)
    monkeypatch.setenv(kernels.ENV, "auto")
    assert kernels.use_compiled() is False


@pytest.mark.skipif(not kernels.numba_installed(), reason="the fast extra")
def test_the_guard_follows_the_switch(monkeypatch):
    from navfusion import preset
    from navfusion.safety.guard import SafetyGuard
    from p2dx.params import model_params

    spec, params = preset("default"), model_params("p2dx")
    monkeypatch.delenv(kernels.ENV, raising=False)
    assert SafetyGuard(spec, params).params.compiled is True  # auto, numba installed
    assert SafetyGuard(spec, params).memory.compiled is True
    monkeypatch.setenv(kernels.ENV, "numba")
    assert SafetyGuard(spec, params).params.compiled is True
    monkeypatch.setenv(kernels.ENV, "numpy")
    assert SafetyGuard(spec, params).params.compiled is False
    assert SafetyGuard(spec, params, compiled=True).params.compiled is True
