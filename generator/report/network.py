"""The camera-network plot of the report: ``network.png`` (matplotlib, Agg), a 3-D view and a top view.

Cameras as frustums coloured by acquisition block, the projector in black, point lights as stars,
and ground-truth surface points sampled from the first camera of each block, coloured by object.
"""

from __future__ import annotations

from io import BytesIO
from pathlib import Path

import numpy as np

from generator import io
from generator.dataset.reader import Dataset
from generator.report.images import label_colours


def _frustum_lines(cam: dict, depth: float) -> list[np.ndarray]:
    K = np.array(cam["K"], float)
    R = np.array(cam["R"], float)
    C = np.array(cam["C"], float)
    w, h = cam["width"], cam["height"]
    corners = np.array([[-0.5, -0.5, 1], [w - 0.5, -0.5, 1], [w - 0.5, h - 0.5, 1], [-0.5, h - 0.5, 1]])
    rays = (np.linalg.inv(K) @ corners.T).T
    pts = C + (depth * rays / rays[:, 2:3]) @ R  # camera → world: R^T x
    lines = [np.array([C, p]) for p in pts]
    lines += [np.array([pts[i], pts[(i + 1) % 4]]) for i in range(4)]
    return lines


def surface_points(ds: Dataset, cam_ids: list[str], per_camera: int = 1500) -> tuple:
    """(N, 3) world points and (N,) object labels sampled from a few cameras' truth (read, and
    checked, by Dataset.truth; a layer not written yet, of an incomplete dataset, is left out)."""
    rng = np.random.default_rng(0)
    pts, labels = [], []
    for cid in cam_ids:
        layers = ds.manifest.layers(cid)
        if "position" not in layers or not (ds.root / layers["position"]).exists():
            continue
        P = ds.truth(cid, "position").reshape(-1, 3)
        lab = np.zeros(len(P), np.intp)
        if "objects" in layers and (ds.root / layers["objects"]).exists():
            lab = ds.truth(cid, "objects").reshape(-1).astype(np.intp)
        ok = np.isfinite(P).all(axis=1)
        P, lab = P[ok], lab[ok]
        if len(P):
            pick = rng.choice(len(P), min(per_camera, len(P)), replace=False)
            pts.append(P[pick])
            labels.append(lab[pick])
    if not pts:
        return np.zeros((0, 3)), np.zeros(0, np.intp)
    return np.concatenate(pts), np.concatenate(labels)


def _draw_points(ax3, ax2, points: np.ndarray, labels: np.ndarray, n_objects: int, plane_labels: list[int]) -> None:
    """The sampled surface points, coloured by object label; planes grey and drawn first."""
    if not len(points):
        return
    colours = label_colours(n_objects) / 255.0
    c = colours[np.clip(labels, 0, n_objects)]
    c[np.isin(labels, plane_labels)] = (0.82, 0.82, 0.82)
    order = np.argsort(~np.isin(labels, plane_labels))  # planes first, objects drawn over them
    ax3.scatter(*points[order].T, c=c[order], s=1.5, depthshade=False, linewidths=0)
    ax2.scatter(points[order, 0], points[order, 1], c=c[order], s=1.5, linewidths=0)


def _draw_frustums(ax3, ax2, segs: list[np.ndarray], colors, linewidth: float) -> None:
    # lazy: matplotlib with its Agg canvas and mplot3d takes ~0.5 s to import; only this plot uses it
    from matplotlib.collections import LineCollection
    from mpl_toolkits.mplot3d.art3d import Line3DCollection

    ax3.add_collection3d(Line3DCollection(segs, colors=colors, linewidths=linewidth))
    ax2.add_collection(LineCollection([s[:, :2] for s in segs], colors=colors, linewidths=linewidth))


def _draw_cameras(ax3, ax2, cams: dict, blocks: list[dict], fdepth: float, everything: list, handles: list) -> None:
    """Each block's (unrectified) cameras as frustums and centres in one tab10 colour."""
    import matplotlib  # lazy: as in _draw_frustums

    tab = matplotlib.colormaps["tab10"]
    for i, block in enumerate(blocks):
        colour = tab(i % 10)
        ids = [cid for cid in block["cameras"] if cid in cams and not cams[cid].get("rectified")]
        if not ids:
            continue
        segs = [seg for cid in ids for seg in _frustum_lines(cams[cid], fdepth)]
        _draw_frustums(ax3, ax2, segs, [colour], 0.7)
        Cs = np.array([cams[cid]["C"] for cid in ids])
        everything.append(np.concatenate(segs))
        h = ax3.scatter(*Cs.T, color=colour, s=8, depthshade=False, label=f"{block['id']} ({len(ids)})")
        handles.append(h)


def _draw_projectors(ax3, ax2, projectors: dict, fdepth: float, everything: list, handles: list) -> None:
    for pid, proj in projectors.items():
        segs = _frustum_lines(proj, fdepth * 1.5)
        _draw_frustums(ax3, ax2, segs, "k", 1.2)
        C = np.array(proj["C"])
        everything.append(np.concatenate(segs))
        handles.append(ax3.scatter(*C, color="k", marker="s", s=20, depthshade=False, label=f"projector {pid}"))
        ax3.text(*C, f" {pid}", fontsize=8)
        ax2.annotate(pid, C[:2], fontsize=8, xytext=(4, 4), textcoords="offset points")


def _draw_lights(ax3, ax2, lights: dict, everything: list, handles: list) -> None:
    point_lights = {lid: np.array(li["position"], float) for lid, li in lights.items() if "position" in li}
    if not point_lights:
        return
    L = np.array(list(point_lights.values()))
    everything.append(L)
    handles.append(ax3.scatter(*L.T, color="orange", marker="*", s=90, edgecolors="k", linewidths=0.4,
                               depthshade=False, label="point lights"))
    ax2.scatter(L[:, 0], L[:, 1], color="orange", marker="*", s=90, edgecolors="k", linewidths=0.4)
    for lid, p in point_lights.items():
        ax3.text(*p, f" {lid}", fontsize=8)
        ax2.annotate(lid, p[:2], fontsize=8, xytext=(5, -8), textcoords="offset points")


def _frame_axes(ax3, ax2, everything: list, handles: list) -> None:
    """Limits around everything drawn (one scale on all axes), labels, titles and the legend."""
    allp = np.concatenate(everything) if everything else np.zeros((1, 3))
    lo, hi = allp.min(axis=0), allp.max(axis=0)
    span = np.maximum(hi - lo, 1e-3 * max(float((hi - lo).max()), 1e-3))
    lo, hi = lo - 0.03 * span, hi + 0.03 * span
    ax3.set_xlim(lo[0], hi[0])
    ax3.set_ylim(lo[1], hi[1])
    ax3.set_zlim(lo[2], hi[2])
    ax3.set_box_aspect(tuple(hi - lo))  # one scale on all three axes
    ax3.view_init(elev=28, azim=-68)
    ax3.set_xlabel("x [m]")
    ax3.set_ylabel("y [m]")
    ax3.set_zlabel("z [m]")
    ax3.set_title("camera network (world frame, z up, metres)", fontsize=10)
    ax2.set_xlim(lo[0], hi[0])
    ax2.set_ylim(lo[1], hi[1])
    ax2.set_aspect("equal")
    ax2.grid(alpha=0.3)
    ax2.set_xlabel("x [m]")
    ax2.set_ylabel("y [m]")
    ax2.set_title("top view", fontsize=10)
    ax2.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize=8, borderaxespad=0)


def network_plot(dst: Path, ctx: dict) -> dict:
    """Draw ``network.png``; ctx: cameras, blocks, projectors, lights (plain data), points (N, 3)
    world metres, labels (N,), n_objects, plane_labels. Returns its size in pixels."""
    # lazy: as in _draw_frustums
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from mpl_toolkits.mplot3d import Axes3D  # noqa: F401 - registers the "3d" projection

    cams, points = ctx["cameras"], ctx["points"]
    centre = points.mean(axis=0) if len(points) else np.mean([c["C"] for c in cams.values()], axis=0)
    dist = np.median([np.linalg.norm(np.array(c["C"]) - centre) for c in cams.values()]) if cams else 1.0
    fdepth = 0.12 * dist

    fig = Figure(figsize=(14, 6.4), dpi=100)
    FigureCanvasAgg(fig)
    ax3 = fig.add_subplot(1, 2, 1, projection="3d")
    ax2 = fig.add_subplot(1, 2, 2)
    _draw_points(ax3, ax2, points, ctx["labels"], ctx["n_objects"], ctx["plane_labels"])
    everything = [points] if len(points) else []
    handles: list = []
    _draw_cameras(ax3, ax2, cams, ctx["blocks"], fdepth, everything, handles)
    _draw_projectors(ax3, ax2, ctx["projectors"], fdepth, everything, handles)
    _draw_lights(ax3, ax2, ctx["lights"], everything, handles)
    _frame_axes(ax3, ax2, everything, handles)
    fig.tight_layout()
    buf = BytesIO()
    fig.savefig(buf, format="png")
    io.atomic_write_bytes(dst, buf.getvalue(), durable=False)
    w, h = fig.canvas.get_width_height()
    return {"width": int(w), "height": int(h)}


__all__ = ["network_plot", "surface_points"]
