"""The README's tables of names against the code (a renamed or removed name fails here)."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from controllers import PARAMETERS, make_controller
from scenarios.params import PARAMS

README = (Path(__file__).resolve().parents[1] / "README.md").read_text(encoding="utf-8")


def _controller_rows() -> dict[str, str]:
    """name → the 'main parameters' cell of the README's make_controller table."""
    rows = re.findall(r"^\| `(\w+)` \|[^|]*\| (.*) \|$", README, flags=re.MULTILINE)
    return {name: cell for name, cell in rows if name in PARAMETERS}


def test_the_readme_lists_every_named_controller():
    """Asserts the table has a row for none, conventional and paper."""
    assert set(_controller_rows()) == set(PARAMETERS)


@pytest.mark.parametrize("name", sorted(PARAMETERS))
def test_controller_parameters_in_the_readme_exist_and_their_choices_build(name):
    """Asserts every parameter name in the controller's README row is accepted, and every
    value listed in ``(`a`/`b`)`` after one builds a controller."""
    cell = _controller_rows()[name]
    choices = dict(re.findall(r"`(\w+)` \((`\w+`(?:/`\w+`)+)\)", cell))
    values = {v for vs in choices.values() for v in re.findall(r"`(\w+)`", vs)}
    names = set(re.findall(r"`(\w+)`", cell)) - values
    assert names <= PARAMETERS[name], sorted(names - PARAMETERS[name])
    for key, vs in choices.items():
        for v in re.findall(r"`(\w+)`", vs):
            make_controller(name, **{key: v})


def test_the_readme_lists_every_set_name():
    """Asserts the README's list of --set names is exactly :data:`scenarios.params.PARAMS`."""
    start = README.index("`--set` names (see `list` for ranges):")
    text = README[start:README.index("plus `controller.*`", start)]
    listed = {re.sub(r"=.*", "", n) for n in re.findall(r"`([^`]+)`", text)} - {"--set", "list"}
    assert listed == {p.name for p in PARAMS}
