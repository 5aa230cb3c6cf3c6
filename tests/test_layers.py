"""The package's layers import only downward, and no module reaches into another's private names.

registry → the shared mathematics and types (errors, atomic, linalg, result) → the domain (laws, plants, gains,
theorems, …, native, fmu, jobs) → verification/ → the application (report, campaign, release, cli, docs: the site's
generated pages read the verify records through verification). Every import counts, at the top of a module or
inside a function.
"""

from __future__ import annotations

import ast
import builtins
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
APPLICATION = ("ntsmc.cli", "ntsmc.campaign", "ntsmc.tuning", "ntsmc.report", "ntsmc.docs", "ntsmc.release")
# the exceptions a caller may catch, atomic outputs, the one n×n solve, the result and its file formats
SHARED = ("ntsmc.errors", "ntsmc.atomic", "ntsmc.linalg", "ntsmc.result")


def _module(path: Path) -> str:
    name = ".".join(path.relative_to(ROOT).with_suffix("").parts)
    if name.startswith("verification"):  # installed inside ntsmc (pyproject.toml's wheel.packages)
        name = "ntsmc." + name
    return name.removesuffix(".__init__")


MODULES = {_module(p): p for d in ("ntsmc", "verification") for p in sorted((ROOT / d).rglob("*.py"))}


def _imports(path: Path) -> list[tuple[str, list[str]]]:
    """(module imported, names imported from it) for every import statement in the file."""
    out: list[tuple[str, list[str]]] = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            out.append((node.module, [a.name for a in node.names]))
        elif isinstance(node, ast.Import):
            out += [(a.name, []) for a in node.names]
    return out


def _layer(module: str) -> int:
    if module == "ntsmc.registry":
        return 0
    if module in SHARED:
        return 1
    if module.startswith("ntsmc.verification"):
        return 3
    if module.startswith(APPLICATION) or module == "ntsmc.__main__":
        return 4
    return 2  # the domain


@pytest.mark.parametrize("module", list(MODULES))
def test_imports_go_only_downward(module: str) -> None:
    for imported, _ in _imports(MODULES[module]):
        if imported.split(".")[0] not in ("ntsmc", "verification") or imported == "ntsmc":
            continue
        assert _layer(imported) <= _layer(module), f"{module} (layer {_layer(module)}) imports {imported}"


@pytest.mark.parametrize("module", list(MODULES))
def test_no_private_name_is_imported_from_another_module(module: str) -> None:
    for imported, names in _imports(MODULES[module]):
        if imported.split(".")[0] in ("ntsmc", "verification") and imported != module:
            private = [n for n in names if n.startswith("_") and not n.endswith("__")]
            assert not private, f"{module} imports {private} from {imported}"


def test_the_registry_imports_nothing_of_ntsmc() -> None:
    assert [m for m, _ in _imports(MODULES["ntsmc.registry"]) if m.startswith(("ntsmc", "verification"))] == []


def test_the_theorems_time_bounds_are_the_domains() -> None:
    """ntsmc.theorems (the bounds of Theorems 4, 7 and 9 along a run) sits in the domain, beside the gains it
    applies: the report takes its bounds from there, and it imports neither the verification nor the application."""
    assert _layer("ntsmc.theorems") == _layer("ntsmc.laws")
    imported = {m for m, _ in _imports(MODULES["ntsmc.theorems"])}
    assert not [m for m in imported if m.startswith(("verification", *APPLICATION))], imported
    assert "ntsmc.theorems" in {m for m, _ in _imports(MODULES["ntsmc.report.assembly"])}


def test_the_report_package_only_hands_names_on() -> None:
    """ntsmc/report/__init__.py holds its docstring, re-exports of the report's modules and __all__, nothing else."""
    tree = ast.parse(MODULES["ntsmc.report"].read_text())
    for node in tree.body:
        if isinstance(node, ast.Expr) and isinstance(node.value, ast.Constant):
            continue  # the docstring
        if isinstance(node, ast.ImportFrom):
            assert node.module and node.module.startswith("ntsmc.report."), ast.dump(node)
            continue
        targets = node.targets if isinstance(node, ast.Assign) else []
        assert [t.id for t in targets if isinstance(t, ast.Name)] == ["__all__"], ast.dump(node)


def test_the_gain_conditions_import_no_simulation_but_the_one_run() -> None:
    """ntsmc.gains is pure functions but torque-run's: it reaches the simulation through ntsmc.scenarios only, for
    the one function that runs (scenario_run_torque), never the engines themselves."""
    imported = {m: names for m, names in _imports(MODULES["ntsmc.gains"])}
    assert not {"ntsmc.simulate", "ntsmc.native", "ntsmc.fmu"} & set(imported), sorted(imported)
    assert imported.get("ntsmc.scenarios", ["scenario_run_torque"]) == ["scenario_run_torque"], imported


def test_the_result_and_its_formats_stand_below_every_engine() -> None:
    """ntsmc.result (SimulationResult, CSV, Parquet, NPZ) is a shared type: it imports only the layers below the
    domain, and the engines (the oracle loop, the C core, the FMUs) import it rather than one another."""
    imported = {m for m, _ in _imports(MODULES["ntsmc.result"]) if m.startswith(("ntsmc", "verification"))}
    assert imported and all(_layer(m) <= _layer("ntsmc.result") for m in imported), sorted(imported)
    for engine in ("ntsmc.simulate", "ntsmc.native", "ntsmc.fmu"):
        assert "ntsmc.result" in {m for m, _ in _imports(MODULES[engine])}, engine


def test_the_simulate_command_is_a_thin_adapter() -> None:
    """`ntsmc simulate` parses, calls ntsmc.jobs.simulate and prints: the use case (threads, metrics, provenance,
    the result files) is the domain's, none of it imported by the command's module."""
    found = _imports(MODULES["ntsmc.cli.sim"])
    imported = {m for m, _ in found}
    assert ("ntsmc", ["jobs"]) in found
    assert not {"threading", "json", "numpy", "ntsmc.metrics", "ntsmc.provenance", "ntsmc.result"} & imported


def _exception_classes(path: Path) -> list[str]:
    """The classes a module defines on a built-in exception or on another `…Error` class (by name)."""
    found = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ClassDef):
            for base in (b.id for b in node.bases if isinstance(b, ast.Name)):
                builtin = getattr(builtins, base, None)
                if base.endswith("Error") or (isinstance(builtin, type) and issubclass(builtin, BaseException)):
                    found.append(node.name)
                    break
    return found


def test_the_exceptions_a_caller_may_catch_live_in_errors() -> None:
    """Every exception class of the library is defined in ntsmc.errors (the command line's click exceptions are
    its own; the verification suite's EvidenceError — a check that could not draw its evidence — is caught by
    its runner and becomes the check's record, never a caller's), so a caller catches it without importing the
    part that raises it."""
    inside = ("ntsmc.cli", "ntsmc.verification")
    elsewhere = {
        m: names
        for m, p in MODULES.items()
        if m.startswith("ntsmc") and m != "ntsmc.errors" and not m.startswith(inside)
        if (names := _exception_classes(p))
    }
    assert elsewhere == {}
    assert {"Diverged", "NotPositiveDefinite", "WriteError"} <= set(_exception_classes(MODULES["ntsmc.errors"]))


def _module_aliases(path: Path) -> dict[str, str]:
    """Local name -> module of this package, for every module the file imports as a name (`from ntsmc import
    native`, `import ntsmc.verification.record as record`)."""
    out: dict[str, str] = {}
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            for a in node.names:
                if f"{node.module}.{a.name}" in MODULES:
                    out[a.asname or a.name] = f"{node.module}.{a.name}"
        elif isinstance(node, ast.Import):
            out.update({a.asname: a.name for a in node.names if a.asname and a.name in MODULES})
    return out


@pytest.mark.parametrize("module", list(MODULES))
def test_no_private_name_of_another_module_is_used(module: str) -> None:
    aliases = _module_aliases(MODULES[module])
    used = [
        f"{aliases[node.value.id]}.{node.attr}"
        for node in ast.walk(ast.parse(MODULES[module].read_text()))
        if isinstance(node, ast.Attribute)
        and isinstance(node.value, ast.Name)
        and node.value.id in aliases
        and aliases[node.value.id] != module
        and node.attr.startswith("_")
        and not node.attr.endswith("__")
    ]
    assert not used, f"{module} uses {used}"


def _runtime_imports(path: Path) -> set[str]:
    """The ntsmc modules a module imports when it runs: at its top or inside a function, not in an
    `if TYPE_CHECKING:` block (a type named for the checker only, which Python never imports)."""
    tree = ast.parse(path.read_text())
    skip: set[int] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            skip |= {id(n) for stmt in node.body for n in ast.walk(stmt)}
    out: set[str] = set()
    for node in ast.walk(tree):
        if id(node) in skip:
            continue
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0 and node.module.startswith("ntsmc"):
            # `from ntsmc import native` imports the module ntsmc.native
            subs = {f"{node.module}.{a.name}" for a in node.names} & set(MODULES)
            out |= subs or {node.module}
        elif isinstance(node, ast.Import):
            out |= {a.name for a in node.names if a.name.startswith("ntsmc")}
    return {m for m in out if m in MODULES}


# The one circle allowed: Dask pickles the worker plugin by reference to its module, which must therefore
# import the executor it sets up, while the executor imports the plugin where it registers it (deferring
# distributed, a heavy import).
ALLOWED_CIRCLES = [{"ntsmc.campaign.daskplugin", "ntsmc.campaign.executors"}]


def test_no_import_circle_inside_the_package() -> None:
    graph = {m: _runtime_imports(p) - {m} for m, p in MODULES.items() if m.startswith("ntsmc")}
    # strongly connected components (Tarjan): every component of more than one module is a circle
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    circles: list[set[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        for w in graph.get(v, ()):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = set()
            while True:
                w = stack.pop()
                comp.add(w)
                if w == v:
                    break
            if len(comp) > 1:
                circles.append(comp)

    for v in graph:
        if v not in index:
            visit(v)
    assert [c for c in circles if c not in ALLOWED_CIRCLES] == []


def test_the_circle_test_sees_a_circle_hidden_in_a_function(tmp_path: Path) -> None:
    a = tmp_path / "a.py"
    a.write_text(
        "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from ntsmc.fmu import x\n"
        "def f():\n    from ntsmc.delay import y\n"
    )
    assert _runtime_imports(a) == {"ntsmc.delay"}


def _unexplained_local_imports(path: Path) -> list[str]:
    """The function-local import statements of a file that carry no same-line comment saying why they wait."""
    lines = path.read_text().splitlines()
    out: list[str] = []
    for node in ast.walk(ast.parse("\n".join(lines))):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            for sub in ast.walk(node):
                if isinstance(sub, (ast.Import, ast.ImportFrom)):
                    text = lines[sub.lineno - 1 : sub.end_lineno]
                    if not any("#" in line for line in text):
                        out.append(f"{path.relative_to(ROOT) if path.is_relative_to(ROOT) else path}:{sub.lineno}")
    return out


def test_every_function_local_import_says_why_it_waits() -> None:
    # an import inside a function defers a heavy or platform-specific module, and its comment says which; one
    # without a reason is a circle hidden or a top-level import misplaced
    found = [where for p in MODULES.values() for where in _unexplained_local_imports(p)]
    assert found == []


def test_the_local_import_test_sees_an_unexplained_one(tmp_path: Path) -> None:
    a = tmp_path / "a.py"
    a.write_text("def f():\n    import json\n\ndef g():\n    import fcntl  # platform-specific\n")
    assert _unexplained_local_imports(a) == [f"{a}:2"]
