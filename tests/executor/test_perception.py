"""Perception: the features, the posterior and the verdict of one observation, and its state."""

import numpy as np
import pytest

from tadmp import DataError, Observation
from tadmp.core.features import stage_features
from tadmp.executor.perception import Perception


def test_a_percept_is_the_classifier_and_the_detector_on_the_goal_relative_features(model, demo):
    per = Perception(model)
    per.reset()
    clf, det = model.classifier, model.detector
    clf.reset()
    det.reset()
    i = int(np.argmax(demo.labels == 1))  # at a stage change the posterior is not saturated
    obs = Observation(float(demo.t[i]), demo.position[i], demo.velocity[i], demo.force[i])
    rate = np.array([0.01, 0.0, -0.005])
    got = per.perceive(obs, 1e-3, model.goal, rate)
    u = stage_features(demo.position[i : i + 1], demo.force[i : i + 1], demo.velocity[i : i + 1] - rate,
                       model.goal)[0]  # fmt: skip
    post = clf.update(u, 1e-3)
    d, thr, failure = det.update(demo.force[i], int(np.argmax(post)))
    np.testing.assert_allclose(got.posterior, post, atol=1e-12)
    assert (got.stage, got.distance, got.threshold, got.failure) == (int(np.argmax(post)), d, thr,
                                                                     failure)  # fmt: skip
    assert got.force_norm == pytest.approx(float(np.linalg.norm(demo.force[i])))
    # what the classifier is given: position relative to the goal, force, and the velocity
    # relative to the moving frame (recorded by a classifier that only records)
    seen = []

    class Recorder:
        def update(self, u, dt):
            seen.append((u.copy(), dt))
            return np.array([0.2, 0.5, 0.3])

    per.classifier = Recorder()
    assert per.perceive(obs, 2e-3, model.goal, rate).stage == 1
    np.testing.assert_array_equal(seen[0][0], u)
    assert seen[0][1] == 2e-3


def test_the_state_round_trips_through_the_packed_names(model, demo):
    per = Perception(model)
    per.reset()
    for i in range(0, 400, 4):
        per.perceive(Observation(float(demo.t[i]), demo.position[i], demo.velocity[i],
                                 demo.force[i] + [0.0, 0.0, 30.0]), 1e-3, model.goal, np.zeros(3))  # fmt: skip
    state = per.packed_state()
    assert state["count"] > 0 and set(state) == {"belief", "count", "count_long"}
    other = Perception(model)
    other.unpack_state(state)
    assert other.packed_state()["count"] == state["count"]


def test_the_first_observation_must_carry_what_the_features_need(model, demo):
    from synthetic import with_orientation
    from tadmp import TaskModel

    d6 = with_orientation(demo)
    d6 = d6.replace(torque=np.zeros((d6.n_samples, 3)))
    m = TaskModel.learn(d6, features="paper+torque", measured_positions=True)
    per = Perception(m)
    assert per.needs == ("torque",) and not per.compilable
    bare = Observation(0.0, demo.position[0], demo.velocity[0], demo.force[0])
    with pytest.raises(DataError, match="need the torque in every observation"):
        per.check_first(bare)
    assert not per.has_what_it_needs(bare._replace(torque=np.array([np.nan, 0.0, 0.0])))
    assert per.has_what_it_needs(bare._replace(torque=np.zeros(3)))
