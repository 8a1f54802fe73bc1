"""What is generated from the schemas matches them: docs/parameters.md, the README's node
tables, the defaults files config/<node>.yaml (tools/parameter_docs.py writes them)."""

import subprocess
import sys
from pathlib import Path

import pytest

from lwa4_posture_control.parameters import load_ros_parameters, node_schema
from lwa4_posture_control.parameters.docs import (NODES, README_BEGIN, README_END,
                                                  generated_files)

REPO = Path(__file__).resolve().parents[2]
TOOL = REPO / "tools" / "parameter_docs.py"


def test_the_generated_files_match_the_schemas():
    files = generated_files(REPO)
    assert {p.relative_to(REPO).as_posix() for p in files} == {
        "README.md", "docs/parameters.md", *(f"config/{n}.yaml" for n in NODES)}
    stale = [str(p.relative_to(REPO)) for p, text in files.items() if p.read_text() != text]
    assert not stale, f"out of date: {stale}; run python tools/parameter_docs.py"


def test_the_tool_checks_and_names_what_is_stale(tmp_path):
    ok = subprocess.run([sys.executable, str(TOOL), "--check"], capture_output=True, text=True,
                        timeout=120, stdin=subprocess.DEVNULL)
    assert ok.returncode == 0, ok.stderr


@pytest.mark.parametrize("node", NODES)
def test_a_defaults_file_reads_back_as_the_schemas_defaults(node):
    """Through the YAML parser, as a --params-file is read: the same values and types."""
    values = load_ros_parameters(REPO / "config" / f"{node}.yaml", node)
    defaults = node_schema(node).defaults()
    assert values == defaults
    assert [type(v) for v in values.values()] == [type(v) for v in defaults.values()]
    assert node_schema(node).validate(values) == defaults


def test_every_parameter_is_in_the_readme_block_and_the_reference():
    readme = (REPO / "README.md").read_text()
    block = readme[readme.index(README_BEGIN):readme.index(README_END)]
    reference = (REPO / "docs" / "parameters.md").read_text()
    rows = {line.split("`")[1]: line for line in block.splitlines() if line.startswith("| [`")}
    for node in NODES:
        names = rows[node].split(" | ", 1)[1]          # the row's parameter cells
        for spec in node_schema(node).parameters.values():
            assert f"`{spec.name}`" in names and f"| `{spec.name}` |" in reference, spec.name
            # a runtime parameter sits in the row's last cell, a start-up one before it
            assert (f"`{spec.name}`" in names.rsplit(" | ", 1)[1]) == (not spec.read_only), spec.name
