"""In a checkout, the top-level ``analysis/`` folder under the name a wheel ships it as.

A wheel installs ``analysis/`` as ``cowvla/_analysis`` (pyproject.toml's sources mapping), never
as a top-level ``analysis`` package that could clash with another distribution's; this file,
left out of the wheel, gives a checkout the same name by pointing the package at the folder.
So ``cowvla`` and the tests import ``cowvla._analysis.*``; ``analysis/`` imports itself
relatively, and ``from analysis import ...`` still works in a checkout (not in a wheel).
"""

from pathlib import Path

__path__ = [str(Path(__file__).resolve().parents[2] / "analysis")]
