"""Frames of an array inside an .npz, read one at a time.

`np.load(f)["depth"][i]` decompresses the whole array on every access: for a recorded
stack that is the whole recording per frame (~20 ms a frame for a 70-frame 320x240
stack, and a long recording does not fit in memory). `NpzFrames` reads the array's
header once and then streams its frames in order from the zip member, decompressing
each once. Object arrays are refused (no pickle is read).
"""

from __future__ import annotations

import zipfile
from collections.abc import Iterator
from pathlib import Path

import numpy as np

from perception.errors import PerceptionError


class NpzFrames:
    """The leading-axis slices of array `name` in the .npz at `path`."""

    def __init__(self, path: Path, name: str):
        self.path, self.name = Path(path), name
        with self._open() as f:
            self.shape, self.dtype, self._offset = self._header(f)

    def _open(self):
        try:
            z = zipfile.ZipFile(self.path)
            return _Member(z, z.open(f"{self.name}.npy"))
        except (OSError, KeyError, zipfile.BadZipFile) as exc:
            raise PerceptionError(f"{self.path}: no readable '{self.name}' array ({exc})") from exc

    def _header(self, f) -> tuple[tuple[int, ...], np.dtype, int]:
        try:
            version = np.lib.format.read_magic(f)
            fmt = np.lib.format
            read = fmt.read_array_header_1_0 if version == (1, 0) else fmt.read_array_header_2_0
            shape, fortran, dtype = read(f)
        except ValueError as exc:
            raise PerceptionError(f"{self.path}: '{self.name}' is not a numpy array ({exc})") from exc
        if dtype.hasobject:
            raise PerceptionError(f"{self.path}: '{self.name}' holds Python objects; not read")
        if fortran and len(shape) > 1:
            raise PerceptionError(f"{self.path}: '{self.name}' is in Fortran order; save it in C order")
        return tuple(shape), dtype, f.tell()

    def __len__(self) -> int:
        return self.shape[0] if self.shape else 0

    def __iter__(self) -> Iterator[np.ndarray]:
        frame_shape = self.shape[1:]
        n = int(np.prod(frame_shape)) * self.dtype.itemsize
        with self._open() as f:
            self._header(f)
            for _ in range(len(self)):
                buf = f.read(n)
                if len(buf) != n:
                    raise PerceptionError(f"{self.path}: '{self.name}' ends early (a truncated file)")
                yield np.frombuffer(buf, dtype=self.dtype).reshape(frame_shape)


class _Member:
    """A zip member opened with its archive, closed together."""

    def __init__(self, archive: zipfile.ZipFile, member):
        self.archive, self.member = archive, member

    def __enter__(self):
        return self.member

    def __exit__(self, *exc) -> None:
        self.member.close()
        self.archive.close()
