"""Controller discovery: the built-in catalog, third-party catalogs and per-name entry points; one broken one never takes the others down."""

import importlib
import importlib.metadata
import json
import pkgutil
import re
import subprocess
import sys

import pytest

import furuta_controllers
from furuta_bench.core.errors import ConfigError
from furuta_bench.execution import registry
from furuta_bench.execution.registry import (
    ENTRY_POINT_GROUP,
    MODULES_GROUP,
    controller_names,
    controller_statuses,
    load_controller,
)
from furuta_bench.interfaces import RegisteredController, declared_controllers
from furuta_controllers.catalog import CONTROLLERS

BUILT_IN = {
    "zero", "lqr", "lqr_integral", "lqr_kalman", "pid", "energy_swingup", "swingup_lqr", "lifted_mpc", "lifted_mpc_integral",
    "lifted_mpc_compensated", "mpc", "mpc_osqp", "mpc_osqp_sparse", "mpc_disturbance", "tvmpc_case_a", "tvmpc_case_b", "nmpc",
    "nmpc_ipopt", "disk_pid", "disk_lqr", "disk_mpc", "disk_mpc_seed003", "nxt_servo_lqr", "nxt_mpc", "nxt_cascade_pid",
    "nxt_single_pid", "ars_balance", "ars_swingup", "gp_mpc", "eic",
}  # fmt: skip

PLUGIN_DECORATED = '''
from furuta_bench.interfaces import controller


@controller("third_decorated")
def build(context):
    """A third-party controller declared with the decorator."""
'''

PLUGIN_CATALOG = """
CONTROLLERS = {"cat_good": "plugin_cat_controllers", "cat_broken": "plugin_raises", "cat_liar": "plugin_cat_controllers"}
"""

PLUGIN_CAT_CONTROLLERS = '''
from furuta_bench.interfaces import controller


@controller("cat_good")
def build(context):
    """A controller a third-party catalog lists."""
'''


@pytest.fixture
def extra_entry_points(monkeypatch, tmp_path):
    """Register extra entry points (name -> value) beside the installed ones, for one test; ``catalogs`` go to the catalog group."""
    (tmp_path / "plugin_raises.py").write_text('raise RuntimeError("plugin is broken\\nsecond line of detail")\n')
    (tmp_path / "plugin_exits.py").write_text("import sys\nsys.exit(3)\n")
    (tmp_path / "plugin_good.py").write_text('def make(context):\n    """A third-party controller that loads."""\n')
    (tmp_path / "plugin_decorated.py").write_text(PLUGIN_DECORATED)
    (tmp_path / "plugin_catalog.py").write_text(PLUGIN_CATALOG)
    (tmp_path / "plugin_cat_controllers.py").write_text(PLUGIN_CAT_CONTROLLERS)
    monkeypatch.syspath_prepend(str(tmp_path))
    real = importlib.metadata.entry_points

    def install(pairs, catalogs=()):
        extra = {
            ENTRY_POINT_GROUP: [importlib.metadata.EntryPoint(name=n, value=v, group=ENTRY_POINT_GROUP) for n, v in pairs],
            MODULES_GROUP: [importlib.metadata.EntryPoint(name=n, value=v, group=MODULES_GROUP) for n, v in catalogs],
        }

        def entry_points(**selection):
            return [*real(**selection), *extra.get(selection.get("group"), [])]

        monkeypatch.setattr(registry.importlib.metadata, "entry_points", entry_points)

    return install


def test_every_built_in_controller_loads():
    statuses = controller_statuses()
    assert BUILT_IN <= set(statuses)
    assert list(statuses) == controller_names()
    broken = {name: s.error for name, s in statuses.items() if s.broken}
    assert broken == {}
    assert statuses["lqr"].factory is load_controller("lqr")
    assert statuses["lqr"].distribution == "furuta-bench" and statuses["lqr"].target == "furuta_controllers.lqr:lqr"
    assert isinstance(statuses["lqr"].factory, RegisteredController) and statuses["lqr"].factory.name == "lqr"


def test_all_thirty_built_in_controllers_are_listed_with_their_summaries():
    statuses = controller_statuses()
    assert set(statuses) >= BUILT_IN and len(BUILT_IN) == 30 and set(CONTROLLERS) == BUILT_IN
    assert all(statuses[name].summary and not statuses[name].broken for name in BUILT_IN)
    assert {name: statuses[name].target for name in BUILT_IN} == {name: f"{module}:{name}" for name, module in CONTROLLERS.items()}


def test_the_catalog_table_and_the_decorators_agree():
    """The decorators are the declarations; the catalog only says where they are, so ``list`` needs no import."""
    for info in pkgutil.walk_packages(furuta_controllers.__path__, "furuta_controllers."):
        importlib.import_module(info.name)
    declared = {name: entry.module for name, entry in declared_controllers().items() if entry.module.split(".")[0] == "furuta_controllers"}
    assert declared == CONTROLLERS


def test_loading_one_controller_imports_only_its_module():
    code = (
        "import sys\n"
        "from furuta_bench.execution.registry import controller_names, load_controller\n"
        "assert len(controller_names()) >= 30\n"
        "load_controller('zero')\n"
        "print(sorted(m for m in sys.modules if m.startswith('furuta_controllers')))\n"
    )
    result = subprocess.run([sys.executable, "-P", "-c", code], capture_output=True, text=True, check=True)
    assert result.stdout.split() == ["['furuta_controllers',", "'furuta_controllers.baseline',", "'furuta_controllers.catalog']"]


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
    assert len(statuses) == len(BUILT_IN) + 2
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


def test_a_per_name_entry_point_may_point_at_a_decorated_controller(extra_entry_points):
    extra_entry_points([("third_decorated", "plugin_decorated:build")])
    factory = load_controller("third_decorated")
    assert isinstance(factory, RegisteredController) and factory.name == "third_decorated"
    assert controller_statuses()["third_decorated"].summary == "A third-party controller declared with the decorator."


def test_a_third_party_catalog_adds_its_controllers_and_its_broken_ones_stay_apart(extra_entry_points):
    extra_entry_points([], catalogs=[("plugin", "plugin_catalog"), ("broken_catalog", "plugin_raises"), ("missing_catalog", "no_such_catalog_xyz")])
    statuses = controller_statuses()
    assert (
        statuses["cat_good"].summary == "A controller a third-party catalog lists."
        and statuses["cat_good"].target == "plugin_cat_controllers:cat_good"
    )
    assert statuses["cat_broken"].error == "RuntimeError: plugin is broken second line of detail"
    assert statuses["cat_liar"].error == "LookupError: plugin_cat_controllers declares no controller 'cat_liar', though its catalog says it does"
    assert statuses["broken_catalog"].error == "RuntimeError: plugin is broken second line of detail"
    assert statuses["missing_catalog"].error == "ModuleNotFoundError: No module named 'no_such_catalog_xyz'"
    assert not any(statuses[name].broken for name in BUILT_IN)
    with pytest.raises(ConfigError) as raised:
        load_controller("cat_broken")
    assert str(raised.value) == (
        "controller 'cat_broken': plugin_raises:cat_broken (catalog plugin_catalog) is broken: RuntimeError: plugin is broken second line of detail"
    )
    with pytest.raises(ConfigError, match=r"^controller 'missing_catalog': controller catalog 'no_such_catalog_xyz' is broken: ModuleNotFoundError"):
        load_controller("missing_catalog")


def test_a_name_a_catalog_and_an_entry_point_give_differently_is_refused(extra_entry_points):
    extra_entry_points([("lqr", "plugin_good:make")])
    assert "registered differently by more than one package" in controller_statuses()["lqr"].error
    with pytest.raises(ConfigError, match=r"controller 'lqr': entry point 'furuta_controllers.lqr:lqr \| plugin_good:make' is broken"):
        load_controller("lqr")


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


# -- MODULE:NAME, the documented way to run an installed module's controller ------------------------


def test_module_name_loads_the_installed_module_and_hashes_its_source():
    import hashlib
    import pathlib

    import furuta_controllers.learned
    import furuta_controllers.lqr
    from furuta_bench.execution.controller_specs import resolve_controller

    spec = resolve_controller("furuta_controllers.lqr:lqr_integral")
    assert spec.factory is load_controller("lqr_integral") and spec.name == "furuta_controllers.lqr:lqr_integral"
    assert spec.source_sha256 == hashlib.sha256(pathlib.Path(furuta_controllers.lqr.__file__).read_bytes()).hexdigest()
    assert resolve_controller("furuta_controllers.baseline:zero").factory is load_controller("zero")  # the decorated function, by its name
    assert resolve_controller("furuta_controllers.learned:make_learned").factory is furuta_controllers.learned.make_learned  # a factory object
    assert resolve_controller("furuta_controllers:lqr").factory is load_controller("lqr")  # a package finds its modules' declarations


@pytest.mark.parametrize(
    "spec, message",
    [
        ("no_such_module_here:make", "cannot import module 'no_such_module_here': ModuleNotFoundError"),
        ("furuta_controllers.lqr:no_such_factory", "furuta_controllers.lqr has no 'no_such_factory'"),
        ("furuta_controllers.lqr:__doc__", "is not callable"),
        ("furuta_controllers.lqr:not-a-name", "is not a Python name"),
        ("furuta_controllers.lqr:LQR", "'LQR' is declared as several controllers (lqr, lqr_integral): name one of them"),
        ("furuta_controllers.lqr:make_lqr", "furuta_controllers.lqr has no 'make_lqr' (it declares lqr, lqr_integral)"),
    ],
)
def test_a_bad_module_factory_is_one_line(spec, message):
    from furuta_bench.execution.controller_specs import resolve_controller

    with pytest.raises(ConfigError, match=re.escape(message)):
        resolve_controller(spec)


def test_furuta_bench_run_takes_a_module_factory(tmp_path):

    from furuta_bench.commands.cli import main

    argv = ["run", "--scenario", "qube/balance-v1", "--controller", "furuta_controllers.lqr:lqr", "--set", "duration=5", "--out", str(tmp_path)]
    assert main(argv) == 0  # balanced: the module's controller really ran
    (folder,) = [p for p in tmp_path.iterdir() if p.is_dir()]
    assert folder.name.startswith("qube__balance-v1__furuta_controllers.lqr_lqr-")
    metrics = json.loads((folder / "metrics.json").read_text())
    assert metrics["controller"] == "furuta_controllers.lqr:lqr" and metrics["success"] is True
