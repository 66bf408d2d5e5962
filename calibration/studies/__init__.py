"""The source study's three studies (bimodal PGS + MCC mixture, special-shaped primaries,
special-shaped clusters) run with the calibrated parameters, and its six findings computed
from the runs (issue #7).

Modules: :mod:`.statistics` (the finding statistics, pure functions), :mod:`.cases` (run
configs and simulations of each study case), :mod:`.runner` (one case run -> one netCDF file),
:mod:`.findings` (the runs of all studies -> findings table and study variables),
:mod:`.figures` (report figures).
"""
