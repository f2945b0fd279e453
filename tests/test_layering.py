"""The layering of the three parts and of the judge's own layers, checked statically on the source and once at run time.

The judge's layers, lowest first (``LAYERS``): ``core`` (errors, options, I/O, the numeric environment; and the
contestants' contract ``furuta_bench.interfaces``), ``devices`` (one folder per device), ``sim`` (plants, the episode
loop, scenarios, metrics, fidelity), ``outputs`` (plots, recordings, videos of one episode), ``execution`` (episodes
as work: result folders, the suite, sweeps, executors, the registry), ``reporting`` (pages and comparisons from saved
results), ``gym``, ``studies``, ``commands``. A module imports only from its own layer or a lower one, wherever the
import stands (a lazy import inside a function is still a dependency); ``furuta_bench`` itself, ``__main__`` and the
public ``testing`` check sit on top.

    studies (src/furuta_bench/studies/, and the CLI on top)   drive the runner, call the estimators
      |                         |
    judge (src/furuta_bench/)     contestants (src/furuta_controllers/, imported as furuta_controllers)
                                  use only the judge's public model and contract

(a) the judge never imports the contestants or the studies; (b) the contestants never import
the studies, the runner, the suite, the CLI or the plant (they never see it); (c) ``import
furuta_bench`` loads no contestant module, and importing every contestant module loads none of
the modules of (b), even indirectly. Every ``import``, ``from ... import``, relative
import and ``importlib.import_module("...")`` / ``__import__("...")`` with a literal name
counts, wherever it stands (module level or inside a function: a lazy import is still a
dependency); a dynamic import of any other computed name fails, as the check cannot follow it
(a package importing its own submodules, ``f"{__name__}.{name}"``, is allowed: they are
scanned too; so are the loaders of modules the user names, listed in ``USER_NAMED_IMPORTS``). Failures name each offending ``file:line``.
"""

from __future__ import annotations

import ast
import dataclasses
import pathlib
import subprocess
import sys

ROOT = pathlib.Path(__file__).resolve().parents[1]
SOURCE_FOLDERS = {"furuta_bench": ROOT / "src" / "furuta_bench", "furuta_controllers": ROOT / "src" / "furuta_controllers"}

JUDGE_MAY_NOT_IMPORT = ("furuta_controllers", "furuta_bench.studies")
JUDGE_EXEMPT = ("src/furuta_bench/studies/", "src/furuta_bench/commands/")  # the studies, and the commands on top of them
CONTESTANTS_MAY_NOT_IMPORT = (
    "furuta_bench.studies",
    "furuta_bench.sim.runner",
    "furuta_bench.execution.suite",
    "furuta_bench.commands.cli",
    "furuta_bench.sim.plant",
    "furuta_bench.devices.mjcf",
)
DYNAMIC_IMPORTERS = {"import_module", "__import__"}
USER_NAMED_IMPORTS = {
    # (file, function): imports of a module the user names at run time, like the entry points of
    # furuta_bench.execution.registry: no dependency of the code itself, so no layering to check
    ("src/furuta_bench/execution/controller_specs.py", "_from_module"): "--controller MODULE:FACTORY",
    ("src/furuta_bench/execution/registry.py", "_import_declaring_module"): "the module an installed catalog names for a controller",
}


@dataclasses.dataclass(frozen=True)
class Import:
    """One import statement or call: the module (absolute dotted name), the names taken from it
    by ``from module import a, b`` (each may be a submodule), and where it stands."""

    file: str
    line: int
    module: str
    names: tuple[str, ...] = ()

    def modules(self) -> list[str]:
        """The module and every ``module.name`` it may load (``from furuta_bench import studies``)."""
        return [self.module, *(f"{self.module}.{name}" for name in self.names)]


def module_name(path: pathlib.Path, package: str, folder: pathlib.Path) -> str:
    """Dotted import name of a source file (``src/furuta_controllers/sysid/greybox.py`` ->
    ``furuta_controllers.sysid.greybox``; a package's ``__init__.py`` -> the package)."""
    parts = list(path.relative_to(folder).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join([package, *parts])


def _absolute(name: str, level: int, package: str) -> str:
    """Resolve a relative import (``level`` leading dots) against the importing package."""
    if level == 0:
        return name
    base = package.split(".")
    base = base[: len(base) - (level - 1)]
    return ".".join([*base, name] if name else base)


def _literal(node: ast.AST | None) -> str | None:
    return node.value if isinstance(node, ast.Constant) and isinstance(node.value, str) else None


def _own_submodule(node: ast.AST | None) -> bool:
    """``f"{__name__}.{...}"``: a package importing its own submodules (plugin discovery, e.g.
    ``furuta_bench.devices``); those files are in the scanned tree, so nothing is hidden."""
    if not isinstance(node, ast.JoinedStr) or len(node.values) < 2:
        return False
    head, dot = node.values[0], node.values[1]
    return (
        isinstance(head, ast.FormattedValue)
        and isinstance(head.value, ast.Name)
        and head.value.id in {"__name__", "__package__"}
        and isinstance(dot, ast.Constant)
        and str(dot.value).startswith(".")
    )


def _dynamic_import_call(node: ast.Call) -> bool:
    """``importlib.import_module(...)``, ``import_module(...)`` or ``__import__(...)``."""
    function = node.func
    if isinstance(function, ast.Attribute):
        return function.attr == "import_module"
    return isinstance(function, ast.Name) and function.id in DYNAMIC_IMPORTERS


def scan_source(source: str, file: str, module: str, is_package: bool = False) -> tuple[list[Import], list[str]]:
    """Every import in ``source`` (anywhere in the tree), and the dynamic imports whose name is
    not a literal (which no static check can follow), as ``file:line`` descriptions."""
    package = module if is_package else module.rpartition(".")[0]
    found: list[Import] = []
    unresolved: list[str] = []
    tree = ast.parse(source, filename=file)
    enclosing: dict[ast.AST, str] = {}  # node -> innermost function around it (ast.walk goes outside in)
    for function in ast.walk(tree):
        if isinstance(function, ast.FunctionDef | ast.AsyncFunctionDef):
            enclosing.update((child, function.name) for child in ast.walk(function))
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found += [Import(file, node.lineno, alias.name) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = _absolute(node.module or "", node.level, package)
            found.append(Import(file, node.lineno, base, tuple(alias.name for alias in node.names if alias.name != "*")))
        elif isinstance(node, ast.Call) and _dynamic_import_call(node):
            name = _literal(node.args[0]) if node.args else None
            anchor = next((_literal(k.value) for k in node.keywords if k.arg == "package"), None)
            if anchor is None and len(node.args) > 1:
                anchor = _literal(node.args[1])
            if name is None and _own_submodule(node.args[0] if node.args else None):
                continue
            if name is None and (file, enclosing.get(node)) in USER_NAMED_IMPORTS:
                continue
            if name is None:
                unresolved.append(f"{file}:{node.lineno}: dynamic import of a non-literal name (in {enclosing.get(node, 'module level')})")
            elif name.startswith("."):
                level = len(name) - len(name.lstrip("."))
                found.append(Import(file, node.lineno, _absolute(name.lstrip("."), level, anchor or package)))
            else:
                found.append(Import(file, node.lineno, name))
    return found, unresolved


def source_files(package: str) -> list[pathlib.Path]:
    return sorted(p for p in SOURCE_FOLDERS[package].rglob("*.py") if "__pycache__" not in p.parts)


def scan_package(package: str) -> tuple[list[Import], list[str]]:
    imports: list[Import] = []
    unresolved: list[str] = []
    for path in source_files(package):
        name = module_name(path, package, SOURCE_FOLDERS[package])
        found, dynamic = scan_source(path.read_text(encoding="utf-8"), path.relative_to(ROOT).as_posix(), name, path.name == "__init__.py")
        imports += found
        unresolved += dynamic
    return imports, unresolved


def matches(module: str, prefixes: tuple[str, ...]) -> bool:
    return any(module == prefix or module.startswith(prefix + ".") for prefix in prefixes)


def first_match(i: Import, prefixes: tuple[str, ...]) -> str | None:
    """The first module ``i`` loads that falls under one of ``prefixes``, if any."""
    return next((module for module in i.modules() if matches(module, prefixes)), None)


def violations(imports: list[Import], forbidden: tuple[str, ...], exempt: tuple[str, ...] = ()) -> list[str]:
    """``file:line: imports module`` for each import of a forbidden module, in file order."""
    found = {(i.file, i.line, first_match(i, forbidden)) for i in imports if not i.file.startswith(exempt)}
    return [f"{file}:{line}: imports {module}" for file, line, module in sorted(found) if module is not None]


def _report(problems: list[str]) -> str:
    text = "\n".join(problems)
    print(text)  # shown with -s or -rA as well as in the assertion
    return text


# -- the scanner itself: each form it must see --------------------------------------------


def test_the_scanner_sees_lazy_relative_and_string_imports():
    source = """
import importlib
from importlib import import_module
import furuta_bench.sim.runner as r
from furuta_bench import studies, core

def later():
    from furuta_controllers.lqr import LQR
    from ..runner import run
    from . import plant
    importlib.import_module("furuta_bench.execution.suite")
    import_module(".mjcf", package="furuta_bench.devices")
    __import__("furuta_controllers.mpc")
    importlib.import_module(name_from_somewhere)
    importlib.import_module(f"{__name__}.{info.name}")
"""
    found, unresolved = scan_source(source, "x/y.py", "furuta_bench.sim.tools.y")
    seen = {(module, i.line) for i in found for module in i.modules()}
    for expected in [
        ("furuta_bench.sim.runner", 4),
        ("furuta_bench.studies", 5),
        ("furuta_controllers.lqr", 8),
        ("furuta_bench.sim.runner", 9),
        ("furuta_bench.sim.tools.plant", 10),
        ("furuta_bench.execution.suite", 11),
        ("furuta_bench.devices.mjcf", 12),
        ("furuta_controllers.mpc", 13),
    ]:
        assert expected in seen, (expected, sorted(seen))
    assert unresolved == ["x/y.py:14: dynamic import of a non-literal name (in later)"]
    # a user-named import is allowed only in the function listed for it
    user_loader = "def _from_module(module_name):\n    return importlib.import_module(module_name)\n"
    assert scan_source(user_loader, "src/furuta_bench/execution/controller_specs.py", "furuta_bench.execution.controller_specs")[1] == []
    assert scan_source(user_loader, "src/furuta_bench/execution/suite.py", "furuta_bench.execution.suite")[1] == [
        "src/furuta_bench/execution/suite.py:2: dynamic import of a non-literal name (in _from_module)"
    ]
    assert violations(found, ("furuta_controllers",)) == ["x/y.py:8: imports furuta_controllers.lqr", "x/y.py:13: imports furuta_controllers.mpc"]
    assert violations(found, ("furuta_bench.studies",)) == ["x/y.py:5: imports furuta_bench.studies"]
    assert not matches("furuta_bench.runners", ("furuta_bench.sim.runner",))  # a prefix of a name is not the module


def test_the_scan_covers_both_packages_and_sees_the_cli_use_the_studies():
    judge, _ = scan_package("furuta_bench")
    contestants, _ = scan_package("furuta_controllers")
    assert len(source_files("furuta_bench")) > 15 and len(source_files("furuta_controllers")) > 15
    # the identify command runs the study from inside a function: a lazy import the scan must see
    cli = [i for i in judge if i.file == "src/furuta_bench/commands/identify.py" and first_match(i, JUDGE_MAY_NOT_IMPORT)]
    assert cli, "the scan missed the identify command's lazy import of the identification study"
    assert any(i.file.startswith("src/furuta_bench/studies/") and first_match(i, ("furuta_controllers.sysid",)) for i in judge)
    assert any(first_match(i, ("furuta_bench.interfaces",)) for i in contestants)


# -- the rules ----------------------------------------------------------------------------

LAYERS = ("core", "devices", "sim", "outputs", "execution", "reporting", "gym", "studies", "commands")
TOP = ("furuta_bench", "furuta_bench.__main__", "furuta_bench.testing", "furuta_bench.device_check")
"""The package's own entry points: the lazy Python API, ``python -m furuta_bench``, the contestants' and the devices' checks."""
CORE_AT_TOP = ("furuta_bench.interfaces",)
"""The contestants' contract keeps its short public path; it is core (it imports nothing above core)."""
KNOWN_BACK_EDGES: dict[tuple[str, str], str] = {}
"""Back edges still in the tree, each with what removes it; a new one fails, and a removed one must leave this list."""


def layer_of(module: str) -> str | None:
    """The layer of a judge module (``None``: not the judge's, or one of ``TOP``)."""
    if module in TOP or not module.startswith("furuta_bench."):
        return None
    if matches(module, CORE_AT_TOP):
        return "core"
    if matches(module, ("furuta_bench.models",)):
        return "devices"
    head = module.split(".")[1]
    return head if head in LAYERS else "unplaced"


def back_edges(imports: list[Import]) -> dict[tuple[str, str], str]:
    """(file, imported layer-top module) -> ``file:line: imports module`` for each import of a higher layer."""
    found: dict[tuple[str, str], str] = {}
    for i in imports:
        source = layer_of(module_name(ROOT / i.file, "furuta_bench", SOURCE_FOLDERS["furuta_bench"]))
        if source is None:
            continue
        for module in i.modules():
            target = layer_of(module)
            if target in LAYERS and source in LAYERS and LAYERS.index(target) > LAYERS.index(source):
                key = (i.file, ".".join(module.split(".")[:3]))
                found.setdefault(key, f"{i.file}:{i.line}: {source} imports {module} ({target})")
    return found


def test_every_judge_module_has_a_layer():
    unplaced = sorted(
        name
        for path in source_files("furuta_bench")
        if layer_of(name := module_name(path, "furuta_bench", SOURCE_FOLDERS["furuta_bench"])) == "unplaced"
    )
    assert not unplaced, "put each module in one of the layers " + ", ".join(LAYERS) + ":\n" + _report(unplaced)


def test_the_layers_import_only_downwards():
    imports, _ = scan_package("furuta_bench")
    found = back_edges(imports)
    new = [text for key, text in sorted(found.items()) if key not in KNOWN_BACK_EDGES]
    assert not new, "a layer imports a higher one (core < devices < sim < outputs < execution < reporting < gym < studies < commands):\n" + _report(
        new
    )
    gone = [key for key in KNOWN_BACK_EDGES if key not in found]
    assert not gone, f"remove these from KNOWN_BACK_EDGES, they are fixed: {gone}"


def test_the_layer_check_sees_a_lazy_back_edge():
    lazy = "def page():\n    from furuta_bench.commands.cli import build_parser\n"
    found, _ = scan_source(lazy, "src/furuta_bench/sim/metrics.py", "furuta_bench.sim.metrics")
    assert list(back_edges(found).values()) == ["src/furuta_bench/sim/metrics.py:2: sim imports furuta_bench.commands.cli (commands)"]
    assert layer_of("furuta_bench.interfaces") == "core" and layer_of("furuta_bench.testing") is None


def test_the_judge_imports_neither_the_contestants_nor_the_studies():
    imports, _ = scan_package("furuta_bench")
    problems = violations(imports, JUDGE_MAY_NOT_IMPORT, exempt=JUDGE_EXEMPT)
    assert not problems, "the judge must not import the contestants or the studies:\n" + _report(problems)


def test_the_contestants_never_import_the_studies_the_runner_or_the_plant():
    imports, _ = scan_package("furuta_controllers")
    problems = violations(imports, CONTESTANTS_MAY_NOT_IMPORT)
    assert not problems, "contestant code must not import the studies, runner, suite, CLI or plant:\n" + _report(problems)


def test_the_studies_use_only_public_contestant_modules():
    imports, _ = scan_package("furuta_bench")
    private = sorted(
        {
            f"{i.file}:{i.line}: imports {module}"
            for i in imports
            if i.file.startswith("src/furuta_bench/studies/")
            for module in i.modules()
            if matches(module, ("furuta_controllers",)) and any(part.startswith("_") for part in module.split(".")[1:])  # a private module or name
        }
    )
    assert not private, "the studies call the contestants' public estimators only:\n" + _report(private)


def test_no_dynamic_import_hides_a_dependency():
    problems = scan_package("furuta_bench")[1] + scan_package("furuta_controllers")[1]
    assert not problems, "give importlib.import_module a literal name, so the layering check can follow it:\n" + _report(problems)


def test_import_furuta_bench_loads_no_contestant_module():
    def contestant_modules_after(statement: str) -> list[str]:
        listing = "print(sorted(m for m in sys.modules if m.split('.')[0] == 'furuta_controllers' or m.startswith('furuta_bench.studies')))"
        result = subprocess.run(
            [sys.executable, "-P", "-c", f"import sys; {statement}; {listing}"], capture_output=True, text=True, check=True, cwd=ROOT
        )
        return ast.literal_eval(result.stdout.strip())

    assert contestant_modules_after("import furuta_bench") == []
    # the listing would have seen one
    assert "furuta_controllers.sysid.identify" in contestant_modules_after("import furuta_bench, furuta_controllers.sysid.identify")


def test_importing_every_contestant_module_loads_no_plant_runner_or_study():
    """The transitive form of (b): a judge module the contestants may use must not itself pull in
    the plant or the runner behind their back."""
    code = (
        "import importlib, pkgutil, sys, furuta_controllers\n"
        "for m in pkgutil.walk_packages(furuta_controllers.__path__, 'furuta_controllers.'):\n"
        "    importlib.import_module(m.name)\n"
        "print('\\n'.join(sorted(m for m in sys.modules if m.startswith('furuta'))))\n"
    )
    result = subprocess.run([sys.executable, "-P", "-c", code], capture_output=True, text=True, check=True, cwd=ROOT)
    loaded = result.stdout.split()
    assert "furuta_controllers.sysid.identify" in loaded and "furuta_controllers.lqr" in loaded, loaded
    problems = [module for module in loaded if matches(module, CONTESTANTS_MAY_NOT_IMPORT)]
    assert not problems, "importing the contestants loads " + _report(problems)


def test_no_private_name_is_imported_from_another_module():
    """``from furuta_bench.x import _helper`` couples two modules through a name that promises nothing:
    make it public (and documented) or keep it in its module. Checked over both packages, the tests and the benchmarks."""
    imports = scan_package("furuta_bench")[0] + scan_package("furuta_controllers")[0]
    for folder in ("tests", "benchmarks"):
        for path in sorted((ROOT / folder).rglob("*.py")):
            imports += scan_source(path.read_text(encoding="utf-8"), path.relative_to(ROOT).as_posix(), f"{folder}.{path.stem}")[0]
    private = sorted(
        f"{i.file}:{i.line}: imports {i.module}.{name}"
        for i in imports
        if i.module.split(".")[0] in SOURCE_FOLDERS
        for name in i.names
        if name.startswith("_") and not name.startswith("__")
    )
    assert not private, "private names used across modules:\n" + _report(private)
