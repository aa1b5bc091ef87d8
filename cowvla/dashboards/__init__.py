"""Dashboards over a group's runs: W&B workspaces and reports as code, and a local HTML report.

A group is an experiment (``cowvla train experiment=NAME``) or a sweep (its name); both read
the local run files under ``paths.runs``, so nothing here needs W&B to build.
"""
