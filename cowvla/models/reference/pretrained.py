"""Save and load a reference policy as a folder: ``config.json`` + ``model.safetensors``."""

from __future__ import annotations

import json
from dataclasses import asdict
from pathlib import Path

from safetensors.torch import load_file, save_file

CONFIG_NAME, WEIGHTS_NAME = "config.json", "model.safetensors"


class SavesItself:
    """Mixin for an ``nn.Module`` built from one config dataclass (``config_class``)."""

    config_class: type

    def save_pretrained(self, directory: str | Path) -> None:
        directory = Path(directory)
        directory.mkdir(parents=True, exist_ok=True)
        (directory / CONFIG_NAME).write_text(json.dumps(asdict(self.config), indent=2))
        save_file({k: v.contiguous() for k, v in self.state_dict().items()}, directory / WEIGHTS_NAME)

    @classmethod
    def from_pretrained(cls, directory: str | Path, device="cpu"):
        directory = Path(directory)
        model = cls(cls.config_class(**json.loads((directory / CONFIG_NAME).read_text())))
        model.load_state_dict(load_file(directory / WEIGHTS_NAME))
        return model.to(device)
