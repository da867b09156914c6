"""``trainer=ddp``: validation results gathered from every rank, rank 0's clock for wall-clock schedules, and a
two-process CPU fit through the entry point."""

from __future__ import annotations

import os
import socket
import subprocess
import sys
from pathlib import Path

import pytest
import torch.multiprocessing as mp

from training.distributed import from_rank_zero, gather_by_index, merge_by_index, world_size

ROOT = Path(__file__).resolve().parents[1]


def test_one_process_is_the_identity():
    assert world_size() == 1
    assert gather_by_index({3: True, 1: False}) == {1: False, 3: True}
    assert from_rank_zero(0.25) == 0.25


def test_merge_keeps_the_first_rank_of_a_padded_sample():
    # a DistributedSampler over 5 samples on 2 ranks: rank 0 gets 0, 2, 4; rank 1 gets 1, 3 and 0 again (padding)
    rank0 = {0: "a", 2: "c", 4: "e"}
    rank1 = {1: "b", 3: "d", 0: "a-repeat"}
    assert merge_by_index([rank0, rank1]) == {0: "a", 1: "b", 2: "c", 3: "d", 4: "e"}


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _worker(rank: int, port: int, queue) -> None:
    import torch.distributed as dist

    dist.init_process_group("gloo", init_method=f"tcp://127.0.0.1:{port}", rank=rank, world_size=2)
    try:
        shard = {i: i % 3 == 0 for i in range(rank, 7, 2)}  # rank 0: 0 2 4 6, rank 1: 1 3 5
        if rank == 1:
            shard[0] = "padding"  # the sampler's repeat of sample 0
        queue.put((rank, gather_by_index(shard), from_rank_zero(0.1 * (rank + 1)), world_size()))
    finally:
        dist.destroy_process_group()


def test_two_ranks_see_the_whole_split_and_rank_zeros_clock():
    ctx = mp.get_context("spawn")
    queue = ctx.Queue()
    port = _free_port()
    procs = [ctx.Process(target=_worker, args=(r, port, queue)) for r in range(2)]
    for p in procs:
        p.start()
    got = dict((r, rest) for r, *rest in (queue.get(timeout=120) for _ in procs))
    for p in procs:
        p.join(timeout=60)
    whole = {i: i % 3 == 0 for i in range(7)}
    for rank in (0, 1):
        merged, clock, n = got[rank]
        assert merged == whole  # every target once, the padded repeat dropped
        assert clock == pytest.approx(0.1)  # rank 0's value on both ranks
        assert n == 2


def test_ddp_fit_on_two_cpu_processes(tmp_path):
    """``python -m training model=srcnn trainer=ddp`` with two CPU processes (gloo): the fit, the gathered
    validation and the test pass end without error, and one metrics.csv is written."""
    from tests.test_sr_training import write_sr_images

    data = write_sr_images(tmp_path / "images", 6)
    env = dict(os.environ, HYDRA_FULL_ERROR="1", OMP_NUM_THREADS="1")
    cmd = [sys.executable, "-m", "training", "model=srcnn", "data=sr_folder", f"data.root={data}", "data.patch_size=16",
           "data.batch_size=4", "torch_threads=1", "trainer=ddp", "trainer.accelerator=cpu", "trainer.devices=2", "trainer.precision=32-true",
           "trainer.sync_batchnorm=false", "trainer.max_epochs=1", "logger=csv", f"hydra.run.dir={tmp_path / 'run'}"]  # fmt: skip
    out = subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr[-3000:]
    assert (tmp_path / "run" / "metrics.csv").is_file()
    assert "test/psnr" in out.stdout + out.stderr
