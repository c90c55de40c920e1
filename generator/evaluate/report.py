"""Pictures and the terminal table of an evaluation (OpenCV drawing; no matplotlib).

- :func:`difference_picture`: a colour-coded error map with a scale bar and a legend;
- :func:`histogram_picture`: an error histogram with axes;
- :func:`error_colors`: per-point colours for the error-coloured PLY;
- :func:`format_table`: the text table printed by ``plasterbench evaluate``.

Colours: signed errors run blue (negative: the reconstruction is in front of / inside the
truth) through white (0) to red (positive: behind / outside), saturating at ±limit;
unsigned errors (angles) use OpenCV's viridis. Pixels without an estimate are black, pixels
without ground truth grey.
"""

from __future__ import annotations

import math

import cv2
import numpy as np

from generator.numbers import format_number

# coolwarm's end points (Moreland 2009), RGB
_NEGATIVE = np.array([59, 76, 192], dtype=np.float64)
_POSITIVE = np.array([180, 4, 38], dtype=np.float64)
_WHITE = np.array([247, 247, 247], dtype=np.float64)
NO_ESTIMATE = (0, 0, 0)
NO_TRUTH = (128, 128, 128)


def diverging_colors(values: np.ndarray, limit: float) -> np.ndarray:
    """(...,) signed values → (..., 3) uint8 RGB, blue at −limit, white at 0, red at +limit."""
    t = np.clip(np.nan_to_num(np.asarray(values, dtype=np.float64) / limit), -1.0, 1.0)[..., None]
    rgb = np.where(t < 0, _WHITE + (-t) * (_NEGATIVE - _WHITE), _WHITE + t * (_POSITIVE - _WHITE))
    return np.round(rgb).astype(np.uint8)


def sequential_colors(values: np.ndarray, limit: float) -> np.ndarray:
    """(...,) values in [0, limit] → (..., 3) uint8 RGB (viridis)."""
    v = np.clip(np.nan_to_num(np.asarray(values, dtype=np.float64) / limit), 0.0, 1.0)
    grey = np.round(v * 255).astype(np.uint8)
    shape = grey.shape
    bgr = cv2.applyColorMap(grey.reshape(-1, 1), cv2.COLORMAP_VIRIDIS).reshape(*shape, 3)
    return bgr[..., ::-1].copy()


def error_colors(values: np.ndarray, limit: float, signed: bool = True) -> np.ndarray:
    return diverging_colors(values, limit) if signed else sequential_colors(values, limit)


def _text(img, text, org, scale=0.45, color=(20, 20, 20), thickness=1):
    cv2.putText(img, text, org, cv2.FONT_HERSHEY_SIMPLEX, scale, color, thickness, cv2.LINE_AA)


def difference_picture(values: np.ndarray, possible: np.ndarray, estimated: np.ndarray, limit: float,
                       unit: str, title: str, signed: bool = True, unit_factor: float = 1.0) -> np.ndarray:
    """A colour-coded error map with a scale bar underneath.

    values : (H, W) float errors (NaN where unknown); possible : (H, W) bool, ground truth
    exists; estimated : (H, W) bool, the reconstruction gives a value; limit : the error at
    which colours saturate; unit : the label of the scale bar, values × unit_factor.

    Returns (h, w, 3) uint8 RGB; images narrower than 480 px are enlarged (nearest).
    """
    H, W = values.shape
    colours = error_colors(values, limit, signed)
    colours[possible & ~estimated] = NO_ESTIMATE
    colours[~possible] = NO_TRUTH
    zoom = max(1, int(math.ceil(480 / W)))
    body = cv2.resize(colours, (W * zoom, H * zoom), interpolation=cv2.INTER_NEAREST)
    width = body.shape[1]
    bar_h, pad = 14, 10
    panel = np.full((bar_h + 70, width, 3), 255, dtype=np.uint8)
    x0, x1 = pad + 36, width - pad - 36
    ramp = np.linspace(-limit if signed else 0.0, limit, max(2, x1 - x0))
    panel[28 : 28 + bar_h, x0 : x0 + len(ramp)] = error_colors(ramp, limit, signed)[None]
    ticks = [-limit, -limit / 2, 0.0, limit / 2, limit] if signed else [0.0, limit / 4, limit / 2, 3 * limit / 4, limit]
    for t in ticks:
        x = int(round(x0 + (t - ramp[0]) / (ramp[-1] - ramp[0]) * (len(ramp) - 1)))
        cv2.line(panel, (x, 28 + bar_h), (x, 28 + bar_h + 4), (20, 20, 20), 1)
        label = format_number(t * unit_factor, 3)
        if t == ticks[-1]:  # the colours saturate beyond the ends of the bar
            label = ("+" if signed else ">= ") + label
        elif t == ticks[0] and signed:
            label = "<= " + label
        _text(panel, label, (max(0, x - 4 * len(label)), 28 + bar_h + 18))
    _text(panel, f"{title} [{unit}]", (pad, 20), 0.5)
    legend = "black: no estimate   grey: no ground truth"
    _text(panel, legend, (pad, panel.shape[0] - 8), 0.4, (60, 60, 60))
    return np.vstack([body, panel])


def histogram_picture(values: np.ndarray, lo: float, hi: float, unit: str, title: str, bins: int = 60,
                      unit_factor: float = 1.0) -> np.ndarray:
    """A histogram of ``values`` over [lo, hi] (those outside are counted in the caption).

    Returns (360, 640, 3) uint8 RGB.
    """
    v = np.asarray(values, dtype=np.float64)
    v = v[np.isfinite(v)]
    counts, edges = np.histogram(v, bins=bins, range=(lo, hi))
    below, above = int(np.count_nonzero(v < lo)), int(np.count_nonzero(v > hi))
    Wd, Ht = 640, 360
    img = np.full((Ht, Wd, 3), 255, dtype=np.uint8)
    left, right, top, bottom = 60, 20, 40, 60
    pw, ph = Wd - left - right, Ht - top - bottom
    peak = max(1, int(counts.max()) if len(counts) else 1)
    cv2.rectangle(img, (left, top), (left + pw, top + ph), (90, 90, 90), 1)
    for k, c in enumerate(counts):
        x_a = left + int(round(k * pw / bins))
        x_b = left + int(round((k + 1) * pw / bins)) - 1
        y = top + ph - int(round(c / peak * ph))
        centre = 0.5 * (edges[k] + edges[k + 1])
        colour = diverging_colors(np.array(centre), max(abs(lo), abs(hi))) if lo < 0 else \
            sequential_colors(np.array(centre), hi)
        cv2.rectangle(img, (x_a, y), (max(x_a, x_b), top + ph), tuple(int(c) for c in colour.reshape(3)[::-1]), -1)
        if c:
            cv2.rectangle(img, (x_a, y), (max(x_a, x_b), top + ph), (110, 110, 110), 1)
    for t in np.linspace(lo, hi, 5):
        x = int(round(left + (t - lo) / (hi - lo) * pw))
        cv2.line(img, (x, top + ph), (x, top + ph + 5), (20, 20, 20), 1)
        label = format_number(t * unit_factor, 3)
        _text(img, label, (max(0, x - 4 * len(label)), top + ph + 20))
    _text(img, f"[{unit}]", (left + pw // 2 - 20, top + ph + 40))
    for frac in (0.0, 0.5, 1.0):
        y = top + ph - int(round(frac * ph))
        _text(img, str(int(round(frac * peak))), (4, y + 4), 0.4)
    _text(img, title, (left, 24), 0.5)
    _text(img, f"n = {len(v)}, outside the range: {below} below, {above} above", (left, Ht - 8), 0.4, (60, 60, 60))
    return img[..., ::-1].copy()  # drawn as BGR (cv2 colours), returned as RGB


# --------------------------------------------------------------------------------------------
# The terminal table


def _num(value) -> str:
    """A table cell's number: 4 significant digits, "-" where there is none (None, NaN)."""
    return format_number(value, 4, missing="-")


def _rows(headers: list[str], rows: list[list]) -> list[str]:
    cells = [[str(h) for h in headers]] + [[_num(c) if not isinstance(c, str) else c for c in r] for r in rows]
    widths = [max(len(r[k]) for r in cells) for k in range(len(headers))]
    out = []
    for i, r in enumerate(cells):
        out.append("  ".join(c.ljust(widths[k]) if k == 0 else c.rjust(widths[k]) for k, c in enumerate(r)))
        if i == 0:
            out.append("  ".join("-" * w for w in widths))
    return out


def _mm(v):
    return None if v is None or (isinstance(v, float) and not math.isfinite(v)) else v * 1000.0


def _reference_view_lines(rv: dict, report: dict) -> list[str]:
    unit = rv["unit"]
    gtxt = f"{rv['g'] * 1000:.4g} mm" if unit == "m" else f"{rv['g']:.4g} {unit}"
    lines = ["", f"Reference view (seed 000): g = {gtxt} ({rv['g_rule']}), delta = {report['parameters']['delta']:g}"]
    rows = []
    for name, r in rv["masks"].items():
        if "claimed" in r:
            rows.append([name, r["m"], r["n_claimed"], "-", "-", f"claimed {r['claimed'] * 100:.2f} %"])
            continue
        rows.append([name, r["m"], r["n"], r["accuracy"], r["completeness"],
                     f"{r['rms'] * (1000 if unit == 'm' else 1):.4g}" if r["n"] else "-"])
    lines += _rows(["mask", "m", "n", "a", "c", f"rms [{'mm' if unit == 'm' else unit}]"], rows)
    for name, why in rv.get("unavailable", {}).items():
        lines.append(f"  ({name}: {why})")
    return lines


def _middlebury_lines(mb: dict, report: dict) -> list[str]:
    lines = ["", f"Disparity (Middlebury bad-t, ETH3D avgerr/rms/A_q; px): {mb['note']}"]
    keys = [k for k in next(iter(mb["masks"].values())) if k.startswith("bad")] + \
        ["invalid", "avgerr", "rms", "A50", "A90", "A95", "A99"]
    rows = []
    for name, r in mb["masks"].items():
        rows.append([name, r["n"]] + [(r[k] * 100 if (k.startswith("bad") or k == "invalid")
                                       and r[k] is not None and math.isfinite(r[k]) else r[k]) for k in keys])
    return lines + _rows(["pixels", "n"] + [k + (" %" if k.startswith("bad") or k == "invalid" else "") for k in keys],
                         rows)


def _normals_lines(nm: dict, report: dict) -> list[str]:
    lines = ["", "Normal map (angular error, degrees; within-t over all possible pixels)"]
    rows = []
    keys = ["mean_deg", "median_deg", "rms_deg"] + [k for k in next(iter(nm["masks"].values()))
                                                   if k.startswith("within")]
    for name, r in nm["masks"].items():
        rows.append([name, r["m"], r["n"]] + [r[k] * 100 if k.startswith("within") and r[k] is not None
                                              and math.isfinite(r[k]) else r[k] for k in keys])
    return lines + _rows(["mask", "m", "n"] + [k.replace("_deg", "") + (" %" if k.startswith("within") else "")
                                               for k in keys], rows)


def _surface_lines(s: dict, report: dict) -> list[str]:
    acc = s["accuracy"]
    lines = ["", f"3D (seed 002): threshold {s['threshold'] * 1000:.4g} mm, reference: {s['reference']['rule']}"]
    lines += _rows(["accuracy data->truth", "n", "mean", "std", "median", "nmad", "rms", "outliers %"],
                   [["signed distance [mm]", acc["n"], _mm(acc["mean"]), _mm(acc["std"]), _mm(acc["median"]),
                     _mm(acc["nmad"]), _mm(acc["rms"]),
                     acc["outliers"] * 100 if math.isfinite(acc["outliers"]) else None]])
    comp = s["completeness"]
    rough = s["roughness"]
    recall = comp["value"] * 100 if comp["value"] is not None else float("nan")
    lines.append(f"completeness truth->data {recall:.2f} %"
                 f" of {comp['n']} samples; precision {s['precision'] * 100:.2f} %; F-score {_num(s['f_score'])}")
    lines.append(f"roughness (r = {rough['radius'] * 1000:.4g} mm): mean {_num(_mm(rough['mean']))} mm, "
                 f"rms {_num(_mm(rough['rms']))} mm over {rough['n']} points")
    if "self_intersections" in s:
        si = s["self_intersections"]
        lines.append(f"self-intersecting faces: {si['faces']} of {si['total']} ({si['share'] * 100:.4g} %)")
    return lines


def _robust_norms_lines(norms: dict, report: dict) -> list[str]:
    lines = ["", "Robust norms (seed 003): E_n = (mean |e|^n)^(1/n); accuracy 1:N = L / E"]
    rows = []
    for name, r in norms.items():
        if name == "scale_length":
            continue
        _norm_rows(rows, name, r)
    lines += _rows(["errors", "n", "E_1/5", "E_1/2", "E_1", "E_2", "median", "1:N (E_1/2)"], rows)
    L = norms.get("scale_length")
    if L:
        lines.append(f"L = {L['value'] * 1000:.4g} mm ({L['rule']})")
    reg = norms.get("surface", {}).get("registration")
    if reg:
        T = reg["transform"]
        lines.append(f"registration: border {reg['border_rule']}; {reg['points']} points; scale {T['scale']:.6f}, "
                     f"rotation {T['rotation_deg']:.4f} deg, translation "
                     f"{np.round(np.array(T['translation_m']) * 1000, 4).tolist()} mm")
    return lines


# family of figures (a key of report["figures"]) → its lines, in the table's order
TABLES = {
    "reference_view": _reference_view_lines,
    "middlebury": _middlebury_lines,
    "normals": _normals_lines,
    "surface": _surface_lines,
    "robust_norms": _robust_norms_lines,
}


def format_table(report: dict) -> str:
    """The evaluation as plain-text tables (lengths in mm, angles in degrees, shares in %)."""
    inp = report["input"]
    lines = [f"evaluate {inp['kind']} {inp['file']} against {report['dataset']}"
             + (f", camera {report['camera']}" if report.get("camera") else "")]
    for family, table in TABLES.items():
        if family in report["figures"]:
            lines += table(report["figures"][family], report)
    if report.get("files"):
        lines += ["", "written: " + ", ".join(report["files"])]
    return "\n".join(lines) + "\n"


def _norm_rows(rows, name, r):
    if "norms" in r:
        f = 1000.0 if r.get("unit") == "m" else 1.0
        n = r["norms"]
        ratio = r.get("ratio", {}).get("E_1/2") if r.get("ratio") else None
        rows.append([f"{name} [{'mm' if f == 1000.0 else r.get('unit')}]", r["n"]]
                    + [None if n[k] is None else n[k] * f for k in ("E_1/5", "E_1/2", "E_1", "E_2", "median")]
                    + [f"1:{ratio:.0f}" if isinstance(ratio, float) and math.isfinite(ratio) else
                       ("1:inf" if r.get("ratio") and ratio is None else "-")])
    for sub in ("before", "after"):
        if "registration" in r and sub in r["registration"]:
            _norm_rows(rows, f"{name} {sub} registration", r["registration"][sub])
