"""A dataset's frames as arrays and metadata, for training code.

``FrameDataset`` is a map-style dataset (``len`` and indexing) over the complete frames
of a dataset folder, in manifest order, optionally of one split or plan kind. Item ``i``
is a dict:

* ``rgb``: (H, W, 3) uint8, RGB order;
* each label set asked for (``sets``): ``component_class``, ``component``,
  ``damage_state``, ``damage``, ``scene`` (uint8 ids), ``instance`` (uint16),
  ``crack``, ``spall``, ``rebar`` (0/1 uint8), from one file each or the packed layout;
* ``depth``: (H, W) float32 metres (0: no surface), with ``depth=True``;
* ``meta``: the frame's manifest line (frame, building, split, kind, camera K, R, t,
  sun, ...), and ``instances``: its building's instance table by id
  (``rastergen.dataset.instances``).

It needs nothing beyond NumPy and OpenCV and holds only paths and JSON, so it pickles
into data-loader workers. With PyTorch, it is a ``torch.utils.data.Dataset`` as it is
(``DataLoader(FrameDataset(...), batch_size=..., collate_fn=...)``), or wrap an item's
arrays with ``torch.from_numpy``.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from rastergen.dataset.folder import INDEX_SETS, MASKS, read_labels, read_manifest
from rastergen.errors import ConfigError

SETS = (*INDEX_SETS, "instance", *MASKS)


class FrameDataset:
    def __init__(
        self,
        root: str | Path,
        split: str | None = None,
        kind: str | None = None,
        sets: tuple[str, ...] = ("component", "damage_state", "damage"),
        depth: bool = False,
    ) -> None:
        self.root = Path(root)
        if not (self.root / "manifest.jsonl").is_file():
            raise ConfigError([f"{self.root}: not a dataset (no manifest.jsonl)"])
        bad = [s for s in sets if s not in SETS]
        if bad:
            raise ConfigError([f"sets: {bad[0]!r} is not a label set; allowed: {', '.join(SETS)}"])
        self.sets, self.depth = tuple(sets), depth
        frames = read_manifest(self.root)
        self.entries = [
            e for e in frames.values() if split in (None, e["split"]) and kind in (None, e["kind"])
        ]
        self._tables: dict[str, dict[int, dict[str, Any]]] = {}

    def __len__(self) -> int:
        return len(self.entries)

    def frames(self) -> list[str]:
        return [e["frame"] for e in self.entries]

    def instances(self, building: str) -> dict[int, dict[str, Any]]:
        """Building ``building``'s instance table by id (read once)."""
        if building not in self._tables:
            path = self.root / "buildings" / f"{building}.json"
            record = json.loads(path.read_text(encoding="utf-8"))
            self._tables[building] = {e["id"]: e for e in record.get("instances", [])}
        return self._tables[building]

    def __getitem__(self, i: int) -> dict[str, Any]:
        if not -len(self) <= i < len(self):
            raise IndexError(f"frame {i} of {len(self)}")
        entry = self.entries[i]
        bgr = cv2.imread(str(self.root / entry["files"]["rgb"]), cv2.IMREAD_COLOR)
        if bgr is None:
            raise ConfigError([f"{entry['files']['rgb']}: missing or not an image"])
        item: dict[str, Any] = {"rgb": cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)}
        labels = read_labels(self.root, entry, self.sets)
        for s in self.sets:
            if s not in labels:
                raise ConfigError([f"{entry['frame']}: the dataset has no {s!r} labels"])
            item[s] = labels[s]
        if self.depth:
            rel = entry["files"]["depth_mm"]
            mm = cv2.imread(str(self.root / rel), cv2.IMREAD_UNCHANGED)
            if mm is None:
                raise ConfigError([f"{rel}: missing or not an image"])
            item["depth"] = mm.astype(np.float32) / 1000.0
        item["meta"] = entry
        item["instances"] = self.instances(entry["building"])
        return item
