"""A Rerun recording (.rrd) of an output folder's load envelope, for interactive viewing.

:func:`write_recording` reads an output folder DIR (``experiment.json``, ``envelope.json``,
``envelope.parquet``, ``histories.parquet``) and writes ``DIR/<name>.rrd`` with rerun-sdk
0.41, holding, for each axis ``<axis>`` of :data:`AXES` (``t_star``, ``time_s``,
``t_normalized``):

- ``envelope/<axis>/<quantity>/<band>``: the force-history percentile bands (``p1`` ...
  ``p99_865``, ``p50`` the median) of envelope.parquet, one series per band, styled with
  :class:`rerun.SeriesLines`; ``envelope/time_s/force_N/design_load`` (and the same over
  ``t_normalized``) draws the design load as a horizontal line;
- ``histories/<axis>/<quantity>/<selection>/case_<id>``: the individual histories of
  histories.parquet (``f_x``, ``force_N``, ``r_c``; selections ``random`` and
  ``highest_load``);
- ``canopy/<axis>/lines``, ``canopy/<axis>/cap``: the cone-sphere outline
  (:mod:`pipeline.geometry`) of the highest-load case at every point of its history, in
  metres in a frame moving with the forebody (flight to +x), so that scrubbing the
  timeline animates the inflation; ``canopy/full_inflation`` and ``canopy/forebody`` are
  static references;
- ``summary``: a Markdown text document (the experiment, the design load, the envelope,
  how to read the axes).

The default blueprint opens tabs over t*, over time and over t / t_i (bands, histories,
r_c, canopy), beside the summary. The recording is named ``<experiment>: load envelope``.

Timeline
--------
The viewer plots every view against the one timeline selected in its time panel (rerun
0.41 has no per-view timeline), so a tab per timeline would open empty but for the
selected one. Every tab therefore plots on the same integer sequence timeline
:data:`TIMELINE`, each axis at its own scale: ``x = 1000 t*``, ``x = time [µs]`` and
``x = 1000 t / t_i`` (:data:`AXES`; the resolution is one unit of x). Each view's visible
range and horizontal axis are set to its data, and a tab's entities are its own, so every
tab opens on its data and the time cursor animates the canopy of the tab in view.

An .rrd is never byte-identical between runs (row ids carry the wall-clock time): it is a
leaf output that no stage should depend on. It is a plain DVC output, kept in git with
the outputs it shows (so a checkout or ``dvc exp apply`` brings back the matching
recording, and a clean clone's ``dvc repro``, whose inputs to it are unchanged, leaves it
and ``dvc.lock`` as committed), and ``recording.json``
(:func:`~pipeline.recording.write.recording_manifest`) describes it by its inputs, the
same for the same inputs.
"""

from __future__ import annotations

from pipeline.recording.layout import (
    AXES,
    BAND_STYLE,
    LEGEND_HEADROOM,
    TIMELINE,
    Axis,
    axis_extents,
    band_ranges,
    blueprint,
)
from pipeline.recording.write import (
    APP_ID,
    RECORDING_MANIFEST,
    REQUIRED_FILES,
    highest_load_case,
    recording_id,
    recording_manifest,
    recording_name,
    summary_text,
    write_recording,
)

__all__ = [
    "APP_ID",
    "AXES",
    "BAND_STYLE",
    "LEGEND_HEADROOM",
    "RECORDING_MANIFEST",
    "REQUIRED_FILES",
    "TIMELINE",
    "Axis",
    "axis_extents",
    "band_ranges",
    "blueprint",
    "highest_load_case",
    "recording_id",
    "recording_manifest",
    "recording_name",
    "summary_text",
    "write_recording",
]
