"""The settings of `robdvt seg train` (robdvt.segmentation.train), importable without torch
so that the command line stays fast. The defaults are the shipped model's settings."""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields
from pathlib import Path
from typing import TYPE_CHECKING

from robdvt.runtime.controller_process import DEFAULT_PHANTOM, REPO_ROOT

if TYPE_CHECKING:
    from robdvt.segmentation.model import UNetConfig

DEFAULT_CACHE = REPO_ROOT / "out" / "seg" / "data"


@dataclass
class TrainSettings:
    train_n: int = 8000
    val_n: int = 800
    data_seed: int = 1
    val_seed: int = 2
    seed: int = 0
    epochs: int = 3
    batch_size: int = 16
    learning_rate: float = 3e-3
    weight_decay: float = 1e-4
    base_channels: int = 16
    levels: int = 3
    input_size: int = 256
    stem_channels: int = 0
    input_rows: int = 224
    roi_rows: int = 224
    channels: str = "16,16,32,64"   # widths per level, comma-separated; "": doubling
    unshuffle_rows: int = 2
    unshuffle_cols: int = 4
    state_head: bool = False
    classes: int = 4
    init: str = "models/segmentation/unet_v2.pt"  # weights to start from ("": random); relative: to the repository
    threads: int = 2
    phantom: str = str(DEFAULT_PHANTOM.relative_to(REPO_ROOT))  # relative: to the repository

    def command(self, out: Path) -> str:
        """The `robdvt seg train` command line with every setting spelled out."""
        parts = ["robdvt seg train", f"--out {out}"]
        for key, value in asdict(self).items():
            text = ("yes" if value else "no") if isinstance(value, bool) else str(value)
            parts.append(f"--{key.replace('_', '-')} {text or chr(34) * 2}")
        return " ".join(parts)

    def check(self) -> None:
        for key in ("train_n", "val_n", "epochs", "batch_size", "threads"):
            if getattr(self, key) < 1:
                raise ValueError(f"--{key.replace('_', '-')}: must be ≥ 1, got {getattr(self, key)}")
        if self.init and not (REPO_ROOT / self.init).is_file():
            raise ValueError(f"--init {self.init}: no such checkpoint")
        if self.learning_rate <= 0:
            raise ValueError(f"--learning-rate: must be > 0, got {self.learning_rate}")
        self.unet_config()

    def unet_config(self) -> UNetConfig:
        """The architecture fields (UNetConfig's names); ValueError naming a bad one."""
        from robdvt.segmentation.model import UNetConfig

        values = {key.name: getattr(self, key.name) for key in fields(UNetConfig)}
        try:
            values["channels"] = tuple(int(c) for c in self.channels.split(",") if c.strip())
        except ValueError as error:
            raise ValueError(f"--channels: expected comma-separated integers, got "
                             f"{self.channels!r}") from error
        try:
            return UNetConfig(**values)
        except ValueError as error:
            raise ValueError(f"architecture settings: {error}") from error
