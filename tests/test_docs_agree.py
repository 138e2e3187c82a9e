"""The help texts and the README agree with the tool: every concrete example command they show
parses, names a scenario that loads, and a named path that the scenario has."""
from __future__ import annotations

import re
import shlex

import pytest

from cdpm_nlp.cli.args import build_parser
from cdpm_nlp.model.scenario import load_scenario

from .conftest import ROOT


def _help_examples() -> list[str]:
    parser = build_parser()
    texts = [parser.epilog or ""]
    for action in parser._subparsers._group_actions:  # noqa: SLF001 - the parser's own sub-commands
        texts += [sub.epilog or "" for sub in action.choices.values()]
    return [line.strip() for text in texts for line in text.splitlines() if line.strip().startswith("cdpm-nlp ")]


def _readme_examples() -> list[str]:
    out = []
    for line in (ROOT / "README.md").read_text(encoding="utf-8").splitlines():
        line = re.sub(r"^\$ ", "", line.strip()).split(";")[0].split("  #")[0].strip()
        if line.startswith("cdpm-nlp ") and "scenarios/" in line and not re.search(r"[\[\]\\…]|\.\.\.", line):
            out.append(line)
    return out


EXAMPLES = sorted(set(_help_examples() + _readme_examples()))


def test_the_examples_were_found():
    assert len(_help_examples()) >= 10 and len(_readme_examples()) >= 10


@pytest.mark.parametrize("command", EXAMPLES)
def test_an_example_command_parses_and_its_scenario_and_path_exist(command):
    argv = shlex.split(command)[1:]
    args = build_parser().parse_args(argv)
    sc = load_scenario(ROOT / args.scenario)
    if args.command == "path" and not (args.path.endswith(".csv") or "/" in args.path):
        assert args.path in sc.paths, f"{command}: the scenario has no path {args.path!r}"


def test_the_top_level_help_names_every_robot_kind():
    text = build_parser().format_help()
    assert "spatial" in text and "rigid" in text
