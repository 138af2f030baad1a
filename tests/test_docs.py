"""docs/ against the code: the tables of names, the runnable examples, the links."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from controllers import PARAMETERS, make_controller
from scenarios.params import PARAMS

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
CONTROLLERS_MD = (DOCS / "controllers.md").read_text(encoding="utf-8")
SCENARIOS_MD = (DOCS / "scenarios.md").read_text(encoding="utf-8")
PAGES = sorted([*DOCS.glob("*.md"), ROOT / "CONTRIBUTING.md", ROOT / "README.md"])


def _controller_rows() -> dict[str, str]:
    """name → the 'main parameters' cell of the make_controller table in docs/controllers.md."""
    rows = re.findall(r"^\| `(\w+)` \|[^|]*\| (.*) \|$", CONTROLLERS_MD, flags=re.MULTILINE)
    return {name: cell for name, cell in rows if name in PARAMETERS}


def test_the_controller_table_lists_every_named_controller():
    """Asserts the table has a row for each name make_controller accepts."""
    assert set(_controller_rows()) == set(PARAMETERS)


@pytest.mark.parametrize("name", sorted(PARAMETERS))
def test_controller_parameters_in_the_table_exist_and_their_choices_build(name):
    """Asserts every parameter name in the controller's row is accepted, and every value
    listed in ``(`a`/`b`)`` after one builds a controller."""
    cell = _controller_rows()[name]
    choices = dict(re.findall(r"`(\w+)` \((`\w+`(?:/`\w+`)+)\)", cell))
    values = {v for vs in choices.values() for v in re.findall(r"`(\w+)`", vs)}
    names = set(re.findall(r"`(\w+)`", cell)) - values
    assert names <= PARAMETERS[name], sorted(names - PARAMETERS[name])
    for key, vs in choices.items():
        for v in re.findall(r"`(\w+)`", vs):
            make_controller(name, **{key: v})


def test_the_scenarios_page_lists_every_set_name():
    """Asserts the list of --set names in docs/scenarios.md is exactly scenarios.params.PARAMS."""
    start = SCENARIOS_MD.index("`--set` names (see `list` for ranges):")
    text = SCENARIOS_MD[start:SCENARIOS_MD.index("plus `controller.*`", start)]
    listed = {re.sub(r"=.*", "", n) for n in re.findall(r"`([^`]+)`", text)} - {"--set", "list"}
    assert listed == {p.name for p in PARAMS}


def test_the_builtin_scenario_table_lists_every_scenario_file():
    """Asserts the built-in scenarios table names exactly the files of scenarios/builtin/."""
    files = {p.stem for p in (ROOT / "scenarios" / "builtin").glob("*.toml")}
    start = SCENARIOS_MD.index("## Built-in scenarios")
    table = SCENARIOS_MD[start:SCENARIOS_MD.index("\n\n", SCENARIOS_MD.index("|", start))]
    assert set(re.findall(r"^\| `([\w-]+)` \|", table, flags=re.MULTILINE)) == files


def test_the_benchmark_page_lists_every_task_id():
    """Asserts the task table and the leaderboard of docs/benchmark.md cover the registered ids."""
    from wheelchair_env.tasks import TASK_IDS

    text = (DOCS / "benchmark.md").read_text(encoding="utf-8")
    rows = set(re.findall(r"^\| `(Wheelchair\w+-v\d+)` \|", text, flags=re.MULTILINE))
    boards = set(re.findall(r"^### (Wheelchair\w+-v\d+)$", text, flags=re.MULTILINE))
    assert rows == boards == set(TASK_IDS)


def test_the_controllers_page_example_runs():
    """Asserts the python block of docs/controllers.md runs (its loop shortened)."""
    (code,) = re.findall(r"^```python\n(.*?)^```$", CONTROLLERS_MD, flags=re.MULTILINE | re.DOTALL)
    assert "range(5000)" in code
    exec(compile(code.replace("range(5000)", "range(20)"), "docs/controllers.md", "exec"),
         {"__name__": "docs"})


@pytest.mark.parametrize("page", PAGES, ids=lambda p: p.name)
def test_relative_links_in_the_docs_exist(page):
    """Asserts that every relative link of README, CONTRIBUTING and docs/ points at a file."""
    text = page.read_text(encoding="utf-8")
    for target in re.findall(r"\]\(([^)#:]+)(?:#[^)]*)?\)", text):
        assert (page.parent / target).exists(), f"{page.name}: {target}"


def test_env_api_has_one_home():
    """Asserts the old ENV_API page is gone (merged into docs/env.md) and no page links to it."""
    assert not (DOCS / "ENV_API.md").exists()
    for page in PAGES:
        assert "ENV_API.md" not in page.read_text(encoding="utf-8"), page.name


def _scenario_command_lines() -> list[str]:
    blocks = re.findall(r"^```bash\n(.*?)^```$", SCENARIOS_MD, flags=re.MULTILINE | re.DOTALL)
    return [line.split("#")[0].strip() for b in blocks for line in b.splitlines()
            if line.startswith("wheelchair-testbed ")]


@pytest.mark.parametrize("line", _scenario_command_lines())
def test_scenario_page_command_lines_parse(line):
    """Asserts that each command line of docs/scenarios.md is accepted by the CLI's parser."""
    import shlex

    from scenarios.cli import build_parser

    build_parser().parse_args(shlex.split(line)[1:])
