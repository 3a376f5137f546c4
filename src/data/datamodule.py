"""Windows of trajectories for training, and whole trajectories for rollouts.

A window predicting steps s .. s+W-1 carries the displacements of steps s-2 .. s+W
(the three-step history every feature set may use, plus the step after the last
prediction, which gives the last target), the loads at s .. s+W-1 and the element
forces at s-1 (Piers' initial hidden state) and at s+W-1 (the force-loss target).
Fixed-topology graphs are stacked densely: ``(batch, time, nodes, channels)``.
"""

from __future__ import annotations

import lightning as L
import numpy as np
import torch
from omegaconf import DictConfig
from torch.utils.data import DataLoader, Dataset, Sampler, Subset

from src.common.errors import ConfigError
from src.data.h5 import TrajectorySet
from src.data.store import ensure_split, load_split
from src.data.trajectories import Trajectories
from src.graphs import graph_from_split, graph_module
from src.graphs.statistics import feature_statistics

HISTORY = 3  # displacement steps n-2, n-1, n behind each prediction


class WindowDataset(Dataset):
    def __init__(self, trajectories: Trajectories, window: int, stride: int) -> None:
        first, last = HISTORY - 1, trajectories.steps - 1 - window  # need d(s+W)
        if last < first:
            raise ConfigError(
                f"window {window} needs trajectories of at least {window + HISTORY} steps; "
                f"data have {trajectories.steps}"
            )
        n = trajectories.displacement.shape[0]
        starts = range(first, last + 1, stride)
        self.index = [(i, s) for i in range(n) for s in starts]
        self.data, self.window = trajectories, window

    def __len__(self) -> int:
        return len(self.index)

    def __getitem__(self, k: int) -> dict[str, torch.Tensor]:
        i, s = self.index[k]
        w, d = self.window, self.data
        item = {
            "window": torch.tensor([i, s]),  # (trajectory, first predicted step), for messages
            "displacement": d.displacement[i, s - 2 : s + w + 1],
        }
        if d.external_force is not None:
            item["external_force"] = d.external_force[i, s : s + w]
        for name, values in d.targets.items():  # extra targets of the predicted states s+1 .. s+W
            item[name] = values[i, s + 1 : s + w + 1]
        if d.internal_force is not None:
            item["internal_force_start"] = d.internal_force[i, s - 1]
            item["internal_force_end"] = d.internal_force[i, s + w - 1]
        return item


class EpochSampler(Sampler[int]):
    """``batches`` batches per epoch, drawn from a permutation seeded by (seed, epoch).

    An epoch is a fixed number of steps, so checkpoints at epoch ends fall at known
    steps, and a run resumed from one sees exactly the batches an uninterrupted run
    would have seen (Lightning calls ``set_epoch`` before each epoch). Under DDP each
    process takes every world-th item of the same permutation (trainer/ddp.yaml turns
    Lightning's own distributed sampler off), so one step sees world x batch windows."""

    def __init__(self, n_items: int, batch_size: int, batches: int, seed: int) -> None:
        self.n_items, self.count, self.seed, self.epoch = n_items, batch_size * batches, seed, 0

    def set_epoch(self, epoch: int) -> None:
        self.epoch = epoch

    def __len__(self) -> int:
        rank, world = _process_rank()
        return len(range(rank, self.count, world))

    def __iter__(self):
        rng = torch.Generator().manual_seed(self.seed * 1_000_003 + self.epoch)
        repeats = -(-self.count // self.n_items)
        order = torch.cat([torch.randperm(self.n_items, generator=rng) for _ in range(repeats)])
        rank, world = _process_rank()
        return iter(order[: self.count][rank::world].tolist())


def _process_rank() -> tuple[int, int]:
    """(rank, world size) of this process in a DDP group; (0, 1) without one."""
    dist = torch.distributed
    if dist.is_available() and dist.is_initialized():
        return dist.get_rank(), dist.get_world_size()
    return 0, 1


class TrajectoryDataModule(L.LightningDataModule):
    """Loads (generating if needed) a scene's splits and serves training windows."""

    def __init__(
        self,
        data: DictConfig,
        data_dir: str,
        window: int,
        stride: int,
        batch_size: int,
        eval_splits: list[str],
        steps_per_epoch: int = 1,
        seed: int = 0,
        val_steps: int | None = None,
    ) -> None:
        super().__init__()
        self.steps_per_epoch = int(steps_per_epoch)  # the run's schema has checked these (src/harness/schema.py)
        self.seed = int(seed)
        self.val_steps = val_steps
        self.data_cfg = data
        self.data_dir = data_dir
        self.window, self.stride, self.batch_size = int(window), int(stride), int(batch_size)
        self.splits = ["train", "valid", *eval_splits]
        self.sets: dict[str, TrajectorySet] = {}
        self._tensors: dict[str, Trajectories] = {}
        self.graph = None
        self.statistics: dict[str, tuple[torch.Tensor, torch.Tensor]] = {}

    def prepare_data(self) -> None:
        for split in self.splits:
            ensure_split(self.data_cfg, split, self.data_dir)

    def setup(self, stage: str | None = None) -> None:
        if self.sets:
            return
        self.sets = {split: load_split(self.data_cfg, split, self.data_dir) for split in self.splits}
        self.targets = tuple(graph_module(self.data_cfg.scene).EXTRA_TARGETS)
        self._tensors = {split: Trajectories.from_split(data, self.targets) for split, data in self.sets.items()}
        self.targets = tuple(t for t in self.targets if t in self._tensors["train"].targets)  # those recorded
        self.graph = graph_from_split(self.data_cfg.scene, self.sets["train"])
        self.statistics = feature_statistics(self.graph, self.trajectories("train"))

    def trajectories(self, split: str) -> Trajectories:
        return self._tensors[split]

    def train_dataloader(self) -> DataLoader:
        windows = WindowDataset(self.trajectories("train"), self.window, self.stride)
        sampler = EpochSampler(len(windows), self.batch_size, self.steps_per_epoch, self.seed)
        return DataLoader(windows, batch_size=self.batch_size, sampler=sampler, drop_last=True)

    def every_window(self, split: str = "train") -> DataLoader:
        """Every window of ``split`` once, starting at every step, in order (a fit over the
        whole split)."""
        windows = WindowDataset(self.trajectories(split), self.window, stride=1)
        return DataLoader(windows, batch_size=self.batch_size, shuffle=False)

    def val_dataloader(self) -> DataLoader:
        """The validation split's windows side by side, or, with ``val_steps``, as many as
        hold that many steps, evenly spaced over them: every model's validation loss then
        averages the same number of steps, whatever its window (one step for Baseline I)."""
        windows = WindowDataset(self.trajectories("valid"), self.window, self.window)
        if self.val_steps is not None and self.val_steps < len(windows) * self.window:
            count = max(self.val_steps // self.window, 1)
            windows = Subset(windows, np.linspace(0, len(windows) - 1, count).round().astype(int).tolist())
        return DataLoader(windows, batch_size=self.batch_size, shuffle=False)
