"""The command line's building blocks: exit codes, option types, the parser class, shared options."""

from __future__ import annotations

import argparse
import json
import re
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from tadmp.config import SIM, Setting, settings
from tadmp.errors import ConfigError

EXIT_FAILED = 1
"""A check that ran and found a problem (``tadmp ros2 check``)."""


EXIT_USAGE = 2


def ray_address(text: str) -> str:
    from tadmp.eval.cluster import check_address

    try:
        return check_address(text)
    except ConfigError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def add_ray(p: argparse.ArgumentParser) -> None:
    p.add_argument("--ray", nargs="?", const="local", default=None, type=ray_address,
                   metavar="ADDRESS",
                   help="run the simulated trials as Ray tasks (extra 'cluster'): no ADDRESS "
                   "starts a local Ray instance of --jobs CPUs on loopback, 'auto' joins the "
                   "running cluster, ray://HOST:PORT a remote one; default: local processes")  # fmt: skip


def numbers(text: str, names: str) -> np.ndarray:
    """``text`` as the comma-separated finite numbers ``names`` (``"X,Y,Z"``) stand for."""
    n = names.count(",") + 1
    try:
        parts = [float(p) for p in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected {names} numbers, got {text!r}") from None
    if len(parts) != n or not all(np.isfinite(parts)):
        raise argparse.ArgumentTypeError(f"expected {n} finite numbers {names}, got {text!r}")
    return np.array(parts)


def number_tuple(text: str) -> tuple[float, ...]:
    """Comma-separated finite numbers, any count (an empty text: none)."""
    if not text.strip():
        return ()
    return tuple(float(v) for v in numbers(text, ",".join("V" * (text.count(",") + 1))))


def vector3(text: str) -> np.ndarray:
    return numbers(text, "X,Y,Z")


def quaternion(text: str) -> np.ndarray:
    return numbers(text, "X,Y,Z,W")


def mm_vector(text: str) -> np.ndarray:
    return vector3(text) * 1e-3


def per_recording_goals(goals: Sequence[np.ndarray] | None, n: int) -> list[np.ndarray | None]:
    """``--goal`` given once per recording, in order (or once for one recording), or not at all
    (each recording's labels YAML ``goal:``, else its last position); another count is refused."""
    if not goals:
        return [None] * n
    if len(goals) != n:
        raise ConfigError(f"{n} recording(s) and {len(goals)} --goal: give --goal once per "
                          "recording, in order, or none (each recording's labels YAML 'goal:', "
                          "else its last position)")  # fmt: skip
    return list(goals)


def sensor_model(args: argparse.Namespace) -> Any:
    """The raw sensor of ``--wrench-frame``, ``--sensor-rotation``, ``--tool-mass``,
    ``--tool-com`` (None when none is given: the recording's force is the environment's)."""
    from tadmp.data.wrench import SensorModel

    given = (args.wrench_frame, args.sensor_rotation, args.tool_mass, args.tool_com)
    if all(v is None for v in given):
        return None
    return SensorModel(
        frame=args.wrench_frame or "world",
        rotation=np.array([0.0, 0.0, 0.0, 1.0]) if args.sensor_rotation is None
        else args.sensor_rotation,
        tool_mass_kg=args.tool_mass or 0.0,
        tool_com_m=np.zeros(3) if args.tool_com is None else args.tool_com,
    )  # fmt: skip


def bag_topics(pairs: Sequence[str] | None) -> Any:
    """``--topic KEY=NAME`` options as a :class:`tadmp.data.bag.BagTopics` (None when none)."""
    if not pairs:
        return None
    from dataclasses import fields

    from tadmp.data.bag import BagTopics

    keys = [f.name for f in fields(BagTopics)]
    names: dict[str, str] = {}
    for pair in pairs:
        key, sep, name = pair.partition("=")
        if not sep or key not in keys or not name:
            raise ConfigError(f"--topic expects KEY=NAME with KEY one of {keys}, got {pair!r}")
        names[key] = name
    return BagTopics(**names)


def emit(args: argparse.Namespace, record: dict[str, Any], lines: Sequence[str]) -> None:
    if args.json:
        print(json.dumps(record, default=jsonable))
    else:
        print("\n".join(lines))


def jsonable(o: object) -> object:
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")


def atomic(path: Path) -> Any:
    from tadmp._files import atomic_write

    return atomic_write(path, "w")


def ros2_overrides(args: argparse.Namespace, names: Sequence[str]) -> dict[str, Any]:
    """The node parameters given as command-line options (``--ros-args -p`` sets the rest)."""
    out: dict[str, Any] = {}
    for name in names:
        value = getattr(args, name, None)
        if value is None:
            continue
        if isinstance(value, np.ndarray):
            value = [float(v) for v in value]
        out[name] = value
    return out


def setting_type(s: Setting) -> Any:
    """The parser of a setting's value on the command line, by its declared type: a number, a
    name of its choices, comma-separated numbers for a tuple, and ``none`` for an optional one
    (0 too, where only positive values are valid)."""
    kinds = {"int": int, "float": float, "str": str}
    base = s.type.replace(" | None", "")
    if base.startswith("tuple"):
        return number_tuple
    convert = kinds[base]
    if "| None" not in s.type:
        return convert

    def optional(text: str) -> Any:
        if text.strip().lower() == "none":
            return None
        try:
            value = convert(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a {base} or none, got {text!r}") from None
        return None if s.positive and value == 0 else value

    optional.__name__ = base  # argparse names it in its error message
    return optional


def add_settings(
    p: argparse.ArgumentParser | Any,
    config: object,
    names: Sequence[str] | None = None,
    *,
    with_defaults: bool = True,
    flags: dict[str, Sequence[str]] | None = None,
    choices: dict[str, Sequence[str]] | None = None,
) -> tuple[str, ...]:
    """Add an option for each setting of ``config`` named in ``names`` (default: all), built from
    its declaration (:func:`tadmp.config.settings`): ``--name-with-dashes`` (``flags`` gives
    other spellings), its type, its help with unit and default. A boolean that defaults to true
    is turned off by ``--no-NAME``. Without defaults an option not given stays None, so that
    another source (the node's ``--ros-args -p``) still applies. ``choices`` names the valid
    values of a setting whose registry, not its declaration, knows them. Returns the names."""
    declared = {s.name: s for s in settings(config)}
    chosen = tuple(declared) if names is None else tuple(names)
    for name in chosen:
        s = declared[name]
        value = getattr(config, name)
        default = value if with_defaults else None
        help_text = s.describe().replace("%", "%%")  # argparse formats the help with %
        if s.type == "bool":
            if value:
                help_text = "turns off: " + help_text
            flag = f"--no-{name}" if value else f"--{name}"
            given = (flag.replace("_", "-"), *(flags or {}).get(name, ()))
            p.add_argument(*given, dest=name, action="store_false" if value else "store_true",
                           default=default, help=help_text)  # fmt: skip
            continue
        given = (f"--{name}".replace("_", "-"), *(flags or {}).get(name, ()))
        valid = (choices or {}).get(name) or s.choices or None
        if "| None" in s.type:
            off = "none" + (" or 0" if s.positive else "")
            help_text = help_text.replace(" (default", f" ({off} sets none; default", 1)
        metavar = "X,Y,Z,..." if s.type.startswith("tuple") else None if valid else "VALUE"
        p.add_argument(*given, dest=name, type=setting_type(s), default=default,
                       choices=None if valid is None else tuple(valid), metavar=metavar,
                       help=help_text)  # fmt: skip
    return chosen


def setting_values(args: argparse.Namespace, config: object) -> dict[str, Any]:
    """Every setting of ``config`` as parsed by the options of :func:`add_settings` (with their
    defaults), by name."""
    return {s.name: getattr(args, s.name) for s in settings(config)}


SCENE_FAILURE_SETTINGS = ("fixture_dz_mm", "debris_mm", "peg", "roll_deg", "pitch_deg",
                          "press_limit_n", "drop_s", "grip_n")  # fmt: skip
"""The scene's failures (:data:`tadmp.sim.case.SCENE_FAILURES`) as ``run --sim`` takes them."""


def add_scene_options(
    p: argparse.ArgumentParser,
    *,
    with_defaults: bool,
    failures: bool = False,
    robot: bool = False,
) -> None:
    """The simulated set-up's options of ``run --sim`` and ``ros2 sim``, with ``failures`` the
    scene's failures too and with ``robot`` the choice of simulated robot. Without defaults they
    stay None when not given, so that the node's parameters (``--ros-args -p``) still apply."""

    def default(value: float) -> float | None:
        return value if with_defaults else None

    p.add_argument("--offset-mm", type=float, default=default(0.0),
                   help="grasp offset, mm (default 0)")  # fmt: skip
    p.add_argument("--direction-deg", type=float, default=default(0.0),
                   help="offset direction, deg (default 0)")  # fmt: skip
    p.add_argument("--yaw-deg", type=float, default=default(0.0),
                   help="grasp yaw about the insertion axis, deg (default 0; the square peg "
                   "jams beyond about 3.4)")  # fmt: skip
    p.add_argument("--goal-mm", type=mm_vector, dest="goal",  # metres once parsed
                   help="goal X,Y,Z in mm; the fixture follows (default: the model's goal)")  # fmt: skip
    add_settings(p, SIM, ("friction", "noise_n", "seed"), with_defaults=with_defaults)
    if robot:
        add_settings(p, SIM, ("robot",), with_defaults=with_defaults)
    if failures:
        add_settings(p, SIM, SCENE_FAILURE_SETTINGS, with_defaults=with_defaults)


NEGATIVE_VALUE = re.compile(r"^-(\d|\.\d)[\d.eE+\-]*(,\s*[+-]?(\d|\.\d)[\d.eE+\-]*)*$")
"""A value that starts with a minus: ``-400,-100,200``, ``-3``, ``-1e-3,0,0``."""


def node_parameters_help() -> str:
    """The node's parameters for ``tadmp ros2 run --help``, from their declarations."""
    import textwrap

    from tadmp.ros2.parameters import PARAMETERS

    lines = ["node parameters (docs/ros2.md has the table):"]
    for p in PARAMETERS:
        lines += textwrap.wrap(f"{p.name}: {p.describe()}", 88, initial_indent="  ",
                               subsequent_indent="      ")  # fmt: skip
    return "\n".join(lines)


class Parser(argparse.ArgumentParser):
    def parse_known_args(  # type: ignore[override]
        self, args: Sequence[str] | None = None, namespace: argparse.Namespace | None = None
    ) -> tuple[argparse.Namespace, list[str]]:
        """Negative values parse: ``--goal-mm -400,-100,200`` reads as ``--goal-mm=-400,...``
        (argparse alone takes ``-400,-100,200`` for an option and refuses it)."""
        tokens = list(sys.argv[1:] if args is None else args)
        joined: list[str] = []
        i = 0
        while i < len(tokens):
            tok = tokens[i]
            action = self._option_string_actions.get(tok)
            if (action is not None and action.nargs is None and i + 1 < len(tokens)
                    and NEGATIVE_VALUE.match(tokens[i + 1])):  # fmt: skip
                joined.append(f"{tok}={tokens[i + 1]}")
                i += 2
                continue
            if tok == "--":
                joined += tokens[i:]
                break
            joined.append(tok)
            i += 1
        return super().parse_known_args(joined, namespace)

    def error(self, message: str) -> None:  # type: ignore[override]
        self.exit(EXIT_USAGE, f"{self.prog}: error: {message}\n(see '{self.prog} --help')\n")


def add_realtime(p: argparse.ArgumentParser) -> None:
    p.add_argument("--realtime-priority", type=int, default=0, metavar="N",
                   help="run the node under SCHED_FIFO at priority N (1-99; needs the "
                   "permission, e.g. ulimit -r): a short latency tail on a loaded machine "
                   "(default 0: normal scheduling)")  # fmt: skip
