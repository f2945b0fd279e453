"""Controllers declare the devices and tasks they support; scenarios name their task."""

import pytest

from furuta_bench.commands.cli import main
from furuta_bench.core.errors import ConfigError
from furuta_bench.execution.controller_specs import check_supports, resolve_controller
from furuta_bench.execution.registry import controller_statuses
from furuta_bench.interfaces import TASKS, Supports, supports_of
from furuta_bench.sim.scenarios import builtin_scenarios, get_scenario, load_scenario_file


def test_every_registered_controller_declares_what_it_supports():
    undeclared = [name for name, status in controller_statuses().items() if not isinstance(getattr(status.factory, "supports", None), Supports)]
    assert undeclared == []


def test_every_device_has_a_controller_and_every_task_a_controller():
    declared = [supports_of(status.factory) for status in controller_statuses().values()]
    for scenario in builtin_scenarios().values():
        assert any(s.accepts_device(scenario.plant) and scenario.task in s.tasks for s in declared if s.devices is not None), scenario.id


def test_swingup_scenarios_say_so_and_the_task_is_not_part_of_the_result_key():
    assert get_scenario("qube/swingup-v1").task == "swingup"
    assert get_scenario("srv02/swingup-v1").task == "swingup"
    assert get_scenario("qube/balance-v1").task == "balance"
    import dataclasses

    balance = get_scenario("qube/balance-v1")
    relabelled = dataclasses.replace(balance, task="swingup")
    assert relabelled.spec_hash() == balance.spec_hash()
    assert relabelled.to_dict()["task"] == "swingup"


def test_a_scenario_file_with_an_unknown_task_is_one_line(tmp_path):
    path = tmp_path / "mine.toml"
    path.write_text('plant = "qube"\n[x-v1]\nduration = 1.0\ncontrol_period = 0.01\ninitial_state = {}\ntask = "juggle"\n')
    with pytest.raises(ConfigError, match=r"task: expected one of 'balance', 'swingup', got 'juggle'"):
        load_scenario_file(path)


def test_supports_validates_its_fields():
    with pytest.raises(ValueError, match="tasks"):
        Supports(tasks=("dance",))
    with pytest.raises(ValueError, match="devices"):
        Supports(devices=())
    assert Supports(devices=("qube",)).accepts_device("qube") and not Supports(devices=("qube",)).accepts_device("nxt")
    assert Supports().accepts_device("anything") and set(Supports().tasks) <= set(TASKS)


def test_a_malformed_declaration_is_a_config_error_and_none_is_the_default():
    def factory(context):
        raise AssertionError("never built")

    assert supports_of(factory) == Supports()
    factory.supports = ("qube",)
    with pytest.raises(ConfigError, match="supports must be a furuta_bench.interfaces.Supports, got tuple"):
        supports_of(factory)


def test_a_controller_on_a_device_it_does_not_declare_is_refused():
    with pytest.raises(ConfigError, match=r"controller lqr: written for device\(s\) qube, srv02, not nxt"):
        check_supports(resolve_controller("lqr"), "nxt")
    check_supports(resolve_controller("zero"), "nxt")  # any device


def test_run_refuses_it_with_one_line_and_writes_nothing(tmp_path, capsys):
    out = tmp_path / "out"
    code = main(["run", "--plant", "nxt", "--scenario", "balance-v1", "--controller", "lqr", "--out", str(out)])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and "written for device(s) qube, srv02, not nxt" in err[0]
    assert not out.exists()


def test_list_shows_what_a_controller_supports(capsys):
    assert main(["list", "--controller", "energy_swingup"]) == 0
    assert "supports: devices qube, srv02; tasks swingup" in capsys.readouterr().out


def test_robustness_refuses_a_controller_on_a_task_it_does_not_declare(tmp_path, capsys):
    out = tmp_path / "rob"
    code = main(["robustness", "--plant", "qube", "--scenario", "swingup-v1", "--controller", "lqr", "--quick", "--out", str(out)])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and "controller lqr declares the task(s) balance; qube/swingup-v1 is a swingup scenario" in err[0]
    assert not out.exists()


def test_robustness_refuses_a_controller_of_another_device(tmp_path, capsys):
    code = main(["robustness", "--plant", "qube", "--controller", "nxt_mpc", "--quick", "--out", str(tmp_path / "rob")])
    assert code == 2 and "controller nxt_mpc: written for device(s) nxt, not qube" in capsys.readouterr().err
