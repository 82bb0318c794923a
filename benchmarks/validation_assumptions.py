"""How far the nominal prediction of a held-out test moves across the plausible range of
each value of that test which is an assumption rather than a published number.

Usage:  python benchmarks/validation_assumptions.py [--file data/raw/tests/aspire_flight_tests.csv]
        [--calibration metrics/calibration.json] [--comparison metrics/comparison.json]
        [--model-form metrics/model_form.json] [--params params.yaml] [--experiments experiments]

For each variation of :data:`VARIATIONS` the test's row is rewritten with the varied
value, read by the ingest stage's own reader (:func:`pipeline.testdata.reading.read_test_data`:
the same conversion to k_t, k_p, q0 and S_p) and predicted as the validate stage predicts
it (:func:`pipeline.analysis.validation.nominal_case` at the base experiment's nominal
coefficients and the test's own type's C_R / C_D, in simulate's mode, the peak of the
whole history). Prints, per test and
variation, the nominal peak force [N], its ratio to the shipped row's nominal and
ln(nominal / measured). The reference figures are in data/raw/tests/README.md.

A temperature variation keeps the reported Mach number and dynamic pressure (the
published values) and moves the temperature of the atmosphere at the pressure altitude
by ``delta_T_K``: the speed of sound scales as sqrt(T), V0 = M a, rho = 2 q0 / V0^2
(an ideal gas at the same pressure), given to the reader as ``density_kg_m3`` with
``velocity_m_s`` and ``mach``.
"""

from __future__ import annotations

import argparse
import csv
import math
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from pipeline.analysis.validation import (  # noqa: E402
    ValidationSettings,
    experiment_at,
    nominal_case,
    read_base,
)
from pipeline.montecarlo.evaluate import simulate_cases  # noqa: E402
from pipeline.montecarlo.simulate import SimulationSettings, simulation_settings  # noqa: E402
from pipeline.params import load_params  # noqa: E402
from pipeline.physics.atmosphere import atmosphere  # noqa: E402
from pipeline.testdata.reading import read_test_data  # noqa: E402

#: (row, column, values) of every assumption of the shipped validation files: the
#: plausible range of each (data/raw/tests/README.md says why), the shipped value inside it.
VARIATIONS: dict[str, list[tuple[int, str, tuple[float, ...]]]] = {
    "aspire_flight_tests": [
        (1, "forebody_mass_kg", (500.0, 750.0, 1000.0, 1250.0, 1500.0)),
        (1, "parachute_mass_kg", (50.0, 60.0, 70.0, 81.6)),
        (1, "delta_T_K", (-15.0, -7.5, 0.0, 7.5, 15.0)),
        (1, "d0_m", (21.35, 21.5)),
        (2, "forebody_mass_kg", (500.0, 750.0, 1000.0, 1250.0, 1500.0)),
        (2, "parachute_mass_kg", (77.0, 81.6, 86.0)),
        (2, "delta_T_K", (-15.0, -7.5, 0.0, 7.5, 15.0)),
        (2, "d0_m", (21.35, 21.5)),
    ],
}

#: (row, label, {column: value}) the corners of the ranges above taken together: every
#: assumption at the end that lowers the prediction, and at the end that raises it.
CORNERS: dict[str, list[tuple[int, str, dict[str, float]]]] = {
    "aspire_flight_tests": [
        (1, "all low", {"forebody_mass_kg": 500.0, "parachute_mass_kg": 81.6, "d0_m": 21.35, "delta_T_K": 15.0}),
        (1, "all high", {"forebody_mass_kg": 1500.0, "parachute_mass_kg": 50.0, "delta_T_K": -15.0}),
        (2, "all low", {"forebody_mass_kg": 500.0, "parachute_mass_kg": 86.0, "d0_m": 21.35, "delta_T_K": 15.0}),
        (2, "all high", {"forebody_mass_kg": 1500.0, "parachute_mass_kg": 77.0, "delta_T_K": -15.0}),
    ],
}


def varied_record(record: dict[str, str], changes: dict[str, float]) -> dict[str, str]:
    """The file's row with the given values changed; ``delta_T_K`` moves the temperature at
    the row's altitude at its reported Mach number and dynamic pressure (module notes)."""
    out = dict(record)
    for column, value in changes.items():
        if column != "delta_T_K":
            out[column] = repr(value)
    delta_t = changes.get("delta_T_K", 0.0)
    if delta_t:
        mach, q0 = float(record["mach"]), float(record["dynamic_pressure_Pa"])
        _, sound_speed, temperature, _ = (float(x) for x in atmosphere(float(record["altitude_m"])))
        velocity = mach * sound_speed * math.sqrt((temperature + delta_t) / temperature)
        out.update(altitude_m="", density_factor="", velocity_m_s=repr(velocity),
                   density_kg_m3=repr(2.0 * q0 / velocity**2))
    return out


def nominal_peak_N(record: dict[str, str], folder: Path, stem: str, base_path: Path, base: dict,
                   settings: ValidationSettings, paths: dict[str, str], run: SimulationSettings) -> float:
    """The validate stage's nominal prediction [N] of one raw row, read by the ingest reader."""
    path = folder / f"{stem}.csv"
    columns = list(record)
    with open(path, "w", newline="", encoding="utf-8") as handle:
        writer = csv.DictWriter(handle, fieldnames=columns)
        writer.writeheader()
        writer.writerow(record)
    test = read_test_data(path).iloc[0].to_dict()
    experiment = experiment_at(test, base_path, base, settings, "residual_factor", paths)
    result = simulate_cases(nominal_case(test, experiment), mode=run.mode, post_inflation=run.post_inflation)
    if str(result["status"].iloc[0]) != "inflated":
        return math.nan
    return float(result["peak_force_N"].iloc[0])


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--file", default="data/raw/tests/aspire_flight_tests.csv")
    parser.add_argument("--calibration", default="metrics/calibration.json")
    parser.add_argument("--comparison", default="metrics/comparison.json")
    parser.add_argument("--model-form", default="metrics/model_form.json", dest="model_form")
    parser.add_argument("--params", default="params.yaml")
    parser.add_argument("--experiments", default="experiments")
    args = parser.parse_args(argv)

    stem = Path(args.file).stem
    settings = ValidationSettings.from_params(load_params(args.params, "validation"), args.params)
    run = simulation_settings(args.params)
    paths = {"calibration": args.calibration, "comparison": args.comparison, "model_form": args.model_form}
    base_path, base = read_base(args.experiments, settings.base_experiment, args.params)
    with open(args.file, newline="", encoding="utf-8") as handle:
        records = {int(r["row"]): r for r in csv.DictReader(handle)}
    extra = ["density_kg_m3", "velocity_m_s", "density_factor"]
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)

        def predict(record: dict[str, str]) -> float:
            full = {**{c: "" for c in extra}, **record}
            return nominal_peak_N(full, folder, stem, base_path, base, settings, paths, run)

        shipped = {row: predict(record) for row, record in records.items()}
        print(f"{stem}: nominal prediction of the shipped rows (base {settings.base_experiment}, {run.mode} mode)")
        for row, value in shipped.items():
            measured = float(records[row]["peak_force_N"])
            print(f"  row {row}: nominal {value:.4g} N, measured {measured:.4g} N, "
                  f"ln(nominal / measured) {math.log(value / measured):+.3f}")
        print("row  assumption          value      nominal_N   / shipped  ln(nom/meas)")
        runs = [(row, column, value, {column: value}) for row, column, values in VARIATIONS.get(stem, [])
                for value in values]
        runs += [(row, "corner", label, changes) for row, label, changes in CORNERS.get(stem, [])]
        for row, column, value, changes in runs:
            measured = float(records[row]["peak_force_N"])
            peak = predict(varied_record(records[row], changes))
            shown = f"{value:>8.4g}" if isinstance(value, float) else f"{value:>8}"
            print(f"{row:>3}  {column:<18} {shown}  {peak:>11.5g}  {peak / shipped[row]:>9.4f}"
                  f"  {math.log(peak / measured):>+11.3f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
