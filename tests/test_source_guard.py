"""Importing the uninstalled source tree by accident fails with one clear line."""

import shutil
import subprocess
import sys

import furuta_bench._source_guard as source_guard
from furuta_bench._source_guard import check_installed


def test_the_installed_package_passes():
    check_installed()  # furuta_bench.models is importable here (editable or wheel install)


def fake_source_tree(tmp_path, *, with_models: bool):
    """A furuta_bench folder whose __init__ runs the guard first, as the real one does."""
    package = tmp_path / "furuta_bench"
    package.mkdir()
    shutil.copy(source_guard.__file__, package / "_source_guard.py")
    (package / "__init__.py").write_text("from furuta_bench._source_guard import check_installed\ncheck_installed()\n")
    if with_models:
        (package / "models").mkdir()
        (package / "models" / "__init__.py").write_text("")
    return package


def import_without_site_packages(tmp_path):
    # -S: no site-packages, so no installed or editable furuta_bench can answer for models.
    return subprocess.run([sys.executable, "-S", "-c", "import furuta_bench"], cwd=tmp_path, capture_output=True, text=True, check=False, timeout=60)


def test_the_bare_source_tree_names_itself_and_the_fix_in_one_line(tmp_path):
    package = fake_source_tree(tmp_path, with_models=False)
    result = import_without_site_packages(tmp_path)
    assert result.returncode == 1
    last = result.stderr.strip().splitlines()[-1]
    assert last.startswith(f"ImportError: furuta_bench imported from the source tree at {package.resolve()} without installing it: ")
    assert "pip install -e ." in last and ".venv/bin/python" in last


def test_a_tree_with_its_models_imports(tmp_path):
    fake_source_tree(tmp_path, with_models=True)
    result = import_without_site_packages(tmp_path)
    assert result.returncode == 0, result.stderr
