"""Figures and tables of the CoWVLA paper, computed from plain arrays and DataFrames.

Each module reproduces one figure or table; its numeric core is a set of pure functions and
its `plot_*`/`write_*` functions write a PNG (or table files) plus the CSV of the data behind
it, returning the paths. A module that ``cowvla analyze`` runs also says how (`analysis.base`):
``DESCRIPTION``, ``find`` (its inputs among runs and artifacts) and ``run``; `analysis.registry`
names them.
"""
