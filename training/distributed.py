"""Multi-process training (``trainer=ddp``, Lightning DDP): what every rank must see the same.

- **Validation and test metrics** are computed on the whole split, not on one rank's shard: each rank keeps its
  per-sample results keyed by the sample's index in the split, ``gather_by_index`` merges them. Lightning's
  ``DistributedSampler`` pads the last shard with repeats of the first samples; a key already taken is skipped,
  so a repeated sample is not counted twice.
- **Wall-clock schedules** (``trainer.max_time``: the lr follows the fraction of the time budget spent) read
  rank 0's clock (``from_rank_zero``), so every rank changes its learning rate at the same step and the
  replicas stay identical.

With one process (no process group) every helper is the identity, at no cost.
"""

from __future__ import annotations

import torch.distributed as dist


def world_size() -> int:
    return dist.get_world_size() if dist.is_available() and dist.is_initialized() else 1


def gather_objects(obj) -> list:
    """``obj`` of every rank, in rank order (``[obj]`` in one process). A collective: every rank calls it."""
    if world_size() == 1:
        return [obj]
    out = [None] * world_size()
    dist.all_gather_object(out, obj)
    return out


def merge_by_index(parts: list[dict]) -> dict:
    """Per-rank ``{sample index: result}`` dicts -> one; the first rank that saw an index keeps it (the
    sampler's padding repeats samples of the first ranks on the last ones)."""
    merged: dict = {}
    for part in parts:
        for k, v in part.items():
            merged.setdefault(k, v)
    return dict(sorted(merged.items()))


def gather_by_index(per_sample: dict) -> dict:
    """This rank's ``{sample index: result}`` merged with every other rank's (``merge_by_index``)."""
    return merge_by_index(gather_objects(per_sample))


def from_rank_zero(value):
    """Rank 0's ``value`` on every rank (the value itself in one process). A collective: every rank calls it."""
    if world_size() == 1:
        return value
    box = [value]
    dist.broadcast_object_list(box, src=0)
    return box[0]
