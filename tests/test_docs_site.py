"""The documentation site builds with ``mkdocs build --strict``: every page in the nav exists, no link or
API reference (mkdocstrings, from the docstrings) is broken."""

import os
import pathlib
import subprocess
import sys

ROOT = pathlib.Path(__file__).resolve().parent.parent


def test_the_site_builds_strictly(tmp_path):
    env = dict(os.environ, NO_MKDOCS_2_WARNING="1")
    done = subprocess.run(
        [sys.executable, "-m", "mkdocs", "build", "--strict", "--site-dir", str(tmp_path / "site")],
        cwd=ROOT,
        capture_output=True,
        text=True,
        env=env,
        timeout=600,
    )
    assert done.returncode == 0, done.stderr[-3000:]
    api = (tmp_path / "site" / "api" / "index.html").read_text(encoding="utf-8")
    assert "check_controller" in api and "ControllerContext" in api  # the API pages were made from the docstrings
    assert (tmp_path / "site" / "controllers" / "index.html").is_file()


def test_every_doc_is_in_the_site_nav():
    import yaml

    nav = yaml.safe_load((ROOT / "mkdocs.yml").read_text(encoding="utf-8"))["nav"]

    def pages(entries):
        for entry in entries:
            for value in entry.values():
                yield from pages(value) if isinstance(value, list) else [value]

    assert set(pages(nav)) == {p.name for p in (ROOT / "docs").glob("*.md")}
