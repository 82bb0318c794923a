"""The package's architecture, held by tests over its import graph.

1. Every module that a DVC stage imports (its import closure, found by walking the
   source's ``import`` statements, those inside functions included) is covered by that
   stage's ``deps`` in ``dvc.yaml``: otherwise an edit to it leaves the stage's output
   stale while ``dvc status`` says all is up to date.
2. Each layer imports only what its rule allows (docs/architecture.md, "Map of the package").
"""

from __future__ import annotations

import ast
import re
import warnings
from functools import cache
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[2]
PACKAGE = ROOT / "pipeline"


# --------------------------------------------------------------------------- the graph
def module_path(name: str) -> Path | None:
    """Source file of a ``pipeline`` module or package, or None if it is no module."""
    parts = name.split(".")
    if parts[0] != "pipeline":
        return None
    base = ROOT.joinpath(*parts)
    if (base / "__init__.py").is_file():
        return base / "__init__.py"
    if base.with_suffix(".py").is_file():
        return base.with_suffix(".py")
    return None


def module_name(path: Path) -> str:
    parts = path.relative_to(ROOT).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _resolve_relative(path: Path, node: ast.ImportFrom) -> str:
    package = module_name(path).split(".")
    if path.name != "__init__.py":
        package = package[:-1]
    base = package[: len(package) - (node.level - 1)] if node.level > 1 else package
    return ".".join([*base, *([node.module] if node.module else [])])


@cache
def imports_of(path: Path) -> tuple[tuple[str, tuple[str, ...], int], ...]:
    """(module, imported names, line) of every import statement in a file."""
    found = []
    for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
        if isinstance(node, ast.Import):
            for alias in node.names:
                found.append((alias.name, (), node.lineno))
        elif isinstance(node, ast.ImportFrom):
            source = _resolve_relative(path, node) if node.level else node.module or ""
            found.append((source, tuple(a.name for a in node.names), node.lineno))
    return tuple(found)


def pipeline_modules_imported(path: Path) -> set[str]:
    """``pipeline`` modules that executing ``path`` imports directly: each named module,
    a submodule named by ``from package import submodule``, and every parent package
    (whose ``__init__`` runs first)."""
    out: set[str] = set()
    for source, names, _ in imports_of(path):
        if not source.startswith("pipeline"):
            continue
        out.add(source)
        out.update(f"{source}.{n}" for n in names if module_path(f"{source}.{n}") is not None)
    for name in list(out):
        parts = name.split(".")
        out.update(".".join(parts[:i]) for i in range(1, len(parts)))
    return {name for name in out if module_path(name) is not None}


def import_closure(path: Path) -> set[Path]:
    """Every ``pipeline`` source file that running ``path`` can execute."""
    seen: set[Path] = set()
    todo = [path, *(module_path(p) for p in _parents(module_name(path)))]
    while todo:
        current = todo.pop()
        if current is None or current in seen:
            continue
        seen.add(current)
        todo.extend(module_path(name) for name in pipeline_modules_imported(current))
        if current.name == "__init__.py" and "def __getattr__" in current.read_text():
            # a package that imports its modules on first use (PEP 562) may run any of them
            todo.extend(sorted(current.parent.glob("*.py")))
    return seen


def _parents(name: str) -> list[str]:
    parts = name.split(".")
    return [".".join(parts[:i]) for i in range(1, len(parts))]


def all_modules() -> list[Path]:
    return sorted(p for p in PACKAGE.rglob("*.py") if "__pycache__" not in p.parts)


# ------------------------------------------------------------------- 1. dvc.yaml deps
def dvc_stages() -> dict[str, dict]:
    return yaml.safe_load((ROOT / "dvc.yaml").read_text())["stages"]


def stage_entry_point(stage: dict) -> Path:
    body = stage.get("do", stage)
    words = body["cmd"].split()
    assert words[:3] == ["python", "-m", "pipeline"], f"dvc.yaml: unexpected command {body['cmd']!r}"
    return PACKAGE / "stages" / f"{words[3]}.py"


def covered(path: Path, deps: list[str]) -> bool:
    relative = path.relative_to(ROOT)
    for dep in deps:
        dep_path = Path(dep.replace("${item}", "_"))
        if relative == dep_path or dep_path in relative.parents:
            return True
    return False


def stage_closure(stage: dict) -> set[Path]:
    # `python -m pipeline STAGE` runs pipeline/__main__.py, which runs the command line,
    # which imports the stage's module.
    return import_closure(PACKAGE / "__main__.py") | import_closure(stage_entry_point(stage))


@pytest.mark.parametrize("name", sorted(dvc_stages()))
def test_every_module_a_stage_imports_is_one_of_its_deps(name):
    stage = dvc_stages()[name]
    deps = [d if isinstance(d, str) else next(iter(d)) for d in stage.get("do", stage).get("deps", [])]
    missing = sorted(str(p.relative_to(ROOT)) for p in stage_closure(stage) if not covered(p, deps))
    assert not missing, f"dvc.yaml: stage {name!r} imports modules missing from its deps: {missing}"


def test_the_closure_walk_sees_imports_inside_functions(tmp_path):
    # The walk must not stop at the top of a file: a stage that imports its library
    # inside run() depends on that library all the same.
    stage = PACKAGE / "stages" / "report.py"
    top_level = [n for n in ast.parse(stage.read_text()).body if isinstance(n, (ast.Import, ast.ImportFrom))]
    assert not any((getattr(n, "module", None) or "").startswith("pipeline") for n in top_level)
    closure = import_closure(stage)
    # reached only through the import inside run()
    assert PACKAGE / "report" / "render.py" in closure
    assert PACKAGE / "outputs" / "folder.py" in closure


# ------------------------------------------------------------------------- 2. layers
def _imports_by_module() -> dict[str, list[tuple[str, tuple[str, ...], int]]]:
    return {module_name(p): list(imports_of(p)) for p in all_modules()}


def _pipeline_imports(name: str) -> set[str]:
    return {m for m in pipeline_modules_imported(module_path(name))}


def _in(name: str, package: str) -> bool:
    return name == package or name.startswith(package + ".")


LAYER_RULES: dict[str, tuple[str, ...]] = {
    # layer: the pipeline packages (besides itself and its parents) it may import
    "pipeline.stats": ("pipeline.errors",),
    "pipeline.contracts": ("pipeline.errors", "pipeline.io", "pipeline.stats"),
}

FORBIDDEN: list[tuple[str, str]] = [
    # (importer, imported): importer must never import imported
    ("pipeline.physics", "pipeline.experiments"),
    ("pipeline.recording", "pipeline.report"),
    ("pipeline.model", "pipeline.montecarlo"),
    ("pipeline.model", "pipeline.experiments"),
    ("pipeline.model", "pipeline.physics"),
]


@pytest.mark.parametrize("layer", sorted(LAYER_RULES))
def test_layer_imports_only_what_its_rule_allows(layer):
    allowed = LAYER_RULES[layer]
    bad = []
    for name in _imports_by_module():
        if not _in(name, layer):
            continue
        for imported in _pipeline_imports(name):
            if _in(imported, layer) or imported == "pipeline" or any(_in(imported, a) for a in allowed):
                continue
            bad.append(f"{name} imports {imported}")
    assert not bad, f"layer {layer} may import only {allowed}: {bad}"


@pytest.mark.parametrize("importer, imported", FORBIDDEN)
def test_forbidden_imports(importer, imported):
    bad = [f"{name} imports {m}" for name in _imports_by_module() if _in(name, importer)
           for m in _pipeline_imports(name) if _in(m, imported)]
    assert not bad, bad


def test_no_private_name_is_imported_across_modules():
    bad = []
    for path in all_modules():
        for source, names, line in imports_of(path):
            if not source.startswith("pipeline"):
                continue
            private = [n for n in names if n.startswith("_") and not n.startswith("__")]
            private += [p for p in source.split(".") if p.startswith("_") and not p.startswith("__")]
            if private:
                bad.append(f"{path.relative_to(ROOT)}:{line}: {source} {private}")
    assert not bad, bad


def test_no_broad_except_around_imports():
    bad = []
    for path in all_modules():
        for node in ast.walk(ast.parse(path.read_text())):
            if not isinstance(node, ast.Try):
                continue
            has_import = any(isinstance(n, (ast.Import, ast.ImportFrom)) for s in node.body for n in ast.walk(s))
            broad = any(h.type is None or (isinstance(h.type, ast.Name) and h.type.id in ("Exception", "BaseException"))
                        for h in node.handlers)
            if has_import and broad:
                bad.append(f"{path.relative_to(ROOT)}:{node.lineno}")
    assert not bad, f"an import guarded by a broad except hides a broken install: {bad}"


# A stage is argument parsing and one library call: its run() may unpack arguments,
# call the library, and print a line of summary; anything more belongs in the library.
STAGE_RUN_MAX_STATEMENTS = 12


def stage_modules() -> list[Path]:
    return sorted(p for p in (PACKAGE / "stages").glob("*.py") if p.name != "__init__.py")


@pytest.mark.parametrize("path", stage_modules(), ids=lambda p: p.stem)
def test_stages_are_thin(path):
    tree = ast.parse(path.read_text())
    functions = {n.name: n for n in tree.body if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef))}
    assert set(functions) == {"add_arguments", "run"}, \
        f"{path.name}: a stage defines add_arguments and run only, found {sorted(functions)}"
    assert not [n for n in tree.body if isinstance(n, ast.ClassDef)], f"{path.name}: no classes in a stage"
    run = functions["run"]
    statements = [n for n in ast.walk(run) if isinstance(n, ast.stmt)][1:]
    assert len(statements) <= STAGE_RUN_MAX_STATEMENTS, \
        f"{path.name}: run() has {len(statements)} statements: move the work into the library"
    loops = [n for n in ast.walk(run) if isinstance(n, (ast.For, ast.While, ast.ListComp, ast.DictComp,
                                                          ast.SetComp, ast.GeneratorExp))]
    assert not loops, f"{path.name}: run() loops or builds collections (line {loops[0].lineno if loops else ''})"
    dicts = [n for n in ast.walk(run) if isinstance(n, ast.Dict) and len(n.keys) > 2]
    assert not dicts, f"{path.name}: run() builds a dict (line {dicts[0].lineno}): metrics belong in the library"


# ----------------------------------------------------------------------- 3. room sizes
# A function a reader can hold in mind: up to about 80 lines (docstrings aside), held by a
# test. A module is cut where its code divides, not squeezed under a number: one above
# about 500 lines is named in a warning, a prompt to look for its seam, never a failure.
# The kernel is exempt: its step loop is one compiled function on purpose.
MODULE_LINES_NOTE = 500
MAX_FUNCTION_LINES = 80
SIZE_EXEMPT = {PACKAGE / "model" / "kernel.py"}


def _code_lines(node: ast.AST) -> int:
    body = node.body
    if body and isinstance(body[0], ast.Expr) and isinstance(getattr(body[0], "value", None), ast.Constant) \
            and isinstance(body[0].value.value, str):
        body = body[1:]
    return 0 if not body else body[-1].end_lineno - body[0].lineno + 1


def test_functions_stay_small_and_long_modules_are_named():
    long_functions, long_modules = [], []
    for path in all_modules():
        if path in SIZE_EXEMPT:
            continue
        n_lines = len(path.read_text().splitlines())
        if n_lines > MODULE_LINES_NOTE:
            long_modules.append(f"{path.relative_to(ROOT)}: {n_lines} lines")
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)) and _code_lines(node) > MAX_FUNCTION_LINES:
                long_functions.append(f"{path.relative_to(ROOT)}:{node.lineno} {node.name}: {_code_lines(node)} lines")
    if long_modules:
        warnings.warn(f"modules above {MODULE_LINES_NOTE} lines (cut where the code divides): {long_modules}",
                      stacklevel=1)
    assert not long_functions, long_functions


# ------------------------------------------------------------- 4. the README's map
def _readme_map() -> str:
    """The map of the package, room by room (docs/architecture.md, which the README names)."""
    text = (ROOT / "docs" / "architecture.md").read_text()
    start = text.index("# Map of the package")
    end = text.index("\n## ", start + 1) if "\n## " in text[start + 1:] else len(text)
    return text[start:end]


def test_readme_map_names_every_room_and_only_rooms_that_exist():
    block = _readme_map()
    named = set(re.findall(r"`(pipeline(?:/[\w]+)+(?:\.py)?/?)`", block))
    assert named, "the map names no module"
    missing = sorted(n for n in named if not (ROOT / n.rstrip("/")).exists())
    assert not missing, f"README map names modules that do not exist: {missing}"
    rooms = {f"pipeline/{p.name}/" if p.is_dir() else f"pipeline/{p.name}"
             for p in PACKAGE.iterdir() if p.name not in ("__pycache__", "__init__.py", "__main__.py")
             and (p.is_dir() or p.suffix == ".py")}
    unnamed = sorted(r for r in rooms if r not in named and r.rstrip("/") not in named)
    assert not unnamed, f"README map leaves out: {unnamed}"


# ------------------------------------------------------------- 5. a fast command line
HEAVY = ("numba", "scipy", "pandas", "pyarrow", "matplotlib", "rerun", "dask", "SALib", "fluids")


def test_the_command_line_and_its_help_load_no_heavy_library():
    """Building the whole command line (``python -m pipeline --help``) imports every stage
    module: each keeps its library inside ``run`` so that a stage loads only what it uses."""
    import subprocess
    import sys

    script = ("import sys; from pipeline.cli import build_parser; build_parser(); "
              f"print(sorted(m for m in {HEAVY!r} if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", script], cwd=ROOT, capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]", f"the command line imports {out.stdout.strip()}"
