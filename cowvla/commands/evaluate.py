"""``cowvla eval``: score a policy (scripted / expert_chunks / random / replay / a trained checkpoint /
one served by ``cowvla serve``) on every suite.

``policy=…`` and ``checkpoint=…`` are shorthands for ``eval.policy`` / ``eval.checkpoint``.
"""

from __future__ import annotations

from cowvla.config.compose import compose
from cowvla.stages.eval import POLICIES
from cowvla.stages.pipeline import run_pipeline

SHORTHANDS = {"policy": "eval.policy", "checkpoint": "eval.checkpoint"}


def expand_shorthands(overrides: list[str]) -> list[str]:
    out = []
    for item in overrides:
        key, sep, value = item.partition("=")
        out.append(f"{SHORTHANDS[key]}={value}" if sep and key in SHORTHANDS else item)
    return out


def usage() -> str:
    return (
        f"usage: cowvla eval [policy={'|'.join(POLICIES)}] [checkpoint=DIR] [OVERRIDES ...]\n\n"
        "Score a policy on the fixed initial states of every suite (Wilson 95% intervals).\n"
        "checkpoint=DIR takes a finetune artifact directory; without it, the variant's own chain is built.\n"
        "policy=remote eval.remote=ws://HOST:PORT evaluates a policy that `cowvla serve` serves there."
    )


def run(overrides: list[str]) -> int:
    cfg = compose(expand_shorthands(overrides))
    outcomes = run_pipeline(cfg, target="eval")
    print((outcomes["eval"].artifact.path / "table.txt").read_text())
    return 0
