"""The trial runner: each finished trial is stored at once, so that a rerun resumes."""

import pytest

pytest.importorskip("mujoco")

from tadmp.errors import ConfigError
from tadmp.eval.trials import load_result, run_all, trial


def test_with_one_job_a_finished_trial_is_kept_when_a_later_one_fails(teleop_model, tmp_path):
    teleop_model.save(tmp_path / "m.npz")
    good = trial("classification", "nominal", seed=3)
    bad = trial("classification", "broken", fault="no-such-fault")
    with pytest.raises(ConfigError):
        run_all(tmp_path / "m.npz", [good, bad], tmp_path / "out", jobs=1)
    kept = load_result(tmp_path / "out", good)
    assert kept is not None and kept["summary"]["success"]
    assert load_result(tmp_path / "out", bad) is None
    # the rerun finds it and does not run it again
    again = run_all(tmp_path / "m.npz", [good], tmp_path / "out", jobs=1)
    assert again[good.key] == kept


def _quick(name):
    """A trial that ends at once: its goal lies outside the workspace (``workspace`` abort)."""
    return trial("goal", name, fault="workspace")


@pytest.fixture
def two_batches(teleop_model, tmp_path):
    from tadmp.eval.trials import Batch

    teleop_model.save(tmp_path / "m.npz")
    a = Batch(tmp_path / "m.npz", [_quick("a0"), _quick("a1")], tmp_path / "a")
    b = Batch(tmp_path / "m.npz", [_quick("b0")], tmp_path / "b")
    return a, b


@pytest.mark.parametrize("jobs", [1, 2])
def test_the_runner_hands_back_each_batch_in_any_order_and_stores_every_trial(two_batches, jobs):
    from tadmp.eval.trials import TrialRunner

    a, b = two_batches
    told = []
    with TrialRunner(jobs=jobs, total=3, progress=lambda d, n: told.append((d, n))) as runner:
        assert runner.submit(a) == 0 and runner.submit(b) == 1
        second, first = runner.results(1), runner.results(0)
    assert set(first) == {"goal__a0", "goal__a1"} and set(second) == {"goal__b0"}
    assert all(r["summary"]["abort_reason"] == "workspace" for r in [*first.values(), *second.values()])
    for batch in (a, b):
        for s in batch.specs:
            assert load_result(batch.out_dir, s) is not None
    assert told[-1] == (3, 3) and [d for d, _ in told] == sorted(d for d, _ in told)


def test_the_runner_starts_no_pool_when_every_trial_is_stored(two_batches):
    """``jobs=0`` is refused by the pool, so only a runner that starts one raises."""
    from tadmp.eval.trials import TrialRunner, run_batches

    a, b = two_batches
    run_batches([a], jobs=1)
    with TrialRunner(jobs=0) as runner:
        runner.submit(a)  # all stored: no pool
        assert set(runner.results(0)) == {"goal__a0", "goal__a1"}
        with pytest.raises(ConfigError):
            runner.submit(b)
