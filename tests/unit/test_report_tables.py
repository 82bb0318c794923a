"""The inputs table: each dispersion's source (``reference``) as the experiment gives it."""

from pipeline.report.tables import NO_REFERENCE, dispersion_table

SOURCE = "Table 1 of the paper, row 2; sigma: assumption"


def _experiment(flat_reference=None, nested_reference=None):
    nested = {"dist": "uniform", "low": 0.4, "high": 0.6}
    flat = dict(nested, column="canopy_mass_fraction")
    if nested_reference:
        nested["reference"] = nested_reference
    if flat_reference:
        flat["reference"] = flat_reference
    return {"name": "x", "parachute": {"type": "ringsail", "canopy_mass_fraction": nested,
                                       "mass_kg": {"dist": "normal", "mean": 12.0, "std": 0.5}},
            "dispersions": {"parachute.canopy_mass_fraction": flat}}


def test_reference_printed_from_the_flat_or_the_nested_record():
    for exp in (_experiment(flat_reference=SOURCE), _experiment(nested_reference=SOURCE)):
        dispersed, _ = dispersion_table(exp)
        row = dispersed.set_index("input").loc["parachute.canopy_mass_fraction"]
        assert row["reference"] == SOURCE
        assert "reference" not in row["parameters"]  # a source, not a parameter of the distribution
        assert row["mean"] == 0.5


def test_without_reference_the_table_says_none():
    dispersed, _ = dispersion_table(_experiment())
    assert set(dispersed["reference"]) == {NO_REFERENCE}
