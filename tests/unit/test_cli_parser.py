"""`cranectl.cli.app.build_parser`: a command line's own command alone, declared as among all of them."""

from __future__ import annotations

import argparse
import subprocess
import sys

import pytest

from cranectl.cli.app import COMMANDS, build_parser


def _subparsers(parser: argparse.ArgumentParser) -> dict[str, argparse.ArgumentParser]:
    (action,) = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    return dict(action.choices)


def _declared(parser: argparse.ArgumentParser) -> list[tuple[tuple[str, ...], str, object, object]]:
    """What a parser accepts: option strings, destination, default and choices of each argument."""
    return [(tuple(a.option_strings), a.dest, a.default, a.choices) for a in parser._actions]


@pytest.mark.parametrize("command", [None, "nonsense", "--version", "-h"])
def test_without_a_known_command_all_commands_are_declared(command: str | None) -> None:
    assert list(_subparsers(build_parser(command))) == list(COMMANDS)


@pytest.mark.parametrize("command", COMMANDS)
def test_a_command_alone_is_declared_as_among_all(command: str) -> None:
    alone = _subparsers(build_parser(command))
    assert list(alone) == [command]
    every = _subparsers(build_parser())[command]
    assert _declared(alone[command]) == _declared(every)
    assert alone[command].get_default("handler") is every.get_default("handler")


def test_the_simulate_command_imports_no_other_command() -> None:
    # in a fresh interpreter, as `cranectl simulate` starts: the other commands' modules stay unimported
    others = [f"cranectl.cli.{name}" for name in COMMANDS if name not in ("simulate", "animate")]  # it animates
    code = (
        "import sys\n"
        "from cranectl.cli.app import build_parser\n"
        "build_parser('simulate').parse_args(['simulate', '--no-figures'])\n"
        f"print(sorted(set({others!r}) & set(sys.modules)), 'cranectl.cli.simulate' in sys.modules)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split()
    assert out == ["[]", "True"]
