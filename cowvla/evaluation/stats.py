"""Confidence intervals for success rates and for the means of per-episode measures.

The Wilson score interval stays inside [0, 1] and is honest at 0 % and 100 %, where the
normal approximation collapses to a zero-width interval; with 20 episodes a task it is wide
(e.g. 19/20 → [0.76, 0.99]), which is why tables report it.
"""

from __future__ import annotations

import math


def wilson_interval(successes: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """``(low, high)`` Wilson score interval of ``successes`` out of ``n`` (z=1.96: 95 %)."""
    if n < 1:
        raise ValueError(f"episode count n={n}; expected at least 1")
    if not 0 <= successes <= n:
        raise ValueError(f"successes={successes} out of range; expected 0..{n}")
    p = successes / n
    z2 = z * z
    centre = (p + z2 / (2 * n)) / (1 + z2 / n)
    half = z / (1 + z2 / n) * math.sqrt(p * (1 - p) / n + z2 / (4 * n * n))
    # Clamp to the estimate as well: at 0/n or n/n rounding would otherwise exclude it.
    return max(0.0, min(p, centre - half)), min(1.0, max(p, centre + half))


def mean_interval(values, z: float = 1.96) -> tuple[float, float, float, int]:
    """``(mean, low, high, n)`` of the finite ``values``: a normal-approximation 95 % interval
    of the mean (zero width for a single value); NaNs (not applicable) are left out, and no
    finite value at all gives ``(nan, nan, nan, 0)``."""
    x = [float(v) for v in values if v == v]
    n = len(x)
    if n == 0:
        return math.nan, math.nan, math.nan, 0
    mean = sum(x) / n
    if n == 1:
        return mean, mean, mean, 1
    sd = math.sqrt(sum((v - mean) ** 2 for v in x) / (n - 1))
    half = z * sd / math.sqrt(n)
    return mean, mean - half, mean + half, n
