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
    from tadmp.core.sequence import StageSequencer

    per = Perception(model, sequencer=StageSequencer(3, 500))
    per.reset()
    for i in range(0, 400, 4):
        per.perceive(Observation(float(demo.t[i]), demo.position[i], demo.velocity[i],
                                 demo.force[i] + [0.0, 0.0, 30.0]), 1e-3, model.goal, np.zeros(3))  # fmt: skip
    state = per.packed_state()
    assert state["count"] > 0 and set(state) == {"belief", "count", "count_long", "seq_stage",
                                                 "seq_candidate", "seq_count"}  # fmt: skip
    other = Perception(model, sequencer=StageSequencer(3, 500))
    other.unpack_state(state)
    back = other.packed_state()
    np.testing.assert_array_equal(back.pop("belief"), state.pop("belief"))
    assert back == state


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


def test_the_extra_blocks_follow_the_paper_features_in_their_canonical_order(model, demo):
    from synthetic import with_orientation
    from tadmp import TaskModel
    from tadmp.core.features import orientation_error

    d6 = with_orientation(demo)
    rng = np.random.default_rng(4)
    d6 = d6.replace(torque=rng.normal(size=(d6.n_samples, 3)))
    m = TaskModel.learn(d6, features="paper+angular_velocity+torque+orientation",
                        measured_positions=True)  # fmt: skip
    per = Perception(m)
    assert per.extra == ("torque", "orientation", "angular_velocity")  # the canonical order
    seen = []

    class Recorder:
        def update(self, u, dt):
            seen.append(u.copy())
            return np.array([0.2, 0.5, 0.3])

    per.classifier = Recorder()
    q = np.array([0.1, -0.2, 0.05, 0.97])
    q /= np.linalg.norm(q)
    obs = Observation(0.0, demo.position[0], demo.velocity[0], demo.force[0],
                      orientation=q, torque=np.array([0.4, -0.5, 0.6]),
                      angular_velocity=np.array([0.01, 0.02, -0.03]))  # fmt: skip
    per.perceive(obs, 1e-3, m.goal, np.zeros(3))
    u = seen[0]
    assert u.shape == (18,)
    np.testing.assert_array_equal(u[9:12], obs.torque)
    q_goal = m.orientation_dmp.goal_orientation_
    np.testing.assert_allclose(u[12:15], orientation_error(q, q_goal), atol=1e-12)
    assert np.linalg.norm(u[12:15]) > 1e-3  # the error from the goal's, not the orientation
    # an execution's own goal orientation is the reference when it is given
    per2 = Perception(m, goal_orientation=q)
    per2.classifier = Recorder()
    seen.clear()
    per2.perceive(obs, 1e-3, m.goal, np.zeros(3))
    np.testing.assert_allclose(seen[0][12:15], 0.0, atol=1e-12)
    np.testing.assert_array_equal(u[15:18], obs.angular_velocity)


def test_a_detector_on_force_and_torque_is_given_both_and_its_verdict_is_the_percept_s(demo):
    from synthetic import with_orientation
    from tadmp import TaskModel

    d6 = with_orientation(demo)
    rng = np.random.default_rng(5)
    d6 = d6.replace(torque=0.05 * rng.normal(size=(d6.n_samples, 3)))
    m = TaskModel.learn(d6, detector_features="force+torque", measured_positions=True)
    per = Perception(m)
    per.reset()
    seen = []

    class Recorder:
        def update(self, w, k):
            seen.append((np.array(w, dtype=np.float64), k))
            return 7.0, 5.0, True

    per.detector = Recorder()
    i = int(np.argmax(demo.labels == 1))
    obs = Observation(float(demo.t[i]), demo.position[i], demo.velocity[i], demo.force[i],
                      torque=np.array([0.4, -0.5, 0.6]))  # fmt: skip
    got = per.perceive(obs, 1e-3, m.goal, np.zeros(3))
    (w, k), = seen
    np.testing.assert_array_equal(w, np.concatenate((demo.force[i], [0.4, -0.5, 0.6])))
    assert k == got.stage and (got.distance, got.threshold, got.failure) == (7.0, 5.0, True)
    assert got.force_norm == pytest.approx(float(np.linalg.norm(demo.force[i])))  # force alone
