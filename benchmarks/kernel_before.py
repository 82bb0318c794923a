"""The kernel of another commit, loaded beside this checkout's in one process, for timing
the two in turns on the same cases (``bench_model.py --before COMMIT``).

The kernel module is self-contained (numpy, numba, math), so the commit's
``pipeline/model/kernel.py`` is written under ``benchmarks/.kernel_before/<commit>/`` (its
numba cache beside it, compiled once) and imported under a name of its own.
"""

from __future__ import annotations

import importlib.util
import subprocess
import sys
from pathlib import Path
from types import ModuleType

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
KERNEL_PATH = "pipeline/model/kernel.py"


def load_kernel(commit: str) -> ModuleType:
    """The module pipeline/model/kernel.py of ``commit`` (a git revision of this repository)."""
    full = subprocess.run(["git", "rev-parse", "--verify", f"{commit}^{{commit}}"], cwd=ROOT,
                          capture_output=True, text=True, check=True).stdout.strip()
    source = subprocess.run(["git", "show", f"{full}:{KERNEL_PATH}"], cwd=ROOT, capture_output=True,
                            text=True, check=True).stdout
    name = f"kernel_{full[:12]}"
    path = ROOT / "benchmarks" / ".kernel_before" / full[:12] / f"{name}.py"
    path.parent.mkdir(parents=True, exist_ok=True)
    if not path.exists() or path.read_text() != source:  # rewritten only when it differs
        path.write_text(source)
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return module


def run_before(module: ModuleType, params: np.ndarray, n_blocks: int) -> tuple[np.ndarray, np.ndarray]:
    """(results, status codes) of the other kernel on the leading columns of ``params``
    that its layout has (this checkout's parameters extend that layout)."""
    old = np.ascontiguousarray(params[:, :module.N_PARAMS])
    out = np.empty((old.shape[0], module.N_OUT))
    status = np.empty(old.shape[0], dtype=np.int64)
    module.integrate_batch(old, out, status, n_blocks)
    return out, status


def median_interval(ratios: np.ndarray, confidence: float = 0.95) -> tuple[float, float, float]:
    """(median, low, high) of paired ratios, the interval distribution-free from the order
    statistics (the binomial(n, 1/2) quantiles; Hollander and Wolfe, Nonparametric
    Statistical Methods, 3.6)."""
    from scipy.stats import binom

    x = np.sort(np.asarray(ratios, dtype=float))
    n = x.size
    # the d-th smallest to the d-th largest (1-based), d the largest with P(B <= d - 1) <= alpha / 2
    d = max(1, int(binom.ppf((1.0 - confidence) / 2.0, n, 0.5)))
    return float(np.median(x)), float(x[d - 1]), float(x[n - d])
