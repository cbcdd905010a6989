"""Every default is stated once, in tadmp.config, and every entry point reads it."""

from __future__ import annotations

import argparse
import dataclasses
import inspect

import pytest

from tadmp.cli import build_parser
from tadmp.config import EXECUTOR, LEARN, SIM, ExecutorConfig, LearnConfig, settings
from tadmp.core.anomaly import FailureDetector
from tadmp.core.dmp import DMP
from tadmp.core.stages import StageClassifier
from tadmp.errors import ConfigError
from tadmp.executor import Executor
from tadmp.model import TaskModel
from tadmp.sim.case import SimCase
from tadmp.sim.env import SensorParams
from tadmp.sim.scene import SceneParams


def defaults(fn) -> dict[str, object]:
    """Keyword defaults of a function, or field defaults of a dataclass."""
    if dataclasses.is_dataclass(fn):
        return {f.name: f.default for f in dataclasses.fields(fn)
                if f.default is not dataclasses.MISSING}  # fmt: skip
    return {name: p.default for name, p in inspect.signature(fn).parameters.items()
            if p.default is not inspect.Parameter.empty}  # fmt: skip


def shared(fn, config) -> dict[str, tuple[object, object]]:
    """(default, config value) of every parameter of ``fn`` that the config names."""
    fields = config.kwargs()
    return {k: (v, fields[k]) for k, v in defaults(fn).items() if k in fields}


@pytest.mark.parametrize(("fn", "config", "complete"), [
    (DMP.__init__, LEARN, False),
    (StageClassifier.__init__, LEARN, False),
    (SceneParams, SIM, False),
    (SensorParams, SIM, False),
    (SimCase, SIM, False),
])  # fmt: skip
def test_entry_points_take_their_defaults_from_the_config(fn, config, complete):
    pairs = shared(fn, config)
    assert pairs, "the entry point shares no parameter with its config"
    assert {k: d for k, (d, _) in pairs.items()} == {k: c for k, (_, c) in pairs.items()}
    if complete:  # learn and the executor offer every field of their config
        assert set(pairs) == set(config.kwargs())


def test_the_detector_class_keeps_the_papers_rule_where_learn_differs():
    pairs = shared(FailureDetector.__init__, LEARN)
    # the estimator's own defaults are the paper's rule; TaskModel.learn passes tadmp's
    assert pairs.pop("persistence") == (1, LEARN.persistence)
    assert pairs.pop("force_margin") == (None, LEARN.force_margin)
    assert all(d == c for d, c in pairs.values()), pairs


def _options(parser, *path):
    """The options of a sub-command, by dest."""
    for name in path:
        sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
        parser = sub.choices[name]
    return parser, {a.dest: a for a in parser._actions}


@pytest.mark.parametrize(
    ("path", "config", "argv"),
    [(("train",), LEARN, ["train", "demo.csv", "--out", "m.npz"]),
     (("run",), EXECUTOR, ["run", "m.npz", "--sim"])],
)  # fmt: skip
def test_every_setting_is_an_option_with_its_declared_help_and_default(path, config, argv):
    """``train`` offers every learning setting and ``run`` every executor setting, generated
    from the declarations: a setting added to the config is an option with its help."""
    parser = build_parser()
    sub, options = _options(parser, *path)
    parsed = parser.parse_args(argv)
    for s in settings(config):
        assert s.name in options, f"{s.name} has no option of tadmp {' '.join(path)}"
        action = options[s.name]
        assert s.help.replace("%", "%%") in action.help
        assert getattr(parsed, s.name) == s.default
        flag = ("--no-" if s.default is True else "--") + s.name.replace("_", "-")
        assert flag in action.option_strings
    help_text = sub.format_help().replace("\n", " ")
    assert all(("-" + s.name.replace("_", "-")) in help_text for s in settings(config))


def test_cli_settings_parse_by_their_declared_type():
    parser = build_parser()
    train = parser.parse_args(["train", "d.csv", "--out", "m.npz", "--n-basis", "50",
                               "--force-margin", "0", "--sustained-s", "none",
                               "--no-transition-tolerant", "--statistics", "pooled",
                               "--noise-floor", "2"])  # fmt: skip
    assert (train.n_basis, train.force_margin, train.sustained_s) == (50, None, None)
    assert (train.transition_tolerant, train.statistics, train.noise_floor_n) == (
        False, "pooled", 2.0)  # fmt: skip
    run = parser.parse_args(["run", "m.npz", "--sim", "--goal-ramp-s", "0", "--tau", "2",
                             "--strategy", "rotational", "--no-recovery"])  # fmt: skip
    # 0 is a valid goal ramp (the paper's goal adaptation), not "none"
    assert (run.goal_ramp_s, run.tau, run.strategy, run.recovery) == (0.0, 2.0, "rotational", False)
    with pytest.raises(SystemExit):
        parser.parse_args(["train", "d.csv", "--out", "m.npz", "--statistics", "median"])
    with pytest.raises(SystemExit):
        parser.parse_args(["run", "m.npz", "--sim", "--strategy", "wiggle"])
    with pytest.raises(SystemExit):
        parser.parse_args(["train", "d.csv", "--out", "m.npz", "--n-basis", "many"])


def test_cli_defaults_are_the_configs():
    parser = build_parser()
    run = parser.parse_args(["run", "m.npz", "--sim"])
    assert (run.friction, run.noise_n, run.seed) == (SIM.friction, SIM.noise_n, SIM.seed)
    # the ROS sim and node leave them unset so that the node's parameters apply
    sim = parser.parse_args(["ros2", "sim"])
    assert (sim.friction, sim.noise_n, sim.seed, sim.rate_hz) == (None, None, None, None)
    node = parser.parse_args(["ros2", "run", "m.npz"])
    assert (node.command_mode, node.goal, node.autostart, node.recovery) == (None,) * 4
    node = parser.parse_args(["ros2", "run", "m.npz", "--no-recovery", "--goal", "0.1,0,0.2"])
    assert node.recovery is False and node.goal == (0.1, 0.0, 0.2)
    assert parser.parse_args(["evaluate"]).force_margin == LEARN.force_margin


def test_a_config_is_handed_over_whole(demo):
    paper = LearnConfig(n_basis=60, persistence=1, force_margin=None)
    model = TaskModel.learn(demo, **paper.kwargs())
    assert model.dmp.n_basis == 60
    assert (model.detector.persistence, model.detector.force_margin) == (1, None)
    cautious = ExecutorConfig(max_recoveries=0, done_speed=1e-3, force_limit_n=30.0)
    ex = Executor(model, **cautious.kwargs())
    assert (ex.config.max_recoveries, ex.config.done_speed, ex.force_limit_n) == (0, 1e-3, 30.0)
    # the config whole, and a keyword over one of its fields
    ex = Executor(model, config=cautious, force_limit_n=40.0)
    assert ex.config == dataclasses.replace(cautious, force_limit_n=40.0)
    assert ex.force_limit_n == 40.0


def test_learning_takes_every_default_from_its_config(demo):
    """What learn hands each part is the config's, field by field (a LearnConfig given whole)."""
    import tadmp.model.learn as learn

    assert learn._settings(None, {}) == LEARN
    assert learn._settings(None, {"n_sigma": 4.0}) == dataclasses.replace(LEARN, n_sigma=4.0)
    model = TaskModel.learn(demo, config=dataclasses.replace(LEARN, n_basis=60), phases=1)
    assert model.dmp.n_basis == 60 and model.classifier.phases == 1
    det = model.detector
    assert (det.n_sigma, det.persistence, det.force_margin, det.noise_floor_n) == (
        LEARN.n_sigma, LEARN.persistence, LEARN.force_margin, LEARN.noise_floor_n)
    with pytest.raises(ConfigError, match=r"unknown learning settings \['nsigma'\]"):
        TaskModel.learn(demo, nsigma=3.0)


def test_the_executor_takes_every_default_from_its_config(demo):
    model = TaskModel.learn(demo, n_basis=60)
    assert Executor(model).config == EXECUTOR


def test_an_unknown_executor_setting_is_refused_naming_the_settings(demo):
    model = TaskModel.learn(demo, n_basis=60)
    with pytest.raises(ConfigError, match=r"unknown executor settings \['max_sped'\].*max_speed"):
        Executor(model, max_sped=0.1)


def test_configs_are_frozen():
    with pytest.raises(dataclasses.FrozenInstanceError):
        LEARN.n_basis = 3  # type: ignore[misc]
