# Metadata of reefing_ratio.csv, read with it by pipeline.physics.reefing.load_reefing_table.
# The table turns a reefing ratio tau_r = D_r / D_0 (the reefing line's diameter over the
# canopy's nominal diameter) into the drag-area ratio (C_D S)_r / (C_D S)_0 (the reefed
# canopy's steady drag area over the fully open canopy's), one curve per canopy type.
# Every type the reader knows is listed under `types` with its status:
#   cited:   the csv holds its curve (its rows' `source` name where each value comes from);
#   missing: no curve whose values could be checked was at hand; the reader refuses tau_r
#            for it in one line, and a stage of that type must give its drag-area ratio.
# `unreefed_from_tau_r`: the source states that the line no longer reefs the canopy from
# this reefing ratio on (drag-area ratio 1); above it the reader returns 1. Without it the
# reader refuses any tau_r beyond the curve's last point. See docs/reefing.md.
reefing_ratio: D_r / D_0
drag_area_ratio: (C_D S)_r / (C_D S)_0
types:
  flat_circular:
    status: cited
    source: >-
      T. W. Knacke, Parachute Recovery Systems Design Manual, NWC TP 6575, 1992,
      section 5 (reefing), the curve for flat circular canopies, as digitised by
      C. P. Hoult, "Parachute Reefing", 2013
    unreefed_from_tau_r: 0.62
  ringsail:
    status: missing
    reason: >-
      Knacke (NWC TP 6575, section 5) and Ewing, Bixby and Knacke (Recovery Systems
      Design Guide, AFFDL-TR-78-151, 1978) plot reefing curves for ringsail canopies,
      but no digitised values that could be checked against them were at hand
  disk_gap_band:
    status: missing
    reason: >-
      reefed disk-gap-band drag was measured in wind tunnels (Bobbitt and Mayhue,
      AIAA Paper 70-1172, 1970), but no values that could be checked were at hand
  hemisflo:
    status: missing
    reason: no published reefing curve of a Hemisflo canopy was at hand
  hyperflo:
    status: missing
    reason: no published reefing curve of a Hyperflo canopy was at hand
  parasonic:
    status: missing
    reason: no published reefing curve of a Parasonic canopy was at hand
  extended_skirt:
    status: missing
    reason: >-
      the flat circular curve is the nearest cited one, but an extended skirt's skirt
      geometry differs and no curve for it could be checked
