"""Every axis of the report's figures has its unit: a force in kN, never [-]."""

import pytest

from pipeline.report.figures import plot_unit


@pytest.mark.parametrize("quantity, expected", [
    ("peak_force_N", (1e-3, "kN")), ("force_factored_N", (1e-3, "kN")), ("design_load_N", (1e-3, "kN")),
    ("inflation_time_s", (1.0, "s")), ("payload_load_factor", (1.0, "g")),
    ("payload_load_factor_model", (1.0, "g")), ("opening_load_factor", (1.0, "-")), ("fx_max", (1.0, "-")),
])
def test_unit_of_each_quantity(quantity, expected):
    assert plot_unit(quantity) == expected


def test_a_quantity_without_a_known_unit_is_refused_not_called_dimensionless():
    with pytest.raises(KeyError, match="no unit known"):
        plot_unit("mystery")
