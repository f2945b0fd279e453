"""Packaging promises: MJCF ships inside the package; the judge never imports the contestants."""

import pathlib
import subprocess
import sys

import furuta_bench
from furuta_bench.devices import device_names
from furuta_bench.devices.mjcf import model_path


def test_mjcf_files_ship_with_the_package():
    package_dir = pathlib.Path(furuta_bench.__file__).parent
    for plant in device_names():
        path = model_path(plant)
        assert path.is_file()
        assert (path.parent / "common" / "scene.xml").is_file()
        assert path.parent == package_dir / "models"  # the src/ layout: the same place installed and editable


def test_import_furuta_bench_does_not_import_controllers_or_rerun():
    code = (
        "import sys, furuta_bench.sim.fidelity.furuta, furuta_bench.commands.cli;"
        " print(sorted(m for m in ('furuta_controllers', 'rerun') if m in sys.modules))"
    )
    result = subprocess.run([sys.executable, "-P", "-c", code], capture_output=True, text=True, check=True)
    assert result.stdout.strip() == "[]"


def test_controllers_package_imports_as_furuta_controllers():
    import furuta_controllers

    assert pathlib.Path(furuta_controllers.__file__).parent.name == "furuta_controllers"
