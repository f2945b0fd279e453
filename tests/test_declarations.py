"""Registration in code: the ``@controller`` decorator, and a file's declarations learned in a child process."""

import dataclasses
import json
import pathlib
import pickle
import re
import subprocess
import sys
import textwrap

import pytest

from furuta_bench.commands.cli import main
from furuta_bench.core.errors import ConfigError
from furuta_bench.core.options import option
from furuta_bench.execution import declarations
from furuta_bench.execution.controller_specs import resolve_controller
from furuta_bench.execution.declarations import controller_declarations, file_declarations
from furuta_bench.execution.registry import load_controller
from furuta_bench.interfaces import RegisteredController, Supports, controller, declared_controllers, supports_of
from furuta_bench.testing import check_controller, default_context


@dataclasses.dataclass(frozen=True)
class GainSettings:
    k: float = option(2.0, "gain, V/rad", low=0.0)
    solver: str = option("daqp", "which solver")


@dataclasses.dataclass(frozen=True)
class OtherSettings:
    horizon: int = option(20, "horizon, steps", low=1, high=400)


class Built:
    def __init__(self, context, settings=None):
        self.context, self.settings = context, settings

    def reset(self):
        pass

    def step(self, y, t):
        return 0.0


def context(**options):
    return dataclasses.replace(default_context("qube"), options=options)


# --- the decorator ----------------------------------------------------------------------------------


def test_the_decorator_registers_a_function_and_returns_it_unchanged():
    def build(context, settings):
        """A test controller built by a function.

        More detail."""
        return Built(context, settings)

    returned = controller("t_function", settings=GainSettings, supports=Supports(devices=("qube",), tasks=("balance", "swingup")))(build)
    assert returned is build
    entry = declared_controllers()["t_function"]
    assert isinstance(entry, RegisteredController) and entry.build is build and entry.module == __name__
    # the contract the judge's consumers read
    assert entry.settings_type is GainSettings and supports_of(entry) == Supports(devices=("qube",), tasks=("balance", "swingup"))
    assert entry.__doc__.startswith("A test controller built by a function.") and entry.summary == "A test controller built by a function."
    built = entry(context(k=3, solver="osqp"))
    assert isinstance(built, Built) and built.settings == GainSettings(k=3.0, solver="osqp") and isinstance(built.settings.k, float)
    assert entry(context()).settings == GainSettings()


def test_the_decorator_on_a_class_returns_the_class_and_stacks_several_names():
    @controller("t_class_a", settings=GainSettings, doc="The class with gains.")
    @controller("t_class_b", settings=OtherSettings)
    class Stacked(Built):
        """The stacked class."""

    assert isinstance(Stacked, type) and Stacked.__name__ == "Stacked"
    assert isinstance(Stacked(None, None), Stacked)  # still usable as a class
    a, b = declared_controllers()["t_class_a"], declared_controllers()["t_class_b"]
    assert a.build is b.build is Stacked
    assert (a.settings_type, b.settings_type) == (GainSettings, OtherSettings)
    assert (a.summary, b.summary) == ("The class with gains.", "The stacked class.")
    built = b(context(horizon=40.0))
    assert isinstance(built, Stacked) and built.settings.horizon == 40 and isinstance(built.settings.horizon, int)


def test_options_are_coerced_and_rejected_in_one_line():
    factory = load_controller("lqr")
    assert factory(context(r=2.0)).settings.r == 2.0
    with pytest.raises(ConfigError) as raised:
        factory(context(r=-1.0))
    assert str(raised.value) == "controller lqr: ctrl.r: expected a real number > 0, got -1"
    with pytest.raises(ConfigError, match=r"^controller lqr: unknown option\(s\) ctrl.horizon; options: ctrl.q_alpha, ") as raised:
        factory(context(horizon=3))
    assert "\n" not in str(raised.value)


def test_without_settings_the_build_gets_the_context_as_it_is():
    seen = []

    @controller("t_no_settings")
    def build(context):
        seen.append(dict(context.options))
        return Built(context)

    entry = declared_controllers()["t_no_settings"]
    assert entry.settings_type is None and entry.supports == Supports()
    entry(context(anything="goes"))
    assert seen == [{"anything": "goes"}]


def test_a_name_declared_twice_is_refused_and_a_reimport_is_not():
    @controller("t_twice")
    def first(context):
        return Built(context)

    def second(context):
        return Built(context)

    with pytest.raises(ConfigError, match=r"controller 't_twice' is declared twice: by .*first \(in .*\) and by .*second \(in .*\)"):
        controller("t_twice")(second)
    assert declared_controllers()["t_twice"].build is first
    # the same module imported again (a reload, a file loaded twice) replaces its own declaration
    source = "from furuta_bench.interfaces import controller\n@controller('t_reimported')\ndef build(context):\n    return None\n"
    for _ in range(2):
        namespace = {"__name__": "t_reimported_module"}
        exec(compile(source, "t_reimported_module.py", "exec"), namespace)
    assert declared_controllers()["t_reimported"].build is namespace["build"]


@pytest.mark.parametrize("name", ["", "1st", "my-mpc", "with space", "_private", "a.b", "file.py:x", 3])
def test_a_bad_name_is_refused_on_the_decorators_line(name):
    with pytest.raises(ValueError, match=r"controller name .*: expected letters, digits and _, starting with a letter"):
        controller(name)


def test_bad_declarations_are_refused():
    @dataclasses.dataclass(frozen=True)
    class Required:
        k: float = dataclasses.field(metadata={"doc": "no default"})

    with pytest.raises(TypeError, match="settings must be a settings dataclass"):
        controller("t_bad", settings=GainSettings())
    with pytest.raises(TypeError, match="every option needs a default; k has none"):
        controller("t_bad", settings=Required)
    with pytest.raises(TypeError, match="supports must be a furuta_bench.interfaces.Supports"):
        controller("t_bad", supports=("qube",))
    with pytest.raises(TypeError, match="decorate the build function or class"):
        controller("t_bad")(42)
    assert "t_bad" not in declared_controllers()


def test_a_registered_controller_pickles_by_reference_to_its_build():
    factory = load_controller("lqr")
    copy = pickle.loads(pickle.dumps(factory))
    assert copy == factory and copy.__doc__ == factory.__doc__ and copy.build is factory.build


# --- a file's declarations, learned in a child process ------------------------------------------------

TWO_CONTROLLERS = '''
"""Two controllers in a file of one's own."""
import dataclasses
import os

from furuta_bench.core.options import option
from furuta_bench.interfaces import Supports, controller

print("garbage on stdout from the top level")
os.write(1, b"more garbage, on fd 1\\n")


@dataclasses.dataclass(frozen=True)
class Gains:
    k_alpha: float = option(35.0, "pendulum gain, V/rad", low=0.0)
    clip: bool = option(True, "clip to the amplifier")
    mode: str = option("pd", "which law")


class StateFeedback:
    def __init__(self, context, settings):
        self.limit, self.settings = context.voltage_limit, settings

    def reset(self):
        pass

    def step(self, y, t):
        theta, alpha, dtheta, dalpha = y
        u = 2.0 * theta - self.settings.k_alpha * alpha + 1.5 * dtheta - 3.0 * dalpha
        return max(-self.limit, min(self.limit, u)) if self.settings.clip else u


@controller("file_feedback", settings=Gains, supports=Supports(devices=("qube", "srv02")))
def feedback(context, settings):
    """State feedback u = -K y from a file.

    Not part of the summary."""
    return StateFeedback(context, settings)


@controller("file_zero", supports=Supports(tasks=("balance", "swingup")))
class Zero:
    """Always 0 V, from a file."""

    def __init__(self, context):
        pass

    def reset(self):
        pass

    def step(self, y, t):
        return 0.0
'''


@pytest.fixture
def two_controllers(tmp_path):
    path = tmp_path / "mine.py"
    path.write_text(TWO_CONTROLLERS)
    return path


def test_a_files_declarations_come_from_a_child_process_and_leave_no_pycache(two_controllers):
    found = file_declarations(two_controllers)
    assert [d.name for d in found] == ["file_feedback", "file_zero"]
    feedback, zero = found
    assert feedback.summary == "State feedback u = -K y from a file." and zero.summary == "Always 0 V, from a file."
    assert feedback.supports == Supports(devices=("qube", "srv02")) and zero.supports == Supports(tasks=("balance", "swingup"))
    assert [(o.name, o.type_text, o.default, o.doc) for o in feedback.options] == [
        ("k_alpha", "float >= 0", 35.0, "pendulum gain, V/rad"),
        ("clip", "bool", True, "clip to the amplifier"),
        ("mode", "str", "pd", "which law"),
    ]
    assert zero.options is None
    assert sorted(p.name for p in two_controllers.parent.iterdir()) == ["mine.py"]  # no __pycache__ beside it
    assert not any(getattr(m, "__file__", None) == str(two_controllers) for m in list(sys.modules.values()))  # it never ran in this process
    # list --controller FILE.py[:NAME]
    assert controller_declarations(str(two_controllers)) == found
    assert controller_declarations(f"{two_controllers}:file_zero") == [zero]
    with pytest.raises(ConfigError, match=r"mine.py has no 'nope' \(it declares file_feedback, file_zero\)"):
        controller_declarations(f"{two_controllers}:nope")


def test_a_registered_name_and_a_module_are_described_too():
    (lqr,) = controller_declarations("lqr")
    assert lqr.summary == "LQR with the reference feed-forward gain (no integral state)." and lqr.options[0].name == "q_theta"
    assert controller_declarations("furuta_controllers.lqr:lqr_integral")[0].options[-1].default == 2.0
    (learned,) = controller_declarations("furuta_controllers.learned:make_learned")  # a factory object, not registered
    assert learned.name == "learned" and [o.name for o in learned.options] == ["policy"]


@pytest.mark.parametrize(
    ("top_level", "message"),
    [
        ("raise SystemExit(0)\n", r"its top level exited \(SystemExit: 0\)"),
        ("import sys\nsys.exit(3)\n", r"its top level exited \(SystemExit: 3\)"),
        ("import os\nos._exit(7)\n", r"exited with code 7 and no reply"),
        ("import os\nos._exit(0)\n", r"exited with code 0 and no reply"),
        ("raise KeyboardInterrupt\n", r"importing it failed: KeyboardInterrupt"),
        ('raise RuntimeError("broken\\nover two lines")\n', r"failed: RuntimeError: broken over two lines"),
        ("while True:\n    pass\n", r"took longer than 3 s"),
        ("import time\ntime.sleep(600)\n", r"took longer than 3 s"),
    ],
)
def test_a_file_that_raises_exits_or_hangs_is_one_line_naming_it(tmp_path, top_level, message):
    path = tmp_path / "bad.py"
    path.write_text(top_level)
    with pytest.raises(ConfigError, match=message) as raised:
        file_declarations(path, timeout=3.0)
    text = str(raised.value)
    assert text.startswith(f"{path}: ") and "\n" not in text and "Traceback" not in text
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.py"]


def test_a_missing_file_and_an_unreadable_reply_are_one_line(tmp_path, monkeypatch):
    with pytest.raises(ConfigError, match=r"missing.py: no such file"):
        file_declarations(tmp_path / "missing.py")
    real = subprocess.Popen
    for reply in ("{not json", "[1, 2]", '{"declarations": [{"name": "x"}]}'):

        def garbage(command, reply=reply, **kwargs):
            return real([sys.executable, "-c", f"import sys; sys.stdout.write({reply!r})"], **kwargs)

        monkeypatch.setattr(declarations.subprocess, "Popen", garbage)
        with pytest.raises(ConfigError, match=r"x.py: unreadable reply from the process reading its declarations") as raised:
            file_declarations("x.py")
        assert "\n" not in str(raised.value)


# --- FILE.py:NAME and FILE.py in the run path (imported in process, for now) -----------------------------


def test_run_takes_a_files_registered_name_and_the_file_alone(two_controllers, tmp_path):
    spec = f"{two_controllers}:file_feedback"
    out = tmp_path / "out"
    argv = ["run", "--plant", "qube", "--scenario", "balance-v1", "--controller", spec, "--set", "duration=0.5", "--set", "ctrl.k_alpha=30"]
    assert main([*argv, "--out", str(out)]) in (0, 1)
    (folder,) = [p for p in out.iterdir() if p.is_dir()]
    metrics = json.loads((folder / "metrics.json").read_text())
    assert metrics["controller"] == spec and metrics["status"] == "completed"
    resolved = resolve_controller(spec)
    assert resolved.factory.name == "file_feedback" and resolved.source_sha256 is not None
    assert resolved.factory(context(k_alpha=30)).settings.k_alpha == 30.0
    assert resolve_controller(f"{two_controllers}:Zero").factory.name == "file_zero"  # the decorated class, by its attribute name
    with pytest.raises(ConfigError, match=r"the file declares file_feedback, file_zero; name one"):
        resolve_controller(str(two_controllers))
    single = tmp_path / "single.py"  # another file: its names must differ (one process, one registry)
    one = TWO_CONTROLLERS.replace('@controller("file_zero", supports=Supports(tasks=("balance", "swingup")))\n', "")
    single.write_text(one.replace("file_", "single_"))
    assert resolve_controller(str(single)).factory.name == "single_feedback"
    argv = ["run", "--plant", "qube", "--scenario", "balance-v1", "--controller", str(single), "--set", "duration=0.3", "--out", str(out)]
    assert main(argv) in (0, 1)
    assert not (tmp_path / "__pycache__").exists() and not (two_controllers.parent / "__pycache__").exists()  # the run path writes none either


def test_a_file_without_declarations_still_runs_its_plain_factory(tmp_path):
    path = tmp_path / "plain.py"
    path.write_text(textwrap.dedent(TWO_CONTROLLERS).replace("@controller(", "# @controller("))
    assert file_declarations(path) == []
    with pytest.raises(ConfigError, match=r"plain.py: the file declares no controller \(@controller\); name its factory: .*plain.py:FACTORY$"):
        controller_declarations(str(path))
    with pytest.raises(ConfigError, match=r"the file declares no controller \(@controller\); name its factory"):
        resolve_controller(str(path))
    factory = resolve_controller(f"{path}:Zero").factory
    assert not isinstance(factory, RegisteredController) and type(factory(context())).__name__ == "Zero"


def test_the_documented_own_controller_declares_and_runs(tmp_path):
    usage = (pathlib.Path(__file__).resolve().parents[1] / "docs" / "usage.md").read_text(encoding="utf-8")
    example = re.search(r"```python\n(.*?)```", usage[usage.index("**Your own controller**") :], re.S).group(1)
    path = tmp_path / "my_controller.py"
    path.write_text(example)
    (declared,) = file_declarations(path)
    assert declared.name == "my_feedback" and [o.name for o in declared.options] == ["k_alpha"]
    assert declared.supports.devices == ("qube", "srv02")
    factory = resolve_controller(str(path)).factory
    check_controller(factory, context(k_alpha=30.0))
