"""The task table: four LIBERO-shaped suites of ten tasks each, plus action-free `play` tasks.

- ``spatial``: three identical yellow cubes; which one to move depends on where it is.
- ``object``: one target among four different objects, always into the basket.
- ``goal``: one fixed set of things, ten different goals.
- ``long``: two sub-goals in a row (twice the step limit).
- ``play``: extra tasks whose rollouts are only used as action-free video.

A task is a `TaskSpec` (what callers see) plus a `Layout` (what is on the table and which
predicates make it a success), looked up by the spec's ``global_index``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

from cowvla.envs.task import TaskSpec
from cowvla.envs.tabletop.catalog import OBJECT_NAMES, RECEPTACLE_PREPOSITION, TABLE_REGION_PHRASE

SUITES = ("spatial", "object", "goal", "long")
PLAY_SUITE = "play"
# Steps one sub-goal gets: the expert needs ~15-35 (two legs of a few pixels a step).
STEPS_PER_SUBGOAL = 60
# Evaluation seeds live at and above this value; training and video seeds stay below it, so a
# demo never starts from an evaluation initial state. Validation seeds (for choices made by
# looking at success) live in their own range above the evaluation seeds.
EVAL_SEED_BASE = 1_000_000_000
VALIDATION_SEED_BASE = 2_000_000_000
MAX_EVAL_EPISODES = 1000

# Spatial selectors: which of several identical objects is meant.
SELECTORS = ("leftmost", "rightmost", "front", "back", "center")
_SELECTOR_PHRASES = {
    "leftmost": ("{o} on the left", "left-most {o}", "{o} furthest to the left"),
    "rightmost": ("{o} on the right", "right-most {o}", "{o} furthest to the right"),
    "front": ("{o} at the front", "front-most {o}", "{o} closest to the robot"),
    "back": ("{o} at the back", "back-most {o}", "{o} furthest from the robot"),
    "center": ("{o} in the middle", "most central {o}", "{o} nearest the centre of the table"),
}


@dataclass(frozen=True)
class Subgoal:
    """One success predicate.

    Parameters:
        kind: ``place`` (object ``obj`` released inside ``target``) or ``press`` (the button).
        obj: object slot in the layout, or a spatial selector resolved per initial state.
        target: a receptacle name, a table-region name, or an int: the slot of an object to
            stack on.
    """

    kind: str
    obj: int | str = 0
    target: str | int = ""


@dataclass(frozen=True)
class Layout:
    """What a task puts on the table.

    Parameters:
        scene: names the procedural background (tasks sharing a scene share a background).
        objects: object kinds, one per slot.
        receptacles: receptacle kinds present.
        button: whether the button is present.
        subgoals: predicates that must all hold at once for success, in the order the expert
            tackles them.
        distractors: extra objects of other kinds drawn per initial state.
    """

    scene: str
    objects: tuple[str, ...]
    receptacles: tuple[str, ...] = ()
    button: bool = False
    subgoals: tuple[Subgoal, ...] = ()
    distractors: int = 0


def _place(obj: int | str, target: str | int) -> Subgoal:
    return Subgoal("place", obj, target)


_PRESS = Subgoal("press")
_SPATIAL_OBJECTS = ("yellow cube",) * 3
_GOAL_SCENE = dict(scene="goal", objects=("red cube", "blue ball", "green ball"), receptacles=("plate", "bowl"), button=True)


def _spatial() -> list[Layout]:
    return [
        Layout("spatial", _SPATIAL_OBJECTS, ("plate", "bowl"), subgoals=(_place(sel, target),))
        for sel in SELECTORS
        for target in ("plate", "bowl")
    ]


def _object() -> list[Layout]:
    return [Layout("object", (name,), ("basket",), subgoals=(_place(0, "basket"),), distractors=3) for name in OBJECT_NAMES]


def _goal() -> list[Layout]:
    goals = [(_place(o, r),) for o in range(3) for r in ("plate", "bowl")]
    goals += [(_PRESS,), (_place(1, 0),), (_place(0, "left"),), (_place(1, "front"),)]
    return [Layout(**_GOAL_SCENE, subgoals=g) for g in goals]


def _long() -> list[Layout]:
    kitchen = dict(scene="long_kitchen", receptacles=("basket", "plate"))
    return [
        Layout(**_GOAL_SCENE, subgoals=(_place(0, "plate"), _place(1, "bowl"))),
        Layout(**_GOAL_SCENE, subgoals=(_place(1, "plate"), _place(2, "bowl"))),
        Layout(**_GOAL_SCENE, subgoals=(_PRESS, _place(0, "bowl"))),
        Layout("long_basket", ("red cube", "yellow cube", "cyan cube", "pink ball"), ("basket",),
               subgoals=(_place(0, "basket"), _place(1, "basket"))),
        Layout(objects=("purple triangle", "orange triangle", "white diamond"), **kitchen,
               subgoals=(_place(0, "basket"), _place(1, "plate"))),
        Layout("long_button", ("white diamond", "black diamond", "cyan cube"), ("plate",), button=True,
               subgoals=(_place(0, "plate"), _PRESS)),
        Layout("spatial", _SPATIAL_OBJECTS, ("plate", "bowl"), subgoals=(_place("leftmost", "plate"), _place("rightmost", "bowl"))),
        Layout(**_GOAL_SCENE, subgoals=(_place(1, 0), _place(2, "plate"))),
        Layout(**_GOAL_SCENE, subgoals=(_place(0, "left"), _place(1, "bowl"))),
        Layout(objects=("pink ball", "black diamond", "green ball"), **kitchen,
               subgoals=(_place(0, "basket"), _place(1, "plate"))),
    ]


def _play() -> list[Layout]:
    scene = dict(scene="play", objects=("orange triangle", "cyan cube", "pink ball"), receptacles=("plate", "bowl"), button=True)
    goals = [
        (_place(0, "bowl"),), (_place(1, "plate"),), (_PRESS,), (_place(2, "back"),),
        (_place(1, "front"),), (_place(0, 2),), (_place(2, "bowl"), _place(0, "plate")), (_place(1, "left"),),
    ]
    return [Layout(**scene, subgoals=g) for g in goals]


def _object_phrase(layout: Layout, obj: int | str, variant: int) -> str:
    if isinstance(obj, str):
        return _SELECTOR_PHRASES[obj][variant].format(o=layout.objects[0])
    return layout.objects[obj]


def _subgoal_phrase(layout: Layout, goal: Subgoal, variant: int) -> str:
    """Variant 0 is LIBERO's "pick up ... and place it ..."; 1 and 2 are paraphrases."""
    if goal.kind == "press":
        return ("press the button", "push the button", "press down the button")[variant]
    o = _object_phrase(layout, goal.obj, variant)
    if isinstance(goal.target, int):
        base = layout.objects[goal.target]
        return (f"pick up the {o} and place it on top of the {base}", f"stack the {o} on the {base}",
                f"put the {o} on top of the {base}")[variant]
    if goal.target in TABLE_REGION_PHRASE:
        where = TABLE_REGION_PHRASE[goal.target]
        return (f"pick up the {o} and place it on {where}", f"move the {o} to {where}", f"put the {o} on {where}")[variant]
    prep = RECEPTACLE_PREPOSITION[goal.target]
    into = "onto" if prep == "on" else "into"
    return (f"pick up the {o} and place it {prep} the {goal.target}", f"put the {o} {prep} the {goal.target}",
            f"move the {o} {into} the {goal.target}")[variant]


def _instruction(layout: Layout, variant: int) -> str:
    if len(layout.subgoals) == 1:
        return _subgoal_phrase(layout, layout.subgoals[0], variant)
    # Two parts read best with the short forms; the pairs differ so every wording is distinct.
    v1, v2 = ((1, 1), (1, 2), (2, 0))[variant]
    first, second = _subgoal_phrase(layout, layout.subgoals[0], v1), _subgoal_phrase(layout, layout.subgoals[1], v2)
    return (f"{first} and then {second}", f"first {first}, then {second}", f"{first}, and after that {second}")[variant]


def _slug(layout: Layout, goal: Subgoal) -> str:
    if goal.kind == "press":
        return "press_button"
    obj = layout.objects[0] if isinstance(goal.obj, str) else layout.objects[goal.obj]
    obj = f"{goal.obj}_{obj}" if isinstance(goal.obj, str) else obj
    relation = f"on_{layout.objects[goal.target]}" if isinstance(goal.target, int) else f"to_{goal.target}"
    return f"{obj}_{relation}".replace(" ", "_")


def _build() -> tuple[dict[str, list[TaskSpec]], list[Layout]]:
    suites: dict[str, list[TaskSpec]] = {}
    layouts: list[Layout] = []
    builders = {"spatial": _spatial, "object": _object, "goal": _goal, "long": _long, PLAY_SUITE: _play}
    for suite, build in builders.items():
        suites[suite] = []
        for index, layout in enumerate(build()):
            spec = TaskSpec(
                suite=suite,
                index=index,
                name="_then_".join(_slug(layout, g) for g in layout.subgoals),
                instruction=_instruction(layout, 0),
                paraphrases=(_instruction(layout, 1), _instruction(layout, 2)),
                max_steps=STEPS_PER_SUBGOAL * len(layout.subgoals),
                global_index=len(layouts),
            )
            suites[suite].append(spec)
            layouts.append(layout)
    return suites, layouts


_SUITE_TASKS, _LAYOUTS = _build()
_ALL = [t for tasks in _SUITE_TASKS.values() for t in tasks]


def get_tasks(suite: str) -> list[TaskSpec]:
    """The tasks of one suite (a benchmark suite or ``play``), in index order."""
    if suite not in _SUITE_TASKS:
        raise ValueError(f"unknown suite {suite!r}; expected one of {', '.join(_SUITE_TASKS)}")
    return list(_SUITE_TASKS[suite])


def get_task(suite: str, index: int) -> TaskSpec:
    """One task by suite and index."""
    tasks = get_tasks(suite)
    if not 0 <= index < len(tasks):
        raise ValueError(f"unknown task index {index} in suite {suite!r}; expected 0..{len(tasks) - 1}")
    return tasks[index]


def suite_tasks(suites: Sequence[str], task_indices: Mapping[str, Sequence[int]] | None = None) -> list[TaskSpec]:
    """The tasks of ``suites``, restricted to ``task_indices[suite]`` where a suite is named there."""
    tasks = []
    for suite in suites:
        chosen = get_tasks(suite)
        if task_indices is not None and task_indices.get(suite) is not None:
            wanted = list(task_indices[suite])
            bad = [i for i in wanted if not 0 <= i < len(chosen)]
            if bad or not wanted:
                raise ValueError(f"task indices {wanted} for suite {suite!r}; expected a non-empty list within 0..{len(chosen) - 1}")
            chosen = [chosen[i] for i in wanted]
        tasks.extend(chosen)
    return tasks


def play_tasks() -> list[TaskSpec]:
    """Tasks used only for action-free video."""
    return get_tasks(PLAY_SUITE)


def all_tasks() -> list[TaskSpec]:
    """Every task, ordered by ``global_index``."""
    return list(_ALL)


def layout_of(task: TaskSpec) -> Layout:
    """The layout behind a registered task; anything else is rejected."""
    if not isinstance(task, TaskSpec):
        raise ValueError(f"task {task!r} is not a TaskSpec; expected one from get_task() or get_tasks()")
    if not 0 <= task.global_index < len(_ALL) or _ALL[task.global_index] != task:
        raise ValueError(f"task {task.suite}/{task.name} does not match a registered tabletop task; "
                         "expected a TaskSpec from get_task() or get_tasks()")
    return _LAYOUTS[task.global_index]


def eval_seeds(suite: str, task_index: int, n: int = 20) -> list[int]:
    """The fixed evaluation initial states of a task: ``n`` seeds, the same on every call."""
    return _seed_range(EVAL_SEED_BASE, suite, task_index, n)


def validation_seeds(suite: str, task_index: int, n: int = 20) -> list[int]:
    """Initial states for validation: disjoint from the evaluation and the training seeds.

    Anything chosen by looking at closed-loop success (benchmark settings, learning rates,
    checkpoints) is chosen on these, so the fixed evaluation states stay a held-out test.
    """
    return _seed_range(VALIDATION_SEED_BASE, suite, task_index, n)


def _seed_range(base: int, suite: str, task_index: int, n: int) -> list[int]:
    if suite not in SUITES:
        raise ValueError(f"unknown suite {suite!r} for evaluation; expected one of {', '.join(SUITES)}")
    if not 1 <= n <= MAX_EVAL_EPISODES:
        raise ValueError(f"number of evaluation episodes {n} out of range; expected 1..{MAX_EVAL_EPISODES}")
    task = get_task(suite, task_index)
    return [base + MAX_EVAL_EPISODES * task.global_index + i for i in range(n)]
