"""The parts of the generated docs, one module per doc (``benchmarks/regenerate_docs.py`` collects them).

A module here exposes ``PARTS``: a tuple of :class:`Part`. A part makes one piece of text: a whole file, or the
block between ``<!-- BEGIN name -->`` and ``<!-- END name -->`` of a hand-written doc, so the prose around a
number can stay hand-written while the number itself is regenerated.

A part whose numbers come from a slow study (minutes) splits it in two: ``study()`` runs the measurement and
returns a JSON-ready dict, committed as ``docs/data/<part name>.json``; ``make(check)`` renders the text from that
committed JSON (fast, so the default test run checks it). ``python benchmarks/regenerate_docs.py`` runs the studies
and then renders; ``--render-only`` renders from the committed data; ``--check`` never runs a study.
"""

from __future__ import annotations

import dataclasses
import importlib
import json
import pathlib
import pkgutil
from collections.abc import Callable

ROOT = pathlib.Path(__file__).resolve().parent.parent.parent
DOCS = ROOT / "docs"
DATA = DOCS / "data"


@dataclasses.dataclass(frozen=True)
class Part:
    """One generated piece of text: a whole file (``block=None``), or the block ``<!-- BEGIN block -->`` ... ``<!-- END block -->``."""

    name: str
    path: pathlib.Path
    block: str | None
    make: Callable[[bool], str]
    """Makes the text; given True when only checking (nothing may be written then)."""
    checked_by_tests: bool
    about: str
    study: Callable[[], dict] | None = None
    """The slow measurement behind ``make``, if any: its result is committed as :func:`data_path`."""

    @property
    def data_path(self) -> pathlib.Path:
        return DATA / f"{self.name}.json"


def load_data(name: str) -> dict:
    """A study's committed result (``docs/data/<name>.json``); a missing file names the command that makes it."""
    path = DATA / f"{name}.json"
    if not path.exists():
        raise SystemExit(f"{path.relative_to(ROOT)} is missing: python benchmarks/regenerate_docs.py --part {name}")
    return json.loads(path.read_text(encoding="utf-8"))


def save_data(part: Part, data: dict) -> None:
    """Writes a study's result atomically (sorted keys, so a rerun with equal numbers changes no byte)."""
    part.data_path.parent.mkdir(parents=True, exist_ok=True)
    tmp = part.data_path.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(data, indent=1, sort_keys=True) + "\n", encoding="utf-8")
    tmp.replace(part.data_path)


def discover() -> tuple[Part, ...]:
    """Every module's ``PARTS``, in module-name order."""
    parts: list[Part] = []
    for info in sorted(pkgutil.iter_modules(__path__), key=lambda m: m.name):
        module = importlib.import_module(f"{__name__}.{info.name}")
        parts.extend(getattr(module, "PARTS", ()))
    return tuple(parts)
