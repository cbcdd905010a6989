"""Real robot data (HIRO snap assembly), read from ../shared/data/hiro; skipped when absent."""

import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT.parent / "shared" / "data" / "hiro"
pytestmark = pytest.mark.skipif(not DATA.is_dir(), reason="../shared/data/hiro is not here")
sys.path.insert(0, str(ROOT / "examples"))

from tadmp import DataError, TaskModel  # noqa: E402


@pytest.fixture(scope="module")
def hiro():
    import hiro_real_data

    return hiro_real_data


def test_trials_load_with_four_stages_and_the_mating_goal(hiro):
    demo = hiro.load_hiro_trial(DATA / "success" / "20121127-HIROSA-S-02")
    assert demo.stage_names == hiro.STAGES
    assert abs(demo.sample_period - 0.005) < 1e-6
    counts = demo.samples_per_stage()
    assert all(n > 100 for n in counts.values())
    # the goal is where mating starts, not the last sample (the arm moves away afterwards)
    assert np.linalg.norm(demo.position[-1] - demo.goal) > 0.05
    # the logged pose jumps 55 mm at the rotation start: velocity must not spike there
    assert np.max(np.linalg.norm(demo.velocity, axis=1)) < 0.5


def test_one_sample_stage_loads_but_cannot_be_learnt(hiro):
    demo = hiro.load_hiro_trial(DATA / "success" / "20121127-HIROSA-S-30")
    assert demo.samples_per_stage()["rotation"] == 1
    with pytest.raises(DataError, match="rotation"):
        TaskModel.learn(demo)


def test_orientation_unwraps(hiro):
    raw = np.loadtxt(DATA / "success" / "20121127-HIROSA-S-02" / "R_CartPos.dat")[:, 4:7]
    rpy = hiro.load_hiro_orientation(DATA / "success" / "20121127-HIROSA-S-02")
    assert np.max(np.abs(np.diff(rpy, axis=0))) < 1.0
    assert np.max(np.abs(np.diff(raw, axis=0))) >= np.max(np.abs(np.diff(rpy, axis=0)))


def test_one_demonstration_classifies_and_detects(hiro):
    res = hiro.evaluate(DATA)
    paper = res["detectors"]["paper: 0.3 N floor, 1 sample, predicted stage only"]
    distance_only = res["detectors"]["distance only: + persistence 10 samples (50 ms here)"]
    high = res["detectors"]["+ 12 sigma, persistence 10"]
    # stage classification: the other 2012 success with the same stage structure
    assert paper["trials"]["success/20121127-HIROSA-S-10"]["accuracy"] > 0.9
    # the paper's detector read naively alarms on every real success, as expected
    assert paper["false_alarms_on_successes"] == paper["successes"]
    # every detector still flags both failures during contact
    for d in (paper, distance_only, high):
        assert d["failures_flagged_in_contact"] == d["failures"]
    # a 12-sigma, 50 ms threshold quiets the success with the demonstrated stage structure
    assert not high["trials"]["success/20121127-HIROSA-S-10"]["flagged"]


def test_force_margin_quiets_real_successes_and_flags_failures_in_contact(hiro):
    res = hiro.evaluate(DATA)
    d = res["detectors"]["tadmp default: persistence 10 + force margin 1.25"]
    assert d["false_alarms_on_successes"] == 0
    assert d["failures_flagged_in_contact"] == d["failures"] == 2
    for key, r in d["trials"].items():
        if key.startswith("failure"):
            # flagged while pushing in contact (insertion starts at 3.37 s), not at the start
            assert r["first_flag_s"] > 3.4


def test_held_out_statistics_quiet_a_held_out_real_success_and_keep_the_failures(hiro):
    """Leave one out among the three successes that show every stage, the force margin off (the
    distance alone): the held-out statistics remove a false alarm the in-sample ones raise."""
    import warnings

    from tadmp.data.streams import tare_force
    from tadmp.model.classify import classify_recording

    trials = {k: tare_force(v, 0.5) for k, v in hiro.trials(DATA).items()}
    full = sorted(k for k in trials if k.startswith("success")
                  and np.all(np.bincount(trials[k].labels, minlength=4) >= 2))  # fmt: skip
    failures = sorted(k for k in trials if k.startswith("failure"))
    alarms = {"all": 0, "none": 0}
    for held in full:
        train = [trials[k] for k in full if k != held]
        for held_out in ("all", "none"):
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")  # HIRO is position-controlled: no stiffness
                model = TaskModel.learn(train, force_margin=None, measured_positions=True,
                                        held_out_statistics=held_out)  # fmt: skip

            def flagged(key, model=model):
                rec = trials[key]
                return classify_recording(model, rec, goal=rec.goal).summary()["failure_detected"]

            alarms[held_out] += flagged(held)
            assert all(flagged(f) for f in failures)
    assert alarms["all"] < alarms["none"]
