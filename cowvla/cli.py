"""The ``cowvla`` command: one table from subcommand to its module in `cowvla.commands`.

    cowvla train +ablation=motion_cot          # the whole chain, cached stages reused
    cowvla reproduce --seeds 0,1,2             # the main job from empty artifact roots, with its spread
    cowvla eval policy=scripted                # score a policy on the built-in suites
    cowvla sweep lambda_grid -m                # a paper table as a Hydra multirun
    cowvla analyze motion-clusters             # figures and tables from real runs
    cowvla data generate preset=smoke          # just the benchmark's dataset
    cowvla bench env                           # speed figures, measured side by side
    cowvla serve checkpoint=DIR --port 8000    # a trained policy behind a websocket
    cowvla runs --format md                    # the local run registry
    cowvla dashboard lambda_grid               # W&B workspace + report definitions (JSON, or --save)
    cowvla report lambda_grid                  # one self-contained HTML page
    cowvla artifacts verify                    # recompute every artifact's checksums

Everything after the subcommand is Hydra overrides (``key=value``), except the few flags each
subcommand documents. Each module has ``usage()`` (its ``--help``) and ``run(args) -> int``.
Bad input (a `UserError`) ends with one line on stderr and exit code 2; a NaN loss or a write
that failed for lack of room (disk full, quota, file-size limit) with one line and exit code 1.
"""

from __future__ import annotations

import errno
import importlib
import sys
from collections.abc import Sequence

from cowvla.errors import NonFiniteLossError, StorageError, UserError

OUT_OF_ROOM = (errno.ENOSPC, errno.EFBIG, errno.EDQUOT)  # a write that failed for lack of room

# name -> (module in cowvla.commands, one-line summary for the top-level help)
COMMANDS: dict[str, tuple[str, str]] = {
    "train": ("train", "run a variant's whole chain (cached stages reused)"),
    "reproduce": ("reproduce", "the main job from an empty artifact root per seed, with its spread"),
    "sweep": ("sweep", "run a sweep from sweeps/ (paper tables, grids, Optuna)"),
    "eval": ("evaluate", "closed-loop evaluation on the built-in suites"),
    "analyze": ("analyze", "figures and tables from runs and artifacts"),
    "data": ("data", "generate or inspect the benchmark dataset"),
    "bench": ("bench", "speed and memory, measured side by side"),
    "serve": ("serve", "a trained policy behind a websocket (cowvla eval policy=remote)"),
    "runs": ("runs", "list local runs; show or rerun one"),
    "artifacts": ("artifacts", "verify built artifacts (checksums)"),
    "dashboard": ("dashboard", "W&B workspace and report definitions for a group"),
    "report": ("report", "a self-contained HTML report of a group"),
}
USAGE = f"usage: cowvla {{{','.join(COMMANDS)}}} [OVERRIDES ...] (cowvla SUBCOMMAND --help)"


def _top_help() -> str:
    lines = [USAGE, "", "subcommands:"]
    lines += [f"  {name:<9} {summary}" for name, (_, summary) in COMMANDS.items()]
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    args = list(sys.argv[1:] if argv is None else argv)
    if not args or args[0] in ("-h", "--help", "help"):
        print(_top_help())
        return 0 if args else 2
    name, rest = args[0], args[1:]
    if name not in COMMANDS:
        print(f"cowvla: error: unknown subcommand {name!r}; expected one of {', '.join(COMMANDS)}", file=sys.stderr)
        return 2
    command = importlib.import_module(f"cowvla.commands.{COMMANDS[name][0]}")
    if "-h" in rest or "--help" in rest:
        print(command.usage())
        return 0
    try:
        return command.run(rest)
    except UserError as exc:
        print(f"cowvla {name}: error: {exc}", file=sys.stderr)
        return 2
    except (NonFiniteLossError, StorageError) as exc:
        print(f"cowvla {name}: error: {exc}", file=sys.stderr)
        return 1
    except OSError as exc:
        if exc.errno not in OUT_OF_ROOM:
            raise
        where = f"{exc.filename}: " if exc.filename else ""
        print(f"cowvla {name}: error: {where}{exc.strerror or exc}; no artifact was half-written; "
              "make room and rerun (finished stages and checkpoints are reused)", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print(f"cowvla {name}: interrupted; rerun the same command to resume", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
