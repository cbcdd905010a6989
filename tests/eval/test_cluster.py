"""Trials as Ray tasks: a local instance of 2 CPUs on loopback, results equal to local processes."""

import importlib.util
import json
import sys
import time

import numpy as np
import pytest

pytest.importorskip("mujoco")
# not imported here: the local instance's loopback settings must come before Ray's first import
if importlib.util.find_spec("ray") is None:
    pytest.skip("Ray is not installed (extra 'cluster')", allow_module_level=True)

from tadmp.cli import main
from tadmp.errors import ConfigError, ModelFileError
from tadmp.eval.cluster import LOCAL, RayPool, check_address, trial_pool
from tadmp.eval.trials import compute_trial, load_arrays, run_all, trial


@pytest.fixture(scope="module")
def ray_pool():
    """One local Ray instance for the module (a pool opened inside it joins it, leaves it open)."""
    pool = RayPool(LOCAL, num_cpus=2)
    yield pool
    pool.shutdown()


def _specs():
    # a nominal run that keeps its arrays, and a 3 mm misalignment that the spiral recovers
    return [
        trial("classification", "trial00", offset_mm=0.2, direction_deg=40.0, noise_n=0.1,
                  seed=0, keep_arrays=True),
        trial("recovery", "paper_3mm_0deg", offset_mm=3.0, seed=11),
    ]  # fmt: skip


def test_a_local_instance_has_the_cpus_asked_for_and_talks_over_loopback_only(ray_pool):
    import ray

    assert ray_pool.cpus == 2
    nodes = ray.nodes()
    assert len(nodes) == 1 and nodes[0]["NodeManagerAddress"] == "127.0.0.1"
    assert ray_pool.submit(json.dumps, [1, 2]).result(timeout=60) == "[1, 2]"


def test_ray_trials_equal_the_local_processes_trials(ray_pool, teleop_model, tmp_path):
    teleop_model.save(tmp_path / "m.npz")
    specs = _specs()
    t0 = time.perf_counter()
    local = run_all(tmp_path / "m.npz", specs, tmp_path / "local", jobs=2)
    t1 = time.perf_counter()
    on_ray = run_all(tmp_path / "m.npz", specs, tmp_path / "ray", ray=LOCAL)
    t2 = time.perf_counter()
    print(f"2 trials: local processes {t1 - t0:.1f} s, Ray tasks {t2 - t1:.1f} s")
    assert on_ray == local  # the trials are deterministic: equal records, wherever they ran
    assert on_ray[specs[1].key]["summary"]["recovery"]["succeeded"]
    for folder in ("local", "ray"):  # the driver stored them, records and arrays
        rec = json.loads((tmp_path / folder / f"{specs[0].key}.json").read_text())
        assert rec == local[specs[0].key]
    a, b = (load_arrays(tmp_path / f, specs[0]) for f in ("local", "ray"))
    assert a.keys() == b.keys() and all(np.array_equal(a[k], b[k]) for k in a)
    assert not (tmp_path / "ray" / f"{specs[1].key}.npz").exists()  # only what the spec keeps
    # a resumed run reads them back: the same records, nothing run again
    assert run_all(tmp_path / "m.npz", specs, tmp_path / "ray", ray=LOCAL) == on_ray


def test_a_trial_that_fails_on_ray_raises_its_own_error_in_the_driver(ray_pool):
    with pytest.raises(ModelFileError, match="not a tadmp model file"):
        ray_pool.submit(compute_trial, b"not a model", _specs()[1]).result(timeout=60)


def test_tune_on_ray_equals_tune_in_local_processes(ray_pool, teleop_model, tmp_path):
    from tadmp.eval.tune import tune, tune_cases

    teleop_model.save(tmp_path / "m.npz")
    # nominal runs only (the shortest): what is compared is where the runs went, not the study
    cases = [s for s in tune_cases(quick=True) if s.experiment == "nominal"][:1]
    kw = {"trials": 2, "cases": cases, "held_out": cases, "seed": 3}
    local = tune(tmp_path / "m.npz", tmp_path / "a.npz", jobs=2, **kw)
    on_ray = tune(tmp_path / "m.npz", tmp_path / "b.npz", ray=LOCAL, **kw)
    for key in ("before", "after", "validation", "history", "best_trial"):
        assert on_ray[key] == local[key]
    assert (tmp_path / "a.npz").read_bytes() == (tmp_path / "b.npz").read_bytes()


@pytest.mark.parametrize("address", ["auto", "local", "ray://head:10001", "10.0.0.5:6379"])
def test_ray_addresses_are_accepted(address):
    assert check_address(address) == address


@pytest.mark.parametrize("address", ["", "m.npz", "ray://head", "http://x:1"])
def test_anything_else_is_refused_with_what_to_write(address):
    with pytest.raises(ConfigError, match="not a Ray address"):
        check_address(address)


def test_the_cli_says_when_ray_took_the_model_file(tmp_path, capsys):
    with pytest.raises(SystemExit):
        main(["tune", "--ray", "m.npz", "--out", str(tmp_path / "t.npz")])
    assert "'m.npz' is not a Ray address" in capsys.readouterr().err
    assert not (tmp_path / "t.npz").exists()


def test_without_ray_installed_it_says_which_extra_to_install(monkeypatch):
    monkeypatch.setitem(sys.modules, "ray", None)  # import ray raises ImportError
    with pytest.raises(ConfigError, match=r"tadmp\[cluster\]"), trial_pool(ray=LOCAL):
        pass


def test_bad_jobs_are_refused():
    with pytest.raises(ConfigError, match="jobs"), trial_pool(jobs=0):
        pass
