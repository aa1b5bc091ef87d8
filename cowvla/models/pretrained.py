"""Models that save and load themselves, as the Hugging Face libraries do.

``model.save_pretrained(dir)`` writes ``config.json`` (the class name and its config dataclass)
and ``model.safetensors`` (the weights); ``Cls.from_pretrained(dir)`` rebuilds it, and
`load_pretrained` picks the class from ``config.json`` (an extractor or latent-action folder
of either kind). Every model family's top-level module subclasses `Pretrained`.

A config field that a later version removes stays loadable: the config class lists it in
``RETIRED`` (field -> the one value whose behaviour the code still has, or `ANY_VALUE` for a field
that never changed what the model computes), so folders saved before load as they did, and a
folder saved with a setting the code no longer has is refused by name.
"""

from __future__ import annotations

import json
from dataclasses import asdict
from pathlib import Path
from typing import Any, ClassVar

import torch
from safetensors.torch import load_model, save_file, save_model

CONFIG_NAME = "config.json"
WEIGHTS_NAME = "model.safetensors"
ANY_VALUE = object()  # in a RETIRED map: whatever the folder saved, the model computed the same

_CLASSES: dict[str, type["Pretrained"]] = {}


class Pretrained:
    """Mixin for an ``nn.Module`` built from one config dataclass kept as ``self.config``.

    A subclass whose constructor takes more than the config overrides `pretrained_extra`
    (what else to save, as JSON) and `from_saved` (how to build it from ``config.json``).
    """

    config_class: ClassVar[type]

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        _CLASSES[cls.__name__] = cls

    def pretrained_extra(self) -> dict:
        return {}

    @classmethod
    def from_saved(cls, saved: dict) -> "Pretrained":
        return cls(cls.config_class(**saved["config"]))

    def save_pretrained(self, directory: str | Path, state_dict: dict[str, torch.Tensor] | None = None) -> Path:
        """Write ``config.json`` and the weights: the module's own, or ``state_dict`` (gathered from shards)."""
        directory = Path(directory)
        directory.mkdir(parents=True, exist_ok=True)
        saved = {"class": type(self).__name__, "config": asdict(self.config), **self.pretrained_extra()}
        (directory / CONFIG_NAME).write_text(json.dumps(saved, indent=2, default=str))
        if state_dict is None:
            save_model(self, str(directory / WEIGHTS_NAME))
        else:
            save_file(state_dict, str(directory / WEIGHTS_NAME))
        return directory

    def load_weights(self, directory: str | Path, strict: bool = True) -> tuple[list[str], list[str]]:
        """Load another folder's weights into this model; ``(missing, unexpected)`` keys when not strict."""
        missing, unexpected = load_model(self, str(Path(directory) / WEIGHTS_NAME), strict=strict)
        return sorted(missing), sorted(unexpected)

    @classmethod
    def from_pretrained(cls, directory: str | Path, device: torch.device | str = "cpu"):
        """The model saved in ``directory``, on ``device``, in eval mode."""
        saved = read_config(directory)
        if saved["class"] != cls.__name__:
            raise ValueError(f"{directory}: holds a {saved['class']}, not a {cls.__name__}")
        saved["config"] = _without_retired(cls.config_class, saved["config"], directory)
        model = cls.from_saved(saved)
        model.load_weights(directory)
        return model.to(device).eval()


def _without_retired(config_class: type, fields: dict, directory: str | Path) -> dict:
    """A saved config's fields less those ``config_class.RETIRED`` lists, each checked against
    the value the code still implements."""
    retired = getattr(config_class, "RETIRED", {})
    for name, kept in retired.items():
        if name in fields and kept is not ANY_VALUE and fields[name] != kept:
            raise ValueError(f"{directory}: saved with {name}={fields[name]!r}, a setting this version of "
                             f"{config_class.__name__} no longer has (only {kept!r})")
    return {name: value for name, value in fields.items() if name not in retired}


def read_config(directory: str | Path) -> dict:
    path = Path(directory) / CONFIG_NAME
    if not path.is_file():
        raise FileNotFoundError(f"{directory}: no {CONFIG_NAME}; expected a folder written by save_pretrained")
    return json.loads(path.read_text())


def load_pretrained(directory: str | Path, device: torch.device | str = "cpu"):
    """Whatever model ``directory`` holds (the class named in its ``config.json``)."""
    name = read_config(directory)["class"]
    if name not in _CLASSES:
        raise ValueError(f"{directory}: unknown model class {name!r}; expected one of {sorted(_CLASSES)}")
    return _CLASSES[name].from_pretrained(directory, device)
