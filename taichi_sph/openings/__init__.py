"""Open boundaries: buffer-zone inlets and outlets (docs/open_boundaries.md).

:mod:`.patches` holds the host side (geometry, buffer lattices, speed schedules, case
checks, capacity); :mod:`.zones` the device side (the buffers' update each step, element
creation and removal, the crossing counters); :mod:`.balance` the flows the runner writes;
:mod:`.patch_heat` the heat conducted across the patches (from the buffers' own rates).
"""
