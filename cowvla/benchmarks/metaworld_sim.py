"""Meta-World's simulator (the ``metaworld`` package) as a `VecEnv`, its scripted policies as
the expert, and the recording of the training splits.

Imported only when a Meta-World environment or dataset is asked for (`MetaWorldBenchmark`);
needs ``pip install -e .[metaworld]``. Without a display, MuJoCo renders through OSMesa
(``MUJOCO_GL=osmesa``, set here unless already set; Debian's ``libosmesa6``).

Frames are rendered by MuJoCo's own `mujoco.Renderer`, one per task and camera setting in a
process (a renderer draws any environment of its model). The shadow map is the cost of a
frame on a CPU: with Meta-World's ``shadowsize`` of 4096 a frame takes about five times as
long as without (``cowvla bench env benchmark=metaworld_mt10``); both it and multisampling are
set on the model before its renderer is built, as MuJoCo reads them then. Cameras whose image
up axis points below the horizon (the corner cameras) render upside down; `upright` turns
those frames by 180°, live and recorded alike. An observation renders its frames when a
policy or the evaluator first reads them: policies that act on chunks look every
``chunk_len`` steps, and the scripted, random and replay policies never.
"""

from __future__ import annotations

import atexit
import multiprocessing
import os
import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property, lru_cache
from typing import Any

if not os.environ.get("DISPLAY"):
    os.environ.setdefault("MUJOCO_GL", "osmesa")
if "MUJOCO_GL" in os.environ:
    os.environ.setdefault("PYOPENGL_PLATFORM", os.environ["MUJOCO_GL"])

import metaworld  # noqa: E402
import mujoco  # noqa: E402
import numpy as np  # noqa: E402
from metaworld.env_dict import ALL_V3_ENVIRONMENTS  # noqa: E402
from metaworld.policies import ENV_POLICY_MAP  # noqa: E402
from tqdm import tqdm  # noqa: E402

from cowvla.benchmarks.base import Benchmark, TaskSpec, TrainingData  # noqa: E402
from cowvla.benchmarks.metaworld_spec import ROBOT_TYPE, STATE_NAMES, STATES_PER_SEED  # noqa: E402
from cowvla.benchmarks.simulator_batch import SimulatorBatch  # noqa: E402
from cowvla.benchmarks.tabletop import split_seed  # noqa: E402
from cowvla.data.episode import Episode  # noqa: E402
from cowvla.errors import UserError  # noqa: E402
from cowvla.envs.privileged import ReadsEnvironment  # noqa: E402

# Meta-World's scripted policies warn that their own gains exceed [-1, 1]; the actions are clipped.
warnings.filterwarnings("ignore", message=r"Constant\(s\) may be too high", category=UserWarning)

FPS = 80  # Meta-World's control rate: 5 MuJoCo steps of 2.5 ms per action
PROPRIO_DIM = 4  # hand position and gripper opening: the observation's first four values
_MAX_ATTEMPTS_PER_EPISODE = 5  # a task whose expert fails this often per kept demo is reported


@dataclass(frozen=True)
class RenderSettings:
    """How frames are rendered: square ``image_size`` frames of ``views`` (camera names, the
    main one first), with or without the shadow map, ``offsamples`` multisamples."""

    image_size: int
    views: tuple[str, ...]
    shadows: bool
    offsamples: int

    def __post_init__(self):
        object.__setattr__(self, "views", tuple(self.views))


def _task_class(name: str):
    if name not in ALL_V3_ENVIRONMENTS:
        raise UserError(f"benchmark.instructions: {name!r} is not a Meta-World v3 task; "
                        f"expected one of {', '.join(ALL_V3_ENVIRONMENTS)}")
    return ALL_V3_ENVIRONMENTS[name]


def max_steps(name: str) -> int:
    """Meta-World's own step limit of a task (``max_path_length``, 500 for every v3 task)."""
    return int(_task_class(name).max_path_length)


@lru_cache(maxsize=64)
def _seed_tasks(name: str, seed: int) -> tuple:
    """The 50 tasks (object and goal positions) ``metaworld.MT1`` samples for ``name`` at ``seed``."""
    return tuple(metaworld.MT1(name, seed=seed).train_tasks)


def metaworld_task(name: str, state: int):
    """The Meta-World task of initial state ``state``: task ``state % 50`` of the seed ``state // 50``."""
    return _seed_tasks(name, state // STATES_PER_SEED)[state % STATES_PER_SEED]


def upright(frame: np.ndarray, up_z: float) -> np.ndarray:
    """A ``(H, W, 3)`` frame turned by 180° when its camera's image up axis points down (``up_z < 0``)."""
    return np.ascontiguousarray(frame[::-1, ::-1]) if up_z < 0 else frame


@lru_cache(maxsize=None)
def _renderer(name: str, render: RenderSettings) -> mujoco.Renderer:
    """This process's renderer of a task's model under ``render``."""
    model = _task_class(name)().model  # a fresh copy: the vis settings below are this renderer's own
    model.vis.quality.shadowsize = model.vis.quality.shadowsize if render.shadows else 0
    model.vis.quality.offsamples = render.offsamples
    for view in render.views:
        if mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, view) < 0:
            cameras = [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_CAMERA, i) for i in range(model.ncam)]
            raise UserError(f"benchmark.views: task {name} has no camera {view!r}; expected some of {', '.join(cameras)}")
    buffer = min(model.vis.global_.offwidth, model.vis.global_.offheight)
    if render.image_size > buffer:
        raise UserError(f"benchmark.image_size={render.image_size}: {name}'s offscreen buffer is "
                        f"{model.vis.global_.offwidth}x{model.vis.global_.offheight}; expected at most {buffer}")
    renderer = mujoco.Renderer(model, render.image_size, render.image_size)
    atexit.register(renderer.close)  # while the GL library is still loaded
    return renderer


class _Sim:
    """One Meta-World environment: reset to an initial state, step, render, its expert's action."""

    def __init__(self, name: str):
        self.name = name
        self.env = _task_class(name)()
        self.expert = ENV_POLICY_MAP[name]()
        self.obs = np.zeros(39)

    def reset(self, state: int) -> None:
        self.env.set_task(metaworld_task(self.name, int(state)))
        self.obs, _ = self.env.reset()

    def step(self, action: np.ndarray) -> bool:
        self.obs, _, _, _, info = self.env.step(np.asarray(action, dtype=np.float32))
        return bool(info["success"])

    def expert_action(self) -> np.ndarray:
        return np.clip(self.expert.get_action(self.obs), -1.0, 1.0).astype(np.float32)

    def render(self, render: RenderSettings) -> np.ndarray:
        """``(V, H, W, 3)`` uint8, every view upright."""
        renderer = _renderer(self.name, render)
        out = []
        for view in render.views:
            renderer.update_scene(self.env.data, camera=view)
            up_z = self.env.data.cam(view).xmat[7]  # row z, column y (image up) of the camera frame
            out.append(upright(renderer.render(), up_z))
        return np.stack(out)

    def snapshot(self) -> tuple:
        """Everything a step changes: MuJoCo's full physics state (mocap included) and the
        environment's step count and last observations (the next observation stacks the last)."""
        state = np.empty(mujoco.mj_stateSize(self.env.model, mujoco.mjtState.mjSTATE_FULLPHYSICS))
        mujoco.mj_getState(self.env.model, self.env.data, state, mujoco.mjtState.mjSTATE_FULLPHYSICS)
        attrs = {k: np.copy(getattr(self.env, k)) if isinstance(getattr(self.env, k), np.ndarray) else getattr(self.env, k)
                 for k in ("curr_path_length", "_prev_obs", "_last_stable_obs", "_did_see_sim_exception")}
        return state, attrs, self.obs.copy()

    def restore(self, snapshot: tuple) -> None:
        state, attrs, self.obs = snapshot[0], snapshot[1], snapshot[2].copy()
        mujoco.mj_setState(self.env.model, self.env.data, state, mujoco.mjtState.mjSTATE_FULLPHYSICS)
        mujoco.mj_forward(self.env.model, self.env.data)
        for key, value in attrs.items():
            setattr(self.env, key, np.copy(value) if isinstance(value, np.ndarray) else value)


class MetaWorldObservation:
    """What a policy sees of a batch of Meta-World environments.

    ``views`` ``(B, V, H, W, 3)`` and ``image`` (the main view, ``(B, H, W, 3)``) are rendered
    on first access and must be read before the environments step again. ``state`` ``(B, 4)``
    float32: hand position and gripper opening; ``step`` ``(B,)``: steps taken.
    """

    def __init__(self, env: "MetaWorldVecEnv", state: np.ndarray, step: np.ndarray):
        self._env, self._version = env, env.version
        self.state, self.step = state, step

    @cached_property
    def views(self) -> np.ndarray:
        if self._env.version != self._version:
            raise RuntimeError("a Meta-World observation's frames were read after its environments stepped on")
        return self._env.render()

    @property
    def image(self) -> np.ndarray:
        return self.views[:, 0]

    def main_views(self, members: Sequence[int]) -> np.ndarray:
        """The main view of ``members`` only, unless every view is already rendered: filming a few
        episodes of a batch must not render the whole batch every step."""
        if "views" in self.__dict__:
            return self.views[list(members), 0]
        if self._env.version != self._version:
            raise RuntimeError("a Meta-World observation's frames were read after its environments stepped on")
        return self._env.render(members)[:, 0]


class MetaWorldVecEnv(SimulatorBatch):
    """A batch of Meta-World environments, one task each, stepped one after another; a finished
    member (success, or Meta-World's step limit) is frozen until the next reset.

    Parameters:
        tasks: the benchmark's tasks.
        names: their Meta-World task names.
        render: how frames are rendered.
    """

    simulator, action_dim, action_dtype = "Meta-World", 4, np.float32

    def __init__(self, tasks: Sequence[TaskSpec], names: Sequence[str], render: RenderSettings):
        super().__init__(tasks)
        self.render_settings = render
        self._sims = [_Sim(name) for name in names]
        self.version = 0

    def _reset_members(self, initial_states: Sequence[int]) -> None:
        for sim, state in zip(self._sims, initial_states):
            sim.reset(state)

    def _step_member(self, member: int, action: np.ndarray) -> bool:
        return self._sims[member].step(np.clip(action, -1.0, 1.0))  # actions in [-1, 1], as Meta-World clips

    def render(self, members: Sequence[int] | None = None) -> np.ndarray:
        """``(B, V, H, W, 3)`` uint8: the views of every member (or of ``members``) now, upright."""
        sims = self._sims if members is None else [self._sims[b] for b in members]
        return np.stack([sim.render(self.render_settings) for sim in sims])

    def privileged_state(self) -> np.ndarray:
        """``(B, 39)`` float32: Meta-World's observation (hand, objects, the previous step's, goal)."""
        return np.stack([sim.obs for sim in self._sims]).astype(np.float32)

    def expert_actions(self) -> np.ndarray:
        """``(B, 4)``: each task's scripted policy's action for the current state."""
        return np.stack([sim.expert_action() for sim in self._sims])

    def snapshot(self) -> tuple:
        return [s.snapshot() for s in self._sims], self._steps.copy(), self._success.copy(), self._done.copy()

    def restore(self, snapshot: tuple) -> None:
        sims, self._steps, self._success, self._done = snapshot[0], *(a.copy() for a in snapshot[1:])
        for sim, state in zip(self._sims, sims):
            sim.restore(state)
        self.version += 1

    def close(self) -> None:
        """Free the environments (the renderers stay, shared by the process)."""
        for sim in self._sims:
            sim.env.close()
        self._sims = []

    def _observation(self) -> MetaWorldObservation:
        self.version += 1
        state = np.stack([sim.obs[:PROPRIO_DIM] for sim in self._sims]).astype(np.float32)
        return MetaWorldObservation(self, state, self._steps.copy())


class ScriptedMetaWorldPolicy(ReadsEnvironment):
    """Meta-World's scripted policy of each task (privileged: it reads the true state)."""

    def act(self, obs) -> np.ndarray:
        return self._env.expert_actions()


def expert_lookahead(env: MetaWorldVecEnv, chunk_len: int) -> np.ndarray:
    """``(B, chunk_len, 4)``: the scripted policies' next steps from the current state, run
    without rendering and undone afterwards (`ExpertChunkPolicy`'s plan)."""
    snapshot = env.snapshot()
    steps = []
    for _ in range(chunk_len):
        action = env.expert_actions()
        env.step(action)
        steps.append(action)
    env.restore(snapshot)
    return np.stack(steps, axis=1)


# --- recording the training splits ------------------------------------------------------------

@dataclass(frozen=True)
class _Job:
    name: str
    state: int
    noise: float
    render: RenderSettings


@lru_cache(maxsize=None)
def _worker_sim(name: str) -> _Sim:
    return _Sim(name)


def record(job: _Job) -> dict[str, Any]:
    """One scripted episode from ``job.state``: frames before every action and the final one,
    the expert's action at each (executed with Gaussian noise of std ``job.noise``, seeded by
    the state), proprioception and the privileged state; ends at success or the step limit."""
    sim = _worker_sim(job.name)
    sim.reset(job.state)
    rng = np.random.default_rng([job.state, list(ALL_V3_ENVIRONMENTS).index(job.name)])
    frames, labels, states = [], [], []
    success, limit = False, max_steps(job.name)
    for _ in range(limit):
        frames.append(sim.render(job.render))
        label = sim.expert_action()
        labels.append(label)
        states.append(sim.obs.copy())
        executed = np.clip(label + job.noise * rng.standard_normal(label.shape), -1.0, 1.0)
        if sim.step(executed):
            success = True
            break
    frames.append(sim.render(job.render))
    labels.append(sim.expert_action())  # the last frame is labelled with the expert's next action
    states.append(sim.obs.copy())
    frames = np.stack(frames)  # (T, V, H, W, 3)
    states = np.stack(states).astype(np.float32)
    return {"frames": frames, "actions": np.stack(labels), "state": states[:, :PROPRIO_DIM], "env_state": states,
            "success": success}


def collect(benchmark: Benchmark, tasks: Sequence[TaskSpec], episodes_per_task: int, first_state: int,
            noise: float, render: RenderSettings, workers: int, labelled: bool, progress: bool = True,
            desc: str = "scripted episodes") -> list[Episode]:
    """Successful scripted episodes, ``episodes_per_task`` per task, ordered by task then state.

    Each task draws initial states ``first_state, first_state + 1, ...`` in order and keeps the
    first ``episodes_per_task`` that succeed; an episode depends only on its state, so the
    result is the same for any number of ``workers`` (processes). Workers are spawned, not
    forked: a forked child would inherit this process's OSMesa contexts without their threads.
    """
    if episodes_per_task == 0 or not tasks:
        return []
    kept: dict[int, list[tuple[int, dict]]] = {t.global_index: [] for t in tasks}
    next_state = {t.global_index: first_state for t in tasks}
    pool = multiprocessing.get_context("spawn").Pool(workers) if workers > 1 else None
    try:
        with tqdm(total=len(tasks) * episodes_per_task, desc=desc, disable=not progress) as bar:
            while True:
                jobs = []
                for t in tasks:
                    missing = episodes_per_task - len(kept[t.global_index])
                    if missing and next_state[t.global_index] - first_state >= _MAX_ATTEMPTS_PER_EPISODE * episodes_per_task:
                        raise RuntimeError(f"Meta-World's scripted policy of {benchmark.metaworld_name(t)} succeeded "
                                           f"{len(kept[t.global_index])} times in {next_state[t.global_index] - first_state} "
                                           f"episodes with action noise {noise}; expected {episodes_per_task}")
                    jobs += [(t, _Job(benchmark.metaworld_name(t), next_state[t.global_index] + k, noise, render))
                             for k in range(missing)]
                    next_state[t.global_index] += missing
                if not jobs:
                    break
                results = (pool.imap if pool else map)(record, [job for _, job in jobs])
                for (task, job), result in zip(jobs, results):
                    if result["success"]:
                        kept[task.global_index].append((job.state, result))
                        bar.update(1)
    finally:
        if pool is not None:
            pool.close()
            pool.join()
    episodes = []
    for t in tasks:
        for state, r in kept[t.global_index]:
            views = {name: r["frames"][:, v] for v, name in enumerate(render.views) if v > 0}
            episodes.append(Episode(r["frames"][:, 0], t.instruction, t.global_index, t.suite, t.name,
                                    actions=r["actions"] if labelled else None, ee_pos=r["state"],
                                    env_state=r["env_state"], success=True, seed=state, views=views))
    return episodes


def training_data(benchmark: Benchmark, cfg: Any, progress: bool = True) -> TrainingData:
    """``video`` (action-free episodes of the chosen tasks and of the play tasks), ``demos``
    (action-labelled) and ``generic`` (non-robot moving shapes), all from the scripted policies."""
    from cowvla.envs.tabletop import generic_videos

    bench = cfg.benchmark
    task_indices = None if bench.task_indices is None else {k: v for k, v in bench.task_indices.items()}
    tasks = benchmark.tasks(list(bench.suites), task_indices)
    render = RenderSettings(bench.image_size, tuple(bench.views), bool(bench.shadows), int(bench.offsamples))
    workers = int(cfg.perf.env_workers)

    def split(name: str, chosen, n: int, labelled: bool) -> list[Episode]:
        first = 1000 * split_seed(bench.seed, name) * STATES_PER_SEED  # far above the eval and validation states
        return collect(benchmark, chosen, n, first, float(bench.action_noise), render, workers, labelled, progress,
                       desc=f"{name} episodes")

    video = split("video", tasks, bench.video_episodes_per_task, False)
    video += split("play", benchmark.play_tasks(tasks), bench.play_episodes_per_task, False)
    demos = split("demos", tasks, bench.demos_per_task, True)
    generic = generic_videos(bench.generic_videos, bench.generic_frames, bench.image_size,
                             seed=split_seed(bench.seed, "generic"))
    instructions = sorted({e.instruction for e in video + demos})
    return TrainingData({"video": video, "demos": demos, "generic": generic}, instructions, FPS,
                        {"demos/mean_length": float(np.mean([e.length for e in demos]))},
                        robot_type=ROBOT_TYPE, state_names=STATE_NAMES)


# --- speed (cowvla bench env) -----------------------------------------------------------------

def speed(benchmark: Benchmark, cfg: Any, n_tasks: int = 3, steps: int = 200, renders: int = 20) -> dict:
    """Steps/s of recording (a frame every step) with the shadow map off and on, and of
    evaluation (stepping, and a frame every ``finetune.chunk_len`` steps as a chunked policy
    reads them), with 500-episode and demo-collection estimates; wall and process CPU time."""
    import time

    bench = cfg.benchmark
    tasks = benchmark.tasks(list(bench.suites), dict(bench.task_indices or {}))
    out: dict[str, Any] = {"benchmark": benchmark.name, "image_size": bench.image_size, "views": list(bench.views),
                           "offsamples": bench.offsamples}
    for shadows in (False, True):
        render = RenderSettings(bench.image_size, tuple(bench.views), shadows, int(bench.offsamples))
        wall, cpu, n = time.perf_counter(), time.process_time(), 0
        for task in tasks[:n_tasks]:
            n += len(record(_Job(benchmark.metaworld_name(task), 1000 * STATES_PER_SEED, 0.0, render))["frames"])
        wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
        demos = len(tasks) * bench.demos_per_task * n / min(n_tasks, len(tasks))  # frames to record
        out[f"record_shadows={str(shadows).lower()}"] = {
            "frames": n, "steps_per_s": n / wall, "cpu_steps_per_s": n / cpu,
            "demos_minutes_on_cpu": demos / (n / cpu) / 60}
    env = MetaWorldVecEnv(tasks[:1], [benchmark.metaworld_name(tasks[0])],
                          RenderSettings(bench.image_size, tuple(bench.views), bool(bench.shadows), int(bench.offsamples)))
    env.reset([0])
    rng = np.random.default_rng(0)
    wall, cpu = time.perf_counter(), time.process_time()
    for _ in range(steps):
        env._sims[0].step(rng.uniform(-1, 1, 4))
    step_wall, step_cpu = (time.perf_counter() - wall) / steps, (time.process_time() - cpu) / steps
    env.render()  # builds the renderer
    wall, cpu = time.perf_counter(), time.process_time()
    for _ in range(renders):
        env.render()
    render_wall, render_cpu = (time.perf_counter() - wall) / renders, (time.process_time() - cpu) / renders
    env.close()
    chunk = cfg.finetune.chunk_len
    full = 500 * max_steps(benchmark.metaworld_name(tasks[0]))  # 500 episodes that never succeed
    out["eval"] = {"step_ms": 1000 * step_wall, "cpu_step_ms": 1000 * step_cpu, "render_ms": 1000 * render_wall,
                   "cpu_render_ms": 1000 * render_cpu, "frame_every": chunk,
                   "500_episodes_cpu_minutes": full * (step_cpu + render_cpu / chunk) / 60,
                   "500_episodes_cpu_minutes_frame_every_step": full * (step_cpu + render_cpu) / 60}
    return out
