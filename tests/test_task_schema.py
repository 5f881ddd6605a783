"""docs/tasks.md carries exactly the key table of the task schema (hot_core.tasks.schema.markdown()),
so the page cannot drift from what load_task validates; and the schema refuses a malformed file
naming the key, on every task on the task path."""
import copy
from pathlib import Path

import pytest
import yaml
from task_path import TASKS

from hot_core import task_yaml_path
from hot_core.errors import ConfigError
from hot_core.tasks import schema

DOC = Path(__file__).resolve().parents[1] / "docs" / "tasks.md"


def _tables(text: str) -> list[str]:
    """Each markdown table of the page (its consecutive '|' lines), as text."""
    out, cur = [], []
    for line in text.splitlines():
        if line.startswith("|"):
            cur.append(line)
        elif cur:
            out.append("\n".join(cur) + "\n")
            cur = []
    if cur:
        out.append("\n".join(cur) + "\n")
    return out


def test_the_docs_carry_exactly_the_schemas_table():
    tables = [t for t in _tables(DOC.read_text()) if t.startswith("| key | type |")]
    assert len(tables) == 1, "docs/tasks.md must hold one key table"
    assert tables[0] == schema.markdown(), ("docs/tasks.md's key table is not hot_core.tasks.schema.markdown(): "
                                            "regenerate it (docs/tasks.md says how)")


def test_every_key_of_the_schema_is_on_the_page():
    text = DOC.read_text()
    for at, *_ in schema._rows(schema.SCHEMA, ""):
        assert f"`{at}`" in text


@pytest.mark.parametrize("name", TASKS)
def test_an_unknown_or_mistyped_key_is_refused_naming_it(name):
    raw = yaml.safe_load(task_yaml_path(name).read_text())
    bad = copy.deepcopy(raw)
    bad["grammar"]["max_head_linkz"] = 2
    with pytest.raises(ConfigError, match=r"grammar\.max_head_linkz: unknown key"):
        schema.validate(bad, task_yaml_path(name))
    bad = copy.deepcopy(raw)
    bad["grammar"]["max_head_links"] = "two"
    with pytest.raises(ConfigError, match=r"grammar\.max_head_links: must be an integer"):
        schema.validate(bad, task_yaml_path(name))
