"""Traced kernels kept between processes: stored_jit with a kernel store, the CLI's folder store."""

from __future__ import annotations

import numpy as np
import pytest

from aerosid.cli._cache import FolderStore
from aerosid.models import _store
from aerosid.models._jax import _stored_name, jax, jnp, stored_jit


class DictStore:
    def __init__(self):
        self.data, self.loads = {}, 0

    def load(self, key):
        self.loads += 1
        return self.data.get(key)

    def save(self, key, data):
        self.data[key] = data


def _kernel(x, A):
    """A small scan with a solve inside (a LAPACK custom call), as the filter kernels have."""
    def step(c, a):
        return jnp.linalg.solve(A + jnp.eye(3) * a, c), c.sum()
    return jax.lax.scan(step, x, jnp.linspace(1.0, 2.0, 7))


@pytest.fixture
def store():
    s = DictStore()
    _store.set_store(s)
    yield s
    _store.set_store(None)


def test_stored_kernel_gives_the_numbers_of_jit(store):
    x, A = jnp.arange(3.0), jnp.diag(jnp.array([2.0, 3.0, 4.0])) + 0.1
    plain = jax.jit(_kernel)(x, A)
    first = stored_jit(_kernel, (x, A), lambda: "k1")(x, A)
    assert list(store.data) == [_stored_name("k1", {})] and store.data[_stored_name("k1", {})]
    calls = []
    second = stored_jit(lambda *a: calls.append(a) or _kernel(*a), (x, A), lambda: "k1")(x, A)
    assert calls == []  # loaded from the store: the function is not traced again
    for a, b, c in zip(jax.tree.leaves(plain), jax.tree.leaves(first), jax.tree.leaves(second),
                       strict=True):
        np.testing.assert_array_equal(a, b)
        np.testing.assert_array_equal(a, c)


def test_damaged_entry_is_traced_again(store):
    x, A = jnp.arange(3.0), jnp.eye(3) * 2.0
    store.data[_stored_name("k2", {})] = b"Xnot a compiled kernel"
    out = stored_jit(_kernel, (x, A), lambda: "k2")(x, A)
    np.testing.assert_array_equal(out[1], jax.jit(_kernel)(x, A)[1])


def test_without_a_store_the_key_is_not_computed():
    def key():
        raise AssertionError("key computed without a store")
    x, A = jnp.arange(3.0), jnp.eye(3)
    np.testing.assert_array_equal(stored_jit(_kernel, (x, A), key)(x, A)[0],
                                  jax.jit(_kernel)(x, A)[0])


def test_folder_store_round_trip(tmp_path):
    s = FolderStore(tmp_path / "sub")
    assert s.load("a") is None
    s.save("a", b"\x00\x01")
    assert s.load("a") == b"\x00\x01"
    (tmp_path / "file").write_text("x")
    FolderStore(tmp_path / "file" / "below").save("b", b"1")  # unwritable: no error


def test_filter_kernel_key_follows_the_model_structure():
    """The export key of a filter kernel changes with a model constant, the shapes, the F cells."""
    from aerosid.estimation.filter_error import _structure_key, get_kernels
    from aerosid.models.library import hfb320_longitudinal
    from aerosid.models.simulate import Layout

    def key(rho=0.792, n=50, cells=((0, 0), (1, 1))):
        model = hfb320_longitudinal(rho=rho)
        lay = Layout(tuple(model.parameter_names), tuple(model.states), tuple(model.outputs))
        kern = get_kernels(model, lay, cells)
        args = (jnp.ones(lay.size + len(cells)), jnp.arange(n) * 0.1,
                jnp.ones((n, len(model.inputs))), jnp.ones((n, len(model.outputs))),
                jnp.eye(len(model.outputs)))
        return _structure_key(kern, "evaluate", args, ())

    base = key()
    assert key() == base                       # a new model object of the same structure
    assert key(rho=0.8) != base                # a constant of the equations
    assert key(n=51) != base                   # the data length
    assert key(cells=((0, 0),)) != base        # the process-noise structure


def _plain_kernel(x, y, *, power):
    """No custom call: stored compiled."""
    return jax.lax.scan(lambda c, a: (c * a + y, c.sum()), x, jnp.linspace(0.5, 1.5, 5))[0] ** power


def test_stored_jit_per_signature_and_static_value(store):
    from aerosid.models._jax import StoredJit

    keys = []

    def key(signature, static):
        keys.append((signature, static))
        return f"k{len(keys)}"

    kern = StoredJit(_plain_kernel, key, ("power",))
    x, y = jnp.arange(3.0), jnp.ones(3)
    for power in (1, 2):
        np.testing.assert_array_equal(kern(x, y, power=power),
                                      jax.jit(_plain_kernel, static_argnames="power")(
                                          x, y, power=power))
    kern(x, y, power=2)                                      # the same kernel again
    kern(jnp.arange(4.0), jnp.ones(4), power=2)              # a new shape: a new kernel
    assert [s for s, _ in keys] == [(((3,), "float64"),) * 2] * 2 + [(((4,), "float64"),) * 2]
    assert [st for _, st in keys] == [(("power", 1),), (("power", 2),), (("power", 2),)]
    assert sorted(store.data) == sorted(_stored_name(k, {}) for k in ("k1", "k2", "k3"))
    # inside a transformation (tracers) it is plain jit: the gradient goes through it
    g = jax.grad(lambda v: kern(v, y, power=2).sum())(x)
    np.testing.assert_allclose(g, jax.grad(lambda v: _plain_kernel(v, y, power=2).sum())(x))


def test_a_kernel_that_cannot_be_serialised_is_not_tried_again(store, monkeypatch):
    from jax.experimental import serialize_executable

    x, A = jnp.arange(3.0), jnp.eye(3) * 2.0
    tries = []

    def fail(*a, **k):
        tries.append(1)
        raise ValueError("cannot serialise")

    monkeypatch.setattr(serialize_executable, "serialize", fail)
    for _ in range(2):
        out = stored_jit(_kernel, (x, A), lambda: "k4")(x, A)
        np.testing.assert_array_equal(out[1], jax.jit(_kernel)(x, A)[1])
    assert tries == [1] and store.data[_stored_name("k4", {})] == b""


def test_stored_simulator_gives_the_numbers_of_jit(store):
    """The simulator's moments through the store equal plain jit's; a new simulator of the same
    structure loads them (no tracing); the key follows the model's equations and the shapes."""
    from aerosid.models.library import short_period
    from aerosid.models.simulate import Layout, Simulator

    def moments(model, n=40, trace=None):
        t = np.arange(n) * 0.05
        u = np.where((t > 0.2) & (t < 0.5), 0.02, 0.0)[:, None]
        lay = Layout(tuple(model.parameter_names), tuple(model.states), tuple(model.outputs))
        full = np.r_[[model.parameters[p] for p in lay.parameters], 0.01, 0.0, 0.0, 0.0]
        positions = (0, 1, len(lay.parameters))
        sim = Simulator(model, lay)
        if trace is not None:  # record every trace of the moments pass
            sim._mom._fn = lambda *a, **k: trace.append(1) or sim._moments(*a, **k)
        return sim.output_moments(full[list(positions)], full, t, u, np.zeros((n, 2)), positions)

    model = short_period()
    _store.set_store(None)
    plain = moments(model)
    _store.set_store(store)
    traced = []
    stored = moments(model, trace=traced)
    assert traced == [1] and len(store.data) == 1
    loaded = moments(model, trace=traced)        # a new simulator: its pass comes from the store
    assert traced == [1] and len(store.data) == 1
    for a, b, c in zip(plain, stored, loaded, strict=True):
        np.testing.assert_array_equal(a, b)
        np.testing.assert_array_equal(a, c)
    moments(short_period(biases=False))
    assert len(store.data) == 2                # other equations: another key
    moments(model, n=41)
    assert len(store.data) == 3                # another data length: another kernel


def test_stabilization_gains_of_one_shape_share_a_stored_kernel(store):
    """The gain K of output error with artificial stabilisation is a kernel argument: simulators
    of gains of one shape (the stabilised start phase's 1.0 K and 0.2 K) share one stored
    kernel, each with the numbers of plain jit for its own gain."""
    from aerosid.models.library import short_period
    from aerosid.models.simulate import Layout, Simulator

    model = short_period()
    n = 40
    t = np.arange(n) * 0.05
    u = np.where((t > 0.2) & (t < 0.5), 0.02, 0.0)[:, None]
    z = np.column_stack([np.sin(t), np.cos(t)]) * 0.01
    lay = Layout(tuple(model.parameter_names), tuple(model.states), tuple(model.outputs))
    full = np.r_[[model.parameters[p] for p in lay.parameters], 0.01, 0.0, 0.0, 0.0]
    positions = (0, 1, len(lay.parameters))

    def moments(kappa):
        sim = Simulator(model, lay, stabilization=kappa * np.eye(2))
        return sim.output_moments(full[list(positions)], full, t, u, z, positions)

    _store.set_store(None)
    plain = [moments(kappa) for kappa in (1.0, 0.2)]
    _store.set_store(store)
    stored = [moments(kappa) for kappa in (1.0, 0.2)]
    assert len(store.data) == 1
    assert store.loads == 1   # the second simulator takes the kernel the first has in use
    for a, b in zip(jax.tree.leaves(plain), jax.tree.leaves(stored), strict=True):
        np.testing.assert_array_equal(a, b)
    assert np.abs(plain[0][0] - plain[1][0]).max() > 1e-4   # the gains act


def test_a_compiled_kernel_takes_other_argument_types(store):
    """A kernel stored compiled, called with a Python scalar or a weakly typed array (types
    other than the compiled ones), gives the numbers of jit; the key follows the options."""
    def kern(x, a):
        return x * a + 1.0

    x = jnp.arange(3.0)
    spec = (jax.ShapeDtypeStruct((3,), jnp.float64), jax.ShapeDtypeStruct((), jnp.float64))
    stored_jit(kern, spec, lambda: "k5")(x, np.float64(2.0))
    loaded = stored_jit(kern, spec, lambda: "k5")
    assert store.data[_stored_name("k5", {})][:1] == b"X"
    for a in (np.float64(2.0), 2.0, jnp.asarray(2.0)):
        np.testing.assert_array_equal(loaded(x, a), jax.jit(kern)(x, a))
    assert _stored_name("k5", {"compiler_options": {"xla_backend_optimization_level": 1}}) \
        != _stored_name("k5", {})


_FRESH = """
import sys
import numpy as np
from aerosid.cli._cache import FolderStore
from aerosid.models import _store
from aerosid.models._jax import jax, jnp, stored_jit
sys.path.insert(0, sys.argv[2])
from test_kernel_store import _kernel
_store.set_store(FolderStore(sys.argv[1]))
x, A = jnp.arange(3.0), jnp.diag(jnp.array([2.0, 3.0, 4.0])) + 0.1
out = stored_jit(lambda *a: sys.exit("traced again"), (x, A), lambda: "k6")(x, A)
np.save(sys.argv[1] + "/out.npy", np.asarray(out[0]))
"""


def test_a_stored_kernel_with_lapack_runs_in_a_new_process(tmp_path):
    """A compiled kernel with a LAPACK custom call, loaded by a fresh process (whose LAPACK
    kernels nothing else initialises), gives the numbers of jit without being traced."""
    import subprocess
    import sys
    from pathlib import Path

    x, A = jnp.arange(3.0), jnp.diag(jnp.array([2.0, 3.0, 4.0])) + 0.1
    _store.set_store(FolderStore(tmp_path))
    try:
        stored_jit(_kernel, (x, A), lambda: "k6")(x, A)
    finally:
        _store.set_store(None)
    assert (tmp_path / _stored_name("k6", {})).read_bytes()[:1] == b"L"
    subprocess.run([sys.executable, "-c", _FRESH, str(tmp_path), str(Path(__file__).parent)],
                   check=True)
    np.testing.assert_array_equal(np.load(tmp_path / "out.npy"), jax.jit(_kernel)(x, A)[0])


def test_options_this_xla_lacks_are_dropped_and_known_ones_cost_no_trial(store):
    """A compiler option XLA does not know: the kernel compiles without it (stored and plain),
    with the numbers of plain jit; options it knows are used without a trial compilation."""
    from aerosid.models._jax import Jit, _known

    x, A = jnp.arange(3.0), jnp.diag(jnp.array([2.0, 3.0, 4.0])) + 0.1
    want = jax.jit(_kernel)(x, A)
    unknown = {"compiler_options": {"xla_no_such_option_in_any_xla": True}}
    for got in (stored_jit(_kernel, (x, A), lambda: "k7", **unknown)(x, A),
                Jit(_kernel, **unknown)(x, A)):
        for a, b in zip(jax.tree.leaves(want), jax.tree.leaves(got), strict=True):
            np.testing.assert_array_equal(a, b)
    trials = _known.cache_info().misses
    known = {"compiler_options": {"xla_cpu_parallel_codegen_split_count": 1}}
    stored_jit(_kernel, (x, A), lambda: "k8", **known)(x, A)
    Jit(_kernel, **known)(x + 1.0, A)
    assert _known.cache_info().misses == trials
