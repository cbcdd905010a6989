"""The compiled fast paths equal their numpy references."""

import numpy as np
import pytest

from dmp_kernel import kernel_steps
from fake_robot import FakeRobot, run
from tadmp import DMP, Executor
from tadmp.core import kernels

pytestmark = pytest.mark.skipif(not kernels.AVAILABLE, reason="numba is not installed")


def test_compiled_dmp_step_equals_numpy(demo):
    slow = DMP(n_basis=150).fit(demo.t, demo.position)
    slow.reset(goal=demo.goal + 0.01)
    a, va = kernel_steps(slow, 40000)  # past the end of the phase
    for _ in range(40000):
        b, _ = slow.step(1e-3)
    np.testing.assert_allclose(a, b, atol=1e-12)
    np.testing.assert_allclose(va, slow.velocity, atol=1e-12)


# without the temporal filter, nominal and jammed: tests/core/test_tick.py (the same comparison,
# and the hand-back codes)
@pytest.mark.parametrize(("temporal_filter", "offset"), [(True, (0.0, 0.0))])
def test_compiled_executor_equals_reference(model, demo, temporal_filter, offset):
    logs = []
    model.classifier.temporal_filter = temporal_filter
    try:
        for fast in (True, False):
            ex = Executor(model, fast=fast)
            assert ex.fast is fast
            run(ex, FakeRobot(demo.position[0], hole_offset=offset), max_time=45.0)
            logs.append(ex.log.array())
    finally:
        model.classifier.temporal_filter = False
    a, b = logs
    assert a.shape == b.shape
    np.testing.assert_allclose(a, b, atol=1e-9)


def test_compiled_filter_and_monotone_fit_equal_numpy(demo):
    from tadmp import StageClassifier
    from tadmp.core import segments
    from tadmp.core.features import stage_features

    X = stage_features(demo.position, demo.force, demo.velocity, demo.goal)
    rng = np.random.default_rng(3)
    Xn = X + rng.normal(0, 0.5, X.shape) * X.std(axis=0)
    clf = StageClassifier(temporal_filter=True).fit(X, demo.labels, dt=1e-3)
    fast = clf.predict_proba(Xn[:5000])
    clf.fast_batch = False
    np.testing.assert_allclose(fast, clf.predict_proba(Xn[:5000]), atol=1e-12)
    noisy = StageClassifier().fit(X, demo.labels).predict(Xn)
    compiled = segments.monotone_fit(noisy, 3)
    available = kernels.AVAILABLE
    try:
        kernels.AVAILABLE = False
        reference = segments.monotone_fit(noisy, 3)
    finally:
        kernels.AVAILABLE = available
    np.testing.assert_array_equal(compiled, reference)
    assert len(np.unique(compiled)) == 3


@pytest.mark.parametrize("tolerant", [True, False])
def test_compiled_batch_equals_numpy_and_sklearn(model, demo, tolerant):
    import copy

    from tadmp.core.features import stage_features

    clf, det = copy.copy(model.classifier), copy.copy(model.detector)
    det.transition_tolerant = tolerant
    X = stage_features(demo.position, demo.force, demo.velocity, demo.goal)
    fast = clf.predict_proba(X)
    clf.fast_batch = False
    slow = clf.predict_proba(X)
    per_class = clf.qda_.predict_proba((X - clf.scaler_mean_) / clf.scaler_scale_)
    ref = per_class.reshape(X.shape[0], clf.n_stages_, -1).sum(axis=2)  # a stage: its phases
    assert np.abs(fast - slow).max() < 1e-9 and np.abs(fast - ref).max() < 1e-9
    # the folded Cholesky form is the same quadratic form as the whitener's
    clf.fast_batch = True
    ll_fast = clf.log_likelihood(X)
    clf.fast_batch = False
    np.testing.assert_allclose(ll_fast, clf.log_likelihood(X), rtol=1e-9, atol=1e-7)
    pred = np.argmax(fast, axis=1)
    d_fast, t_fast = det.evaluate(demo.force, pred)
    det.fast_batch = False
    d_slow, t_slow = det.evaluate(demo.force, pred)
    np.testing.assert_allclose(d_fast, d_slow, rtol=1e-12, atol=1e-12)
    np.testing.assert_array_equal(t_fast, t_slow)


def test_no_kernel_compiles_inside_the_control_loop(model, demo):
    """Every kernel the tick calls was compiled (or loaded) when the executor was built, for the
    very layouts and types the tick passes: a new signature would mean a compile at tick 1."""
    from tadmp import Observation
    from tadmp.core import tick

    ex = Executor(model)
    jitted = {
        f"{mod.__name__}.{n}": getattr(mod, n)
        for mod in (kernels, tick)
        for n in dir(mod)
        if hasattr(getattr(mod, n), "signatures")
    }
    assert "tadmp.core.tick.steady_tick" in jitted
    before = {n: len(k.signatures) for n, k in jitted.items()}
    for i in range(0, 38000, 7):  # through every stage, with the posterior, DMP and log kernels
        ex.step(Observation(demo.t[i], demo.position[i], demo.velocity[i], demo.force[i]))
    assert {n: len(k.signatures) for n, k in jitted.items()} == before


def test_compiled_executor_with_force_margin_equals_reference(demo):
    from fake_robot import K as STIFFNESS
    from tadmp import TaskModel

    model = TaskModel.learn(demo, stiffness=STIFFNESS, force_margin=1.1)
    logs = []
    for fast in (True, False):
        ex = Executor(model, fast=fast)
        run(ex, FakeRobot(demo.position[0], hole_offset=(0.003, 0.0)), max_time=45.0)
        logs.append(ex.log.array())
    assert logs[0].shape == logs[1].shape
    np.testing.assert_allclose(logs[0], logs[1], atol=1e-9)


@pytest.mark.skipif(not kernels.AVAILABLE, reason="needs numba")
def test_a_changed_dependency_drops_the_cached_function(tmp_path, monkeypatch):
    """numba keys a cache on the function's own file; ``jit(depends=)`` adds the files whose
    kernels are compiled into it (the fused tick embeds tadmp.core.kernels)."""
    import importlib

    from numba.core import config

    monkeypatch.setattr(config, "CACHE_DIR", "")  # beside the module, as without NUMBA_CACHE_DIR
    dep = tmp_path / "dep.py"
    dep.write_text("# v1\n")
    (tmp_path / "cached_mod.py").write_text("def add_one(x):\n    return x + 1\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    mod = importlib.import_module("cached_mod")
    cache = tmp_path / "__pycache__"

    def entries() -> list[str]:
        return sorted(p.name for p in cache.glob("cached_mod.add_one-*.nb[ic]"))

    assert kernels.jit(mod.add_one, depends=[str(dep)])(1) == 2
    written = entries()
    assert any(name.endswith(".nbc") for name in written)
    kernels.jit(mod.add_one, depends=[str(dep)])  # nothing changed: the cache stays
    assert entries() == written
    dep.write_text("# v2\n")
    again = kernels.jit(mod.add_one, depends=[str(dep)])
    assert entries() == []  # the dependency changed: the stale entries are gone
    assert again(2) == 3
    assert entries()  # compiled and cached again
