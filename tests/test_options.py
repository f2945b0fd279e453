"""Typed controller settings: coercion against the declared type, bounds, one-line errors, the
option table, and every registered controller's declaration."""

from __future__ import annotations

import dataclasses
import math
from typing import Literal

import numpy as np
import pytest

from furuta_bench.core.errors import ConfigError
from furuta_bench.core.options import OptionInfo, describe_settings, format_options, option, settings_from_options, validate_settings
from furuta_bench.execution.registry import controller_names, load_controller
from furuta_bench.testing import default_context


@dataclasses.dataclass(frozen=True)
class Example:
    """One field of every supported kind."""

    enabled: bool = option(True, "a switch")
    horizon: int = option(20, "steps", low=1, high=400)
    weight: float = option(1.0, "a weight", low=0.0)
    gain: float = option(0.5, "a strictly positive gain", low=0.0, low_exclusive=True)
    offset: float = option(0.0, "an unbounded number")
    fraction: float = option(0.5, "at most one", high=1.0)
    solver: Literal["daqp", "osqp"] = option("daqp", "QP solver")
    level: Literal[1, 2, 3] = option(2, "an integer choice")
    label: str = option("plain", "free text")
    limit: float | None = option(None, "a limit, or none for the scenario's", low=0.0, low_exclusive=True)
    budget: int | None = option(None, "an optional count", low=1)


def coerce(name, value):
    return getattr(settings_from_options(Example(), {name: value}, "demo"), name)


def rejected(name, value) -> str:
    with pytest.raises(ConfigError) as error:
        settings_from_options(Example(), {name: value}, "demo")
    message = str(error.value)
    assert "\n" not in message and message.startswith(f"controller demo: ctrl.{name}: expected ")
    return message


@pytest.mark.parametrize(
    ("value", "expected"),
    [
        (True, True),
        (False, False),
        (1.0, True),
        (0.0, False),
        (1, True),
        (0, False),
        (np.bool_(True), True),
        ("true", True),
        ("FALSE", False),
        ("Yes", True),
        ("no", False),
        ("on", True),
        ("OFF", False),
        ("1", True),
        ("0", False),
    ],
)
def test_bool_accepts_booleans_one_zero_and_the_usual_words(value, expected):
    assert coerce("enabled", value) is expected


@pytest.mark.parametrize("value", [2.0, 0.5, -1, "maybe", "", "2", None])
def test_bool_rejects_anything_else(value):
    assert "expected a boolean (true/false, yes/no, on/off, 1/0)" in rejected("enabled", value)


def test_int_accepts_whole_numbers_and_returns_an_int():
    for value in (40.0, 40, np.int64(40), np.float64(40.0)):
        result = coerce("horizon", value)
        assert result == 40 and type(result) is int


@pytest.mark.parametrize("value", [40.5, "abc", "40", True, math.inf, math.nan, None])
def test_int_rejects_fractions_text_booleans_and_non_finite(value):
    assert "expected a whole number in [1, 400]" in rejected("horizon", value)


def test_int_bounds_are_inclusive_and_enforced():
    assert coerce("horizon", 1.0) == 1 and coerce("horizon", 400.0) == 400
    assert rejected("horizon", 1e6) == "controller demo: ctrl.horizon: expected a whole number in [1, 400], got 1000000"
    assert rejected("horizon", 0.0) == "controller demo: ctrl.horizon: expected a whole number in [1, 400], got 0"


def test_float_accepts_finite_real_numbers():
    assert coerce("offset", -3.25) == -3.25 and type(coerce("offset", 2)) is float
    assert coerce("weight", 0.0) == 0.0  # inclusive lower bound
    assert coerce("fraction", 1.0) == 1.0 and coerce("fraction", -7.0) == -7.0


@pytest.mark.parametrize("value", ["abc", "1.5", True, False, math.inf, -math.inf, math.nan, None])
def test_float_rejects_text_booleans_and_non_finite(value):
    assert "expected a real number" in rejected("offset", value)


def test_float_bounds_name_the_range():
    assert rejected("weight", -0.1) == "controller demo: ctrl.weight: expected a real number >= 0, got -0.1"
    assert rejected("gain", 0.0) == "controller demo: ctrl.gain: expected a real number > 0, got 0"
    assert rejected("fraction", 1.5) == "controller demo: ctrl.fraction: expected a real number <= 1, got 1.5"
    assert rejected("offset", "abc") == "controller demo: ctrl.offset: expected a real number, got 'abc'"


def test_literal_accepts_only_the_listed_values():
    assert coerce("solver", "osqp") == "osqp"
    assert rejected("solver", "OSQP") == "controller demo: ctrl.solver: expected one of 'daqp', 'osqp', got 'OSQP'"
    rejected("solver", 1.0)
    assert coerce("level", 3.0) == 3 and type(coerce("level", 3.0)) is int
    assert "expected one of 1, 2, 3" in rejected("level", 4.0)
    rejected("level", 2.5)


def test_str_accepts_text_only():
    assert coerce("label", "fancy") == "fancy"
    assert "expected text" in rejected("label", 3.0)


def test_optional_fields_take_none_or_the_inner_type():
    assert coerce("limit", None) is None and coerce("limit", "none") is None and coerce("limit", "None") is None
    assert coerce("limit", 0.3) == 0.3
    assert rejected("limit", 0.0) == "controller demo: ctrl.limit: expected a real number > 0 or none, got 0"
    assert "expected a real number > 0 or none, got 'abc'" in rejected("limit", "abc")
    assert coerce("budget", 5.0) == 5 and coerce("budget", "none") is None
    assert "expected a whole number >= 1 or none" in rejected("budget", 2.5)


def test_no_options_returns_the_defaults_and_options_replace_only_their_fields():
    defaults = Example()
    assert settings_from_options(defaults, {}, "demo") is defaults
    changed = settings_from_options(defaults, {"horizon": 30.0, "enabled": "off"}, "demo")
    assert changed == dataclasses.replace(defaults, horizon=30, enabled=False)


def test_unknown_options_list_the_known_ones():
    with pytest.raises(ConfigError) as error:
        settings_from_options(Example(), {"horizn": 3.0, "zz": 1.0}, "demo")
    message = str(error.value)
    assert message.startswith("controller demo: unknown option(s) ctrl.horizn, ctrl.zz; options: ")
    assert "ctrl.horizon" in message and "ctrl.solver" in message


def test_defaults_that_break_their_own_declaration_are_reported():
    broken = dataclasses.replace(Example(), horizon=0)
    with pytest.raises(ConfigError, match=r"controller demo: ctrl.horizon: expected a whole number in \[1, 400\], got 0"):
        validate_settings(broken, "demo")
    validate_settings(Example(), "demo")


def test_describe_gives_type_default_and_doc_of_each_option_in_order():
    infos = describe_settings(Example)
    assert [i.name for i in infos] == [f.name for f in dataclasses.fields(Example)]
    table = {i.name: i for i in infos}
    assert table["enabled"] == OptionInfo("enabled", "bool", True, "a switch")
    assert table["horizon"].type_text == "int in [1, 400]"
    assert table["weight"].type_text == "float >= 0"
    assert table["gain"].type_text == "float > 0"
    assert table["fraction"].type_text == "float <= 1"
    assert table["offset"].type_text == "float"
    assert table["solver"].type_text == "'daqp' | 'osqp'"
    assert table["limit"].type_text == "float > 0 or none" and table["limit"].default is None
    assert describe_settings(dataclasses.replace(Example(), horizon=7))[1].default == 7  # an instance shows its values


def test_format_options_prints_one_line_per_option():
    text = format_options(describe_settings(Example))
    lines = text.splitlines()
    assert len(lines) == len(dataclasses.fields(Example))
    assert lines[1].split()[:4] == ["ctrl.horizon", "int", "in", "[1,"] and "default 20" in lines[1] and lines[1].endswith("steps")
    assert "default true" in lines[0] and "default none" in lines[-1] and "default 'daqp'" in text

    @dataclasses.dataclass(frozen=True)
    class Nothing:
        pass

    assert format_options(describe_settings(Nothing)) == "  (no options)"


def test_option_needs_a_one_line_doc():
    with pytest.raises(ValueError, match="one non-empty line"):
        option(1.0, "")
    with pytest.raises(ValueError, match="one non-empty line"):
        option(1.0, "two\nlines")


# --- every registered controller ------------------------------------------------------------------

REGISTERED = controller_names()


@pytest.mark.parametrize("name", REGISTERED)
def test_every_registered_factory_declares_typed_settings_and_a_description(name):
    factory = load_controller(name)
    settings_type = getattr(factory, "settings_type", None)
    assert isinstance(settings_type, type) and dataclasses.is_dataclass(settings_type), f"{name}: no settings_type"
    assert settings_type.__dataclass_params__.frozen
    description = (factory.__doc__ or "").strip().splitlines()
    assert description and description[0].strip(), f"{name}: no one-line description"
    validate_settings(settings_type(), name)  # the defaults pass their own declaration
    for info in describe_settings(settings_type):
        assert info.doc, f"{name}: ctrl.{info.name} has no doc"
        assert info.type_text.split()[0] in ("bool", "int", "float", "str", "file") or "|" in info.type_text
        assert not (info.type_text.startswith("float") and isinstance(info.default, bool)), f"{name}: ctrl.{info.name}"


@pytest.mark.parametrize("name", REGISTERED)
def test_every_registered_factory_rejects_an_unknown_option_by_name(name):
    context = dataclasses.replace(default_context(), options={"no_such_option": 1.0})
    with pytest.raises(ConfigError, match=rf"controller {name}: unknown option\(s\) ctrl.no_such_option; options: "):
        load_controller(name)(context)


@pytest.mark.parametrize("name", [n for n in REGISTERED if n != "zero"])
def test_every_registered_factory_rejects_a_badly_typed_option_by_name(name):
    infos = describe_settings(load_controller(name).settings_type)
    if not infos:  # no options: any option is unknown
        with pytest.raises(ConfigError, match=rf"^controller {name}: unknown option"):
            load_controller(name)(dataclasses.replace(default_context(), options={"anything": 1.0}))
        return
    first = infos[0]
    context = dataclasses.replace(default_context(), options={first.name: "abc"})
    with pytest.raises(ConfigError, match=rf"^controller {name}: ctrl.{first.name}: expected .*, got 'abc'$"):
        load_controller(name)(context)


@pytest.mark.parametrize(
    "name", ["lqr", "lqr_integral", "mpc", "mpc_disturbance", "lifted_mpc", "nmpc", "tvmpc_case_a", "tvmpc_case_b", "energy_swingup"]
)
def test_the_declared_defaults_are_the_ones_the_controller_uses(name):
    factory = load_controller(name)
    controller = factory(default_context("qube"))
    assert controller.settings == factory.settings_type()


def test_typed_options_reach_the_controller_with_their_types():
    context = dataclasses.replace(default_context(), options={"horizon": 12.0, "terminal_set": "off", "theta_limit": 1.2})
    mpc = load_controller("mpc")(context)
    assert mpc.horizon == 12 and type(mpc.settings.horizon) is int
    assert mpc.settings.terminal_set is False and mpc.terminal is None and mpc.theta_limit == 1.2
    with pytest.raises(ConfigError, match=r"controller mpc: ctrl.horizon: expected a whole number in \[1, 400\], got 1000000"):
        load_controller("mpc")(dataclasses.replace(context, options={"horizon": 1e6}))
    with pytest.raises(ConfigError, match=r"controller lqr: ctrl.q_theta: expected a real number >= 0, got 'abc'"):
        load_controller("lqr")(dataclasses.replace(context, options={"q_theta": "abc"}))
    with pytest.raises(ConfigError, match=r"controller lqr: ctrl.r: expected a real number > 0, got 0"):
        load_controller("lqr")(dataclasses.replace(context, options={"r": 0.0}))


def test_lqr_kalman_takes_the_kalman_weights_with_their_prefix():
    context = dataclasses.replace(default_context(), options={"kf_r": 1e-6, "q_alpha": 30.0})
    controller = load_controller("lqr_kalman")(context)
    assert controller.controller.settings.q_alpha == 30.0
    default = load_controller("lqr_kalman")(default_context())
    assert not np.allclose(controller.observer.gain, default.observer.gain)
    with pytest.raises(ConfigError, match=r"controller lqr_kalman: ctrl.kf_r: expected a real number > 0, got -1"):
        load_controller("lqr_kalman")(dataclasses.replace(context, options={"kf_r": -1.0}))


def test_pid_gains_default_to_the_lqr_design_and_can_be_set():
    context = default_context()
    derived = load_controller("pid")(context).settings
    assert all(isinstance(getattr(derived, k), float) for k in ("kp_alpha", "kd_alpha", "kp_theta", "kd_theta", "ki_theta"))
    assert derived.ki_theta == pytest.approx(0.5 * derived.kp_theta)
    chosen = load_controller("pid")(dataclasses.replace(context, options={"kp_alpha": 30.0})).settings
    assert chosen.kp_alpha == 30.0 and chosen.kd_alpha == derived.kd_alpha


def test_swingup_lqr_names_both_angles_when_catch_exceeds_release():
    context = dataclasses.replace(default_context(), options={"catch_deg": 40.0})
    with pytest.raises(ConfigError, match=r"controller swingup_lqr: ctrl.catch_deg \(40\) must not exceed ctrl.release_deg \(30\)"):
        load_controller("swingup_lqr")(context)
    assert load_controller("swingup_lqr")(dataclasses.replace(context, options={"catch_deg": 30.0})).catch_angle == pytest.approx(math.radians(30))
