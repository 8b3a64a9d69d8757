"""``softcto``: the command-line entry point.

Each subcommand module under :mod:`drake_softcto.cli` registers a parser and
a function that calls library code. Exit status: 0 on success, 1 when a
solver did not converge (its files are still written), 2 for bad input
(config, flags, files), 3 when Drake's model library cannot be had
(offline, see ``SOFTCTO_DRAKE_MODELS``), reported in one line without a
traceback.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Sequence
from pathlib import Path

import drake_softcto
from drake_softcto.robot.models import ModelLibraryError

#: (name, help, add_arguments, run) of every subcommand.
_COMMANDS: list[tuple[str, str, Callable, Callable]] = []

EXIT_OK = 0
EXIT_NOT_CONVERGED = 1
EXIT_BAD_INPUT = 2
EXIT_MODEL_LIBRARY = 3


class UsageError(Exception):
    """Bad input from the user; printed in one line, exit status 2."""


def command(name: str, help: str, add_arguments: Callable):
    """Register ``run(args) -> int`` as subcommand ``name``."""

    def decorator(run: Callable) -> Callable:
        _COMMANDS.append((name, help, add_arguments, run))
        return run

    return decorator


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # one line, exit 2, no usage dump
        raise UsageError(f"{self.prog}: {message}")


def build_parser() -> argparse.ArgumentParser:
    from drake_softcto.cli import commands  # noqa: F401  (registers)

    parser = _Parser(
        prog="softcto",
        description="Motion and force planning on soft material (Drake).")
    parser.add_argument("--version", action="version",
                        version=f"drake_softcto {drake_softcto.__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND",
                                parser_class=_Parser)
    for name, help_text, add_arguments, run in _COMMANDS:
        p = sub.add_parser(
            name, help=help_text, description=help_text,
            formatter_class=_DefaultsFormatter)
        add_arguments(p)
        p.set_defaults(run=run)
    return parser


class _DefaultsFormatter(argparse.ArgumentDefaultsHelpFormatter):
    """Each option's default once, and only when it has one (not the
    ``None`` of "see the config" nor the ``False`` of a switch)."""

    def _get_help_string(self, action: argparse.Action) -> str:
        if action.default in (None, False) or "default" in (action.help
                                                           or ""):
            return action.help or ""
        return super()._get_help_string(action)


def _remove_if_new_and_empty(out, existed: bool) -> None:
    """A run that failed leaves no empty ``--out`` folder it made."""
    if out is None or existed:
        return
    path = Path(out)
    if path.is_dir() and not any(path.iterdir()):
        path.rmdir()


def main(argv: Sequence[str] | None = None) -> int:
    out, existed = None, True
    try:
        parser = build_parser()
        args = parser.parse_args(argv)
        if not getattr(args, "command", None):
            parser.print_help()
            return EXIT_BAD_INPUT
        out = getattr(args, "out", None)
        existed = out is None or Path(out).exists()
        return int(args.run(args))
    except UsageError as error:
        print(f"error: {error}", file=sys.stderr)
        _remove_if_new_and_empty(out, existed)
        return EXIT_BAD_INPUT
    except ModelLibraryError as error:
        print(f"error: {error}", file=sys.stderr)
        _remove_if_new_and_empty(out, existed)
        return EXIT_MODEL_LIBRARY
    except (ValueError, FileNotFoundError, IsADirectoryError,
            PermissionError) as error:
        print(f"error: {error}", file=sys.stderr)
        _remove_if_new_and_empty(out, existed)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        _remove_if_new_and_empty(out, existed)
        return 130


if __name__ == "__main__":
    sys.exit(main())
