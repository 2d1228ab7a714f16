"""A dataset's statistics: what it holds, per building and split, beside the paper's.

``dataset_stats(out)`` reads a dataset folder's manifest (each line counts its frame's
label pixels, ``pixels``) and its ``buildings/<b>.json`` (the damage table and the
ground motion of each building) and sums:

* frames per building, split and plan kind;
* components per damage state and class, per building and overall, and the share of
  components in each state (the damage mix a model is trained on);
* label pixels per label set (component, damage state, damage) and label, per split;
* each building's ground motion (record, PGA, the damage target's tries).

``write_stats(out)`` writes them as ``stats.json`` and as ``report.md``, a page of
tables with the paper's QuakeCity (section 4.1) beside them. Both are made from files
in the folder only, so a resumed or sharded run writes the same bytes.
"""

from __future__ import annotations

import json
from collections import Counter, defaultdict
from pathlib import Path
from typing import Any

from rastergen.dataset.folder import COUNTED, read_manifest, write_text
from rastergen.labels import LABEL_SETS

#: the paper's QuakeCity (section 4.1): images at 1920x1080 and their split
PAPER = {"frames": 4688, "train": 3684, "test": 1004, "size": [1920, 1080]}
STATES = ("DS0", "DS1", "DS2", "DS3")


def _buildings(out: Path) -> dict[str, dict[str, Any]]:
    records = {}
    for path in sorted((out / "buildings").glob("b*.json")):
        records[path.stem] = json.loads(path.read_text(encoding="utf-8"))
    return records


def dataset_stats(out: Path, manifest: dict[str, dict[str, Any]] | None = None) -> dict[str, Any]:
    """The statistics of the dataset in ``out`` (module docstring); ``manifest``: its
    complete frames when the caller has read them (``read_manifest``)."""
    entries = list((read_manifest(out) if manifest is None else manifest).values())
    records = _buildings(out)
    frames: dict[str, Any] = {
        "total": len(entries),
        "by_split": dict(sorted(Counter(e["split"] for e in entries).items())),
        "by_building": dict(sorted(Counter(e["building"] for e in entries).items())),
        "by_kind": dict(sorted(Counter(e["kind"] for e in entries).items())),
    }
    pixels: dict[str, dict[str, dict[str, int]]] = {}
    for split in ("all", "train", "test"):
        mine = [e for e in entries if split in ("all", e["split"])]
        sums: dict[str, dict[str, int]] = {}
        for name in COUNTED:
            total: Counter[str] = Counter()
            for e in mine:
                total.update(e.get("pixels", {}).get(name, {}))
            order = [lab.name for lab in LABEL_SETS[name].labels]
            sums[name] = {k: total[k] for k in order if total[k]}
        pixels[split] = sums
    components: dict[str, Any] = {}
    overall: Counter[str] = Counter()
    by_class: dict[str, Counter[str]] = defaultdict(Counter)
    motions = {}
    for bid, rec in records.items():
        rows = rec.get("damage", [])
        states = Counter(STATES[r["damage_state"]] for r in rows)
        for r in rows:
            by_class[r["class"]][STATES[r["damage_state"]]] += 1
        overall.update(states)
        components[bid] = {s: states[s] for s in STATES}
        if "ground_motion" in rec:
            motions[bid] = rec["ground_motion"]
    n = sum(overall.values())
    return {
        "frames": frames,
        "components": {
            "by_building": components,
            "by_class": {c: {s: v[s] for s in STATES} for c, v in sorted(by_class.items())},
            "total": {s: overall[s] for s in STATES},
            "share": {s: round(overall[s] / n, 4) if n else 0.0 for s in STATES},
        },
        "pixels": pixels,
        "ground_motion": motions,
        "paper": PAPER,
    }


def _table(head: list[str], rows: list[list[Any]]) -> str:
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    lines += ["| " + " | ".join(str(x) for x in row) + " |" for row in rows]
    return "\n".join(lines)


def report_markdown(stats: dict[str, Any]) -> str:
    """``report.md``: the statistics as tables, the paper's QuakeCity beside them."""
    f, c, px = stats["frames"], stats["components"], stats["pixels"]
    paper = stats["paper"]
    parts = ["# Dataset statistics", ""]
    parts += [
        "## Frames",
        "",
        _table(
            ["", "this dataset", "paper, QuakeCity (4.1)"],
            [
                ["frames", f["total"], paper["frames"]],
                ["train", f["by_split"].get("train", 0), paper["train"]],
                ["test", f["by_split"].get("test", 0), paper["test"]],
            ],
        ),
        "",
        _table(["building", "frames"], [[b, n] for b, n in f["by_building"].items()]),
        "",
        _table(["plan kind", "frames"], [[k, n] for k, n in f["by_kind"].items()]),
        "",
        "## Components per damage state",
        "",
    ]
    rows = [[b, *(v[s] for s in STATES)] for b, v in c["by_building"].items()]
    rows.append(["**all**", *(c["total"][s] for s in STATES)])
    rows.append(["share", *(f"{100 * c['share'][s]:.1f} %" for s in STATES)])
    parts += [_table(["building", *STATES], rows), ""]
    rows = [[k, *(v[s] for s in STATES)] for k, v in c["by_class"].items()]
    parts += [_table(["class", *STATES], rows), ""]
    motions = stats["ground_motion"]
    if motions:
        rows = []
        for b, m in motions.items():
            t = m.get("target")
            tries = ", ".join(f"{p:g} g: {100 * s:.1f} %" for p, s in t["tries"]) if t else ""
            rows.append([b, m["name"], f"{m['pga_g']:.3f}", tries])
        parts += [
            "## Ground motions",
            "",
            _table(["building", "record", "PGA (g)", "damage target: share per PGA tried"], rows),
            "",
        ]
    parts += ["## Label pixels", ""]
    for name in COUNTED:
        labels = [lab.name for lab in LABEL_SETS[name].labels]
        total = {s: sum(px[s][name].values()) for s in px}
        rows = [
            [lab, *(_share(px[s][name].get(lab, 0), total[s]) for s in px)]
            for lab in labels
            if any(px[s][name].get(lab, 0) for s in px)
        ]
        parts += [f"### {name}", "", _table(["label", *px], rows), ""]
    return "\n".join(parts)


def _share(n: int, total: int) -> str:
    return f"{n} ({100 * n / total:.3f} %)" if total else str(n)


def write_stats(out: Path, manifest: dict[str, dict[str, Any]] | None = None) -> dict[str, Any]:
    """``stats.json`` and ``report.md`` of the dataset in ``out`` (``manifest`` as for
    ``dataset_stats``); returns the stats."""
    stats = dataset_stats(out, manifest)
    write_text(out / "stats.json", json.dumps(stats, indent=1) + "\n")
    write_text(out / "report.md", report_markdown(stats) + "\n")
    return stats
