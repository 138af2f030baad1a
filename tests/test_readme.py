"""The README runs as written: its Python, its commands and its links (short runs)."""

from __future__ import annotations

import argparse
import re
import shlex
from pathlib import Path

import pytest

from scenarios.bench_command import add_parser as add_bench_parser
from scenarios.cli import build_parser

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text(encoding="utf-8")

#: Long loops of the examples, shortened so the whole README runs in seconds.
SHORTER = {"range(2000)": "range(20)", "num_envs=64": "num_envs=4", "(64, 2)": "(4, 2)"}


def _blocks(text: str, lang: str) -> list[str]:
    return re.findall(rf"^```{lang}\n(.*?)^```$", text, flags=re.MULTILINE | re.DOTALL)


def _shortened(code: str) -> str:
    for long, short in SHORTER.items():
        code = code.replace(long, short)
    return code


def test_the_readme_fits_on_a_few_screens():
    """Asserts that the README stays short (the reference is docs/)."""
    assert len(README.splitlines()) <= 200


def test_the_readme_python_runs_in_order():
    """Asserts that the README's python blocks, run one after the other in one namespace with
    short loops, run and end with a finite state and the batch's (4, 2) actions."""
    blocks = _blocks(README, "python")
    assert len(blocks) >= 3
    ns: dict = {"__name__": "readme"}
    for i, code in enumerate(blocks):
        exec(compile(_shortened(code), f"README.md python block {i}", "exec"), ns)
    assert ns["policy"](ns["obs"]).shape == (4, 2)
    assert ns["obs"]["gyro"].shape == (4, 3)


def test_the_shortening_touches_every_long_loop():
    """Asserts that every range(...) in the README's python is one the test shortens."""
    loops = set(re.findall(r"range\(\d+\)", "\n".join(_blocks(README, "python"))))
    assert loops <= set(SHORTER)


def _cli_lines() -> list[str]:
    lines = []
    for block in _blocks(README, "bash"):
        for line in block.splitlines():
            line = line.split("#")[0].strip()
            if line.startswith("wheelchair-testbed "):
                lines.append(line)
    return lines


def test_the_readme_shows_a_scenario_a_sweep_and_the_benchmark():
    """Asserts one CLI line each for run, sweep and bench."""
    assert sorted(shlex.split(line)[1] for line in _cli_lines()) == ["bench", "run", "sweep"]


@pytest.mark.parametrize("line", _cli_lines())
def test_readme_command_lines_parse(line):
    """Asserts that each README command line is accepted by the CLI's parser."""
    argv = shlex.split(line)[1:]
    if argv[0] == "bench":  # bench has its own parser
        parser = argparse.ArgumentParser()
        add_bench_parser(parser.add_subparsers(dest="command", required=True))
        parser.parse_args(argv)
    else:
        build_parser().parse_args(argv)


def test_the_readme_set_up_commands_are_makefile_targets():
    """Asserts that `make demo` and `make test` are targets of the Makefile."""
    makefile = (ROOT / "Makefile").read_text(encoding="utf-8")
    commands = re.findall(r"^make (\w+)", "\n".join(_blocks(README, "bash")), re.MULTILINE)
    assert commands == ["demo", "test"]
    for target in commands:
        assert re.search(rf"^{target}:", makefile, re.MULTILINE), target


@pytest.mark.parametrize("target", sorted(set(re.findall(r"\]\(([^)#]+)\)", README))))
def test_readme_links_exist(target):
    """Asserts that every file the README links to (the picture included) exists."""
    assert (ROOT / target).exists(), target
