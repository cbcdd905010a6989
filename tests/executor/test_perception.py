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
        def update(self, w, k, alone):
            seen.append((np.array(w, dtype=np.float64), k, alone))
            return 7.0, 5.0, True

    per.detector = Recorder()
    i = int(np.argmax(demo.labels == 1))
    obs = Observation(float(demo.t[i]), demo.position[i], demo.velocity[i], demo.force[i],
                      torque=np.array([0.4, -0.5, 0.6]))  # fmt: skip
    got = per.perceive(obs, 1e-3, m.goal, np.zeros(3))
    (w, k, alone), = seen
    np.testing.assert_array_equal(w, np.concatenate((demo.force[i], [0.4, -0.5, 0.6])))
    assert k == got.stage and (got.distance, got.threshold, got.failure) == (7.0, 5.0, True)
    assert not alone
    assert got.force_norm == pytest.approx(float(np.linalg.norm(demo.force[i])))  # force alone
    deep = per.perceive(obs._replace(t=obs.t + 1e-3), 1e-3, m.goal, np.zeros(3), deep=True)
    assert seen[-1][1:] == (2, True) and deep.stage == got.stage  # the insertion alone is judged


def test_a_perception_holds_its_own_copies_and_by_default_senses_the_stage_of_each_sample(model):
    per = Perception(model)
    assert per.classifier is not model.classifier and per.detector is not model.detector
    assert per.stage_names == model.stage_names
    assert per.features == tuple(model.features) and len(per.features) == 3
    assert per.extra == () and per.needs == () and not per.wrench and per.compilable
    # the default sequencer senses each sample's most probable stage, back and forth
    per.reset()
    assert [per.sequencer.update(k) for k in (0, 2, 1, 2)] == [0, 2, 1, 2]
    # the filter's belief is this perception's: another's run leaves it as it was
    other = Perception(model)
    other.reset()
    before = per.packed_state()
    other.perceive(Observation(0.0, model.goal, np.zeros(3), np.array([0.0, 0.0, 40.0])), 1e-3,
                   model.goal, np.zeros(3))  # fmt: skip
    after = per.packed_state()
    np.testing.assert_array_equal(after.pop("belief"), before.pop("belief"))
    assert after == before


def test_an_orientation_feature_needs_an_orientation_part(demo):
    import dataclasses

    from synthetic import with_orientation
    from tadmp import ConfigError, TaskModel

    m = TaskModel.learn(with_orientation(demo), features="paper+orientation",
                        measured_positions=True)  # fmt: skip
    per = Perception(m)
    np.testing.assert_array_equal(per.needs, ("orientation",))
    with pytest.raises(ConfigError, match="use the orientation but it has no orientation part"):
        Perception(dataclasses.replace(m, orientation_dmp=None))


@pytest.mark.parametrize(("features", "detector", "message"), [
    ("paper+torque", "force",
     "the model's stage features ['position', 'force', 'velocity', 'torque'] need the torque in "
     "every observation (Observation.torque); the first one has none"),
    ("paper+angular_velocity", "force",
     "the model's stage features ['position', 'force', 'velocity', 'angular_velocity'] need the "
     "angular velocity in every observation (Observation.angular_velocity); the first one has "
     "none"),
    ("paper", "force+torque",
     "the model's failure detector judges force and torque: it needs the torque in every "
     "observation (Observation.torque); the first one has none"),
])  # fmt: skip
def test_the_first_observation_s_missing_field_is_named_with_who_needs_it(demo, features,
                                                                          detector, message):  # fmt: skip
    from synthetic import with_orientation
    from tadmp import TaskModel

    d6 = with_orientation(demo)
    d6 = d6.replace(torque=0.05 * np.random.default_rng(2).normal(size=(d6.n_samples, 3)))
    m = TaskModel.learn(d6, features=features, detector_features=detector,
                        measured_positions=True)  # fmt: skip
    per = Perception(m)
    full = Observation(0.0, demo.position[0], demo.velocity[0], demo.force[0],
                       torque=np.zeros(3), angular_velocity=np.zeros(3))  # fmt: skip
    per.check_first(full)  # everything there: nothing said
    needed = per.needs[0]
    with pytest.raises(DataError) as err:
        per.check_first(full._replace(**{needed: None}))
    assert str(err.value) == message
    # a field it does not need may be missing
    unneeded = "angular_velocity" if needed == "torque" else "torque"
    per.check_first(full._replace(**{unneeded: None}))


def test_the_forward_filter_s_belief_round_trips_through_the_packed_names(demo):
    from tadmp import TaskModel

    m = TaskModel.learn(demo, temporal_filter=True, measured_positions=True)
    per = Perception(m)
    per.reset()
    fresh = per.packed_state()["belief"].copy()
    for i in range(0, 6000, 10):
        per.perceive(Observation(float(demo.t[i]), demo.position[i], demo.velocity[i],
                                 demo.force[i]), 1e-2, m.goal, np.zeros(3))  # fmt: skip
    state = per.packed_state()
    assert np.abs(state["belief"] - fresh).max() > 0.1  # the belief moved on
    other = Perception(m)
    other.reset()
    other.unpack_state(state)
    np.testing.assert_array_equal(other.packed_state()["belief"], state["belief"])
    # the next posterior follows from the belief unpacked, as from the one it came from
    i = 6000
    obs = Observation(float(demo.t[i]), demo.position[i], demo.velocity[i], demo.force[i])
    a = per.perceive(obs, 1e-2, m.goal, np.zeros(3)).posterior
    b = other.perceive(obs, 1e-2, m.goal, np.zeros(3)).posterior
    np.testing.assert_array_equal(a, b)


def test_every_needed_field_is_checked_not_only_the_first(demo):
    from synthetic import with_orientation
    from tadmp import TaskModel

    d6 = with_orientation(demo)
    d6 = d6.replace(torque=0.05 * np.random.default_rng(3).normal(size=(d6.n_samples, 3)))
    m = TaskModel.learn(d6, features="paper+torque+angular_velocity", measured_positions=True)
    per = Perception(m)
    assert per.needs == ("torque", "angular_velocity")
    obs = Observation(0.0, demo.position[0], demo.velocity[0], demo.force[0], torque=np.zeros(3))
    with pytest.raises(DataError, match="need the angular velocity in every observation"):
        per.check_first(obs)
