"""The ``tadmp`` command.

Every command has ``--help``; ``--json`` prints one JSON object on stdout. Usage and input errors
exit with code 2 and a one-line message (``--debug`` shows the traceback). The parser is
:mod:`tadmp.cli.parser`, the commands :mod:`tadmp.cli.commands` and :mod:`tadmp.cli.ros2`.
"""

from __future__ import annotations

import argparse
import sys
import traceback
import warnings
from collections.abc import Callable, Sequence
from typing import Any

from tadmp.cli.options import EXIT_FAILED, EXIT_USAGE
from tadmp.cli.parser import build_parser
from tadmp.errors import TadmpError, TadmpWarning

__all__ = ["EXIT_FAILED", "EXIT_USAGE", "build_parser", "main"]


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    argv = list(sys.argv[1:] if argv is None else argv)
    ros_args: list[str] = []
    if "--ros-args" in argv:  # everything from --ros-args on belongs to ROS
        i = argv.index("--ros-args")
        argv, ros_args = argv[:i], argv[i:]
    args = parser.parse_args(argv)
    args.ros_args = ros_args
    with warnings.catch_warnings():
        warnings.showwarning = _show_warning(args)
        return _run(args, parser)


def _show_warning(args: argparse.Namespace) -> Callable[..., None]:
    """tadmp's warnings as one line on stderr, named by the command (others as Python shows)."""
    default = warnings.showwarning

    def show(message: Any, category: type[Warning], *rest: Any, **kw: Any) -> None:
        if issubclass(category, TadmpWarning):
            print(f"tadmp {args.command}: warning: {message}", file=sys.stderr)
        else:
            default(message, category, *rest, **kw)

    return show


def _run(args: argparse.Namespace, parser: argparse.ArgumentParser) -> int:
    func: Callable[[argparse.Namespace], int] | None = getattr(args, "func", None)
    if func is None:
        parser.print_help()
        return EXIT_USAGE
    try:
        return func(args)
    except TadmpError as exc:
        if args.debug:
            traceback.print_exc()
        print(f"tadmp {args.command}: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except OSError as exc:
        if args.debug:
            traceback.print_exc()
        print(f"tadmp {args.command}: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
