"""CONTRIBUTING.md's recipes run as written (a recipe that drifts from the code fails here)."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

CONTRIBUTING = (Path(__file__).resolve().parents[1] / "CONTRIBUTING.md").read_text(
    encoding="utf-8")


def python_blocks(text: str) -> list[str]:
    """The bodies of the ```python blocks of a Markdown text, in order."""
    return re.findall(r"^```python\n(.*?)^```$", text, flags=re.MULTILINE | re.DOTALL)


def _recipes() -> dict[str, str]:
    """Recipe heading → its python block (one block per recipe)."""
    out = {}
    for part in re.split(r"^### ", CONTRIBUTING, flags=re.MULTILINE)[1:]:
        title, body = part.split("\n", 1)
        blocks = python_blocks(body)
        if blocks:
            out[title.strip()] = "\n".join(blocks)
    return out


def test_contributing_has_the_four_recipes():
    """Asserts that each of the four recipes is there with a runnable block."""
    assert set(_recipes()) == {"Add a controller", "Add a terrain segment",
                               "Add a sensor fault", "Add a task id"}


@pytest.mark.parametrize("title", sorted(_recipes()))
def test_recipe_runs(title):
    """Asserts that the recipe's code runs without error against the current APIs."""
    code = _recipes()[title]
    exec(compile(code, f"CONTRIBUTING.md: {title}", "exec"), {"__name__": "recipe"})


@pytest.mark.parametrize("path", sorted(set(re.findall(
    r"`((?:wheelchair_env|controllers|scenarios|tests)/[\w/]+\.py)`", CONTRIBUTING))))
def test_modules_named_in_contributing_exist(path):
    """Asserts that every module path the recipes send you to exists."""
    assert (Path(__file__).resolve().parents[1] / path).is_file(), path
