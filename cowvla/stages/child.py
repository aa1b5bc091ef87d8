"""A child process of the stage scheduler (`cowvla.stages.scheduler`): the serial pipeline up to
its node, then what it built (or its error) written where the scheduler reads it.

``python -m cowvla.stages.child CONFIG.yaml RESULT.json NODE [NODE ...]``: the nodes it is to
build, the last one its target (a cache before it is built in this same process).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from omegaconf import OmegaConf

from cowvla.errors import UserError
from cowvla.stages.pipeline import run_pipeline
from cowvla.stages.scheduler import REPORTED


def main(config: str, result: str, *built: str) -> int:
    cfg = OmegaConf.create(Path(config).read_text())
    try:
        outcomes = run_pipeline(cfg, target=built[-1], log=lambda line: None)
    except tuple(REPORTED.values()) as exc:
        Path(result).write_text(json.dumps({"error": [type(exc).__name__, str(exc)]}))
        return 2 if isinstance(exc, UserError) else 1
    except KeyboardInterrupt:
        return 130  # stopped by the scheduler because a sibling failed; that sibling's error is the one shown
    report = {n: (outcomes[n].reused, outcomes[n].seconds, outcomes[n].key) for n in built if n in outcomes}
    Path(result).write_text(json.dumps({"outcomes": report}))
    return 0


if __name__ == "__main__":
    sys.exit(main(*sys.argv[1:]))
