"""The disk cache of compiled CasADi code (tippe_bif.model.compiled): same numbers as the virtual machine, one
compilation per expression, and a clean fallback (None) where no compiler works or a cache entry is damaged."""

import casadi as ca
import numpy as np
import pytest

from tippe_bif.model import compiled


def small_function(k=3.0):
    x = ca.SX.sym("x", 2)
    return ca.Function("cache_probe", [x], [ca.vertcat(ca.sin(x[0]) * x[1] ** k, ca.sqrt(x[0]) / x[1])])


@pytest.fixture
def cache(tmp_path, monkeypatch):
    monkeypatch.setenv("TIPPE_BIF_CACHE", str(tmp_path / "cache"))
    return tmp_path / "cache"


def test_compiled_matches_the_virtual_machine_and_is_built_once(cache):
    if compiled._compiler() is None:
        pytest.skip("no C compiler on this machine")
    fn = small_function()
    fast = compiled.compiled_function(fn)
    assert fast is not None
    libs = list(cache.glob("cache_probe_*.so"))
    assert len(libs) == 1
    stamp = libs[0].stat().st_mtime_ns
    pts = np.array([[0.3, 1.7], [2.0, -0.5], [-1.0, 2.0], [0.0, 0.0]])  # the last two: NaN and a division by 0
    for p in pts:
        with np.errstate(all="ignore"):
            np.testing.assert_array_equal(np.array(fast(p)), np.array(fn(p)))
    again = compiled.compiled_function(small_function())
    assert again is not None and libs[0].stat().st_mtime_ns == stamp  # loaded, not rebuilt
    compiled.compiled_function(small_function(4.0))  # another expression: another entry
    assert len(list(cache.glob("cache_probe_*.so"))) == 2
    assert not list(cache.glob("*.partial"))


def test_no_compiler_gives_none(cache, monkeypatch):
    monkeypatch.setattr(compiled, "_compiler", lambda: None)
    assert compiled.compiled_function(small_function()) is None


def test_a_failing_compiler_gives_none_and_leaves_nothing(cache, monkeypatch):
    monkeypatch.setattr(compiled, "_compiler", lambda: "false")  # a "compiler" that always fails
    assert compiled.compiled_function(small_function()) is None
    assert not list(cache.glob("*"))  # nothing half-written left behind


def test_a_damaged_cache_entry_gives_none(cache, monkeypatch):
    if compiled._compiler() is None:
        pytest.skip("no C compiler on this machine")

    def write_junk(compiler, source, folder, library):
        folder.mkdir(parents=True, exist_ok=True)
        library.write_bytes(b"not a shared library")
        return True

    monkeypatch.setattr(compiled, "_build", write_junk)
    assert compiled.compiled_function(small_function(5.0)) is None
