"""The recording of a reefed opening marks its stages and draws its reefed radii; an
unreefed history (``stage`` 0 throughout) records nothing more."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from rerun.chunk import RrdReader

from pipeline.recording import AXES, write_recording
from pipeline.recording.write import is_reefed_history, reefed_radii, stage_starts, summary_text
from tests.fixtures_reefed import HISTORY_STAGES, write_reefed_fixture
from tests.integration.test_record_stage import _read, _series


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    fx = write_reefed_fixture(tmp_path_factory.mktemp("rec") / "outputs" / "reefed", n=2000)
    path = write_recording(fx["dir"])
    return fx, path, _read(path)


def _top(fx) -> pd.DataFrame:
    h = fx["histories"]
    case = int(h[h["selection"] == "highest_load"].groupby("case_id")["force_N"].max().idxmax())
    return h[h["case_id"] == case].sort_values("t")


def test_the_stage_starts_are_those_of_the_construction(recorded):
    fx, _, entities = recorded
    top = _top(fx)
    s = top["t_normalized"].to_numpy()
    # the construction's stages start at t / t_i = 0, 0.3, 0.6 (reefed 1, reefed 2, full)
    expected_s = [0.0, HISTORY_STAGES[1][1], HISTORY_STAGES[1][3]]
    starts = stage_starts(top)
    assert [code for _, code in starts] == [1, 2, 0]
    np.testing.assert_allclose([s[r] for r, _ in starts], expected_s, atol=1.0 / 80)
    for axis in AXES:
        t, v = _series(entities, f"/histories/{axis.name}/r_c/stage_starts", axis.name)
        rows = [r for r, _ in starts]
        np.testing.assert_allclose(t, top[axis.column].to_numpy()[rows], atol=0.5 / axis.scale * (1 + 1e-9))
        np.testing.assert_array_equal(v, top["r_c"].to_numpy()[rows])
        _, code = _series(entities, f"/stages/{axis.name}/stage", axis.name)
        np.testing.assert_array_equal(code, top["stage"].to_numpy(dtype=float))


def test_the_reefed_radii_are_drawn_at_r_r(recorded):
    fx, _, entities = recorded
    top = _top(fx)
    radii = reefed_radii(top)
    assert radii == pytest.approx({code: r_r for code, *_, r_r in HISTORY_STAGES})
    rp = float(top["rp_m"].iloc[0])
    for code, r_r in radii.items():
        strips = entities[f"/canopy/reefed/stage_{code}"]["static"]["LineStrips2D:strips"]
        widest = max(np.abs(np.asarray(p, dtype=float)[:, 1]).max() for p in strips)
        assert widest == pytest.approx(r_r * rp, rel=1e-6)  # float32 strips; the canopy's largest radius R_c = r_r R_p


def test_each_stages_bands_are_recorded_on_its_own_axis(recorded):
    # the bands of envelope.parquet's t_normalized_<stage> rows, at x = 1000 u, and a tab
    # of their views in the blueprint
    from pipeline.outputs.folder import stage_axes_of
    from pipeline.recording.layout import STAGE_AXES, blueprint

    fx, _, entities = recorded
    bands = fx["bands"]
    names = stage_axes_of(bands)
    assert names == ["t_normalized_reefed_1", "t_normalized_reefed_2", "t_normalized_full"]
    scale = {a.name: a.scale for a in STAGE_AXES}
    for name in names:
        rows = bands[(bands["axis"] == name) & (bands["quantity"] == "force_N")].sort_values("x")
        rows = rows[np.isfinite(rows["p50"])]
        rec = entities[f"/envelope/{name}/force_N/p50"]["rows"].to_pandas().dropna(subset=["x"]).sort_values("x")
        np.testing.assert_allclose(rec["x"].to_numpy() / scale[name], rows["x"], atol=0.5 / scale[name] * (1 + 1e-9))
        np.testing.assert_allclose([v[0] for v in rec["Scalars:scalars"]], rows["p50"], rtol=1e-12)
    tabs = blueprint(stage_axes=tuple(names)).root_container.contents[0].contents
    assert len(tabs) == len(AXES) + 1 and "per stage" in str(tabs[-1].name)
    assert len(blueprint().root_container.contents[0].contents) == len(AXES)


def test_the_summary_gives_the_loads_per_stage(recorded):
    fx, _, entities = recorded
    (text,) = entities["/summary"]["static"]["TextDocument:text"]
    assert "## Stages" in text and "Stage that governs: reefed_2" in text


def test_an_unreefed_history_records_no_stage():
    h = pd.DataFrame({"t": [0.0, 1.0, 2.0], "r_c": [0.2, 0.6, 1.0], "stage": 0, "phase": [0, 0, 1]})
    assert not is_reefed_history(h) and not is_reefed_history(h.drop(columns="stage"))
    assert "## Stages" not in summary_text({"name": "u"}, {"peak_force_N": {"n": 1}, "n_cases": 1})


def test_an_unreefed_recording_has_no_stage_entities(tmp_path):
    from tests.fixtures_envelope import write_envelope_fixture

    fx = write_envelope_fixture(tmp_path / "outputs" / "u", n=400, n_failed=0)
    path = write_recording(fx["dir"])
    logged = str(RrdReader(str(path)).store().summary())
    assert "stage" not in logged and "/canopy/reefed" not in logged
