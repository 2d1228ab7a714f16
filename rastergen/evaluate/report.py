"""The files of an evaluation: ``metrics.json``, ``report.md``, ``report.html`` and per
label set ``confusion/<set>.csv`` and ``confusion/<set>.png``.

The Markdown and the HTML report show the same tables, made from ``metrics.json``'s
data: per set the frames scored and missing, the scores per class, the summary (mean
and frequency-weighted IoU, accuracy) per breakdown (split, building, plan kind, damage
state under the pixel, GSD bin) and, for masks, the boundary-tolerant scores.
"""

from __future__ import annotations

import html
from functools import partial
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from rastergen.dataset.folder import write_text
from rastergen.dataset.writer import atomic_write
from rastergen.evaluate.run import iter_rows, to_json

Table = tuple[list[str], list[list[str]]]


def _f(x: float | None) -> str:
    return "-" if x is None else f"{x:.3f}"


def _ci(x: list[float] | None) -> str:
    return "-" if x is None else f"{x[0]:.3f} - {x[1]:.3f}"


def _pct(x: float | None) -> str:
    return "-" if x is None else f"{100 * x:.4f} %"


def tables(m: dict[str, Any]) -> list[tuple[str, str, Table]]:
    """(set, title, (header, rows)) of every table of the report, in order (instance
    scores last, under "instances")."""
    out: list[tuple[str, str, Table]] = []
    for s, r in m["sets"].items():
        head = ["class", "IoU", "precision", "recall", "F1", "truth px", "predicted px"]
        rows = [
            [
                name,
                _f(c["iou"]),
                _f(c["precision"]),
                _f(c["recall"]),
                _f(c["f1"]),
                str(c["truth_pixels"]),
                str(c["predicted_pixels"]),
            ]
            for name, c in r["all"]["classes"].items()
        ]
        title = (
            f"{r['frames']} frames scored, {r['missing']} without a prediction; "
            f"mean IoU {_f(r['all']['mean_iou'])}, frequency-weighted IoU "
            f"{_f(r['all']['fw_iou'])}, accuracy {_f(r['all']['accuracy'])}"
        )
        out.append((s, title, (head, rows)))
        names = list(r["classes"])
        head = [
            "breakdown",
            "value",
            "pixels",
            "mean IoU",
            "fw IoU",
            "accuracy",
            *(f"IoU {n}" for n in names),
        ]
        rows = []
        for kind, value, sc in iter_rows(r):
            if kind == "all":
                continue
            rows.append(
                [
                    kind,
                    value,
                    str(sc["pixels"]),
                    _f(sc["mean_iou"]),
                    _f(sc["fw_iou"]),
                    _f(sc["accuracy"]),
                    *(_f(sc["classes"][n]["iou"]) for n in names),
                ]
            )
        out.append(
            (s, "by split, building, plan kind, damage state, GSD and crack width", (head, rows))
        )
        ci = r.get("ci95")
        if ci:
            head = ["score", "95 % interval"]
            rows = [["mean IoU", _ci(ci["mean_iou"])]]
            rows += [[f"IoU {n}", _ci(ci["iou"][n])] for n in names]
            rows += [[f"F1 {n}", _ci(ci["f1"][n])] for n in names]
            if "tolerant_f1" in ci:
                rows.append([f"F1 within {m['tolerance_px']:g} px", _ci(ci["tolerant_f1"])])
            caption = (
                f"confidence intervals: bootstrap over frames, {ci['resamples']} resamples, "
                f"seed {ci['seed']} (percentile)"
            )
            out.append((s, caption, (head, rows)))
        fa = r.get("false_alarms")
        if fa:
            head = ["frames without the class", "with an alarm", "frame rate", "pixel rate"]
            rows = [
                [
                    str(fa["clean_frames"]),
                    str(fa["frames_with_an_alarm"]),
                    _f(fa["frame_rate"]),
                    _pct(fa["pixel_rate"]),
                ]
            ]
            out.append(
                (s, "false alarms on undamaged surfaces (truth without the class)", (head, rows))
            )
        if "tolerant" in r:
            k = m["tolerance_px"]
            head = [
                "frames",
                f"precision (<= {k:g} px)",
                f"recall (<= {k:g} px)",
                f"F1 (<= {k:g} px)",
                "truth px",
                "predicted px",
            ]
            rows = [
                [
                    key,
                    _f(t["precision"]),
                    _f(t["recall"]),
                    _f(t["f1"]),
                    str(t["truth_pixels"]),
                    str(t["predicted_pixels"]),
                ]
                for key, t in r["tolerant"].items()
            ]
            out.append((s, f"boundary-tolerant score: a match within {k:g} px", (head, rows)))
    inst = m.get("instances")
    if inst:  # COCO segm scores of instance predictions, overall and per plan kind
        head = ["frames", "AP", "AP50", "AP75", "AP small", "AP medium", "AP large", "AR 100"]
        keys = ("AP", "AP50", "AP75", "AP_small", "AP_medium", "AP_large", "AR_100")
        rows = [[n, *(_f(v[k]) for k in keys)] for n, v in inst.items() if isinstance(v, dict)]
        out.append(("instances", f"{inst['detections']} detections, COCO segm", (head, rows)))
    return out


def markdown(m: dict[str, Any], title: str) -> str:
    lines = [f"# {title}", ""]
    last = None
    for s, caption, (head, rows) in tables(m):
        if s != last:
            lines += [f"## {s}", ""]
            last = s
        lines += [caption, "", "| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
        lines += ["| " + " | ".join(row) + " |" for row in rows]
        lines.append("")
    for s in m["sets"]:
        lines.append(f"Confusion of {s}: `confusion/{s}.csv`, `confusion/{s}.png`.")
    return "\n".join(lines) + "\n"


def page(m: dict[str, Any], title: str) -> str:
    e = html.escape
    parts = [
        "<!doctype html>",
        f"<html lang=en><head><meta charset=utf-8><title>{e(title)}</title>",
        "<style>body{font-family:sans-serif;margin:2em}table{border-collapse:collapse;"
        "margin-bottom:1.5em}td,th{border:1px solid #bbb;padding:2px 6px;text-align:right}"
        "td:first-child,th:first-child{text-align:left}</style></head><body>",
        f"<h1>{e(title)}</h1>",
    ]
    last = None
    for s, caption, (head, rows) in tables(m):
        if s != last:
            parts.append(f"<h2>{e(s)}</h2>")
            if s in m["sets"]:
                parts.append(f'<img src="confusion/{e(s)}.png" alt="confusion matrix of {e(s)}">')
            last = s
        parts.append(f"<p>{e(caption)}</p><table><tr>")
        parts.append("".join(f"<th>{e(h)}</th>" for h in head) + "</tr>")
        for row in rows:
            parts.append("<tr>" + "".join(f"<td>{e(c)}</td>" for c in row) + "</tr>")
        parts.append("</table>")
    parts.append("</body></html>")
    return "\n".join(parts) + "\n"


def confusion_csv(classes: list[str], c: list[list[int]]) -> str:
    """Rows truth, columns prediction, pixel counts."""
    lines = ["truth \\ prediction," + ",".join(classes)]
    for name, row in zip(classes, c, strict=True):
        lines.append(name + "," + ",".join(str(v) for v in row))
    return "\n".join(lines) + "\n"


def confusion_png(classes: list[str], c: list[list[int]]) -> np.ndarray:
    """BGR image of the confusion matrix, each row normalised by its truth pixels
    (white 0 to dark blue 1), the share printed in each cell."""
    a = np.asarray(c, np.float64)
    share = a / np.maximum(a.sum(axis=1, keepdims=True), 1)
    n = len(classes)
    cell, margin = 56, 150
    img = np.full((margin + n * cell + 10, margin + n * cell + 10, 3), 255, np.uint8)
    font = cv2.FONT_HERSHEY_SIMPLEX
    for i in range(n):
        for j in range(n):
            v = share[i, j]
            colour = tuple(int(x) for x in (255 - 120 * v, 255 - 200 * v, 255 - 235 * v))
            y, x = margin + i * cell, margin + j * cell
            cv2.rectangle(img, (x, y), (x + cell - 1, y + cell - 1), colour, -1)
            ink = (255, 255, 255) if v > 0.5 else (0, 0, 0)
            cv2.putText(
                img, f"{v:.2f}", (x + 6, y + cell // 2 + 5), font, 0.45, ink, 1, cv2.LINE_AA
            )
        cv2.putText(
            img,
            classes[i][:18],
            (4, margin + i * cell + cell // 2 + 5),
            font,
            0.42,
            (0, 0, 0),
            1,
            cv2.LINE_AA,
        )
    for j in range(n):  # column names, written upwards
        label = np.full((cell, margin - 10, 3), 255, np.uint8)
        cv2.putText(
            label, classes[j][:18], (4, cell // 2 + 5), font, 0.42, (0, 0, 0), 1, cv2.LINE_AA
        )
        rot = cv2.rotate(label, cv2.ROTATE_90_COUNTERCLOCKWISE)
        img[0 : margin - 10, margin + j * cell : margin + (j + 1) * cell] = rot
    cv2.putText(img, "truth \\ prediction", (4, 16), font, 0.45, (0, 0, 0), 1, cv2.LINE_AA)
    return img


def write_report(out: Path, m: dict[str, Any], title: str) -> list[Path]:
    """Every file of the evaluation into ``out``; returns their paths."""
    out.mkdir(parents=True, exist_ok=True)
    written = []
    for s, r in m["sets"].items():
        path = out / "confusion" / f"{s}.csv"
        path.parent.mkdir(exist_ok=True)
        write_text(path, confusion_csv(r["classes"], r["confusion"]))
        png = out / "confusion" / f"{s}.png"
        ok, data = cv2.imencode(".png", confusion_png(r["classes"], r["confusion"]))
        if not ok:
            raise OSError(f"{png}: could not encode the confusion image")
        atomic_write(png, partial(Path.write_bytes, data=data.tobytes()))
        written += [path, png]
    for name, text in (
        ("metrics.json", to_json(m)),
        ("report.md", markdown(m, title)),
        ("report.html", page(m, title)),
    ):
        write_text(out / name, text)
        written.append(out / name)
    return written
