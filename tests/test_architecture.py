"""The package layout is the architecture: imports only point down the pipeline (ARCHITECTURE.md).

Static checks on the source (``ast``), so they fail on the line that breaks a rule:

- a module imports only from its own package or from packages below it in :data:`LAYERS`;
- no module imports another module's private name (``from x import _y``, ``x._y``);
- no import cycles between modules (imports inside ``if TYPE_CHECKING:`` are types only);
- no attribute of a private name on another object (``study._storage``, ``trial._trial_id``)
  outside the one Optuna adapter, :mod:`codesign.search.adapter`.
- a module's ``__all__`` lists exactly the names other codesign modules import from it (its
  own package's ``__init__`` re-exporting one counts), plus the few of :data:`USER_API`.
"""

from __future__ import annotations

import ast
import functools
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "codesign"

#: Lowest first. A module may import from its own layer or any layer before it.
LAYERS = (
    ("exceptions", "serialize"),  # no codesign imports at all
    ("design",),  # the morphology spec: what a body is
    ("sim",),  # MuJoCo model, acquisition, the robot's noise
    ("readout",),  # the softmax readout, offline and in real time
    ("score",),  # LP, HM, companions, ESP, separability; the evaluator and its presets
    ("robot",),  # the recorded robot: log format and reader, exporter, noise calibration
    ("parts",),  # real parts and the mapping of a design onto them
    ("store",),  # the storage and the trial record
    ("search",),  # study files, samplers, the optimize loop, study analysis
    ("app", "__main__"),  # CLI (and python -m codesign), benchmarks, plots, build sheets, the report
)
ADAPTER = "search/adapter.py"
#: Private-looking names that are public API (namedtuple methods, CPython's documented calls).
PUBLIC_UNDERSCORE = {"_replace", "_asdict", "_fields", "_make", "_field_defaults", "_exit", "_getframe"}


def _layer(unit: str) -> int:
    for i, names in enumerate(LAYERS):
        if unit in names:
            return i
    raise AssertionError(f"codesign/{unit}: not in LAYERS; add the new package to LAYERS and ARCHITECTURE.md")


def _unit(module: str) -> str | None:
    """``codesign.sim.model`` -> ``sim``; ``codesign`` itself (the public facade) -> None."""
    parts = module.split(".")
    if parts[0] != "codesign" or len(parts) == 1:
        return None
    return parts[1]


def _modules() -> list[tuple[str, Path, ast.Module]]:
    out = []
    for path in sorted(PACKAGE.rglob("*.py")):
        rel = path.relative_to(PACKAGE)
        if rel.as_posix() == "__init__.py":
            continue  # the public facade re-exports from every layer
        out.append((rel.as_posix(), path, ast.parse(path.read_text(), str(path))))
    return out


MODULES = _modules()


def _runtime_nodes(tree: ast.Module) -> list[ast.AST]:
    """Every node of ``tree`` except those under ``if TYPE_CHECKING:``."""
    out: list[ast.AST] = []
    todo: list[ast.AST] = [tree]
    while todo:
        node = todo.pop()
        out.append(node)
        for child in ast.iter_child_nodes(node):
            if (
                isinstance(child, ast.If)
                and isinstance(child.test, ast.Name)
                and child.test.id == "TYPE_CHECKING"
            ):
                todo.extend(child.orelse)
                continue
            todo.append(child)
    return out


def _imports(tree: ast.Module, runtime: bool = False) -> list[tuple[int, str, list[str]]]:
    found = []
    for node in _runtime_nodes(tree) if runtime else ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            found.append((node.lineno, node.module, [a.name for a in node.names]))
        elif isinstance(node, ast.Import):
            found.extend((node.lineno, a.name, []) for a in node.names)
    return found


@pytest.mark.parametrize("rel", [m[0] for m in MODULES])
def test_imports_point_down(rel: str) -> None:
    _, path, tree = next(m for m in MODULES if m[0] == rel)
    own = _layer(rel.split("/")[0].removesuffix(".py"))
    for line, module, names in _imports(tree):
        targets = [module] if module != "codesign" else [f"codesign.{n}" for n in names]
        for target in targets:
            unit = _unit(target)
            if unit is not None:
                assert _layer(unit) <= own, f"{path}:{line}: imports {target} from a layer above {rel}"


@pytest.mark.parametrize("rel", [m[0] for m in MODULES])
def test_no_private_names_across_modules(rel: str) -> None:
    _, path, tree = next(m for m in MODULES if m[0] == rel)
    imported_modules = set()
    for line, module, names in _imports(tree):
        for name in names:
            assert not (name.startswith("_") and name not in PUBLIC_UNDERSCORE), (
                f"{path}:{line}: imports the private name {name} from {module}"
            )
        if module.startswith("codesign"):
            imported_modules.update(names)
    for node in ast.walk(tree):
        if not (isinstance(node, ast.Attribute) and node.attr.startswith("_")):
            continue
        if node.attr.startswith("__") or node.attr in PUBLIC_UNDERSCORE:
            continue
        owner = node.value
        if isinstance(owner, ast.Name) and owner.id in ("self", "cls"):
            continue
        if rel == ADAPTER:
            continue  # the one place that may reach into Optuna
        raise AssertionError(
            f"{path}:{node.lineno}: reads the private attribute {node.attr} of another object"
        )


def test_no_import_cycles_between_modules() -> None:
    names = {
        rel.removesuffix(".py").removesuffix("/__init__").replace("/", "."): tree for rel, _, tree in MODULES
    }
    graph: dict[str, set[str]] = {}
    for name, tree in names.items():
        edges = set()
        for _, module, imported in _imports(tree, runtime=True):
            for target in [f"{module}.{n}" for n in imported] + [module]:
                short = target.removeprefix("codesign.")
                if target.startswith("codesign.") and short in names and short != name:
                    edges.add(short)
                    break
        graph[name] = edges
    state: dict[str, int] = {}  # 1 on the current path, 2 done

    def visit(node: str, path: list[str]) -> None:
        state[node] = 1
        for nxt in sorted(graph[node]):
            if state.get(nxt) == 1:
                cycle = path[path.index(nxt) :] + [nxt]
                raise AssertionError("import cycle: " + " -> ".join(cycle))
            if nxt not in state:
                visit(nxt, [*path, nxt])
        state[node] = 2

    for node in sorted(graph):
        if node not in state:
            visit(node, [node])


def test_every_package_has_a_layer() -> None:
    for path in PACKAGE.iterdir():
        if path.is_dir() and (path / "__init__.py").exists():
            _layer(path.name)
        elif path.suffix == ".py" and path.name != "__init__.py":
            _layer(path.stem)


def _package_api(unit: str) -> set[str] | None:
    """The names of ``codesign/<unit>/__init__.py``'s ``__all__`` (None for a module such as
    ``exceptions``, whose own ``__all__`` is its API)."""
    init = PACKAGE / unit / "__init__.py"
    if not init.exists() or unit == "app":  # the top: nothing below uses it
        return None
    return set(_module_all(ast.parse(init.read_text())) or ())


def _is_module(dotted: str) -> bool:
    path = PACKAGE / dotted.removeprefix("codesign.").replace(".", "/")
    return path.with_suffix(".py").exists() or (path / "__init__.py").exists()


@pytest.mark.parametrize("rel", [m[0] for m in MODULES])
def test_imports_from_another_package_name_its_api(rel: str) -> None:
    # Each package's __init__ names what the others may use (ARCHITECTURE.md, "Rules at the
    # seams"): a name imported from another package, or read from one of its modules imported
    # whole, must be in that package's __all__. A new use is a deliberate edit of that list.
    _, path, tree = next(m for m in MODULES if m[0] == rel)
    own = rel.split("/")[0].removesuffix(".py")
    aliases: dict[str, str] = {}  # local name of a module of another package -> that package
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            unit = _unit(node.module)
            if unit is None or unit == own or (api := _package_api(unit)) is None:
                continue
            for a in node.names:
                if _is_module(f"{node.module}.{a.name}"):
                    aliases[a.asname or a.name] = unit  # imported whole: its attributes are checked below
                else:
                    assert a.name in api, (
                        f"{path}:{node.lineno}: imports {a.name} from {node.module}, not in codesign.{unit}'s API"
                    )
        elif isinstance(node, ast.Import):
            for a in node.names:
                unit = _unit(a.name)
                if a.asname and unit is not None and unit != own and _package_api(unit) is not None:
                    aliases[a.asname] = unit
    for node in ast.walk(tree):
        if isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name) and node.value.id in aliases:
            unit = aliases[node.value.id]
            assert node.attr in (_package_api(unit) or set()), (
                f"{path}:{node.lineno}: reads {node.value.id}.{node.attr}, not in codesign.{unit}'s API"
            )


#: A package API name that is also one of its modules and is bound to the function instead: the
#: search package's optimize() from before the package APIs (import its module with importlib).
SHADOWED_MODULES = {("search", "optimize")}


def test_a_package_never_hides_one_of_its_modules_behind_a_name() -> None:
    # 'import codesign.score.evaluate as m' reads the package's attribute: bound to the function
    # evaluate(), it would give the function, and monkeypatching the module would patch nothing.
    import importlib
    import pkgutil
    import types

    for init in sorted(PACKAGE.glob("*/__init__.py")):
        unit = init.parent.name
        package = importlib.import_module(f"codesign.{unit}")
        for info in pkgutil.iter_modules(package.__path__):
            bound = getattr(package, info.name, None)
            if bound is not None and (unit, info.name) not in SHADOWED_MODULES:
                assert isinstance(bound, types.ModuleType), (
                    f"codesign/{unit}/__init__.py binds {info.name} to {bound!r}, hiding codesign.{unit}.{info.name}"
                )


def test_every_api_name_is_a_name_of_the_package() -> None:
    # An __all__ entry that the package does not define (a typo, a removed function, the
    # ``annotations`` feature of ``from __future__ import annotations``) breaks ``import *`` and
    # tells readers of the API a name that is not there.
    import __future__

    import importlib

    for init in sorted(PACKAGE.glob("*/__init__.py")):
        unit = init.parent.name
        api = _package_api(unit)
        if not api:
            continue
        package = importlib.import_module(f"codesign.{unit}")
        for name in sorted(api):
            assert hasattr(package, name), (
                f"codesign/{unit}/__init__.py lists {name} in __all__ but defines no such name"
            )
            assert not isinstance(getattr(package, name), __future__._Feature), (
                f"codesign/{unit}/__init__.py lists the __future__ feature {name} in __all__"
            )


def _dotted(rel: str) -> str:
    """``sim/model.py`` -> ``codesign.sim.model``; ``sim/__init__.py`` -> ``codesign.sim``."""
    return ".".join(["codesign", *rel.removesuffix(".py").removesuffix("/__init__").split("/")])


def _module_all(tree: ast.Module) -> list[str] | None:
    """The names of a module's ``__all__`` (``__all__ = [...]`` or ``__all__: list[str] = []``)."""
    for node in tree.body:
        target = node.targets[0] if isinstance(node, ast.Assign) else getattr(node, "target", None)
        if isinstance(target, ast.Name) and target.id == "__all__" and node.value is not None:
            return list(ast.literal_eval(node.value))
    return None


@functools.cache
def _imported_from_each_module() -> dict[str, set[str]]:
    """Module -> the names other codesign modules (the facade included) import from it: ``from m
    import n``, or ``m.n`` on a module imported whole (``from codesign.readout import accuracy``)."""
    trees = {_dotted(rel): tree for rel, _, tree in MODULES}
    trees["codesign"] = ast.parse((PACKAGE / "__init__.py").read_text())
    used: dict[str, set[str]] = {}
    for importer, tree in trees.items():
        whole: dict[str, str] = {}  # local name -> the codesign module it is bound to
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("codesign"):
                for a in node.names:
                    if f"{node.module}.{a.name}" in trees:
                        whole[a.asname or a.name] = f"{node.module}.{a.name}"
                    elif node.module != importer:
                        used.setdefault(node.module, set()).add(a.name)
            elif isinstance(node, ast.Import):
                whole.update({a.asname: a.name for a in node.names if a.asname and a.name in trees})
        for node in ast.walk(tree):
            if (
                isinstance(node, ast.Attribute)
                and isinstance(node.value, ast.Name)
                and node.value.id in whole
            ):
                if whole[node.value.id] != importer:
                    used.setdefault(whole[node.value.id], set()).add(node.attr)
    return used


#: Names a module's ``__all__`` lists although no other codesign module imports them: what the
#: shipped notebooks and the docs' scripts named beside them import (checked to still do so).
USER_API = {
    ("codesign.app.study_plots", "ANALYSIS_HEATMAPS"): "notebooks/heatmaps.ipynb",
    ("codesign.app.study_plots", "HEATMAP_VALUES"): "notebooks/heatmaps.ipynb",
    ("codesign.app.study_plots", "draw_heatmap"): "notebooks/heatmaps.ipynb",
    ("codesign.app.study_plots", "draw_pareto"): "notebooks/pareto_front.ipynb",
    ("codesign.app.study_plots", "draw_capacity_scatter"): "notebooks/pareto_front.ipynb",
    ("codesign.app.convergence_bench", "REFERENCE"): "docs/convergence_foam/render.py",
    ("codesign.app.convergence_bench", "setting_label"): "docs/convergence_foam/render.py",
    ("codesign.app.convergence_bench", "summarize"): "docs/convergence_foam/render.py",
    ("codesign.app.convergence_bench", "convergence_study"): "docs/convergence_foam/run.py",
    ("codesign.app.convergence_bench", "uniform_base"): "docs/convergence_foam/throughput.py",
    ("codesign.app.hardware.commissioning", "draw_true_body"): "docs/identify/diagnosis/start_posture.py",
    ("codesign.app.report.investigation", "FORCE_RATING_N"): "docs/noise_grid/grid_stats.py",
}


@pytest.mark.parametrize("rel", [m[0] for m in MODULES if not m[0].endswith("__init__.py")])
def test_a_module_all_lists_what_other_modules_import(rel: str) -> None:
    # A module's __all__ is what the other modules may use: a name only its own module (and the
    # tests) use is its internals and stays out; a name another module imports is in it. The
    # package __init__ re-exporting a name is a use; USER_API lists the few names kept for users.
    _, path, tree = next(m for m in MODULES if m[0] == rel)
    module = _dotted(rel)
    listed = _module_all(tree)
    assert listed is not None, f"{path}: no __all__; list the names other modules import (or none: [])"
    used = _imported_from_each_module().get(module, set())
    for name in listed:
        if name not in used and (module, name) not in USER_API:
            raise AssertionError(f"{path}: __all__ lists {name}, which no other codesign module imports")
    for name in sorted(used - set(listed)):
        raise AssertionError(f"{path}: another codesign module imports {name}, which __all__ does not list")


def test_every_user_api_name_is_still_listed_and_used() -> None:
    for (module, name), user in USER_API.items():
        rel = module.removeprefix("codesign.").replace(".", "/") + ".py"
        listed = _module_all(next(tree for r, _, tree in MODULES if r == rel)) or []
        assert name in listed, f"USER_API: {module} no longer lists {name} in __all__; drop the entry"
        assert name in (PACKAGE.parent / user).read_text(), f"USER_API: {user} no longer uses {module}.{name}"


#: The most lines of code (not blank, not a comment, after the docstring) a function may have
#: without a stated reason: a comment starting ``# long:`` on the line above its ``def``.
MAX_FUNCTION_LINES = 60


def _code_lines(node: ast.FunctionDef | ast.AsyncFunctionDef, lines: list[str]) -> int:
    body = node.body
    start = body[0].lineno
    first = body[0]
    if (
        isinstance(first, ast.Expr)
        and isinstance(first.value, ast.Constant)
        and isinstance(first.value.value, str)
    ):
        start = first.end_lineno + 1 if len(body) > 1 and first.end_lineno is not None else body[-1].lineno
    end = node.end_lineno or start
    return sum(1 for line in lines[start - 1 : end] if line.strip() and not line.strip().startswith("#"))


def test_no_function_is_longer_than_sixty_lines_without_a_reason() -> None:
    long = []
    for rel, path, tree in MODULES:
        lines = path.read_text().splitlines()
        for node in ast.walk(tree):
            if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
                n = _code_lines(node, lines)
                first = min([node.lineno, *(d.lineno for d in node.decorator_list)])
                reason = lines[first - 2].strip().startswith("# long:") if first >= 2 else False
                if n > MAX_FUNCTION_LINES and not reason:
                    long.append(f"{rel}:{node.lineno} {node.name} ({n} lines)")
    assert not long, "functions over 60 lines of code without a '# long:' reason: " + ", ".join(long)
