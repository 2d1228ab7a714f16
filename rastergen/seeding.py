"""Seed streams keyed by role.

One root seed per run. Every building, frame and subsystem draws from its own
``numpy.random.SeedSequence`` whose spawn key is derived from a path of role
names, e.g. ``("building", "0", "family", "column.width_x")``. Because a stream
depends only on the root seed and its own path, adding a draw in one subsystem
never shifts the numbers of another.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass

import numpy as np


def _key(part: str | int) -> int:
    """A stable 32-bit integer for one path element (independent of PYTHONHASHSEED)."""
    digest = hashlib.blake2b(str(part).encode("utf-8"), digest_size=4).digest()
    return int.from_bytes(digest, "little")


@dataclass(frozen=True)
class Seeds:
    """A node in the tree of seed streams: a root seed plus a path of roles."""

    root: int
    path: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        if not isinstance(self.root, int) or self.root < 0:
            raise ValueError(f"seed must be a non-negative integer, got {self.root!r}")

    def child(self, *roles: str | int) -> Seeds:
        """The stream for a sub-role, e.g. ``seeds.child("building", 3)``."""
        return Seeds(self.root, self.path + tuple(str(r) for r in roles))

    def sequence(self) -> np.random.SeedSequence:
        return np.random.SeedSequence(self.root, spawn_key=tuple(_key(p) for p in self.path))

    def rng(self) -> np.random.Generator:
        """A fresh generator for this stream; the same path always gives the same numbers."""
        return np.random.Generator(np.random.PCG64(self.sequence()))

    @property
    def label(self) -> str:
        """The seed path as written into manifests: ``"7:building/0/family"``."""
        return f"{self.root}:{'/'.join(self.path)}"
