"""The recording's default layout: every plot names its vertical axis (quantity and unit)
in its title, short enough for its view."""

import re

import pytest
import rerun.blueprint as rrb

from pipeline.recording.layout import Y_AXIS, blueprint

#: Characters of a title shown whole in a view of a row of three at 1600 px (measured on a
#: screenshot of the viewer: 45 were visible).
ROW_OF_THREE_CHARS = 44


def _views(container):
    out = []
    for item in getattr(container, "contents", None) or []:
        if isinstance(item, rrb.View):
            out.append((item, len(container.contents)))
        else:
            out += _views(item)
    return out


@pytest.mark.parametrize("factored", [None, "force_factored_N", "log10_force_factored_N"])
def test_every_plot_title_starts_with_its_y_quantity_and_unit(factored):
    views = _views(blueprint(factored=factored).root_container)
    plots = [(v, n) for v, n in views if v.class_identifier == "TimeSeries"]
    assert len(plots) >= 7
    for view, siblings in plots:
        quantity = str(view.origin).strip("/").split("/")[-1]
        assert view.name.startswith(f"y: {Y_AXIS[quantity]} · "), view.name
        assert re.search(r"\[[^\]]+\]", Y_AXIS[quantity])  # a unit in brackets
        if siblings >= 3:
            assert len(view.name) <= ROW_OF_THREE_CHARS, view.name

