"""The sections of the report page: summary, gallery of shots, ground truth per camera, tables.

Each section is a function of the manifest (and the meta of the images built for it) that
returns its HTML; only images under ``DIR/report/`` appear, linking to the full dataset files.
"""

from __future__ import annotations

import csv
import json
from pathlib import Path

from generator.dataset.manifest import Manifest, ShotEntry, light_data
from generator.dataset.reader import Dataset
from generator.report.images import HUGE_BLOCK, label_colours, scalar_unit, stride
from generator.report.markup import esc, html_table, img_tag, num, rel_link

_ORDER = ["depth", "disparity", "coc", "normal_camera", "normal_world", "objects", "mask", "projector",
          "shadow", "noshadow", "occlusion", "nonocc", "discontinuity"]


_CAPTIONS = {
    "depth": "depth (camera z)", "disparity": "disparity", "normal_camera": "normal, camera frame",
    "normal_world": "normal, world frame", "objects": "object labels", "mask": "mask (surface hit)",
    "noshadow": "lit by every source", "occlusion": "occluded in the other view",
    "nonocc": "non-occluded (Middlebury)", "discontinuity": "depth discontinuities",
}


def _cell(text: str) -> str:
    """A CSV cell: numbers right-aligned with 4 significant digits."""
    try:
        v = float(text)
    except ValueError:
        return f"<td>{esc(text)}</td>"
    if text.strip().lstrip("-").isdigit():
        return f'<td class="n">{esc(text)}</td>'
    return f'<td class="n">{esc(num(v))}</td>'


def _params(obj: dict) -> str:
    skip = {"id", "shape", "material"}
    parts = [f"{k} {num(v, 3)}" for k, v in obj.items() if k not in skip and v is not None]
    mat = obj.get("material")
    if isinstance(mat, dict):
        parts.append("material " + " ".join(f"{num(v, 3)}" for v in mat.values()))
    return "; ".join(parts)


def _layer_sort(name: str) -> tuple:
    for i, prefix in enumerate(_ORDER):
        if name == prefix or name.startswith(prefix + "_") or (prefix == "coc" and "coc" in name):
            return (i, name)
    return (len(_ORDER), name)


def plain_lights(manifest: Manifest) -> dict[str, dict]:
    """Light id → its plain data (id, type, position + intensity or radiance + visible)."""
    return {lid: light_data(light) for lid, light in manifest.lights.items()}


def _suffix(shot: ShotEntry) -> str:
    sid, cam = shot.id, shot.camera
    if sid.startswith(cam + "__"):
        return sid[len(cam) + 2:]
    return "" if sid == cam else sid


def _overview(manifest: Manifest, scene: dict, cams: dict) -> str:
    """The table of what the dataset is: scene, status, versions, render settings, counts, layers."""
    g = manifest.generator
    shots = manifest.shots
    rect = sum(1 for s in shots if s.rectified_from)
    layers = sorted({n for t in manifest.truth.values() for n in t})
    render = scene.get("render", {}) or {}
    sc = manifest.scene
    rows = [
        ("scene", f"{sc.name} (sha256 {sc.sha256[:12]})"),
        ("status", "complete" if manifest.complete else "incomplete"),
        ("generator", f"plasterbench {g.version}, Mitsuba {g.mitsuba}, drjit {g.drjit}, variant {g.variant}"),
        ("render", ", ".join(f"{k} {num(v)}" for k, v in render.items() if not isinstance(v, (dict, list)))),
        ("counts", f"{len(manifest.objects)} objects, {len(manifest.lights)} lights, "
                   f"{len(manifest.projectors)} projectors, {len(cams)} cameras, {len(shots)} shots "
                   f"({rect} rectified), {len(manifest.pairs)} rectified pairs, "
                   f"{len(manifest.files)} files"),
        ("truth layers", ", ".join(layers)),
    ]
    return ('<section id="summary"><h2>Summary</h2><table><tbody>'
            + "".join(f"<tr><th>{esc(k)}</th><td>{esc(v)}</td></tr>" for k, v in rows) + "</tbody></table>")


def _scene_tables(manifest: Manifest, scene: dict, projs: dict) -> str:
    """Objects (with their label), lights and projectors."""
    obj_rows = []
    by_id = {o.get("id"): o for o in scene.get("objects", []) or [] if isinstance(o, dict)}
    for i, oid in enumerate(manifest.objects):
        o = by_id.get(oid, {})
        obj_rows.append([str(i + 1), oid, str(o.get("shape", "")), _params(o)])
    out = ["<h3>Objects</h3>" + html_table(["label", "id", "shape", "parameters"], obj_rows)]
    light_rows = [[lid, li.get("type", ""), num(li.get("position", "")),
                   num(li.get("intensity", li.get("radiance", "")))]
                  for lid, li in plain_lights(manifest).items()]
    out.append("<h3>Lights</h3>" + html_table(["id", "type", "position [m]", "intensity [W/sr] / radiance"],
                                              light_rows))
    if projs:
        sproj = {p.get("id"): p for p in scene.get("projectors", []) or [] if isinstance(p, dict)}
        rows = []
        for pid, p in projs.items():
            s = sproj.get(pid, {})
            K = p["K"]
            rows.append([pid, f"{p['width']}×{p['height']}", num(K[0][0]), num(p["C"]), str(s.get("pattern", "")),
                         num(s.get("brightness", ""))])
        out.append("<h3>Projectors</h3>" + html_table(["id", "LCD px", "f [px]", "centre C [m]", "pattern",
                                                       "brightness"], rows))
    return "".join(out)


def _camera_row(cid: str, c: dict, block_id: str) -> list[str]:
    K = c["K"]
    lens = c.get("lens")
    extra = ""
    if c.get("rectified"):
        r = c["rectified"]
        extra = f"rectified {r.get('role', '')} of pair {r.get('pair', '')} from {r.get('from', '')}"
    if lens:
        extra += (" " if extra else "") + f"thin lens f/{num(lens.get('f_number'))}, focus " \
                                          f"{num(lens.get('focus_distance_m'))} m"
    return [f'<td><a href="#cam-{esc(cid)}">{esc(cid)}</a></td>', f"<td>{esc(block_id)}</td>",
            f"<td>{c['width']}×{c['height']}</td>", f'<td class="n">{num(K[0][0])}</td>',
            f'<td class="n">{num(K[0][2])}</td>', f'<td class="n">{num(K[1][2])}</td>',
            f"<td>{esc(num(c['C']))}</td>", f"<td>{esc(extra)}</td>"]


def _acquisition_tables(blocks: list[dict], cams: dict) -> str:
    """The acquisition blocks and every camera by block."""
    rows = []
    for b in blocks:
        n_rect = sum(1 for c in b["cameras"] if cams.get(c, {}).get("rectified"))
        rows.append([f'<td><a href="#block-{esc(b["id"])}">{esc(b["id"])}</a></td>', f"<td>{esc(b['type'])}</td>",
                     f'<td class="n">{len(b["cameras"]) - n_rect}' + (f" + {n_rect} rectified" if n_rect else "")
                     + "</td>", f'<td class="n">{len(b["shots"])}</td>'])
    out = ["<h3>Acquisition blocks</h3>" + html_table(["block", "type", "cameras", "shots"], rows, raw=True)]
    rows = [_camera_row(cid, cams[cid], b["id"]) for b in blocks for cid in b["cameras"] if cams.get(cid) is not None]
    out.append("<h3>Cameras by block</h3>" + html_table(["camera", "block", "size", "fx [px]", "cx", "cy",
                                                         "centre C [m]", ""], rows, raw=True, cls="scroll"))
    return "".join(out)


def summary_section(manifest: Manifest, scene: dict, blocks: list[dict], cams: dict, projs: dict) -> str:
    return (_overview(manifest, scene, cams) + _scene_tables(manifest, scene, projs)
            + _acquisition_tables(blocks, cams) + "</section>")


def _shot_title(s: ShotEntry) -> str:
    p = s.projector
    bits = [s.id, f"camera {s.camera}", "lights " + (", ".join(s.lights) or "none")]
    if p:
        bits.append(f"projector {p.id} {p.pattern} frame {p.frame}")
    if s.focus_distance is not None:
        bits.append(f"focus {s.focus_distance} m")
    if s.rectified_from:
        bits.append(f"rectified from {s.rectified_from} (pair {s.pair})")
    return "; ".join(str(b) for b in bits)


def gallery_section(blocks: list[dict], meta: dict[str, dict]) -> str:
    out = ['<section id="gallery"><h2>Shots by acquisition block</h2>',
           '<p class="muted">Thumbnails of the delivered PNGs (8-bit, area-averaged); each links to the '
           "full 16-bit image. Hover for the lights and projector frame.</p>"]
    for b in blocks:
        shots = b["shots"]
        out.append(f'<h3 id="block-{esc(b["id"])}">{esc(b["id"])} <span class="muted">({esc(b["type"])}, '
                   f'{len(shots)} shots, {len(b["cameras"])} cameras)</span></h3>')
        if not shots:
            continue
        cams = list(dict.fromkeys(s.camera for s in shots))
        suffixes = list(dict.fromkeys(_suffix(s) for s in shots))
        # rows by camera, or by frame when there are fewer frames than cameras (a turntable)
        by_frame = len(suffixes) < len(cams)
        groups: dict[str, list[ShotEntry]] = {}
        for s in shots:
            groups.setdefault(_suffix(s) if by_frame else s.camera, []).append(s)
        small = " small" if len(shots) > HUGE_BLOCK else ""
        for label, group in groups.items():
            if len(groups) > 1:
                out.append(f"<h4>{'frame' if by_frame else 'camera'} {esc(label or '(none)')}</h4>")
            out.append(f'<div class="grid{small}">')
            for s in group:
                rel = f"thumbs/{s.id}.png"
                if rel in meta:
                    inner = (f'<a href="{esc(rel_link(s.images.png))}">'
                             f'{img_tag(rel, meta[rel], s.id, _shot_title(s))}</a>')
                else:
                    inner = '<span class="muted">image missing</span>'
                out.append(f'<figure id="shot-{esc(s.id)}">{inner}<figcaption>{esc(s.id)}</figcaption></figure>')
            out.append("</div>")
    out.append("</section>")
    return "".join(out)


def _caption(name: str) -> str:
    if name in _CAPTIONS:
        return _CAPTIONS[name]
    if name.startswith("shadow_"):
        return f"lit by {name[len('shadow_'):]}"
    if name.startswith("projector_") and name.endswith("_uv"):
        return f"projector {name[len('projector_'):-3]} pixel: R = u/W, G = v/H"
    return name.replace("_", " ")


def truth_section(manifest: Manifest, blocks: list[dict], cams: dict, meta: dict[str, dict]) -> str:
    truth = manifest.truth
    objects = manifest.objects
    out = ['<section id="truth"><h2>Ground truth per camera</h2>',
           '<p class="muted">Sampled at pixel centres (nearest, every k-th pixel for large images). Grey in '
           "the colour maps and normal maps: no surface (or, for projector pixels, not lit). Normals: "
           "RGB = (n + 1)/2. Masks: white = 255. Scale bars give each map's own range.</p>"]
    if objects:
        colours = label_colours(len(objects))
        out.append('<p class="muted">object labels:' + "".join(
            f'<span class="swatch" style="background:rgb({c[0]},{c[1]},{c[2]})"></span>{esc(o)}'
            for o, c in zip(objects, colours[1:])) + "</p>")
    listed = set()
    for b in blocks:
        ids = [c for c in b["cameras"] if c in truth]
        if not ids:
            continue
        out.append(f"<h3>{esc(b['id'])} <span class=\"muted\">({len(ids)} cameras)</span></h3>")
        for cid in ids:
            listed.add(cid)
            out.append(_camera_truth(cid, cams.get(cid, {}), truth[cid], meta))
    for cid in truth:
        if cid not in listed:
            out.append(_camera_truth(cid, cams.get(cid, {}), truth[cid], meta))
    out.append("</section>")
    return "".join(out)


def _camera_truth(cid: str, cam: dict, layers: dict[str, str], meta: dict[str, dict]) -> str:
    size = f"{cam.get('width', '?')}×{cam.get('height', '?')} px"
    k = stride(int(cam.get("width", 1)))
    shown = f", shown every {k} px" if k > 1 else ""
    out = [f'<div class="cam" id="cam-{esc(cid)}"><h4>{esc(cid)} <span class="muted">{size}{shown}</span></h4>',
           '<div class="grid">']
    for name in sorted(layers, key=_layer_sort):
        rel = f"truth/{cid}/{name}.png"
        m = meta.get(rel)
        if m is None:
            continue
        cap = _caption(name)
        bar = ""
        if "min" in m:
            unit, cmap = scalar_unit(name)
            u = f" {unit}" if unit else ""
            bm = meta.get(f"scale_{cmap}.png")
            if m["min"] is None:
                cap += " (no surface)"
            elif bm:
                ticks = [m["min"], (m["min"] + m["max"]) / 2, m["max"]] if m["width"] >= 150 else [m["min"], m["max"]]
                bar = (f'<img class="bar" src="scale_{cmap}.png" width="{m["width"]}" height="10" '
                       f'alt="{cmap} scale, {num(m["min"])} to {num(m["max"])}{esc(u)}">'
                       '<div class="ticks">' + "".join(f"<span>{num(t)}</span>" for t in ticks) + "</div>")
            cap += f" [{unit}]" if unit else ""
        out.append(f'<figure><a href="{esc(rel_link(layers[name]))}">{img_tag(rel, m, f"{cid} {name}")}</a>{bar}'
                   f'<figcaption style="max-width:{m["width"]}px">{esc(cap)}</figcaption></figure>')
    out.append("</div></div>")
    return "".join(out)


def tables_section(ds: Dataset, files: dict[str, str]) -> str:
    """The pair table and the dataset's tables (each file read, and checked, by Dataset.read)."""
    root, manifest = ds.root, ds.manifest
    out = ['<section id="tables"><h2>Tables</h2>']
    pairs = manifest.pairs
    if pairs:
        rows = [[n, p.block, p.axis, p.cam0, p.cam1, " → ".join(p.sources), num(p.baseline), num(p.doffs)]
                for n, p in pairs.items()]
        out.append("<h3>Rectified pairs</h3>" + html_table(
            ["pair", "block", "axis", "cam0", "cam1", "from", "baseline [m]", "doffs [px]"], rows))
        first = next(iter(pairs.values()))
        if first.disparity:
            out.append(f'<p class="muted">{esc(first.disparity)}</p>')
    rels = sorted(rel for rel in files if rel.startswith("tables/"))
    for rel in rels:
        path = root / rel
        if not path.exists():
            continue
        if rel.endswith(".csv"):
            out.append(_csv_table(ds, rel))
        elif rel.endswith(".txt"):
            text = ds.read(rel, lambda p: p.read_text(encoding="utf-8"), "a UTF-8 text file")
            out.append(f"<h3>{esc(rel)}</h3><pre>{esc(text)}</pre>")
        elif rel.endswith(".json") and not (root / (rel[:-5] + ".csv")).exists():
            out.append(_json_summary(ds.read_json(rel), rel))
    phot = sorted(rel for rel in files if rel.startswith("photometric/") and rel.endswith(".json"))
    if phot:
        out.append('<h3 id="photometric">Photometric sets</h3>')
    for rel in phot:
        path = root / rel
        if path.exists():
            out.append(_photometric(ds.read_json(rel), rel))
    if not pairs and not rels and not phot:
        out.append('<p class="muted">This dataset has no pair, sweep or photometric tables.</p>')
    out.append("</section>")
    return "".join(out)


def _read_csv(path: Path) -> list[list[str]]:
    with open(path, newline="", encoding="utf-8") as f:
        return list(csv.reader(f))


def _csv_table(ds: Dataset, rel: str) -> str:
    rows = ds.read(rel, _read_csv, "a CSV file")
    if not rows:
        return f"<h3>{esc(rel)}</h3><p class='muted'>empty</p>"
    header, body = rows[0], rows[1:]
    units, bins = {}, []
    js = rel[:-len(".csv")] + ".json"
    if (ds.root / js).exists():
        data = ds.read_json(js)
        if isinstance(data, dict):
            units, bins = data.get("units", {}), data.get("bins", [])
    head = [_with_unit(h, units.get(h)) for h in header]
    cells = [[_cell(c) for c in r] for r in body]
    out = [f'<h3>{esc(rel)} <span class="muted">({len(body)} rows; <a href="../{esc(rel)}">CSV</a>)</span></h3>',
           html_table(head, cells, raw=True, cls="scroll")]
    for b in bins:
        try:
            header = [f"{b['angle']} angle \\ {b['ratio']} B/H", *b["ratio_bins"]]
            rows = [[lab, *(str(c) for c in row)] for lab, row in zip(b["angle_bins_deg"], b["counts"])]
        except (KeyError, TypeError):
            continue
        note = f" ({b['unbinned']} unbinned)" if b.get("unbinned") else ""
        out.append(f'<div style="display:inline-block;margin-right:16px;vertical-align:top">'
                   f'<span class="muted">pairs per bin{esc(note)}</span>{html_table(header, rows)}</div>')
    return "".join(out)


def _with_unit(name: str, unit: str | None) -> str:
    """``sigma_z_m`` stays as it is (the unit is in the name), ``gsd_m`` with m/px gets ``[m/px]``."""
    if not unit or unit == "1":
        return name
    if name.endswith("_" + unit.split()[0]):
        return name
    return f"{name} [{unit}]"


def _json_summary(data, rel: str) -> str:
    if isinstance(data, dict):
        rows = [[k, json.dumps(v) if isinstance(v, (dict, list)) else num(v)] for k, v in data.items()]
        return f"<h3>{esc(rel)}</h3>" + html_table(["key", "value"], rows)
    return f"<h3>{esc(rel)}</h3><pre>{esc(json.dumps(data, indent=1)[:4000])}</pre>"


def _photometric(data, rel: str) -> str:
    if not isinstance(data, dict):
        return ""
    rows = [[r.get("shot", ""), r.get("light", ""), num(r.get("position")), num(r.get("direction")),
             num(r.get("direction_camera")), num(r.get("distance")), num(r.get("intensity"))]
            for r in data.get("images", [])]
    out = [f'<h4>{esc(rel)}: camera {esc(data.get("camera", ""))}, target {esc(num(data.get("target")))}, '
           f'ambient {esc(", ".join(data.get("ambient", [])) or "none")}</h4>',
           html_table(["shot", "light", "position [m]", "direction (world)", "direction (camera)", "distance [m]",
                   "intensity [W/sr]"], rows)]
    conv = data.get("conventions") or {}
    if conv:
        out.append("<ul class=\"muted\">" + "".join(f"<li>{esc(k)}: {esc(v)}</li>" for k, v in conv.items()) + "</ul>")
    return "".join(out)


__all__ = ["summary_section", "gallery_section", "truth_section", "tables_section", "plain_lights"]
