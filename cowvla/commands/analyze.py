"""``cowvla analyze WHAT [OVERRIDES]``: the paper's figures and tables from real runs and artifacts.

An analysis finds its inputs first (a missing one exits 2 and leaves nothing behind), then runs
tracked like a stage: local run files under ``paths.runs`` (stage ``analyze``) and, unless
``tracker=none``, a W&B run holding the PNGs. It prints the files it wrote.

    cowvla analyze motion-clusters analysis.n_clips=100 analysis.k=4
    cowvla analyze tables analysis.sweep=ablation_table
"""

from __future__ import annotations

from cowvla._analysis.registry import ANALYSES, output_dir
from cowvla.config.compose import compose
from cowvla.errors import UserError
from cowvla.stages.pipeline import runs_root
from cowvla.tracking import start_run


def usage() -> str:
    return (
        "usage: cowvla analyze WHAT [OVERRIDES ...]\n\n"
        f"analyses: {', '.join(ANALYSES)}\n"
        "each reads the latest matching run or artifact unless told which (docs/reference.md, Analyses)."
    )


def run(args: list[str]) -> int:
    if not args or args[0].startswith("-"):
        raise UserError(f"analyze: name an analysis, one of {', '.join(ANALYSES)}")
    name, overrides = args[0], list(args[1:])
    if name not in ANALYSES:
        raise UserError(f"unknown analysis {name!r}: expected one of {', '.join(ANALYSES)}")
    analysis = ANALYSES[name]
    cfg = compose(overrides)
    found = analysis.find(cfg, overrides)  # before the run starts: a missing input leaves nothing behind
    for what, where in found.sources.items():
        print(f"{what}: {where}")
    for note in found.notes:
        print(f"note: {note}")
    out = output_dir(cfg, name)
    with start_run(cfg, "analyze", name, runs_root(cfg)) as run:
        written = analysis.run(cfg, found.value, out)
        for png in written.pngs:
            run.log_media(f"{name}/{png.stem}", png)
        run.summarize(written.metrics)
    print(f"cowvla analyze {name}: wrote {len(written.files)} files")
    for path in written.files:
        print(f"  {path}")
    return 0
