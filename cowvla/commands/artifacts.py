"""``cowvla artifacts verify [STAGE[/KEY]]``: recompute every checksum of the store's artifacts.

    cowvla artifacts verify                 # every artifact under paths.root
    cowvla artifacts verify finetune        # one stage's artifacts
    cowvla artifacts verify vq/0123abcd...  # one artifact

Prints one line per artifact (``ok`` or ``damaged`` with the first problem, naming the file)
and exits 1 when any is damaged. A damaged artifact is rebuilt by the next run with
``stages.force=[STAGE]``, or automatically with ``artifacts.on_damage=rebuild``. An intact
artifact built by another version of its stage than this checkout's is listed as ``stale``:
its key is not one this checkout computes, so it is never reused (delete it to free the room).
"""

from __future__ import annotations

from cowvla.config.compose import compose
from cowvla.errors import UserError
from cowvla.stages.pipeline import store_for
from cowvla.stages.registry import STAGES

VERSIONS = {stage.name: stage.version for stage in STAGES.values()}  # this checkout's stage versions

ACTIONS = ("verify",)


def usage() -> str:
    return ("usage: cowvla artifacts verify [STAGE[/KEY]] [OVERRIDES ...]\n\n"
            "Recompute the checksums of the artifacts under paths.root (all, one stage's, or one); exit 1 if any is damaged.")


def run(args: list[str]) -> int:
    if not args or args[0] not in ACTIONS:
        raise UserError(f"artifacts: expected one of {', '.join(ACTIONS)} (cowvla artifacts verify [STAGE[/KEY]])")
    rest = args[1:]
    target = rest.pop(0) if rest and "=" not in rest[0] else None
    store = store_for(compose(rest, writes=False))
    stage, _, key = (target or "").partition("/")
    found = [a for a in store.artifacts(stage or None) if not key or a.key == key]
    if target and not found:
        raise UserError(f"artifacts verify {target}: no such artifact under {store.root}; "
                        "expected STAGE or STAGE/KEY of a built artifact")
    damaged = stale = 0
    for artifact in found:
        problems = artifact.problems(full=True)
        damaged += bool(problems)
        if problems:
            verdict = f"damaged  {problems[0]}"
        elif artifact.version != VERSIONS.get(artifact.stage):
            stale += 1
            built_by = "an unrecorded version" if artifact.version is None else f"version {artifact.version}"
            verdict = (f"stale    built by {artifact.stage} {built_by}; this checkout's is "
                       f"{VERSIONS.get(artifact.stage, 'none (no such stage)')}, so it is never reused")
        else:
            verdict = "ok"
        print(f"{artifact.stage}/{artifact.key}  {verdict}")
    print(f"{len(found)} artifact(s) checked, {damaged} damaged, {stale} stale"
          + ("; rebuild with stages.force=[STAGE] or artifacts.on_damage=rebuild" if damaged else ""))
    return 1 if damaged else 0
