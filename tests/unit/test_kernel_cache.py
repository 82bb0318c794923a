"""numba's on-disk cache keys a function on its own source file only: a jitted callee
in another module could change without its caller being recompiled. The project keeps
every jitted function in pipeline/model/kernel.py; these tests hold it to that, and check
that an edit to that one module does reach its cached callers."""

import ast
import importlib
import pkgutil
import subprocess
import sys
import textwrap
from pathlib import Path

from numba.core.registry import CPUDispatcher

import pipeline

KERNEL = "pipeline.model.kernel"


def test_every_jitted_function_lives_in_the_kernel_module():
    found = []
    for info in pkgutil.walk_packages(pipeline.__path__, prefix="pipeline."):
        if info.name.startswith("pipeline.stages") or info.name == "pipeline.__main__":
            continue
        module = importlib.import_module(info.name)
        for name, obj in vars(module).items():
            if isinstance(obj, CPUDispatcher):
                found.append(obj)
                assert obj.py_func.__module__ == KERNEL, (info.name, name)
    assert found  # the kernel itself is found


def test_no_module_but_the_kernel_uses_numba():
    root = Path(pipeline.__file__).parent
    for path in root.rglob("*.py"):
        if path.name == "kernel.py" and path.parent.name == "model":
            continue
        text = path.read_text()
        assert "njit" not in text and "numba.jit" not in text and "@jit" not in text, path


def test_the_kernel_imports_nothing_of_the_package():
    # numba compiles a module's globals into the code as constants, and the cache keys
    # on the kernel's own file: a constant imported from another module (a status code,
    # a tolerance) could change without the cached kernel seeing it.
    path = Path(pipeline.__file__).parent / "model" / "kernel.py"
    imported = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            imported.update(alias.name.split(".")[0] for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            imported.add((node.module or ".").split(".")[0])
    assert imported <= {"__future__", "collections", "math", "numpy", "numba"}, imported


def test_edited_kernel_source_reaches_cached_callers(tmp_path):
    # A module shaped like the kernel: a cached caller of a cached callee in one file.
    source = textwrap.dedent("""
        from numba import njit, prange

        @njit(cache=True)
        def callee(x):
            return x * FACTOR

        @njit(cache=True, parallel=True)
        def caller(xs, out):
            for i in prange(xs.shape[0]):
                out[i] = callee(xs[i])
    """)
    script = "import numpy as np, modk; o = np.empty(3); modk.caller(np.ones(3), o); print(o[0])"
    env_cmd = [sys.executable, "-c", script]

    def run(factor):
        (tmp_path / "modk.py").write_text(f"FACTOR = {factor}\n" + source)
        out = subprocess.run(env_cmd, cwd=tmp_path, capture_output=True, text=True, check=True)
        return float(out.stdout.strip())

    assert run(2.0) == 2.0
    assert run(2.0) == 2.0  # from the cache
    assert run(3.0) == 3.0  # the edit invalidates the cache of both functions
