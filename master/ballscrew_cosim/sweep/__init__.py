"""Design studies: many runs of one base scenario over axes of scenario or rig keys, on Dask.

``config`` reads a sweep file into validated runs (``axes``: the axis kinds; ``keys``: the dotted
keys), ``run`` runs them, ``folder`` keeps the sweep folder consistent, ``report`` makes the table
and plots.
"""
