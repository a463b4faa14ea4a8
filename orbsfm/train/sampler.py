"""A batch sampler that is a pure function of (seed, iteration).

Batch i holds items ``stream[i*B:(i+1)*B]`` of an endless stream of seeded
permutations (one per pass over the data), so a run resumed at iteration i
sees exactly the batches an uninterrupted run would have seen.
"""

from __future__ import annotations

from typing import Iterator

from orbsfm.errors import InvalidValueError


class IterationBatchSampler:
    def __init__(self, n_items: int, batch_size: int, seed: int, start: int, stop: int) -> None:
        if n_items < 1:
            raise InvalidValueError("no training snippets: are the prepared stores empty?")
        self.n, self.b, self.seed, self.start, self.stop = n_items, batch_size, seed, start, stop

    def __len__(self) -> int:
        return max(0, self.stop - self.start)

    def _epoch(self, epoch: int) -> list[int]:
        import torch

        g = torch.Generator().manual_seed(self.seed * 1_000_003 + epoch)
        return torch.randperm(self.n, generator=g).tolist()

    def batch(self, iteration: int) -> list[int]:
        first = iteration * self.b
        out: list[int] = []
        epoch, offset = divmod(first, self.n)
        while len(out) < self.b:
            perm = self._epoch(epoch)
            out.extend(perm[offset : offset + self.b - len(out)])
            epoch, offset = epoch + 1, 0
        return out

    def __iter__(self) -> Iterator[list[int]]:
        for i in range(self.start, self.stop):
            yield self.batch(i)
