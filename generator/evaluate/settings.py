"""What the evaluator scores and with which parameters (no renderer): the typed inputs of
``generator.evaluate.core.evaluate``; docs/metrics.md gives every default and why."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Literal

from generator.truth.masks import DISCONTINUITY_THRESHOLD, DISCONTINUITY_WIDTH
from generator.truth.uniformity import UNIFORM_THRESHOLD, UNIFORM_WINDOW


@dataclass(frozen=True)
class Reconstruction:
    """The reconstruction to score: what it is and where it is."""

    # depth (camera z, metres), disparity (pixels), normals, cloud (points) or mesh (faces)
    kind: Literal["depth", "disparity", "normals", "cloud", "mesh"]
    # The file: PFM, EXR, PNG or NPY for maps; PLY, OBJ, STL or XYZ for clouds and meshes.
    path: str | Path
    # PNG maps: stored integer × scale = metres (depth) or pixels (disparity); 0 = no value.
    scale: float | None = None
    # EXR maps: the channel to read (default: the only one, or Z for depth; X/R for normals).
    channel: str | None = None
    # A value that means "no estimate" (e.g. 0, or -1 of a matcher), besides NaN and ±inf.
    invalid: float | None = None
    # Disparity: the other camera of a rectified pair (baseline, focal length, doffs from it).
    right: str | None = None
    # Disparity without the other camera: baseline in metres and doffs = cx_right − cx_left (px).
    baseline: float | None = None
    doffs: float | None = None
    # Normals: the frame they are given in, and the axes convention.
    frame: Literal["camera", "world"] = "camera"
    # opencv: x right, y down, z forward (ours); diligent: x right, y up, z toward the viewer.
    convention: Literal["opencv", "diligent"] = "opencv"


@dataclass(frozen=True)
class Settings:
    """Every parameter of the figures; None means "the documented default rule"."""

    # g of the reference view, metres. Default: tolerance_relative × the median ground-truth
    # depth of the reference camera (1 % ≈ 14.5 mm at the benchmark's 1.45 m).
    tolerance: float | None = None
    tolerance_relative: float = 0.01
    # Completeness bound δ: a pixel is reconstructed when |R − G| / g ≤ δ.
    delta: float = 1.0
    # g of a normal map's reference-view figures, degrees.
    angle_tolerance_deg: float = 10.0
    # Uniformity mask (generator.truth.masks.textureless, Scharstein & Szeliski 2002): the
    # squared horizontal gradient of the 8-bit grey image averaged over a window × window box
    # is below threshold. With the dataset's values and image, its truth uniformity.png is used.
    uniform_window: int = UNIFORM_WINDOW
    uniform_threshold: float = UNIFORM_THRESHOLD
    # The image of the reference camera for the uniformity mask (default: its first shot with
    # a projector on, else its first shot).
    shot: str | None = None
    # Discontinuity mask (generator.truth.masks.discontinuity_mask): a relative jump of the
    # truth depth that the slope on neither side explains, or a surface next to none, dilated
    # by a (2·width + 1)² square. With the dataset's values, its truth discontinuity.png is used.
    discontinuity_gap: float = DISCONTINUITY_THRESHOLD
    discontinuity_width: int = DISCONTINUITY_WIDTH
    # 3D: the distance threshold of outliers, completeness and the F-score, metres
    # (default g · δ of the reference camera).
    threshold: float | None = None
    # 3D: the roughness kernel radius, metres (default 5 × the median point spacing).
    roughness_radius: float | None = None
    # 3D completeness reference: visible (the truth positions of the dataset's cameras; only the
    # reference camera's for a map) or area (uniform over the exact surfaces, hidden parts too).
    reference: Literal["visible", "area"] = "visible"
    reference_samples: int = 200_000
    # 3D: at most this many data points enter the distance figures (a seeded random subset).
    max_points: int = 500_000
    max_roughness_points: int = 100_000
    # Robust norms: register (7-parameter similarity, E_1/2) after removing a border of
    # `border` pixels (maps: erosion of the estimated region) or metres (clouds; default the
    # study's 2.5 mm).
    register: bool = False
    border: float | None = None
    # Accuracy 1:N = L / E; L in metres (default: the image diagonal in the object plane).
    scale_length: float | None = None
    seed: int = 0


MAP_BORDER_PX = 3
CLOUD_BORDER_M = 0.0025  # "a 2.5 mm border was removed" (seed 003, §V)
ROUGHNESS_SPACINGS = 5.0
