import numpy as np
import pytest
from scipy.spatial.distance import mahalanobis

from tadmp import FailureDetector
from tadmp.errors import ConfigError, DataError


@pytest.fixture(scope="module")
def det(demo):
    return FailureDetector().fit(demo.force, demo.labels)


def test_distance_is_squared_mahalanobis(det):
    f = np.array([[0.5, -1.0, 7.0], [0.0, 0.0, 0.0]])
    for k in range(3):
        ref = [mahalanobis(x, det.means_[k], det.precisions_[k]) ** 2 for x in f]
        np.testing.assert_allclose(det.distance(f, k), ref, rtol=1e-12)


def test_threshold_is_mu_plus_six_sigma(det, demo):
    for k in range(3):
        d = det.distance(demo.force[demo.labels == k], k)
        expected = d.mean() + 6 * max(d.std(), det.min_sigma_d)
        assert det.threshold(k) == pytest.approx(expected)


def _online_and_batch(det, f, k):
    """The online rule over ``f`` (n, d) under stages ``k`` against the batch one: both give the
    same distances, thresholds and flags; the flags."""
    d_b, thr_b = det.evaluate(f, k)
    fail_b = det.is_failure(f, k)
    det.reset()
    out = [det.update(x, int(s)) for x, s in zip(f, k, strict=True)]
    np.testing.assert_allclose([o[0] for o in out], d_b, rtol=1e-12)
    np.testing.assert_allclose([o[1] for o in out], thr_b)
    assert [o[2] for o in out] == fail_b.tolist()
    return fail_b


def test_online_equals_batch(det, demo):
    rng = np.random.default_rng(0)
    f = demo.force[16000:18000] + rng.normal(0, 2, (2000, 3))
    fail = _online_and_batch(det, f, demo.labels[16000:18000])
    assert fail.any() and not fail.all()


def test_jam_force_is_flagged_and_demo_is_not(det, demo):
    # d is chi-square-like: its tail passes mu + 6 sigma on a few demo samples, not more
    assert det.is_failure(demo.force, demo.labels).mean() < 1e-3
    jam = np.array([[0.5, 0.2, 25.0]])
    assert det.is_failure(jam, 1).all()


def test_persistence_needs_consecutive_samples(demo):
    det = FailureDetector(persistence=3).fit(demo.force, demo.labels)
    big = np.array([0, 0, 30.0])
    small = np.zeros(3)
    f = np.array([big, big, small, big, big, big, small])
    assert det.is_failure(f, 0).tolist() == [False, False, False, False, False, True, False]


def test_paper_rule_flags_first_contact_under_the_previous_stage(demo):
    paper = FailureDetector(transition_tolerant=False).fit(demo.force, demo.labels)
    tolerant = FailureDetector().fit(demo.force, demo.labels)
    contact = np.array([[0.3, 0.0, 4.0]])  # normal for alignment, while approach is predicted
    assert paper.is_failure(contact, 0).all()
    assert not tolerant.is_failure(contact, 0).any()


def test_pooled_statistics_share_one_threshold(demo):
    det = FailureDetector(statistics="pooled").fit(demo.force, demo.labels)
    assert np.ptp(det.thresholds_) == 0.0


def test_invalid_parameters():
    with pytest.raises(ConfigError, match="statistics"):
        FailureDetector(statistics="median").fit(np.zeros((4, 3)), np.array([0, 0, 1, 1]))
    with pytest.raises(ConfigError, match="persistence"):
        FailureDetector(persistence=0).fit(np.zeros((4, 3)), np.array([0, 0, 1, 1]))


def test_force_margin_requires_force_beyond_the_demonstrated_peak(demo, tmp_path):
    from tadmp import TaskModel

    base = TaskModel.learn(demo, force_margin=None)
    assert TaskModel.learn(demo).detector.force_margin == 1.25  # tadmp's default
    model = TaskModel.learn(demo, force_margin=1.2)
    det = model.detector
    peak = float(np.linalg.norm(demo.force, axis=1).max())
    assert det.max_force_n_ == pytest.approx(peak)
    assert det.min_failure_force_n_ == pytest.approx(1.2 * peak)
    # an odd but weak force: the distance alone flags it, the margin does not
    weird = np.tile([[3.0, -3.0, 0.5]], (50, 1))
    stage = np.zeros(50, dtype=np.int64)
    assert base.detector.is_failure(weird, stage).any()
    assert not det.is_failure(weird, stage).any()
    # a push harder than anything demonstrated is still a failure, online as in batch
    hard = np.tile([[0.0, 0.0, 1.5 * peak]], (50, 1))
    batch = det.is_failure(hard, stage)
    det.reset()
    online = np.array([det.update(f, 0)[2] for f in hard])
    assert batch.any() and np.array_equal(batch, online)
    # saved and loaded with the model
    model.save(tmp_path / "m.npz")
    back = TaskModel.load(tmp_path / "m.npz").detector
    assert back.force_margin == 1.2 and back.min_failure_force_n_ == pytest.approx(1.2 * peak)
    with pytest.raises(ValueError, match="needs the force"):
        det.failures(np.ones(3), np.zeros(3))


def test_pooled_statistics_are_the_mean_and_std_over_all_samples(demo):
    det = FailureDetector(statistics="pooled", min_sigma_d=0.0).fit(demo.force, demo.labels)
    d = det.distance(demo.force, demo.labels)
    np.testing.assert_allclose(det.mu_d_, d.mean(), rtol=1e-12)
    np.testing.assert_allclose(det.sigma_d_, d.std(), rtol=1e-12)
    per = FailureDetector(min_sigma_d=0.0).fit(demo.force, demo.labels)
    for k in range(3):
        assert per.mu_d_[k] == pytest.approx(d[demo.labels == k].mean(), rel=1e-12)


def test_noise_floor_is_added_to_every_force_covariance(demo):
    quiet = np.zeros_like(demo.force)  # no force variance at all in any stage
    quiet[:, 2] = np.where(demo.labels == 1, 4.0, 0.0) + 1e-6 * np.arange(demo.n_samples) % 1e-5
    det = FailureDetector(noise_floor_n=1.0).fit(quiet, demo.labels)
    for k in range(3):
        assert np.all(np.diag(det.covariances_[k]) >= 1.0)
    # a 1 N touch in free space is inside a 1 N floor's 6-sigma envelope, not without the floor
    touch = np.array([[0.0, 0.0, 1.0]])
    assert not det.is_failure(touch, 0).any()
    assert FailureDetector(noise_floor_n=0.0, min_sigma_d=0.0).fit(quiet + 1e-9 * np.random.default_rng(0).normal(size=quiet.shape), demo.labels).is_failure(touch, 0).all()


def test_shrinkage_pulls_the_covariance_towards_its_mean_variance(demo):
    raw = FailureDetector(noise_floor_n=0.0).fit(demo.force, demo.labels)
    half = FailureDetector(noise_floor_n=0.0, shrinkage=0.5).fit(demo.force, demo.labels)
    for k in range(3):
        c = raw.covariances_[k]
        expected = 0.5 * c + 0.5 * np.trace(c) / 3 * np.eye(3)
        np.testing.assert_allclose(half.covariances_[k], expected, rtol=1e-12)


def test_tolerant_rule_keeps_the_predicted_stage_on_a_tie(demo):
    """Batch (numpy and compiled) and online paths report the same stage's distance when the
    predicted stage and a neighbour fit exactly as well (d / threshold equal)."""
    det = FailureDetector().fit(demo.force, demo.labels)
    det.means_[0] = det.means_[1]
    det.precisions_[0] = 2.0 * det.precisions_[1]  # d_0 = 2 d_1 exactly
    det.mu_d_[0], det.sigma_d_[0] = 2.0 * det.mu_d_[1], 2.0 * det.sigma_d_[1]  # thr_0 = 2 thr_1
    det._finish()
    f = np.array([[0.3, -0.2, 3.0]])
    d1 = float(det.distance(f, 1)[0])
    results = []
    for fast in (False, True):
        det.fast_batch = fast
        d, thr = det.evaluate(f, 1)
        results.append((float(d[0]), float(thr[0])))
    results.append(det.update(f[0], 1)[:2])
    assert results == [(d1, float(det.thresholds_[1]))] * 3


def test_a_margin_without_the_demonstrated_peak_force_is_refused(demo):
    from tadmp.errors import DataError

    det = FailureDetector(force_margin=1.25).fit(demo.force, demo.labels)
    arrays = det.fitted_arrays()
    del arrays["max_force"]
    with pytest.raises(DataError, match="force margin .* no 'max_force'"):
        FailureDetector.from_arrays(det.get_params(), arrays)
    plain = FailureDetector().fit(demo.force, demo.labels)  # no margin: the peak is not needed
    arrays = plain.fitted_arrays()
    del arrays["max_force"]
    assert FailureDetector.from_arrays(plain.get_params(), arrays).min_failure_force_n_ == 0.0


def test_online_rule_needs_the_force_margin_too(demo):
    det = FailureDetector(force_margin=1.25, persistence=1).fit(demo.force, demo.labels)
    limit = det.min_failure_force_n_
    under = np.array([limit - 0.01, 0.0, 0.0])  # far from every stage's force, but not harder
    over = np.array([limit + 0.01, 0.0, 0.0])
    d, thr, failure = det.update(under, 0)
    assert d > thr and not failure
    assert det.update(over, 0)[2]


def test_threshold_scales_the_std_when_it_is_over_its_floor(demo):
    """Eq. (10), mu_d + n_sigma sigma_d, where sigma_d is the distances' own std (not the floor)."""
    det = FailureDetector(n_sigma=4.0, min_sigma_d=1e-3, noise_floor_n=0.0).fit(demo.force, demo.labels)
    for k in range(3):
        d = det.distance(demo.force[demo.labels == k], k)
        assert d.std() > 1.5  # the floor does not hide the formula here
        assert det.threshold(k) == pytest.approx(d.mean() + 4.0 * d.std())


def test_tolerant_rule_takes_the_better_of_both_neighbours(demo):
    """A force like the previous (or the next) stage's, under stage k: the tolerant rule judges it
    under that neighbour, in the numpy and compiled batch paths and online; the strict rule does not."""
    det = FailureDetector().fit(demo.force, demo.labels)
    for neighbour in (0, 2):
        f = det.means_[neighbour][None, :]
        expected = (float(det.distance(f, neighbour)[0]), float(det.thresholds_[neighbour]))
        for fast in (False, True):
            det.fast_batch = fast
            d, thr = det.evaluate(f, 1)
            assert (float(d[0]), float(thr[0])) == pytest.approx(expected)
        det.reset()
        assert det.update(f[0], 1)[:2] == pytest.approx(expected)
    strict = FailureDetector(transition_tolerant=False).fit(demo.force, demo.labels)
    for fast in (False, True):
        strict.fast_batch = fast
        d, thr = strict.evaluate(det.means_[0][None, :], 1)
        assert float(thr[0]) == float(strict.thresholds_[1])
        assert float(d[0]) == pytest.approx(float(strict.distance(det.means_[0][None, :], 1)[0]))


def test_alone_the_stage_is_judged_without_its_neighbours(demo):
    """``update(..., alone=True)`` (a tool deep in the hole): the neighbour that fits better is
    not taken; the force, the wrench detector's too, is judged under the stage given."""
    det = FailureDetector().fit(demo.force, demo.labels)
    f = det.means_[1]  # the alignment's force, judged under the insertion
    assert det.update(f, 2)[1] == det.thresholds_[1]  # the neighbour fits it better
    det.reset()
    d, thr, _ = det.update(f, 2, alone=True)
    assert thr == det.thresholds_[2] and d == pytest.approx(float(det.distance(f[None], 2)[0]))
    wd = FailureDetector().fit(_wrench(demo), demo.labels)
    w = wd.means_[1]
    assert wd.update(w, 2)[1] == wd.thresholds_[1]
    assert wd.update(w, 2, alone=True)[1] == wd.thresholds_[2]


def _wrench(demo, seed=0):
    rng = np.random.default_rng(seed)
    torque = np.column_stack([0.016 * demo.force[:, 1], -0.016 * demo.force[:, 0],
                              rng.normal(0.0, 0.002, demo.n_samples)])  # fmt: skip
    return np.hstack([demo.force, torque])


def test_a_detector_on_the_wrench_is_one_distance_on_force_and_torque(demo):
    W = _wrench(demo)
    det = FailureDetector(persistence=5).fit(W, demo.labels)
    assert det.wrench and det.means_.shape == (3, 6)
    for k in range(3):  # the covariance of each stage's wrench, with both noise floors
        wk = W[demo.labels == k]
        floor = np.diag([det.noise_floor_n**2] * 3 + [det.noise_floor_nm**2] * 3)
        np.testing.assert_allclose(det.covariances_[k], np.cov(wk, rowvar=False) + floor, rtol=1e-12)
        x = W[5 + 2000 * k]
        ref = mahalanobis(x, det.means_[k], det.precisions_[k]) ** 2
        assert det.distance(x[None], k)[0] == pytest.approx(ref, rel=1e-12)
    # the margin reads the force part: the demonstration's peak |F|, not |wrench|
    assert det.max_force_n_ == pytest.approx(np.linalg.norm(demo.force, axis=1).max())
    # online equals batch (the numpy path: the compiled batch kernel is 3-D)
    rng = np.random.default_rng(1)
    w = W[16000:18000] + np.hstack([rng.normal(0, 2, (2000, 3)), rng.normal(0, 0.3, (2000, 3))])
    k = demo.labels[16000:18000]
    assert _online_and_batch(det, w, k).any()
    # with a margin: a wrench under 1.25 x the peak |F| is no failure, whatever its torque
    margin = FailureDetector(force_margin=1.25, persistence=5).fit(W, demo.labels)
    assert not margin.is_failure(w, k).any()
    big = w.copy()
    big[:, :3] *= 3.0
    assert margin.is_failure(big, k).any()
    # a large torque with a force under the margin: abnormal, but the margin reads |F| alone
    twisted = W[16000:16100].copy()
    twisted[:, 3:] += 5.0
    assert margin.distance(twisted, 1).min() > margin.threshold(1)
    assert not _online_and_batch(margin, twisted, np.ones(100, dtype=np.int64)).any()
    again = FailureDetector.from_arrays(det.get_params(), det.fitted_arrays())
    np.testing.assert_allclose(again.distance(w, k), det.distance(w, k), rtol=1e-12)
    assert again.noise_floor_nm == det.noise_floor_nm


def test_a_twist_only_the_torque_shows_is_flagged_by_the_wrench_detector_alone(demo):
    W = _wrench(demo)
    force_det = FailureDetector().fit(demo.force, demo.labels)
    wrench_det = FailureDetector().fit(W, demo.labels)
    i = np.flatnonzero(demo.labels == 1)[500:600]  # pressing on the rim
    twisted = W[i].copy()
    twisted[:, 5] += 0.4  # 0.4 N m about z: the part resists a turn; the force is as demonstrated
    assert not force_det.is_failure(twisted[:, :3], 1).any()
    assert wrench_det.is_failure(twisted, 1).all()
    assert not wrench_det.is_failure(W[i], 1).any()
    with pytest.raises(Exception, match=r"\(n, 3\) \(or a wrench, \(n, 6\)\)"):
        FailureDetector().fit(W[:, :4], demo.labels)


def test_a_distance_sustained_under_the_margin_is_a_failure(demo, tmp_path):
    """``sustain``: the distance alone over its threshold on that many consecutive samples fails,
    whatever |F|; shorter runs of it, under the margin, do not; online as in batch."""
    from tadmp import TaskModel

    det = FailureDetector(persistence=10, force_margin=1.25, sustain=40).fit(demo.force, demo.labels)
    weird = np.array([3.0, -3.0, 0.5])  # odd but under the margin
    stage = np.zeros(100, dtype=np.int64)
    f = np.tile(weird, (100, 1))
    f[30] = 0.0  # a break: the sustained run restarts
    flags = _online_and_batch(det, f, stage)
    assert np.flatnonzero(flags)[0] == 30 + 40  # 40 samples after the break, not 40 from 0
    assert not det.with_params(sustain=0).is_failure(f, stage).any()
    assert not det.is_failure(f[:69], stage[:69]).any()
    # it is a parameter of the file only when set; learn sets it from seconds and the rate
    assert det.get_params()["sustain"] == 40 and det.with_params(sustain=0).get_params()["sustain"] == 0
    model = TaskModel.learn(demo, sustained_s=0.25)
    assert model.detector.sustain == round(0.25 / demo.sample_period)
    assert TaskModel.learn(demo).detector.sustain == round(2.0 / demo.sample_period)  # the default
    assert TaskModel.learn(demo, force_margin=None).detector.sustain == 0  # no margin: not needed
    model.save(tmp_path / "m.npz")
    assert TaskModel.load(tmp_path / "m.npz").detector.sustain == model.detector.sustain
    for bad in (-1, 2.5, True):
        with pytest.raises(ConfigError, match="sustain"):
            FailureDetector(sustain=bad).fit(demo.force, demo.labels)
    with pytest.raises(ConfigError, match="sustained_s"):
        TaskModel.learn(demo, sustained_s=-1.0)


def _demonstrations(seed=0, presses=(5.0, 7.0)):
    """Synthetic demonstrations of three stages, one per pressing force in z (two by default,
    5 and 7 N: what another demonstrator does): (force, labels, groups)."""
    rng = np.random.default_rng(seed)
    forces, labels, groups = [], [], []
    for g, press in enumerate(presses):
        for k, (mean, n) in enumerate(((0.0, 300), (press * 0.5, 200), (press, 400))):
            forces.append(rng.normal([0.0, 0.0, mean], 0.3, (n, 3)))
            labels.append(np.full(n, k))
            groups.append(np.full(n, g))
    return np.vstack(forces), np.concatenate(labels), np.concatenate(groups)


def _left_out_distances(force, labels, groups, names):
    """The reference: each named group's distances under a detector fitted on all the other
    groups, with their stages."""
    d, k = [], []
    for g in names:
        other = FailureDetector().fit(force[groups != g], labels[groups != g])
        d.append(other.distance(force[groups == g], labels[groups == g]))
        k.append(labels[groups == g])
    return np.concatenate(d), np.concatenate(k)


def test_held_out_statistics_are_the_distances_of_each_demonstration_under_the_others():
    force, labels, groups = _demonstrations()
    plain = FailureDetector().fit(force, labels)
    held = FailureDetector().fit(force, labels, groups=groups)
    # the reference: a detector fitted on the other demonstration, the left-out one's distances
    d, k = _left_out_distances(force, labels, groups, (0, 1))
    for s in range(3):
        mu, sd = d[k == s].mean(), d[k == s].std()
        assert held.mu_d_[s] == pytest.approx(max(mu, plain.mu_d_[s]))
        assert held.sigma_d_[s] == pytest.approx(max(sd, plain.sigma_d_[s], 1.0))
    assert held.means_ == pytest.approx(plain.means_)  # the Gaussians are all the samples'
    assert held.thresholds_[2] > 1.5 * plain.thresholds_[2]
    # a third demonstrator pressing 9 N (the two pressed 5 and 7): an alarm in-sample, not with
    # the held-out statistics
    new = np.random.default_rng(9).normal([0.0, 0.0, 9.0], 0.3, (200, 3))
    assert plain.is_failure(new, 2).any() and not held.is_failure(new, 2).any()
    jam = np.random.default_rng(9).normal([6.0, 0.0, 20.0], 0.3, (50, 3))
    assert held.is_failure(jam, 2).any()  # a jam is still one


def test_held_out_statistics_leave_out_each_of_three_demonstrations_against_the_two_others():
    # with two demonstrations, leaving out one is fitting on the other; with three, each is
    # judged under the Gaussians of the two others together
    force, labels, groups = _demonstrations(presses=(5.0, 7.0, 9.0))
    plain = FailureDetector().fit(force, labels)
    held = FailureDetector().fit(force, labels, groups=groups)
    d, k = _left_out_distances(force, labels, groups, (0, 1, 2))
    for s in range(3):
        assert held.mu_d_[s] == pytest.approx(max(d[k == s].mean(), plain.mu_d_[s]))
        assert held.sigma_d_[s] == pytest.approx(max(d[k == s].std(), plain.sigma_d_[s], 1.0))


def test_held_out_statistics_let_one_unlike_demonstration_blind_the_margin_rule():
    # one demonstrator of three pressed twice as hard (14 N against 7 N, as on the Panda): the
    # left-out distances of that one set every threshold ("all"), and a 30 N rim hit, past the
    # force margin, stays under it. "sustained" keeps the thresholds in-sample (the margin rule
    # flags the rim hit) and scales the sustained rule's alone by the held-out statistics
    force, labels, groups = _demonstrations(presses=(7.0, 14.0, 7.5))
    kw = {"force_margin": 1.25, "persistence": 10, "sustain": 200}
    held = FailureDetector(**kw).fit(force, labels, groups=groups)
    plain = FailureDetector(**kw).fit(force, labels)
    sus = FailureDetector(held_out="sustained", **kw).fit(force, labels, groups=groups)
    assert held.thresholds_[2] > 5 * plain.thresholds_[2]
    np.testing.assert_allclose(sus.thresholds_, plain.thresholds_)
    assert sus.sustain_scale_ == pytest.approx(np.max(held.thresholds_ / plain.thresholds_))
    rim = np.random.default_rng(3).normal([0.0, 0.0, 30.0], 0.3, (20, 3))
    assert not held.is_failure(rim, 2).any()
    assert plain.is_failure(rim, 2).any() and sus.is_failure(rim, 2).any()
    # a sideways push under the margin, held longer than the sustained rule waits: flagged
    # in-sample once its distance passes the threshold; with the scaled rule only once it
    # passes sustain_scale_ times it (the demonstrations' spread buys quiet and costs reach)
    thr, scale = sus.thresholds_[2], sus.sustain_scale_
    mean = sus.means_[2]

    def push(x):  # (400, 3) at x N sideways of the stage's mean force, noise-free
        return np.tile(mean + np.array([x, 0.0, 0.0]), (400, 1))

    lo = next(x for x in np.arange(0.5, 40.0, 0.5) if sus.distance(push(x)[:1], 2)[0] > 1.2 * thr)
    hi = next(x for x in np.arange(lo, 80.0, 0.5)
              if sus.distance(push(x)[:1], 2)[0] > 1.2 * scale * thr)  # fmt: skip
    for x, in_sample, scaled in ((lo, True, False), (hi, True, True)):
        f = push(x)
        assert np.linalg.norm(f[0]) < sus.min_failure_force_n_  # the sustained rule's alone
        assert plain.is_failure(f, 2).any() == in_sample
        assert sus.is_failure(f, 2).any() == scaled
        sus.reset()  # the online rule is the batch rule
        assert any(sus.update(v, 2)[2] for v in f) == scaled


def test_held_out_must_name_a_rule():
    force, labels, groups = _demonstrations()
    with pytest.raises(ConfigError, match="held_out must be 'all' or 'sustained'"):
        FailureDetector(held_out="margin").fit(force, labels, groups=groups)


@pytest.mark.parametrize("lacking", [0, 1])
def test_held_out_statistics_skip_a_demonstration_the_others_cannot_judge(lacking):
    force, labels, groups = _demonstrations()
    one_group = FailureDetector().fit(force, labels, groups=np.zeros_like(groups))
    plain = FailureDetector().fit(force, labels)
    assert one_group.thresholds_ == pytest.approx(plain.thresholds_)  # one group: in-sample
    # the other demonstration alone shows stage 2: leaving it out leaves no stage 2 to fit, so
    # it is not left out; leaving out this one works (whichever of the two comes first)
    other = 1 - lacking
    keep = ~((groups == lacking) & (labels == 2))
    f, lab, grp = force[keep], labels[keep], groups[keep]
    held = FailureDetector().fit(f, lab, groups=grp)
    d, k = _left_out_distances(f, lab, grp, (lacking,))
    in_sample = FailureDetector().fit(f, lab)
    for s in (0, 1):
        assert held.mu_d_[s] == pytest.approx(max(d[k == s].mean(), in_sample.mu_d_[s]))
    assert held.mu_d_[2] == pytest.approx(in_sample.mu_d_[2])  # no held-out distance there
    assert (grp == other).any()
    with pytest.raises(DataError, match="groups"):
        FailureDetector().fit(force, labels, groups=groups[:-1])


@pytest.mark.parametrize(("shown", "judged"), [(1, False), (2, True)])
def test_a_demonstration_is_left_out_where_the_others_show_every_stage_twice(shown, judged):
    # the rule: the other demonstrations must show each stage in two samples or more; here
    # demonstration 0 keeps `shown` samples of stage 1
    force, labels, groups = _demonstrations()
    drop = np.flatnonzero((groups == 0) & (labels == 1))[shown:]
    keep = np.ones(labels.size, dtype=bool)
    keep[drop] = False
    f, lab, grp = force[keep], labels[keep], groups[keep]
    held = FailureDetector().fit(f, lab, groups=grp)
    in_sample = FailureDetector().fit(f, lab)

    def mu_d(names):
        d, k = _left_out_distances(f, lab, grp, names)
        return [max(d[k == s].mean(), in_sample.mu_d_[s]) for s in range(3)]

    # demonstration 0 is always judged (under demonstration 1's Gaussians); demonstration 1
    # (under 0's) only when 0 shows stage 1 twice
    expected = mu_d((0, 1) if judged else (0,))
    assert held.mu_d_ == pytest.approx(expected)
    if judged:
        assert held.mu_d_ != pytest.approx(mu_d((0,)))  # judging 1 too shows in the statistics


@pytest.mark.parametrize(("stages", "dims"), [(2, 3), (4, 3), (3, 6)])
def test_each_stages_distance_is_squared_mahalanobis_for_any_stages_and_axes(stages, dims):
    rng = np.random.default_rng(stages * 10 + dims)
    labels = np.repeat(np.arange(stages), 200)
    force = rng.normal(labels[:, None] * 2.0, 0.5 + 0.1 * np.arange(dims), (labels.size, dims))
    det = FailureDetector().fit(force, labels)
    f = rng.normal(1.0, 2.0, (5, dims))
    d = det.distances(f)
    assert d.shape == (5, stages)
    for k in range(stages):
        ref = [mahalanobis(x, det.means_[k], det.precisions_[k]) ** 2 for x in f]
        np.testing.assert_allclose(d[:, k], ref, rtol=1e-12)
