"""A run's result rows as the master produces them: buffered in chunks of CHUNK rows,
kept in memory, or, given a spool folder, appended column by column to one file each
there, so that a run's memory does not grow with its length.

The columns come back (`columns`) as arrays: joined chunks in memory, or read-only
memory maps of the column files, of which a reader touches only the columns it reads.
The spool folder is the run's own (a hidden folder in its run directory) and `discard`
removes it. A write that fails (a full disk) raises OSError once and keeps the rows
stored before it.
"""
from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np

CHUNK = 4096           # rows buffered before they are moved to memory or disk


class ResultRows:
    """Rows of (time [s], the named values), `append`ed one at a time."""

    def __init__(self, names: list[str], spool: Path | None = None) -> None:
        self.names = ["time", *names]
        self.buffer = np.empty((CHUNK, len(self.names)))
        self.filled = 0                  # rows in the buffer
        self.count = 0                   # rows appended in all
        self.chunks: list[np.ndarray] = []
        self.spool = None if spool is None else Path(spool)
        self.files = []                  # the column files, opened with the first chunk
        self.stored = 0                  # rows on disk

    def append(self, time: float, values: np.ndarray) -> None:
        row = self.buffer[self.filled]
        row[0] = time
        row[1:] = values
        self.filled += 1
        self.count += 1
        if self.filled == CHUNK:
            self.store()

    def store(self) -> None:
        """The buffered rows into memory or onto their column files (OSError if the disk
        is full: the rows stored before are kept, the buffered ones dropped)."""
        if not self.filled:
            return
        block = self.buffer[:self.filled]
        if self.spool is None:
            self.chunks.append(block.copy())
            self.filled = 0
            return
        try:
            if not self.files:
                self.spool.mkdir(parents=True, exist_ok=True)
                self.files = [open(self.spool / f"{i:04d}.f64", "wb", buffering=0) for i in range(len(self.names))]
            for column, out in zip(np.ascontiguousarray(block.T), self.files):
                data = memoryview(column.tobytes())
                while data:                          # unbuffered: a short write is written on
                    data = data[out.write(data):]
        except OSError:                  # a full disk: the rows stored before are kept, these dropped
            self.count, self.filled = self.stored, 0
            for out in self.files:
                out.truncate(self.stored * 8)        # only ever shrinks a file: needs no space
            raise
        self.stored += self.filled
        self.filled = 0

    def columns(self) -> dict[str, np.ndarray]:
        """Every column by name ("time" first), all rows appended so far (those stored, if
        the disk filled up)."""
        try:
            self.store()
        except OSError:
            pass
        if self.spool is None:
            table = np.concatenate(self.chunks) if self.chunks else np.empty((0, len(self.names)))
            self.chunks = [table]
            return {name: table[:, i] for i, name in enumerate(self.names)}
        if not self.count:
            return {name: np.empty(0) for name in self.names}
        return {name: np.memmap(self.spool / f"{i:04d}.f64", dtype=np.float64, mode="r", shape=(self.count,))
                for i, name in enumerate(self.names)}

    def discard(self) -> None:
        """Close and remove the spool folder (the columns' memory maps then lose their files)."""
        for out in self.files:
            out.close()
        self.files = []
        if self.spool is not None:
            shutil.rmtree(self.spool, ignore_errors=True)
