"""Controller discovery: one broken third-party entry point never takes the others down."""

import importlib.metadata
import json
import re

import pytest

from furuta_bench.core.errors import ConfigError
from furuta_bench.execution import registry
from furuta_bench.execution.registry import (
    ENTRY_POINT_GROUP,
    controller_names,
    controller_statuses,
    load_controller,
)

BUILT_IN = {"zero", "lqr", "lqr_integral", "lqr_kalman", "pid", "energy_swingup", "swingup_lqr", "mpc", "tvmpc_case_a", "nmpc"}


@pytest.fixture
def extra_entry_points(monkeypatch, tmp_path):
    """Register extra entry points (name -> value) beside the installed ones, for one test."""
    (tmp_path / "plugin_raises.py").write_text('raise RuntimeError("plugin is broken\\nsecond line of detail")\n')
    (tmp_path / "plugin_exits.py").write_text("import sys\nsys.exit(3)\n")
    (tmp_path / "plugin_good.py").write_text('def make(context):\n    """A third-party controller that loads."""\n')
    monkeypatch.syspath_prepend(str(tmp_path))
    real = importlib.metadata.entry_points

    def install(pairs):
        extra = [importlib.metadata.EntryPoint(name=n, value=v, group=ENTRY_POINT_GROUP) for n, v in pairs]

        def entry_points(**selection):
            found = real(**selection)
            return [*found, *extra] if selection.get("group") == ENTRY_POINT_GROUP else found

        monkeypatch.setattr(registry.importlib.metadata, "entry_points", entry_points)

    return install


def test_every_built_in_controller_loads():
    statuses = controller_statuses()
    assert BUILT_IN <= set(statuses)
    assert list(statuses) == controller_names()
    broken = {name: s.error for name, s in statuses.items() if s.broken}
    assert broken == {}
    assert statuses["lqr"].factory is load_controller("lqr")
    assert statuses["lqr"].distribution == "furuta-bench" and statuses["lqr"].target == "furuta_controllers.lqr:make_lqr"


@pytest.mark.parametrize(
    ("value", "error"),
    [
        ("no_such_module_xyz:make", "ModuleNotFoundError: No module named 'no_such_module_xyz'"),
        ("plugin_raises:make", "RuntimeError: plugin is broken second line of detail"),
        ("plugin_exits:make", "SystemExit: 3"),
        ("plugin_good:no_such_factory", "AttributeError: module 'plugin_good' has no attribute 'no_such_factory'"),
        ("math:pi", "math:pi is a float, not a callable factory"),
    ],
)
def test_a_broken_entry_point_is_listed_with_its_error_and_the_others_still_load(extra_entry_points, value, error):
    extra_entry_points([("broken", value), ("third_party", "plugin_good:make")])
    statuses = controller_statuses()
    assert statuses["broken"].broken and statuses["broken"].factory is None
    assert statuses["broken"].error == error and statuses["broken"].summary == f"broken: {error}"
    assert statuses["third_party"].summary == "A third-party controller that loads."
    assert not any(s.broken for name, s in statuses.items() if name != "broken")
    assert callable(load_controller("lqr")) and callable(load_controller("third_party"))

    with pytest.raises(ConfigError) as raised:
        load_controller("broken")
    message = str(raised.value)
    assert message == f"controller 'broken': entry point {value!r} is broken: {error}"
    assert "\n" not in message


def test_a_name_two_packages_register_differently_is_refused(extra_entry_points):
    extra_entry_points([("twice", "plugin_good:make"), ("twice", "math:sqrt"), ("same", "plugin_good:make"), ("same", "plugin_good:make")])
    statuses = controller_statuses()
    assert statuses["twice"].broken and "registered differently by more than one package" in statuses["twice"].error
    assert "plugin_good:make" in statuses["twice"].error and "math:sqrt" in statuses["twice"].error
    assert not statuses["same"].broken  # the same target twice is no conflict
    with pytest.raises(ConfigError, match="controller 'twice': entry point 'plugin_good:make | math:sqrt' is broken"):
        load_controller("twice")


def test_an_unknown_controller_lists_the_registered_ones():
    with pytest.raises(ConfigError, match=r"unknown controller 'nope'; registered controllers: .*\blqr\b"):
        load_controller("nope")


def test_furuta_bench_list_shows_a_broken_controller_and_goes_on(extra_entry_points, capsys):
    from furuta_bench.commands.cli import main

    extra_entry_points([("broken", "no_such_module_xyz:make")])
    assert main(["list"]) == 0
    out = capsys.readouterr().out
    broken = [line for line in out.splitlines() if line.split()[:1] == ["broken"]]
    assert len(broken) == 1 and "ModuleNotFoundError: No module named 'no_such_module_xyz'" in broken[0]
    assert any(line.split()[:1] == ["lqr"] for line in out.splitlines())
    assert "qube/balance-v1" in out.split("scenarios")[-1]  # the listing went on past the controllers


# -- MODULE:FACTORY, the documented way to run an installed module's controller ------------------------


def test_module_factory_loads_the_installed_module_and_hashes_its_source():
    import hashlib
    import pathlib

    import furuta_controllers.lqr
    from furuta_bench.execution.controller_specs import resolve_controller

    spec = resolve_controller("furuta_controllers.lqr:make_lqr")
    assert spec.factory is furuta_controllers.lqr.make_lqr and spec.name == "furuta_controllers.lqr:make_lqr"
    assert spec.source_sha256 == hashlib.sha256(pathlib.Path(furuta_controllers.lqr.__file__).read_bytes()).hexdigest()


@pytest.mark.parametrize(
    "spec, message",
    [
        ("no_such_module_here:make", "cannot import module 'no_such_module_here': ModuleNotFoundError"),
        ("furuta_controllers.lqr:no_such_factory", "furuta_controllers.lqr has no 'no_such_factory'"),
        ("furuta_controllers.lqr:__doc__", "is not callable"),
        ("furuta_controllers.lqr:not-a-name", "is not a Python name"),
    ],
)
def test_a_bad_module_factory_is_one_line(spec, message):
    from furuta_bench.execution.controller_specs import resolve_controller

    with pytest.raises(ConfigError, match=re.escape(message)):
        resolve_controller(spec)


def test_furuta_bench_run_takes_a_module_factory(tmp_path):

    from furuta_bench.commands.cli import main

    argv = ["run", "--scenario", "qube/balance-v1", "--controller", "furuta_controllers.lqr:make_lqr", "--set", "duration=5", "--out", str(tmp_path)]
    assert main(argv) == 0  # balanced: the module's factory really ran
    (folder,) = [p for p in tmp_path.iterdir() if p.is_dir()]
    assert folder.name.startswith("qube__balance-v1__furuta_controllers.lqr_make_lqr-")
    metrics = json.loads((folder / "metrics.json").read_text())
    assert metrics["controller"] == "furuta_controllers.lqr:make_lqr" and metrics["success"] is True
