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
