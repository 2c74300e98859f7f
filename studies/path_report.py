"""What `hairbot eval-paths` writes besides its JSON: the markdown tables and the paper-style figure.

The figure follows the paper's (Fig. "generated paths"): paths over the hair, red for the mesh-based
baseline and orange for the image-based method; here also yellow for the straighter variant.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

TILE_PX = 240
COLUMNS = 3
PHOTO_BITS = 0xF8
PATH_RGB = {"mesh": (220, 30, 30), "image": (255, 140, 0), "straight": (250, 230, 40)}
DRAW_ORDER = ("mesh", "straight", "image")  # the paper's two methods on top
# The paper's mean ratings (section IV, 48 viewers): image-based vs mesh-based.
PAPER_RATINGS = {"completeness": {"image": 1.53, "mesh": 0.99}, "effectiveness": {"image": 0.89, "mesh": 0.32}}
COLUMNS_MD = (  # (summary key, heading, format, higher is better)
    ("failed_share", "failed starts", "{:.3f}", False),
    ("flow_alignment", "flow alignment", "{:.3f}", True),
    ("length_px", "length px", "{:.0f}", True),
    ("length_m", "length m", "{:.3f}", True),
    ("straightness", "straightness", "{:.3f}", True),
    ("coverage", "coverage", "{:.3f}", True),
    ("path_ms_median", "path ms (median)", "{:.2f}", False),
    ("frame_ms_median", "per-frame ms (median)", "{:.1f}", False),
)
# Objective stand-ins for the paper's two ratings: (rating, summary key).
STAND_INS = (("completeness", "coverage"), ("completeness", "failed_share"), ("completeness", "length_m"),
             ("effectiveness", "flow_alignment"))  # fmt: skip


@dataclass(frozen=True)
class FigureTile:
    image: np.ndarray  # (TILE_PX, TILE_PX, 3) uint8 RGB, paths drawn
    label: str


def crop_tile(
    rgb: np.ndarray, mask: np.ndarray, paths: dict[str, list[np.ndarray | None]], starts: np.ndarray, label: str
) -> FigureTile:
    """A square crop around the hair, TILE_PX wide, with every method's paths and the starts."""
    rows, cols = np.nonzero(mask)
    h, w = mask.shape
    side = int(min(max(np.ptp(rows), np.ptp(cols)) * 1.15 + 20, h, w))
    cy, cx = (rows.min() + rows.max()) // 2, (cols.min() + cols.max()) // 2
    y0, x0 = int(np.clip(cy - side // 2, 0, h - side)), int(np.clip(cx - side // 2, 0, w - side))
    scale = TILE_PX / side
    tile = cv2.resize(rgb[y0 : y0 + side, x0 : x0 + side], (TILE_PX, TILE_PX), interpolation=cv2.INTER_AREA)
    tile = np.ascontiguousarray(tile & PHOTO_BITS)  # 5 bits a channel: the PNG stays small, lines unchanged

    def to_tile(p: np.ndarray) -> np.ndarray:
        return np.rint((np.asarray(p, float) - (x0, y0)) * scale).astype(np.int32).reshape(-1, 1, 2)

    for method in DRAW_ORDER:
        for p in paths.get(method, []):
            if p is not None:
                cv2.polylines(tile, [to_tile(p)], False, PATH_RGB[method], 2, cv2.LINE_AA)
    for x, y in to_tile(starts).reshape(-1, 2):
        cv2.circle(tile, (int(x), int(y)), 3, (255, 255, 255), -1, cv2.LINE_AA)
        cv2.circle(tile, (int(x), int(y)), 3, (0, 0, 0), 1, cv2.LINE_AA)
    return FigureTile(tile, label)


def _label(img: np.ndarray, text: str, org: tuple[int, int], scale: float) -> None:
    cv2.putText(img, text, org, cv2.FONT_HERSHEY_SIMPLEX, scale, (20, 20, 20), 1, cv2.LINE_AA)


def write_figure(tiles: list[FigureTile], path: Path) -> Path:
    """Tiles in a grid under a legend, as PNG."""
    if not tiles:
        raise ValueError("no tiles to draw")
    label_h, legend_h = 18, 24
    n_rows = math.ceil(len(tiles) / COLUMNS)
    columns = min(COLUMNS, len(tiles))
    sheet = np.full((legend_h + n_rows * (TILE_PX + label_h), columns * TILE_PX, 3), 255, np.uint8)
    x = 6
    for method, text in (("mesh", "mesh baseline"), ("image", "image-based"), ("straight", "straighter variant")):
        cv2.line(sheet, (x, 12), (x + 24, 12), PATH_RGB[method], 3, cv2.LINE_AA)
        _label(sheet, text, (x + 30, 17), 0.45)
        x += 40 + 9 * len(text)
    for i, t in enumerate(tiles):
        r, c = divmod(i, COLUMNS)
        y = legend_h + r * (TILE_PX + label_h)
        _label(sheet, t.label, (c * TILE_PX + 4, y + 13), 0.4)
        sheet[y + label_h : y + label_h + TILE_PX, c * TILE_PX : (c + 1) * TILE_PX] = t.image
    path.parent.mkdir(parents=True, exist_ok=True)
    cv2.imwrite(str(path), cv2.cvtColor(sheet, cv2.COLOR_RGB2BGR), [cv2.IMWRITE_PNG_COMPRESSION, 9])
    return path


def _cell(value: float | None, fmt: str) -> str:
    return "n/a" if value is None else fmt.format(value)


def _table(rows: list[tuple[str, dict]]) -> list[str]:
    head = ["", "frames", "starts", *(c[1] for c in COLUMNS_MD)]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for name, s in rows:
        cells = [name, str(s["frames"]), str(s["starts"]), *(_cell(s[k], f) for k, _, f, _ in COLUMNS_MD)]
        lines.append("| " + " | ".join(cells) + " |")
    return lines


def compare_with_paper(summary: dict[str, dict]) -> list[dict]:
    """Per stand-in: image vs mesh on it, and whether that order is the paper's (image above mesh).

    Values equal at the table's precision count as a tie (neither agrees nor disagrees)."""
    out = []
    for rating, key in STAND_INS:
        fmt, higher = next((f, h) for k, _, f, h in COLUMNS_MD if k == key)
        a, b = summary["image"][key], summary["mesh"][key]
        if a is None or b is None:
            verdict = "n/a"
        elif fmt.format(a) == fmt.format(b):
            verdict = "tie"
        else:
            verdict = "agrees" if (a > b) == higher else "disagrees"
        out.append({"rating": rating, "measure": key, "higher_is_better": higher, "image": a, "mesh": b,
                    "straight": summary["straight"][key], "verdict": verdict})  # fmt: skip
    return out


def _counts(counts: dict[str, int]) -> str:
    return ", ".join(f"{k} {v}" for k, v in counts.items()) or "none"


def _paragraph(*parts: str) -> str:
    return "".join(parts)


def write_markdown(report: dict, path: Path) -> str:
    """paths.md from the report (path_study.study_report); returns its main table."""
    cfg, summary = report["config"], report["summary"]
    load = ", ".join(f"{v:.2f}" for v in report["loadavg"])
    command = (f"hairbot eval-paths --styles-per-length {cfg['styles_per_length']} --views {','.join(cfg['views'])} "
               f"--starts {cfg['starts']} --seed {cfg['seed']} --comb-width-m {cfg['comb_width_m']} "
               f"--mesh-depth {cfg['mesh_depth']} --max-stroke-m {cfg.get('max_stroke_m', 0.0)}"
               f"{'' if cfg.get('face', True) else ' --no-face'}{' --mask-face' if cfg.get('mask_face') else ''} --out DIR")  # fmt: skip
    table = _table([(m, summary[m]) for m in cfg["methods"]])
    headings = {k: (h, f) for k, h, f, _ in COLUMNS_MD}
    paper = PAPER_RATINGS
    lines = [
        "# Path study: objective measures on the paper-style simulated set",
        "",
        _paragraph(
            f"`{command}`: {cfg['styles_per_length']} styles per length x {len(cfg['views'])} views = ",
            f"{summary['image']['frames']} frames, {cfg['starts']} starts per frame, comb swath ",
            f"{cfg['comb_width_m']} m, the mesh on the {cfg['mesh_depth']} depth. Wall time {report['wall_s']:.0f} s; ",
            f"load average {load} at the end, {report['cpus']} CPUs (times are under that load).",
        ),
        "",
        _paragraph(
            "Per stroke (mean over strokes that were planned): flow alignment = mean |cos| between the path's ",
            "tangent (every 6 px of arc) and the true orientation; length in px and along the true surface in m; ",
            "straightness = chord / arc. Per frame: coverage = share of hair pixels within half a comb swath of any ",
            "of the frame's strokes (mean over frames); failed starts = share of starts with no stroke. Times: one ",
            "planning call (median), and the per-frame preparation (shock filter + orientation field + its ",
            "averaging; for mesh, ",
            "the mesh build).",
        ),
        "",
        *table,
        "",
        _paragraph(
            "The estimated orientation field (shock filter + structure tensor, as the planner computes it) was off ",
            f"the true one by {_cell(report['field_error_deg_median'], '{:.1f}')} deg (median over frames of each ",
            "frame's median over hair pixels); the flow the strokes follow (that field averaged over the hair at ",
            f"the step's scale) by {_cell(report['flow_error_deg_median'], '{:.1f}')} deg. The hair mesh broke into a ",
            f"median of {_cell(report['mesh_pieces_median'], '{:.1f}')} connected pieces per frame at depth steps; ",
            "each mesh path runs to the bottom of its own piece.",
        ),
        "",
        "Why strokes end (planned strokes), and why starts failed:",
        "",
        "| | strokes | stop reasons | failed starts | failure reasons |",
        "|---|---|---|---|---|",
        *(f"| {m} | {sum(summary[m]['stop_reasons'].values())} | {_counts(summary[m]['stop_reasons'])} | "
          f"{sum(summary[m]['failure_reasons'].values())} | {_counts(summary[m]['failure_reasons'])} |"
          for m in cfg["methods"]),
        "",
        "## By hair length",
        "",
        *_table([(f"{length} {m}", s) for length, per in report["by_length"].items() for m, s in per.items()]),
        "",
        "## By view",
        "",
        *_table([(f"{view} {m}", s) for view, per in report["by_view"].items() for m, s in per.items()]),
        "",
        "## Against the paper's ratings",
        "",
        _paragraph(
            "The paper's 48 viewers rated the image-based paths above the mesh-based ones on completeness ",
            f"({paper['completeness']['image']} vs {paper['completeness']['mesh']}) and effectiveness ",
            f"({paper['effectiveness']['image']} vs {paper['effectiveness']['mesh']}). The closest objective ",
            "stand-ins, image-based vs mesh (the straighter variant beside them):",
        ),
        "",
        "| rating | stand-in | better | image | straight | mesh | paper's order (image above mesh) |",
        "|---|---|---|---|---|---|---|",
    ]
    verdicts = report["paper_comparison"]
    for v in verdicts:
        heading, fmt = headings[v["measure"]]
        values = " | ".join(_cell(v[m], fmt) for m in ("image", "straight", "mesh"))
        better = "higher" if v["higher_is_better"] else "lower"
        lines.append(f"| {v['rating']} | {heading} | {better} | {values} | {v['verdict']} |")
    agree = sum(v["verdict"] == "agrees" for v in verdicts)
    lines += [
        "",
        _paragraph(
            f"The objective order agrees with the paper's on {agree} of {len(verdicts)} stand-ins. These are ",
            "stand-ins, not the ratings: viewers judged three drawn paths per style, not coverage or alignment.",
        ),
        "",
        "The same order per view (image vs mesh on each stand-in):",
        "",
        "| view | " + " | ".join(f"{r}: {headings[k][0]}" for r, k in STAND_INS) + " |",
        "|---|" + "---|" * len(STAND_INS),
    ]
    for view, per in report["by_view"].items():
        cells = []
        for v in compare_with_paper(per):
            fmt = headings[v["measure"]][1]
            cells.append(f"{_cell(v['image'], fmt)} vs {_cell(v['mesh'], fmt)}: {v['verdict']}")
        lines.append(f"| {view} | " + " | ".join(cells) + " |")
    lines.append("")
    path.write_text("\n".join(lines))
    return "\n".join(table)
