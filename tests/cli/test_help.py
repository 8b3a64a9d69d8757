"""Every subcommand's --help: each default said once, none invented."""

import argparse
import re

import pytest

from drake_softcto.cli.main import build_parser, main


def _names() -> list[str]:
    sub = next(a for a in build_parser()._actions
               if isinstance(a, argparse._SubParsersAction))
    return sorted(sub.choices)


def test_every_command_is_listed():
    assert {"plan", "validate", "mpc", "benchmark"} <= set(_names())


@pytest.mark.parametrize("name", _names())
def test_help_says_each_default_once(name, capsys):
    with pytest.raises(SystemExit) as done:
        main([name, "--help"])
    assert done.value.code == 0
    text = " ".join(capsys.readouterr().out.split())
    assert "(default: None)" not in text
    assert "(default: False)" not in text
    # No option repeats its default ("(default x) (default: x)").
    assert not re.search(r"\(default [^)]*\) \(default:", text), text
