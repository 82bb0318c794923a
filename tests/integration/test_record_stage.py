"""Stage ``record``: the .rrd read back holds the envelope, the histories and the canopy."""

from __future__ import annotations

import hashlib
import json
import math
from collections import defaultdict

import numpy as np
import pandas as pd
import pyarrow as pa
import pytest
from rerun.chunk import RrdReader

from pipeline import cli
from tests.fixtures_envelope import write_envelope_fixture


@pytest.fixture()
def only_record(monkeypatch):
    # The CLI imports every stage module; test this stage on its own.
    monkeypatch.setattr(cli, "STAGES", [("record", "pipeline.stages.record")])


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    root = tmp_path_factory.mktemp("rec")
    # 2 failures of 4000: the design load, every failure counted as an exceedance, exists
    info = write_envelope_fixture(root / "outputs" / "demo", n=4000, name="demo", seed=3, n_failed=2)
    import pipeline.cli as c

    saved = c.STAGES
    c.STAGES = [("record", "pipeline.stages.record")]
    try:
        assert c.main(["record", "--out", str(info["dir"])]) == 0
    finally:
        c.STAGES = saved
    path = info["dir"] / "demo.rrd"
    return info, path, _read(path)


def _read(path, store=None):
    """entity path -> {"static": {column: value}, "rows": pyarrow Table of temporal rows}."""
    reader = RrdReader(path)
    static: dict[str, dict] = defaultdict(dict)
    batches: dict[str, list] = defaultdict(list)
    for chunk in reader.stream(store=store):
        batch = chunk.to_record_batch()
        entity = batch.schema.metadata[b"rerun:entity_path"].decode()
        kinds = {f.name: (f.metadata or {}).get(b"rerun:kind", b"").decode() for f in batch.schema}
        if not any(k == "index" for k in kinds.values()):
            for name, kind in kinds.items():
                if kind == "data":
                    static[entity][name] = batch.column(name).to_pylist()[-1]
        else:
            batches[entity].append(pa.Table.from_batches([batch]))
    rows = {e: pa.concat_tables(b, promote_options="default") for e, b in batches.items()}
    return {e: {"static": static.get(e, {}), "rows": rows.get(e)} for e in set(static) | set(rows)}


def _points(strip) -> np.ndarray:
    return np.array([np.asarray(p, dtype=float) for p in strip])


#: Axis -> x per axis unit on the sequence timeline "x": the recording's documented scales.
SCALES = {"t_star": 1e3, "time_s": 1e6, "t_normalized": 1e3}


def _series(entities, entity, axis):
    """(axis values, scalars) of a series; the axis value is x / scale, to half a unit of x."""
    rows = entities[entity]["rows"].to_pandas()
    rows = rows.dropna(subset=["x"]).sort_values("x")
    t = rows["x"].to_numpy(dtype=np.int64) / SCALES[axis]
    v = np.array([x[0] for x in rows["Scalars:scalars"]])
    return t, v


def _atol(axis):
    return 0.5 / SCALES[axis] * (1 + 1e-9)


def test_envelope_series_equal_the_parquet(recorded):
    info, _, entities = recorded
    bands = pd.read_parquet(info["dir"] / "envelope.parquet")
    for axis, quantity in (("t_star", "f_x"), ("time_s", "force_N"), ("t_normalized", "f_x"),
                           ("t_normalized", "force_N")):
        frame = bands[(bands["axis"] == axis) & (bands["quantity"] == quantity)].sort_values("x")
        for band in ("p1", "p5", "p50", "p95", "p99", "p99_865"):
            expected = frame[np.isfinite(frame[band])]
            t, v = _series(entities, f"/envelope/{axis}/{quantity}/{band}", axis)
            assert v.size == len(expected), (axis, quantity, band)
            np.testing.assert_array_equal(v, expected[band].to_numpy())
            # x is an integer: the axis value rounded to one unit of x.
            np.testing.assert_allclose(t, expected["x"].to_numpy(), rtol=0, atol=_atol(axis))
    # p99_865 is NaN at the tails of the fixture: those points are left out, not logged.
    assert bands["p99_865"].isna().any()


def test_series_styles(recorded):
    _, _, entities = recorded
    static = entities["/envelope/t_star/f_x/p50"]["static"]
    assert static["SeriesLines:names"] == ["median (P50)"]
    assert entities["/envelope/time_s/force_N/p99_865"]["static"]["SeriesLines:names"] == ["P99.865"]
    # The design load is a horizontal line at envelope.json's value.
    env = json.loads((recorded[0]["dir"] / "envelope.json").read_text())
    _, v = _series(entities, "/envelope/time_s/force_N/design_load", "time_s")
    assert np.all(v == env["design_load_N"])


def test_histories_equal_the_parquet(recorded):
    info, _, entities = recorded
    hist = pd.read_parquet(info["dir"] / "histories.parquet")
    # The fixture's highest-load case was chosen from results/ (largest peak force).
    top = info["highest_case_id"]
    case = hist[hist["case_id"] == top].sort_values("t")
    assert set(case["selection"]) == {"highest_load"}
    # the highest-load case under "top", drawn last (over the others)
    entity = f"/histories/t_star/f_x/top/case_{top:06d}"
    t, v = _series(entities, entity, "t_star")
    np.testing.assert_array_equal(v, case["f_x"].to_numpy())
    np.testing.assert_allclose(t, case["t"].to_numpy(), atol=_atol("t_star"), rtol=0)
    t, v = _series(entities, f"/histories/time_s/force_N/top/case_{top:06d}", "time_s")
    np.testing.assert_array_equal(v, case["force_N"].to_numpy())
    np.testing.assert_allclose(t, case["time_s"].to_numpy(), atol=_atol("time_s"), rtol=0)
    t, v = _series(entities, f"/histories/t_normalized/r_c/top/case_{top:06d}", "t_normalized")
    np.testing.assert_array_equal(v, case["r_c"].to_numpy())
    np.testing.assert_allclose(t, case["t_normalized"].to_numpy(), atol=_atol("t_normalized"), rtol=0)
    assert entities[entity]["static"]["SeriesLines:names"] == [f"highest load: case {top}"]
    # Every random history is there too, with r_c, over every axis.
    for cid in hist.loc[hist["selection"] == "random", "case_id"].unique():
        for axis in SCALES:
            for quantity in ("f_x", "force_N", "r_c"):
                assert f"/histories/{axis}/{quantity}/random/case_{cid:06d}" in entities


def test_canopy_animation(recorded):
    info, _, entities = recorded
    hist = pd.read_parquet(info["dir"] / "histories.parquet")
    case = hist[hist["case_id"] == info["highest_case_id"]].sort_values("t")
    rows = entities["/canopy/t_star/cap"]["rows"].to_pandas().sort_values("x")
    assert len(rows) == len(case)
    np.testing.assert_allclose(rows["x"].to_numpy() / SCALES["t_star"], case["t"].to_numpy(),
                               atol=_atol("t_star"), rtol=0)
    lines = entities["/canopy/t_star/lines"]["rows"].to_pandas().sort_values("x")
    assert all(len(s) == 2 for s in lines["LineStrips2D:strips"])
    # At the last point r_c = 1: rim at +-R_p, f2 = sqrt(a^2 - 1) behind the forebody,
    # a = x0 - pi / 2 (Eq. 6), crown r_c further back; all in metres.
    rp, x0 = case["rp_m"].iloc[-1], case["x0"].iloc[-1]
    assert case["r_c"].iloc[-1] == pytest.approx(1.0)
    f2 = math.sqrt((x0 - math.pi / 2) ** 2 - 1.0)
    cap = _points(rows["LineStrips2D:strips"].iloc[-1][0])
    assert cap[0] == pytest.approx([-f2 * rp, rp], rel=1e-6)
    assert cap[-1] == pytest.approx([-f2 * rp, -rp], rel=1e-6)
    assert cap[:, 0].min() == pytest.approx(-(f2 + 1.0) * rp, rel=1e-6)
    upper = _points(lines["LineStrips2D:strips"].iloc[-1][0])
    assert upper[0] == pytest.approx([0.0, 0.0])
    # The animation runs over all three axes, the strips only temporal (static ones would hide them).
    for axis in SCALES:
        cap = entities[f"/canopy/{axis}/cap"]
        assert len(cap["rows"]) == len(case)
        assert "LineStrips2D:strips" not in cap["static"]
    assert "/canopy/full_inflation" in entities and "/canopy/forebody" in entities


def test_summary_text(recorded):
    info, _, entities = recorded
    env = json.loads((info["dir"] / "envelope.json").read_text())
    text = entities["/summary"]["static"]["TextDocument:text"][0]
    assert entities["/summary"]["static"]["TextDocument:media_type"] == ["text/markdown"]
    assert f"{float(env['design_load_N']):.3e}" == f"{float(text.split('**Design load: ')[1].split(' N')[0]):.3e}"
    assert "demo" in text


def test_recording_id_and_blueprint(recorded):
    info, path, _ = recorded
    reader = RrdReader(path)
    (rec,) = reader.recordings()
    assert rec.application_id == "parachute_inflation"
    from pipeline.recording import recording_id

    experiment = json.loads((info["dir"] / "experiment.json").read_text())
    assert rec.recording_id == recording_id(experiment)
    assert recording_id(dict(experiment)) == rec.recording_id
    assert recording_id({**experiment, "name": "other"}) != rec.recording_id
    (bp,) = reader.blueprints()
    # Blueprint components are rows on the "blueprint" timeline.
    blue = {}
    for entity, v in _read(path, store=bp).items():
        if v["rows"] is not None:
            blue[entity] = {name: v["rows"].column(name).to_pylist() for name in v["rows"].column_names}
    views = {e: (c["ViewBlueprint:space_origin"][0][0], (c.get("ViewBlueprint:display_name") or [[None]])[0][0])
             for e, c in blue.items() if "ViewBlueprint:space_origin" in c}
    origins = {o.lstrip("/") for o, _ in views.values()}
    for origin in ("envelope/t_star/f_x", "envelope/time_s/force_N", "envelope/t_normalized/force_N",
                   "histories/t_star/f_x", "histories/time_s/force_N", "histories/t_star/r_c",
                   "histories/time_s/r_c", "histories/t_normalized/r_c", "canopy", "summary"):
        assert origin in origins, origin
    assert blue["/time_panel"]["TimePanelBlueprint:timeline"] == [["x"]]
    # The viewer lists the recording by name, not by its id.
    assert entities_name(path) == "demo: load envelope"


def entities_name(path):
    props = _read(path)["/__properties"]["static"]
    return props["RecordingInfo:name"][0]


def test_missing_input_writes_nothing(tmp_path, capsys, only_record):
    info = write_envelope_fixture(tmp_path / "out", n=300, name="gone")
    (info["dir"] / "histories.parquet").unlink()
    before = sorted(p.name for p in info["dir"].iterdir())
    assert cli.main(["record", "--out", str(info["dir"])]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "histories.parquet" in err
    assert sorted(p.name for p in info["dir"].iterdir()) == before


def test_name_option(tmp_path, only_record):
    info = write_envelope_fixture(tmp_path / "out", n=300, name="named")
    assert cli.main(["record", "--out", str(info["dir"]), "--name", "custom"]) == 0
    assert (info["dir"] / "custom.rrd").is_file()
    assert not (info["dir"] / "named.rrd").exists()
    assert not [p for p in info["dir"].iterdir() if p.name.startswith(".")]  # no temporaries


def test_views_show_their_data(recorded):
    """Every plot's visible range on "x" spans exactly its axis's data (drawn bands, histories)."""
    info, path, _ = recorded
    (bp,) = RrdReader(path).blueprints()
    blue = {e: v["rows"] for e, v in _read(path, store=bp).items() if v["rows"] is not None}
    bands = pd.read_parquet(info["dir"] / "envelope.parquet")
    hist = pd.read_parquet(info["dir"] / "histories.parquet")
    drawn = bands[bands[["p1", "p50", "p99", "p99_865"]].notna().any(axis=1)]
    columns = {"t_star": "t", "time_s": "time_s", "t_normalized": "t_normalized"}
    plots = 0
    for entity, rows in blue.items():
        if "ViewBlueprint:class_identifier" not in rows.column_names:
            continue
        if rows.column("ViewBlueprint:class_identifier").to_pylist()[0][0] != "TimeSeries":
            continue
        origin = rows.column("ViewBlueprint:space_origin").to_pylist()[0][0].strip("/")
        axis = origin.split("/")[1]
        values = np.concatenate([drawn.loc[drawn["axis"] == axis, "x"].to_numpy(), hist[columns[axis]].to_numpy()])
        ranges = blue[f"{entity}/VisibleTimeRanges"].column("VisibleTimeRanges:ranges").to_pylist()[0]
        (only,) = ranges
        assert only["timeline"] == "x"
        got = np.array([only["range"]["start"], only["range"]["end"]]) / SCALES[axis]
        np.testing.assert_allclose(got, [values.min(), values.max()], atol=_atol(axis), rtol=0)
        plots += 1
    assert plots == 9  # three plots in each of the three tabs


def test_histories_of_other_cases_are_refused(tmp_path, capsys, only_record):
    info = write_envelope_fixture(tmp_path / "out", n=300, name="stale")
    cases = pd.read_parquet(info["dir"] / "cases.parquet")
    cases.loc[0, "altitude_m"] += 1.0
    cases.to_parquet(info["dir"] / "cases.parquet", index=False)
    before = sorted(p.name for p in info["dir"].iterdir())
    assert cli.main(["record", "--out", str(info["dir"])]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "rerun simulate" in err
    assert sorted(p.name for p in info["dir"].iterdir()) == before


def test_the_manifest_describes_the_recording_the_same_at_every_run(tmp_path, only_record):
    info = write_envelope_fixture(tmp_path / "out", n=300, name="twice")
    d = info["dir"]
    assert cli.main(["record", "--out", str(d)]) == 0
    first = (d / "recording.json").read_bytes()
    assert cli.main(["record", "--out", str(d)]) == 0
    assert (d / "recording.json").read_bytes() == first
    manifest = json.loads(first)
    assert manifest["rrd"] == "twice.rrd"
    for name in ("envelope.json", "envelope.parquet", "histories.parquet", "experiment.json"):
        assert manifest["inputs"][name] == hashlib.sha256((d / name).read_bytes()).hexdigest()
    from rerun.chunk import RrdReader

    logged = str(RrdReader(str(d / "twice.rrd")).store().summary())
    assert manifest["entities"] and all(entity in logged for entity in manifest["entities"])


def _views(path):
    (bp,) = RrdReader(path).blueprints()
    views = {}
    for entity, v in _read(path, store=bp).items():
        if v["rows"] is not None and "ViewBlueprint:space_origin" in v["rows"].column_names:
            c = {name: v["rows"].column(name).to_pylist() for name in v["rows"].column_names}
            views[c["ViewBlueprint:space_origin"][0][0].lstrip("/")] = (c.get("ViewBlueprint:display_name")
                                                                        or [[""]])[0][0]
    return views


@pytest.mark.parametrize("factor", [2.0, 1e3])
def test_factored_bands_are_labelled_and_carry_the_design_load(tmp_path, only_record, factor):
    """With bands of the force with the model form, the recording says which band is
    which, draws the design load on the factored ones (not on the model's), and draws
    their log10 when a heavy tail would flatten them on a linear axis."""
    from pipeline import io
    from pipeline.outputs.folder import BAND_UNITS, band_unit_columns

    # no failure: the design load exists (failures count as exceedances, and 2 % would take its rank)
    info = write_envelope_fixture(tmp_path / "out", n=2000, name="factored", seed=3, n_failed=0)
    path = info["dir"] / "envelope.parquet"
    bands = pd.read_parquet(path)
    factored = bands[bands["quantity"] == "force_N"].copy()
    factored["quantity"] = "force_factored_N"
    columns = [c for c in bands if c.startswith("p")]
    factored[columns] = factored[columns] * np.where(np.array([c == "p99_865" for c in columns]), factor, 1.0)
    io.write_parquet(path, pd.concat([bands, factored], ignore_index=True), units=BAND_UNITS,
                     unit_columns=band_unit_columns())
    assert cli.main(["record", "--out", str(info["dir"])]) == 0
    rrd = info["dir"] / "factored.rrd"
    entities = _read(rrd)
    env = json.loads((info["dir"] / "envelope.json").read_text())
    heavy = factor > 10.0
    quantity = "log10_force_factored_N" if heavy else "force_factored_N"
    _, v = _series(entities, f"/envelope/time_s/{quantity}/design_load", "time_s")
    assert np.allclose(v, math.log10(env["design_load_N"]) if heavy else env["design_load_N"])
    assert "/envelope/time_s/force_N/design_load" not in entities
    frame = factored[factored["axis"] == "time_s"].sort_values("x")
    _, v = _series(entities, f"/envelope/time_s/{quantity}/p50", "time_s")
    expected = frame["p50"].to_numpy()
    np.testing.assert_allclose(v, np.log10(expected[np.isfinite(expected)]) if heavy else
                               expected[np.isfinite(expected)], rtol=1e-12)
    views = _views(rrd)
    assert "model alone" in views["envelope/time_s/force_N"]
    assert "with model form" in views[f"envelope/time_s/{quantity}"]
    assert f"envelope/t_normalized/{quantity}" in views
    text = entities["/summary"]["static"]["TextDocument:text"][0]
    assert "**model alone**" in text and "with model form, against the design load" in text
    assert ("log10" in text) == heavy


def test_without_factored_bands_the_recording_says_they_equal_the_models(recorded):
    from pipeline.outputs.folder import FACTORED_BANDS_ABSENT

    info, path, entities = recorded
    assert not (pd.read_parquet(info["dir"] / "envelope.parquet")["quantity"] == "force_factored_N").any()
    assert FACTORED_BANDS_ABSENT in entities["/summary"]["static"]["TextDocument:text"][0]
    assert not [o for o in _views(path) if "factored" in o]
