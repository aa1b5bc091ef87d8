"""An Optuna (>= 4) sweeper: ask/tell over the configured launcher, resumable by study name.

The published ``hydra-optuna-sweeper`` pins optuna < 3, which breaks on SQLAlchemy 2 storage;
this one talks to optuna's current API. Storage is an RDB URL (``sqlite:///…``) or
``journal:PATH`` (a journal file); rerunning with the same study name continues the study up
to ``n_trials`` finished trials. A job that fails (or returns a non-finite value) is recorded
as a failed trial and the study goes on.

Hydra imports every plugin module at every start, so optuna is imported only when a study runs.
"""

import json
import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from hydra.core.config_store import ConfigStore
from hydra.core.utils import JobStatus
from hydra.plugins.sweeper import Sweeper
from hydra.types import HydraContext, TaskFunction
from omegaconf import DictConfig, OmegaConf

if TYPE_CHECKING:
    import optuna

PARAM_TYPES = ("float", "int", "categorical")


@dataclass
class OptunaSweeperConf:
    _target_: str = "hydra_plugins.cowvla_sweepers.optuna_sweeper.OptunaSweeper"
    study_name: str = "cowvla"
    storage: str = "sqlite:///optuna.db"
    direction: str = "maximize"
    n_trials: int = 10
    seed: int = 0
    # name -> {type: float|int|categorical, low, high, log, choices}, or that mapping as a JSON
    # string (dotted names cannot be dict keys in Hydra's command-line grammar).
    params: Any = field(default_factory=dict)


ConfigStore.instance().store(group="hydra/sweeper", name="cowvla_optuna", node=OptunaSweeperConf, provider="cowvla")


def make_storage(url: str):
    if url.startswith("journal:"):
        from optuna.storages import JournalStorage
        from optuna.storages.journal import JournalFileBackend

        return JournalStorage(JournalFileBackend(url[len("journal:"):]))
    return url


def suggest(trial: "optuna.Trial", name: str, spec: dict) -> Any:
    kind = spec.get("type", "float")
    if kind == "float":
        return trial.suggest_float(name, spec["low"], spec["high"], log=spec.get("log", False))
    if kind == "int":
        return trial.suggest_int(name, spec["low"], spec["high"], log=spec.get("log", False))
    if kind == "categorical":
        return trial.suggest_categorical(name, list(spec["choices"]))
    raise ValueError(f"optuna param {name}: type {kind!r}, expected one of {PARAM_TYPES}")


def finished_trials(study: "optuna.Study") -> int:
    import optuna

    done = (optuna.trial.TrialState.COMPLETE, optuna.trial.TrialState.FAIL)
    return sum(t.state in done for t in study.trials)


class OptunaSweeper(Sweeper):
    def __init__(self, study_name: str, storage: str, direction: str, n_trials: int, seed: int, params: Any) -> None:
        super().__init__()
        self.study_name, self.storage, self.direction = study_name, storage, direction
        self.n_trials, self.seed = n_trials, seed
        if isinstance(params, str):
            params = json.loads(params)
        self.params = OmegaConf.to_container(params) if OmegaConf.is_config(params) else dict(params)
        self.launcher = None

    def setup(self, *, hydra_context: HydraContext, task_function: TaskFunction, config: DictConfig) -> None:
        from hydra.core.plugins import Plugins

        self.hydra_context, self.config = hydra_context, config
        self.launcher = Plugins.instance().instantiate_launcher(
            hydra_context=hydra_context, task_function=task_function, config=config
        )

    def sweep(self, arguments: list[str]) -> "optuna.Study":
        import optuna

        study = optuna.create_study(
            study_name=self.study_name, storage=make_storage(self.storage), direction=self.direction,
            sampler=optuna.samplers.TPESampler(seed=self.seed), load_if_exists=True,
        )
        # A trial still running when the study resumes was cut short with its sweep (one sweep
        # drives a study at a time): it is marked failed, so it is counted and not lost.
        for stale in study.get_trials(deepcopy=False, states=(optuna.trial.TrialState.RUNNING,)):
            study.tell(stale.number, state=optuna.trial.TrialState.FAIL)
        while finished_trials(study) < self.n_trials:
            trial = study.ask()
            overrides = [f"{name}={suggest(trial, name, spec)}" for name, spec in self.params.items()]
            (result,) = self.launcher.launch([list(arguments) + overrides], initial_job_idx=trial.number)
            value = result.return_value if result.status == JobStatus.COMPLETED else None
            if isinstance(value, (int, float)) and math.isfinite(value):
                study.tell(trial, float(value))
            else:
                study.tell(trial, state=optuna.trial.TrialState.FAIL)
        return study
