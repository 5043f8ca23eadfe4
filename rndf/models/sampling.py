"""A training-order sampler that a resumed run continues exactly where it stopped."""

from __future__ import annotations

import lightning as L
import torch
from torch.utils.data import Sampler


class EpochShuffle(Sampler[int]):
    """A shuffle of `n` indices drawn from (seed, epoch) alone, so any epoch's order can be rebuilt
    without replaying the ones before it. With `world` processes each takes every `world`-th index
    of the epoch's order (the tail that does not divide is dropped), and `skip` leaves out the first
    `skip` indices of this process's share: a run resumed in the middle of an epoch sees only the
    rest of that epoch, in the order the uninterrupted run would have seen it."""

    def __init__(self, n: int, seed: int):
        self.n, self.seed = int(n), int(seed)
        self.epoch, self.skip, self.rank, self.world = 0, 0, 0, 1

    def set_epoch(self, epoch: int) -> None:
        self.epoch = int(epoch)

    def order(self) -> list[int]:
        """This process's indices of the current epoch, before the skip."""
        g = torch.Generator().manual_seed(self.seed * 1_000_003 + self.epoch)
        perm = torch.randperm(self.n, generator=g)[: self.n // self.world * self.world]
        return perm[self.rank::self.world].tolist()

    def __iter__(self):
        yield from self.order()[self.skip:]

    def __len__(self) -> int:
        return self.n // self.world


class ResumeEpochShuffle(L.Callback):
    """Keeps a train loader sampled by EpochShuffle in step with the trainer: the process's rank
    and the world size at set-up; the epoch (the sampler's and the dataset's) at each epoch's start
    and when training starts, and then the batches of the epoch that Lightning counts as done (its
    restored batch progress: a run resumed in the middle of an epoch, for which Lightning calls no
    epoch-start hook, or one that stopped at max_steps mid-epoch and goes on), so that the sampler
    yields exactly the batches Lightning still runs."""

    def __init__(self, loader):
        if not isinstance(loader.sampler, EpochShuffle):
            raise TypeError(f"ResumeEpochShuffle needs a loader sampled by EpochShuffle, not {type(loader.sampler)}")
        self.loader = loader

    def setup(self, trainer, pl_module, stage):
        self.loader.sampler.rank, self.loader.sampler.world = trainer.global_rank, trainer.world_size

    def on_train_start(self, trainer, pl_module):
        done = int(trainer.fit_loop.epoch_loop.batch_progress.current.ready)
        self._sync(trainer, done if 0 < done < len(self.loader) else 0)

    def on_train_epoch_start(self, trainer, pl_module):
        self._sync(trainer, 0)

    def _sync(self, trainer, done: int) -> None:
        self.loader.sampler.set_epoch(trainer.current_epoch)
        self.loader.dataset.epoch = trainer.current_epoch
        self.loader.sampler.skip = done * self.loader.batch_size
