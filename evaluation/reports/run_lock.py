"""One study run, one process: a ``.lock`` file in the run folder holds the pid of the process training it.

Table 2's and Table 3's studies are long (CPU-hours a run) and resumable; several processes may share one
report folder (two runs at one thread each train faster on two cores than one at two), and each skips a run
another live process holds. A lock whose process is gone (killed, a lost machine) is taken over."""

from __future__ import annotations

import os
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path


def claim_run(run_dir: Path) -> int:
    """Take ``run_dir`` for this process (its ``.lock`` holds our pid): 0 when taken, else the pid of the live
    process that holds it. Several processes may then share one report folder without training one run twice;
    a lock whose process is gone is taken over."""
    from sim_datagen.writer import pid_alive

    run_dir.mkdir(parents=True, exist_ok=True)
    lock = run_dir / ".lock"
    for _ in range(3):
        try:
            fd = os.open(lock, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
        except FileExistsError:
            try:
                pid = int(lock.read_text().strip() or 0)
            except (OSError, ValueError):
                pid = 0
            if pid and pid != os.getpid() and pid_alive(pid):
                return pid
            lock.unlink(missing_ok=True)  # stale: its process is gone
            continue
        with os.fdopen(fd, "w") as f:
            f.write(str(os.getpid()))
        return 0
    raise RuntimeError(f"{lock}: could not take the lock")


def release_run(run_dir: Path) -> None:
    lock = run_dir / ".lock"
    try:
        if int(lock.read_text().strip() or 0) == os.getpid():
            lock.unlink()
    except (OSError, ValueError):
        pass


@contextmanager
def run_claimed(run_dir: Path) -> Iterator[bool]:
    """``with run_claimed(run_dir) as mine:`` -- True while this process holds ``run_dir`` (released on the way
    out, whatever ends the block); False, with a line naming the holder, when another live process trains it."""
    holder = claim_run(run_dir)
    if holder:
        print(f"== {run_dir} is being trained by process {holder}: skipped here (not in this table)")
        yield False
        return
    try:
        yield True
    finally:
        release_run(run_dir)
