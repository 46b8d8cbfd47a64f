"""The disk cache of compiled CasADi code (tippe_bif.compiled): same numbers as the virtual machine, one
compilation per expression, and a clean fallback (None) where no compiler works or a cache entry is damaged."""

import casadi as ca
import numpy as np
import pytest

from tippe_bif import compiled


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


def kernel_probe():
    x, y = ca.SX.sym("x"), ca.SX.sym("y")
    p = ca.SX.sym("p", 2)
    s = ca.sin(x) * p[0] + ca.cos(x) / y
    outs = [ca.sqrt(s) - ca.fabs(y) * ca.sign(x - p[1]), 1 / (x * y) + 2 * s - y**2, ca.sign(y)]
    return ca.Function("kernel_probe", [x, p, y], outs)


def test_pointwise_kernel_is_bit_identical_to_the_virtual_machine(cache):
    if compiled._compiler() is None:
        pytest.skip("no C compiler on this machine")
    fn = kernel_probe()
    kernel = compiled.pointwise_kernel(fn, shared=(1,))
    assert kernel is not None
    rng = np.random.default_rng(3)
    x = np.concatenate([rng.normal(size=5000), [0.0, -0.0, np.nan, np.inf, 1e-308, 0.4]])
    y = np.concatenate([rng.normal(size=5000), [0.0, 1.0, 2.0, -np.inf, 3.0, -0.0]])
    p = np.array([0.7, 0.4])
    with np.errstate(all="ignore"):
        ours = kernel([x, y], [p])
        vm = fn.map(x.size)(x.reshape(1, -1), p.reshape(-1, 1), y.reshape(1, -1))
    for got, want in zip(ours, vm):
        np.testing.assert_array_equal(got, np.array(want).ravel())  # NaN where NaN, every other bit equal
    assert len(list(cache.glob("kernel_probe_kernel_*.so"))) == 1


def test_pointwise_kernel_declines_what_it_cannot_vectorise(cache):
    x = ca.SX.sym("x")
    assert compiled.pointwise_kernel(ca.Function("k1", [x], [ca.atan2(x, 2 * x)])) is None  # an unlisted operation
    assert compiled.pointwise_kernel(ca.Function("k2", [x], [ca.sin(x * x)])) is None  # sin of an intermediate
    v = ca.SX.sym("v", 2)
    assert compiled.pointwise_kernel(ca.Function("k3", [v], [v[0] + v[1]])) is None  # a non-scalar point input


@pytest.mark.parametrize("model", ["viscous", "dry", "contensou", "contensou_exact"])  # the last: no kernel (atan)
def test_averaged_field_on_a_grid_is_bit_identical_to_the_virtual_machine(model):
    from tippe_bif.model.averaged import _evaluate_compiled, averaged_field

    field = averaged_field(model)
    if field.kernel is None and field.compiled is None:
        pytest.skip("no C compiler on this machine")
    W, T = (a.ravel() for a in np.meshgrid(np.linspace(-3, 3, 60), np.linspace(-0.3, np.pi + 0.3, 50)))
    W = np.concatenate([W, [0.0, np.inf, np.nan, 1e-300, -1e300]])
    T = np.concatenate([T, [0.0, 1.0, 2.0, np.pi, 0.0]])
    p = np.array([0.9, 0.2, 2.25, 0.07])
    with np.errstate(all="ignore"):
        ours = _evaluate_compiled(field, W, T, p)
        vm = field.function.map(W.size)(W.reshape(1, -1), T.reshape(1, -1), p.reshape(-1, 1))
    for got, want in zip(ours, vm):
        np.testing.assert_array_equal(got, np.array(want).ravel())


def test_pointwise_kernel_survives_pickling(cache):
    import pickle

    if compiled._compiler() is None:
        pytest.skip("no C compiler on this machine")
    kernel = compiled.pointwise_kernel(kernel_probe(), shared=(1,))
    assert kernel is not None
    x, y, p = np.array([0.3, 1.2]), np.array([0.5, -2.0]), np.array([0.7, 0.4])
    again = pickle.loads(pickle.dumps(kernel))
    for a, b in zip(kernel([x, y], [p]), again([x, y], [p])):
        np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize("model", ["viscous", "dry", "contensou"])
def test_a_subset_of_the_outputs_has_the_same_values(model):
    from tippe_bif.model.averaged import evaluate_field

    W, T = np.meshgrid(np.linspace(-3, 3, 50), np.linspace(0.02, np.pi - 0.02, 40))  # 2000 points: the grid path
    p = [0.9, 0.2, 2.25, 0.07]
    every = evaluate_field(model, W, T, p)
    some = evaluate_field(model, W, T, p, outputs=["theta", "c_paper", "omega0"])
    assert set(some) == {"theta", "c_paper", "omega0", "U", "spin_r"}
    for name, value in some.items():
        np.testing.assert_array_equal(value, every[name])
    with pytest.raises(ValueError, match="outputs must be among"):
        evaluate_field(model, W, T, p, outputs=["nope"])
