"""The kernel's memory by name: no jitted function takes more than eight positional
arguments (the rest are grouped in named tuples), no scratch row or column is addressed by
a raw index, and every field of the run record is read somewhere."""

import ast
import inspect
import re
from pathlib import Path

from numba.core.registry import CPUDispatcher

from pipeline.model import kernel as k

SOURCE = Path(k.__file__).read_text()
MAX_ARGUMENTS = 8


def _jitted():
    return {name: obj for name, obj in vars(k).items() if isinstance(obj, CPUDispatcher)}


def test_no_jitted_function_takes_more_than_eight_arguments():
    jitted = _jitted()
    assert len(jitted) > 40  # the kernel's functions are found
    long = {name: len(inspect.signature(f.py_func).parameters) for name, f in jitted.items()
            if len(inspect.signature(f.py_func).parameters) > MAX_ARGUMENTS}
    assert not long, long


def test_no_raw_slot_index():
    # a scratch array, run record, lane memory or history addressed by a number
    raw = re.findall(r"\b(?:work|works\[l\]|run|runs\[l\]|hist|kept|lanes)\[\s*\d+\s*[\],:]",
                     SOURCE)
    assert not raw, raw
    raw_columns = re.findall(r"\b(?:hist|hists\[g\]|row)\[[^\]]*,\s*\d+\s*\]", SOURCE)
    assert not raw_columns, raw_columns


def test_every_run_field_is_used():
    tree = ast.parse(SOURCE)
    attributes = {node.attr for node in ast.walk(tree) if isinstance(node, ast.Attribute)}
    unused = [name for name in k.RUN_DTYPE.names if name not in attributes]
    assert not unused, unused


def test_scratch_rows_are_distinct_and_inside():
    rows = {"W_K_FIRST": 1, "W_K_LAST": 1, "W_Q": 4, "W_Q_PREV": 4, "W_Y": 1, "W_Y_NEW": 1,
            "W_Y_PREV": 1, "W_Y_TMP": 1, "W_D_TMP": 1, "W_FORCES": 1, "BAND_CURSOR": 1}
    taken = []
    for name, n in rows.items():
        start = getattr(k, name)
        taken.extend(range(start, start + n))
    assert sorted(taken) == list(range(k.N_WORK))
    assert k.N_FORCE_SAMPLES <= k.N_ROW
