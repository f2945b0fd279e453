"""The generated docs are current: each part regenerated (in the pinned numeric environment) equals the committed text.

`python benchmarks/regenerate_docs.py` writes them; this test runs its `--check` for the parts the default
run can afford (machine-dependent columns marked `*` and `Machine:`/`CPU:` lines are left out).
"""

import importlib
import pathlib
import sys

import pytest

HERE = pathlib.Path(__file__).resolve().parent.parent / "benchmarks"


def _generator():
    """benchmarks/regenerate_docs.py (a script beside the other generators, not a package)."""
    if str(HERE) not in sys.path:
        sys.path.insert(0, str(HERE))
    return importlib.import_module("regenerate_docs")


GENERATOR = _generator()


@pytest.mark.parametrize("name", [p.name for p in GENERATOR.PARTS if p.checked_by_tests])
def test_the_committed_part_is_what_its_command_makes(name):
    (part,) = [p for p in GENERATOR.PARTS if p.name == name]
    difference = GENERATOR.stale(part, part.make(True))
    assert not difference, f"{part.path.name} is stale: python benchmarks/regenerate_docs.py --part {name}\n" + "\n".join(difference)


def test_the_check_sees_a_changed_number_and_ignores_timing():
    part = GENERATOR.Part("t", pathlib.Path("x"), None, lambda check: "", True, "")
    table = "| a | b (us) * |\n|---|---|\n| 1.5 | 20 |\n\nMachine: here\n"
    same = GENERATOR.deterministic(table.replace("| 20 |", "| 35 |").replace("here", "there"))
    assert GENERATOR.deterministic(table) == same
    assert GENERATOR.deterministic(table) != GENERATOR.deterministic(table.replace("1.5", "1.6"))
    moved = "| a | b | c * |\n|---|---|---|\n| - | 2 | 9 |\n"
    assert GENERATOR.deterministic(moved) != GENERATOR.deterministic(moved.replace("| - | 2 |", "| 2 | - |"))
    escaped = "| max \\|x\\| | t (us) * |\n|---|---|\n| 1 | 20 |\n"
    assert GENERATOR.deterministic(escaped) == GENERATOR.deterministic(escaped.replace("| 20 |", "| 35 |"))
    assert part.name == "t"
