"""Drag-coefficient table and its interpolation.

The table is read here with the csv module and decimal arithmetic, independently of
:mod:`pipeline.coefficients`.
"""

from __future__ import annotations

import csv
from decimal import Decimal
from pathlib import Path

import numpy as np
import pytest

from pipeline.coefficients import (
    DEFAULT_DRAG_TABLE,
    PARACHUTE_TYPES,
    area_ratio,
    case_area_drag_coefficient,
    drag_coefficient,
    drag_coefficient_uncertainty,
    load_drag_table,
    projected_area_drag_coefficient,
)
from pipeline.errors import InputError

TABLE = Path(__file__).resolve().parents[2] / "data" / "coefficients" / "drag_coefficients.csv"
HEADER = "parachute_type,mach,cd_nominal,cd_projected,relative_uncertainty,source"
META = "projected_area_ratio: 0.5\n"


def write_table(path: Path, text: str, meta: str | None = META) -> Path:
    """A drag table and (unless ``meta`` is None) its metadata file beside it."""
    path.write_text(text, encoding="utf-8")
    if meta is not None:
        path.with_name(f"{path.stem}.meta.yaml").write_text(meta, encoding="utf-8")
    return path


def rows() -> list[dict[str, str]]:
    with open(TABLE, newline="", encoding="utf-8") as handle:
        return list(csv.DictReader(handle))


def points(kind: str, column: str = "cd_projected") -> tuple[np.ndarray, np.ndarray]:
    selected = sorted((float(r["mach"]), float(r[column])) for r in rows() if r["parachute_type"] == kind)
    return np.array([m for m, _ in selected]), np.array([v for _, v in selected])


def test_default_path_is_the_shipped_file():
    assert DEFAULT_DRAG_TABLE == TABLE
    assert TABLE.exists()


def test_projected_is_twice_nominal_in_the_file():
    # S_p = 0.5 S_0, so C_D on S_p is twice C_D on S_0; exact in decimal.
    for r in rows():
        assert Decimal(r["cd_projected"]) == 2 * Decimal(r["cd_nominal"]), r


def test_every_row_names_a_source_and_a_moderate_uncertainty():
    for r in rows():
        assert r["source"].strip()
        assert 0.05 <= float(r["relative_uncertainty"]) <= 0.30


def test_every_type_is_covered_and_dgb_spans_mach_0_to_3_5():
    kinds = {r["parachute_type"] for r in rows()}
    assert kinds == set(PARACHUTE_TYPES)
    mach, _ = points("disk_gap_band")
    assert mach.min() == 0.0 and mach.max() >= 3.5


def test_dgb_values_follow_the_cited_facts():
    # Subsonic C_D0 0.53-0.58 on S_0 (AGARD-AG-319), so 1.06-1.16 on S_p.
    assert 1.06 <= float(drag_coefficient("disk_gap_band", 0.3)) <= 1.16
    # 0.52 averaged from M 1.56 (NASA TM X-1451).
    assert float(drag_coefficient("disk_gap_band", 1.56)) == pytest.approx(1.04)
    # The paper: C_D falls at supersonic speed, with no drag rise above M 1.
    mach = np.linspace(1.0, 3.5, 26)
    cd = drag_coefficient("disk_gap_band", mach)
    assert np.all(np.diff(cd) <= 0)
    assert cd.max() <= float(drag_coefficient("disk_gap_band", 0.6))


@pytest.mark.parametrize("kind", PARACHUTE_TYPES)
def test_interpolation_hits_table_points(kind):
    mach, cd = points(kind)
    assert np.array_equal(drag_coefficient(kind, mach), cd)
    _, unc = points(kind, "relative_uncertainty")
    assert np.array_equal(drag_coefficient_uncertainty(kind, mach), unc)


@pytest.mark.parametrize("kind", PARACHUTE_TYPES)
def test_interpolation_is_linear_between_neighbours(kind):
    mach, cd = points(kind)
    for (m0, c0), (m1, c1) in zip(zip(mach, cd), zip(mach[1:], cd[1:])):
        for w in (0.25, 0.5, 0.75):
            got = float(drag_coefficient(kind, m0 + w * (m1 - m0)))
            assert got == pytest.approx(c0 + w * (c1 - c0), rel=1e-12)
            assert min(c0, c1) <= got <= max(c0, c1)


def test_clamped_beyond_the_table():
    mach, cd = points("disk_gap_band")
    assert float(drag_coefficient("disk_gap_band", 10.0)) == cd[-1]
    table = load_drag_table()
    trimmed = table[(table["parachute_type"] == "disk_gap_band") & (table["mach"] >= 1.0)]
    assert float(drag_coefficient("disk_gap_band", 0.2, table=trimmed)) == trimmed["cd_projected"].iloc[0]


def test_vectorised_shape():
    m = np.array([[0.0, 1.0], [2.0, 3.0]])
    assert drag_coefficient("ringsail", m).shape == (2, 2)
    assert drag_coefficient("ringsail", 0.5).shape == ()


def test_unknown_type_refused():
    with pytest.raises(InputError) as info:
        drag_coefficient("cross", 1.0)
    message = str(info.value)
    assert "'cross'" in message
    assert all(kind in message for kind in PARACHUTE_TYPES)


def test_negative_mach_refused():
    with pytest.raises(InputError, match="Mach"):
        drag_coefficient("disk_gap_band", [-0.1, 1.0])


@pytest.mark.parametrize(
    ("line", "column", "expected"),
    [
        ("disk_gap_band,x,0.55,1.10,0.10,src", "mach", "finite number"),
        ("disk_gap_band,-1,0.55,1.10,0.10,src", "mach", ">= 0"),
        ("cross,0,0.55,1.10,0.10,src", "parachute_type", "known: disk_gap_band"),
        ("disk_gap_band,1,0.55,1.00,0.10,src", "cd_projected", "S_p = 0.5 S_0"),
        ("disk_gap_band,1,0,0,0.10,src", "cd_nominal", "> 0"),
        ("disk_gap_band,1,0.55,1.10,1.5,src", "relative_uncertainty", "(0, 1)"),
        ("disk_gap_band,1,0.55,1.10,0.10,", "source", "assumption"),
        ("disk_gap_band,0,0.50,1.00,0.10,src", "mach", "repeated"),
    ],
)
def test_bad_table_refused(tmp_path, line, column, expected):
    path = write_table(tmp_path / "cd.csv", f"{HEADER}\ndisk_gap_band,0,0.55,1.10,0.10,src\n{line}\n")
    with pytest.raises(InputError) as info:
        load_drag_table(path)
    message = str(info.value)
    assert str(path) in message and "data row 2" in message and f"'{column}'" in message
    assert expected in message


def test_replacement_table_is_used(tmp_path):
    path = write_table(
        tmp_path / "cd.csv",
        f"{HEADER}\ndisk_gap_band,0,0.6,1.2,0.1,own tunnel\ndisk_gap_band,2,0.4,0.8,0.1,own tunnel\n",
    )
    table = load_drag_table(path)
    assert float(drag_coefficient("disk_gap_band", 1.0, table=table)) == pytest.approx(1.0)
    with pytest.raises(InputError, match="no rows for parachute type 'ringsail'"):
        drag_coefficient("ringsail", 1.0, table=table)


# --------------------------------------------------------------------------- area basis


def test_the_shipped_metadata_states_the_papers_basis():
    # The file beside the table, read independently of the module.
    import yaml

    meta = yaml.safe_load((TABLE.parent / "drag_coefficients.meta.yaml").read_text(encoding="utf-8"))
    assert meta["projected_area_ratio"] == 0.5
    assert area_ratio() == 0.5
    assert load_drag_table().attrs["projected_area_ratio"] == 0.5


@pytest.mark.parametrize(("meta", "expected"), [
    (None, "metadata of cd.csv not found"),
    ("other: 1\n", "projected_area_ratio: missing required field"),
    ("projected_area_ratio: 1.5\n", "projected_area_ratio: expected a number in (0, 1]"),
    ("projected_area_ratio: half\n", "projected_area_ratio: expected a number"),
])
def test_a_table_without_its_area_basis_is_refused(tmp_path, meta, expected):
    path = write_table(tmp_path / "cd.csv", f"{HEADER}\ndisk_gap_band,0,0.55,1.10,0.10,src\n", meta)
    with pytest.raises(InputError) as info:
        load_drag_table(path)
    message = str(info.value)
    assert "cd.meta.yaml" in message and expected in message and "\n" not in message


def test_the_basis_of_a_replacement_table_is_its_own(tmp_path):
    # A table on S_p = 0.6 S_0: cd_projected = cd_nominal / 0.6; C_D0 back from either column.
    path = write_table(tmp_path / "cd.csv", f"{HEADER}\ndisk_gap_band,0,0.6,1.0,0.1,own tunnel\n",
                       "projected_area_ratio: 0.6\n")
    table = load_drag_table(path)
    assert area_ratio(table) == 0.6
    # C_D0 = 0.6 on S_0 = pi D_0^2 / 4; on pi (0.3 D_0)^2: 0.6 / (4 x 0.09).
    got = float(projected_area_drag_coefficient("disk_gap_band", 0.0, 0.3, table=table))
    assert got == pytest.approx(0.6 / 0.36, rel=1e-12)
    frame = table.copy()
    frame.attrs = {}
    with pytest.raises(InputError, match="projected_area_ratio"):
        drag_coefficient("disk_gap_band", 0.0, table=frame)


@pytest.mark.parametrize("kind", PARACHUTE_TYPES)
def test_projected_area_c_d_keeps_the_nominal_drag(kind):
    # C_D pi R_p^2 = C_D0 S_0 (the handbook's nominal-area drag, cd_nominal of the file)
    # whatever R_p / D_0; at the paper's 0.35 it is the table's value x 0.5 / 0.49.
    mach, cd0 = points(kind, "cd_nominal")
    d0 = 2.0
    s0 = np.pi * d0**2 / 4
    for rp_over_d0 in (0.30, 0.33, 0.35, 0.38, 0.42):
        c_d = projected_area_drag_coefficient(kind, mach, rp_over_d0)
        np.testing.assert_allclose(c_d * np.pi * (rp_over_d0 * d0) ** 2, cd0 * s0, rtol=1e-12)
    _, table = points(kind)
    np.testing.assert_allclose(projected_area_drag_coefficient(kind, mach, 0.35), table * 0.5 / 0.49, rtol=1e-12)


@pytest.mark.parametrize("kind", PARACHUTE_TYPES)
def test_case_area_c_d_of_the_tables_c_d_keeps_the_nominal_drag(kind):
    # from the table's own C_D (cd_projected of the file): C_D pi R_p^2 = cd_nominal S_0
    mach, cd_projected = points(kind)
    _, cd0 = points(kind, "cd_nominal")
    rp_over_d0 = np.linspace(0.30, 0.42, mach.size)
    c_d = case_area_drag_coefficient(cd_projected, rp_over_d0)
    np.testing.assert_allclose(c_d * np.pi * rp_over_d0**2, cd0 * np.pi / 4, rtol=1e-12)
    assert np.array_equal(c_d, projected_area_drag_coefficient(kind, mach, rp_over_d0))
