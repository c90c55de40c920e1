"""Hypothesis strategies for scene documents: every section of the schema, every acquisition
block type, and mutations of every shipped scene (used by tests/test_fuzz.py and bench/fuzz.py).

A *case* is ``(document, files)``: the plain data of a scene file (or, from
:func:`yaml_text_cases`, its YAML bytes) and the side files it may name (``{relative name:
bytes}`` — a mesh, a pattern recipe, a pattern image), written next to it.

Two kinds of strategy:

- :func:`schema_documents` builds a document section by section from plausible values (mostly
  valid, small enough to render at a tiny resolution), and :func:`typed_value` builds any part of
  the schema straight from the dataclass annotations (right types, arbitrary values), so that
  every ``_check`` sees values the hand-written strategies would not think of;
- :func:`mutated` deletes, replaces, inserts and duplicates keys and items of a document, with
  wrong types, long and odd strings (unicode, path separators, NUL, 10 000 characters), huge and
  tiny numbers, NaN/inf, negative numbers and empty lists.
"""

from __future__ import annotations

import contextlib
import copy
import dataclasses
import io
import math
import types
import typing
from pathlib import Path
from typing import Any, Literal, Union, get_args, get_origin

import numpy as np
import yaml
from hypothesis import strategies as st

from generator.geometry3d import look_at

ROOT = Path(__file__).resolve().parent.parent
SCENES = ROOT / "scenes"
SHIPPED: dict[str, dict] = {p.stem: yaml.safe_load(p.read_text()) for p in sorted(SCENES.glob("*.yaml"))}
PATTERN_NAMES = sorted(p.stem for p in (ROOT / "patterns").glob("*.yaml"))

Case = tuple[dict, dict[str, bytes]]

# --------------------------------------------------------------------------------------------
# Odd values

LONG = "x" * 10_000
ODD_TEXT = [
    "", " ", LONG, "p" * 300, "p" * 300 + ".png", "m" * 300 + ".obj", "r" * 300 + ".yaml", "a/b", "../up",
    "/abs/none.png", "a\\b", "nul\x00byte", "nul\x00.png", "nul\x00.obj", "tab\there", "new\nline", "é", "ünïcödé✓",
    "🙂", "\u202e", ".", "..", "-x", "_x", "CON", "%s{0}", "a:b", "\x7f", "~", "$HOME", "x" * 64, "x" * 65,
    "a" * 255 + ".png", "d/" * 2100 + "x.png", "sphere", "graycode", "blank.yaml", "scene.yaml", "missing.png",
]
ODD_NUMBERS = [
    0, -0.0, -1, 1, 0.5, -0.5, 1e-300, -1e-300, 5e-324, 1e-12, 1e300, -1e300, 1.7976931348623157e308,
    math.nan, math.inf, -math.inf, 2**31 - 1, 2**31, 2**63, -(2**63), 10**400, -(10**400), 65536, 65537, 1e6, 3, 7,
]

odd_strings = st.sampled_from(ODD_TEXT) | st.text(max_size=12)
odd_numbers = st.sampled_from(ODD_NUMBERS) | st.integers(-(10**6), 10**6) | st.floats()


def _weird_leaf() -> st.SearchStrategy:
    return st.one_of(st.none(), st.booleans(), odd_numbers, odd_strings)


weird = st.recursive(
    _weird_leaf(),
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(odd_strings | st.integers(-2, 2), inner, max_size=3),
    max_leaves=6,
)


def _num(lo: float, hi: float) -> st.SearchStrategy[float]:
    return st.floats(lo, hi, allow_nan=False, allow_infinity=False).map(lambda x: round(x, 4))


def _vec(lo: float, hi: float, n: int = 3) -> st.SearchStrategy[list]:
    return st.lists(_num(lo, hi), min_size=n, max_size=n)


# --------------------------------------------------------------------------------------------
# Any part of the schema, from the dataclass annotations


def _hints(cls: type) -> dict[str, Any]:
    return typing.get_type_hints(cls)


def typed_value(tp: Any, depth: int = 0) -> st.SearchStrategy:
    """Plain data of annotation ``tp``: the right shape and types, values from plausible to absurd."""
    origin = get_origin(tp)
    if tp is Any:
        return weird
    if origin in (Union, types.UnionType):
        args = get_args(tp)
        return st.one_of(*[st.none() if a is type(None) else typed_value(a, depth) for a in args])
    if origin is Literal:
        return st.sampled_from(get_args(tp))
    if tp is bool:
        return st.booleans()
    if tp is int:
        return st.integers(-2, 12) | st.sampled_from([0, 1, 2**31, 65537, 10**400, -(2**63)])
    if tp is float:
        return _num(-2.0, 2.0) | _num(0.001, 100.0) | st.sampled_from(ODD_NUMBERS)
    if tp is str:
        return st.sampled_from(["a", "b", "key", "room", "lcd", "cam0", "ball", *PATTERN_NAMES[:4]]) | odd_strings
    if origin is tuple:
        args = get_args(tp)
        if len(args) == 2 and args[1] is Ellipsis:
            return st.lists(typed_value(args[0], depth + 1), max_size=3 if depth < 2 else 1)
        return st.tuples(*[typed_value(a, depth + 1) for a in args]).map(list)
    if dataclasses.is_dataclass(tp):
        return typed_dataclass(tp, depth)
    return weird  # pragma: no cover - an annotation the schema does not use


@st.composite
def typed_dataclass(draw, cls: type, depth: int = 0) -> dict:
    """A mapping for dataclass ``cls``: every required key (mostly) and a random subset of the rest."""
    hints = _hints(cls)
    out = {}
    for f in dataclasses.fields(cls):
        if not f.init:
            continue
        required = f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING
        literal_tag = get_origin(hints[f.name]) is Literal and len(get_args(hints[f.name])) == 1
        if literal_tag or (required and draw(st.integers(0, 19)) > 0) or draw(st.integers(0, 2)) == 0:
            out[f.name] = draw(typed_value(hints[f.name], depth + 1))
    return out


# --------------------------------------------------------------------------------------------
# Sections, plausible values (mostly valid, small)

materials = st.one_of(
    st.just("plaster"), st.just({"type": "plaster"}), st.builds(lambda a: {"type": "plaster", "albedo": a}, _num(0, 1)),
    st.builds(lambda a: {"type": "diffuse", "albedo": a}, _num(0, 1) | _vec(0, 1)),
)

OBJ_TEXT = b"v 0 0 0\nv 0.1 0 0\nv 0 0.1 0\nv 0 0 0.1\nf 1 2 3\nf 1 2 4\nf 1 3 4\nf 2 3 4\n"
MESH_FILES = {
    "tetra.obj": OBJ_TEXT,
    "garbage.obj": b"\x00\xff not a mesh \x89PNG",
    "empty.ply": b"",
    "text.stl": b"solid x\nendsolid x\n",
}


def _placed(shape: str, **extra) -> st.SearchStrategy[dict]:
    fields = {"shape": st.just(shape), **extra}
    optional = {"rotation": _vec(-180, 180), "material": materials}
    return st.fixed_dictionaries(fields, optional=optional)


_center = st.tuples(_num(-0.3, 0.3), _num(-0.3, 0.3), _num(0.0, 0.2)).map(list)
_sections = st.integers(3, 48)

shapes = st.one_of(
    st.fixed_dictionaries({"shape": st.just("sphere"), "center": _center, "radius": _num(0.01, 0.2)},
                          optional={"material": materials}),
    st.fixed_dictionaries({"shape": st.just("plane"), "center": _center},
                          optional={"normal": st.just([0.0, 0.0, 1.0]) | _vec(-1, 1), "size": _vec(0.1, 2, 2),
                                    "rotation": _num(-180, 180), "material": materials}),
    _placed("box", center=_center, size=_vec(0.01, 0.3)),
    _placed("cylinder", center=_center, radius=_num(0.01, 0.1), height=_num(0.01, 0.3), sections=_sections),
    _placed("cone", center=_center, radius=_num(0.01, 0.1), height=_num(0.01, 0.3), sections=_sections),
    _placed("torus", center=_center, major_radius=_num(0.06, 0.1), minor_radius=_num(0.005, 0.05),
            sections=_sections),
    st.fixed_dictionaries({"shape": st.just("mesh"), "file": st.sampled_from(sorted(MESH_FILES) + ["missing.obj"])},
                          optional={"position": _center, "scale": _num(0.1, 3) | _vec(0.1, 3),
                                    "rotation": _vec(-180, 180), "material": materials}),
    st.fixed_dictionaries({"shape": st.just("gentle_sine")},
                          optional={"position": _center, "length": _num(0.05, 0.2), "width": _num(0.01, 0.1),
                                    "base_height": _num(0.01, 0.05), "amplitude": _num(0.001, 0.02),
                                    "periods": _num(0.5, 3), "samples": st.integers(8, 64)}),
    st.fixed_dictionaries({"shape": st.just("protruding_sine")},
                          optional={"position": _center, "period": _num(0.01, 0.1), "amplitude": _num(0.005, 0.05),
                                    "base_height": _num(0.01, 0.05), "samples": st.integers(8, 64),
                                    "rotation": _vec(-180, 180)}),
    st.fixed_dictionaries({"shape": st.just("angular_planes")},
                          optional={"position": _center,
                                    "profile": st.just([[0.0, 0.03], [0.5, 0.05], [1.0, 0.03]]),
                                    "rotation": _vec(-180, 180)}),
)


def small_intrinsics(lo: int = 160, hi: int = 640) -> st.SearchStrategy[dict]:
    """Intrinsics in each of the three forms (explicit, K, preset); sizes lo..hi px."""

    @st.composite
    def build(draw):
        width, height = draw(st.integers(lo, hi)), draw(st.integers(lo * 3 // 4, hi * 3 // 4))
        f = draw(_num(0.6, 2.0)) * width
        cx, cy = (width - 1) / 2 + draw(_num(-5, 5)), (height - 1) / 2 + draw(_num(-5, 5))
        form = draw(st.sampled_from(["explicit", "explicit", "K", "preset"]))
        if form == "K":
            return {"width": width, "height": height, "K": [[f, 0.0, cx], [0.0, f, cy], [0.0, 0.0, 1.0]]}
        if form == "preset":
            return {"preset": "isprs_benchmark"}
        out = {"width": width, "height": height, "fx": f, "fy": f * draw(_num(0.95, 1.05)), "cx": cx, "cy": cy}
        if draw(st.booleans()):
            out["skew"] = draw(_num(-1, 1))
        return out

    return build()


@st.composite
def poses(draw, distance: tuple[float, float] = (0.8, 1.5)) -> dict:
    """A pose looking at the table centre, in one of the four forms."""
    azimuth = draw(_num(-math.pi, math.pi))
    elevation = draw(_num(0.3, 1.2))
    r = draw(_num(*distance))
    C = np.array([r * math.cos(elevation) * math.cos(azimuth), r * math.cos(elevation) * math.sin(azimuth),
                  r * math.sin(elevation)])
    target = np.array([draw(_num(-0.05, 0.05)), draw(_num(-0.05, 0.05)), 0.05])
    form = draw(st.sampled_from(["look_at", "look_at", "look_at_up", "R_t", "R_position", "matrix"]))
    if form.startswith("look_at"):
        out = {"position": [round(float(v), 4) for v in C], "look_at": target.tolist()}
        if form == "look_at_up":
            out["up"] = [0.0, 0.0, 1.0]
        return out
    R = look_at(C, target, np.array([0.0, 0.0, 1.0]))
    t = -R @ C
    if form == "R_t":
        return {"R": R.tolist(), "t": t.tolist()}
    if form == "R_position":
        return {"R": R.tolist(), "position": C.tolist()}
    M = np.eye(4)
    M[:3, :3], M[:3, 3] = R, t
    return {"matrix": M.tolist()}


lenses = st.one_of(
    st.fixed_dictionaries({"focal_mm": _num(8, 100), "focus_distance": _num(0.5, 3), "pixel_pitch_um": _num(2, 20),
                           "f_number": _num(1.4, 22)}),
    st.fixed_dictionaries({"focal_mm": _num(8, 100), "focus_distance": _num(0.5, 3), "pixel_pitch_um": _num(2, 20),
                           "aperture_mm": _num(1, 30)}),
)

exposures = st.one_of(
    st.fixed_dictionaries({"mode": st.just("percentile")}, optional={"percentile": _num(50, 100),
                                                                     "level": _num(0.1, 1)}),
    st.fixed_dictionaries({"mode": st.just("ev"), "ev": _num(-8, 8)}),
)
vignettings = st.one_of(
    st.fixed_dictionaries({"model": st.just("cos4")}, optional={"strength": _num(0, 1)}),
    st.fixed_dictionaries({"model": st.just("radial"), "coefficients": _vec(-0.3, 0.1)}),
)


@st.composite
def sensors(draw, distortion: bool = True) -> dict:
    out = {}
    noisy = draw(st.booleans())
    if noisy:
        out["full_well"] = draw(_num(1000, 50000))
        if draw(st.booleans()):
            out["read_noise"] = draw(_num(0, 20))
        if draw(st.booleans()):
            out["gain"] = draw(_num(0.01, 2))
    if draw(st.booleans()):
        out["exposure"] = draw(exposures)
    bits = draw(st.sampled_from([8, 12, 14, 16]))
    if draw(st.booleans()):
        out["bit_depth"] = bits
        out["dark_offset"] = draw(st.integers(0, 2**bits // 8))
    encoding = draw(st.sampled_from(["srgb", "linear", "raw"]))
    out["encoding"] = encoding
    if encoding == "raw" and draw(st.booleans()):
        out["raw_camera"] = draw(st.sampled_from(["Nikon 5100 (NPL)", "Sigma SDMerill (NPL)"]))
    if draw(st.booleans()):
        out["vignetting"] = draw(vignettings)
    if draw(st.booleans()):
        out["bayer"] = draw(st.sampled_from(["RGGB", "BGGR", "GRBG", "GBRG"]))
    if draw(st.booleans()):
        out["noise_seed"] = draw(st.integers(0, 1000))
    if distortion and draw(st.booleans()):
        out["distortion"] = [draw(_num(-0.3, 0.1)), draw(_num(-0.05, 0.05)), draw(_num(-0.002, 0.002)),
                             draw(_num(-0.002, 0.002)), 0.0]
        out["oversample"] = draw(st.integers(1, 3))
    return out


# Pattern references: shipped names, side files (a recipe, an image), missing ones.
RECIPE_FILES = {
    "pat_uniform.yaml": b"generator: uniform\nparams: {level: 0.5}\n",
    "pat_garbage.yaml": b"generator: [unclosed\n",
    "pat_bad_generator.yaml": b"generator: specklez\n",
}
IMAGE_FILES = {"not_an_image.png": b"\x89PNG\r\n\x1a\n garbage", "empty.exr": b""}


@st.composite
def recipes(draw) -> tuple[str, bytes]:
    """A recipe file of a random generator with typed-random parameters (YAML text)."""
    from generator.scene.patterns import GENERATORS

    name = draw(st.sampled_from(sorted(GENERATORS)))
    params = draw(typed_dataclass(GENERATORS[name].params))
    doc = {"generator": name, "params": params}
    if draw(st.booleans()):
        doc["seed"] = draw(st.integers(-1, 5))
    if draw(st.booleans()):
        doc["resolution"] = draw(st.sampled_from([[32, 24], [0, 24], [64, 48]]))
    return "pat_random.yaml", yaml.safe_dump(doc, allow_unicode=True).encode()


pattern_refs = st.one_of(
    st.sampled_from(PATTERN_NAMES), st.sampled_from(PATTERN_NAMES), st.sampled_from(sorted(RECIPE_FILES)),
    st.just("pat_random.yaml"), st.sampled_from(sorted(IMAGE_FILES)), st.sampled_from(["no_such_pattern", "x.png"]),
)

point_lights = st.fixed_dictionaries({"type": st.just("point"), "intensity": _num(1, 50) | _vec(1, 50),
                                      "position": st.tuples(_num(-1, 1), _num(-1, 1), _num(0.5, 2)).map(list)})
ambient_lights = st.fixed_dictionaries({"type": st.just("ambient"), "radiance": _num(0, 0.2) | _vec(0, 0.2)},
                                       optional={"visible": st.booleans()})
# Point lights and mostly at most one ambient light (two are on together only where shots say so).
_ambient_count = st.sampled_from([1, 0, 1, 1, 1, 1, 1, 1, 1, 1, 1, 2])
lights_ = st.tuples(st.lists(point_lights, max_size=2),
                    _ambient_count.flatmap(lambda n: st.lists(ambient_lights, min_size=n, max_size=n))
                    ).map(lambda pa: pa[0] + pa[1])


@st.composite
def projectors(draw) -> dict:
    out = {"intrinsics": draw(small_intrinsics(32, 96) | st.just({"width": 1024, "height": 768, "fx": 1950.0,
                                                                   "fy": 1950.0, "cx": 511.5, "cy": 383.5})),
           "pose": draw(poses((1.0, 1.5))), "pattern": draw(pattern_refs)}
    if out["intrinsics"].get("preset"):
        out["intrinsics"] = {"width": 64, "height": 48, "fx": 80.0, "fy": 80.0, "cx": 31.5, "cy": 23.5}
    for key, strategy in (("brightness", _num(0, 5)), ("fill_factor", _num(0.1, 1)),
                          ("filter", st.sampled_from(["nearest", "bilinear"]))):
        if draw(st.booleans()):
            out[key] = draw(strategy)
    return out


@st.composite
def shot_groups(draw, ids: dict[str, list[str]], cameras: bool) -> dict:
    """A shot group naming lights, a projector and cameras of the scene (``ids`` by section)."""
    out = {}
    if draw(st.booleans()):
        out["lights"] = draw(st.lists(st.sampled_from(ids["lights"]), unique=True)) if ids["lights"] else []
    if ids["projectors"] and draw(st.booleans()):
        out["projector"] = draw(st.sampled_from(ids["projectors"]))
        choice = draw(st.integers(0, 2))
        if choice == 1:
            out["pattern"] = draw(pattern_refs)
        elif choice == 2:
            out["patterns"] = draw(st.lists(pattern_refs, min_size=1, max_size=3, unique=True))
    if cameras and ids["cameras"] and draw(st.booleans()):
        out["cameras"] = draw(st.lists(st.sampled_from(ids["cameras"]), min_size=1, unique=True))
    return out


@st.composite
def blocks(draw, ids: dict[str, list[str]]) -> dict:
    """One acquisition block of any type, few cameras (for a tiny render)."""
    kind = draw(st.sampled_from(["stations", "linear", "triplet", "turntable", "photometric", "baseline_sweep",
                                 "distance_sweep", "panorama_steps", "focus_sequence"]))
    out: dict[str, Any] = {"type": kind}
    if kind not in ("distance_sweep", "panorama_steps"):
        out["intrinsics"] = draw(small_intrinsics())
    if draw(st.integers(0, 3)) == 0:
        out["sensor"] = draw(sensors(distortion=kind != "triplet"))
    if draw(st.booleans()):
        out["pairs"] = draw(st.booleans())
    if kind == "stations":
        out["poses"] = draw(st.lists(poses(), min_size=1, max_size=3))
    elif kind == "linear":
        out.update(start=draw(poses()), step=draw(_num(0.01, 0.2)), count=draw(st.integers(1, 3)))
        if draw(st.booleans()):
            out["direction"] = draw(st.sampled_from([[1.0, 0.0, 0.0], [0.6, 0.8, 0.0], [0.0, 1.0, 0.1]]))
    elif kind == "triplet":
        out.update(center=draw(poses().filter(lambda p: "look_at" in p)), baselines=draw(_vec(0.02, 0.3, 2)))
        if draw(st.booleans()):
            out["convergent"] = draw(st.booleans())
    elif kind == "turntable":
        out.update(camera=draw(poses()), steps=draw(st.integers(1, 3)), step_deg=draw(_num(1, 120)))
        if draw(st.booleans()):
            out["axis_point"] = draw(_vec(-0.05, 0.05))
        if ids["objects"] and draw(st.booleans()):
            out["objects"] = draw(st.lists(st.sampled_from(ids["objects"]), min_size=1, unique=True))
        if draw(st.booleans()):
            out["projector_follows"] = draw(st.booleans())
    elif kind == "photometric":
        out["pose"] = draw(poses())
        if ids["point"] and draw(st.booleans()):
            out["lights"] = draw(st.lists(st.sampled_from(ids["point"]), min_size=1, max_size=2, unique=True))
        if ids["ambient"] and draw(st.booleans()):
            out["ambient"] = draw(st.lists(st.sampled_from(ids["ambient"]), max_size=1))
    elif kind == "baseline_sweep":
        out["base"] = draw(poses().filter(lambda p: "look_at" in p))
        if draw(st.booleans()):
            out["baselines"] = draw(st.lists(_num(0.05, 0.4), min_size=1, max_size=2))
        else:
            out["angles_deg"] = draw(st.lists(_num(5, 40), min_size=1, max_size=2))
        for key, strategy in (("axis", st.sampled_from(["horizontal", "vertical"])),
                              ("path", st.sampled_from(["circle", "line"])), ("target", _vec(-0.05, 0.05))):
            if draw(st.booleans()):
                out[key] = draw(strategy)
    elif kind == "distance_sweep":
        out.update(target=[0.0, 0.0, 0.05], distances=draw(st.lists(_num(0.6, 1.5), min_size=1, max_size=2)),
                   direction=draw(st.sampled_from([[0.0, 1.0, -0.5], [1.0, 0.0, -0.7], [0.0, 1.0, 0.0]])),
                   resolution=[draw(st.integers(200, 640)), draw(st.integers(150, 480))])
        if draw(st.booleans()):
            out["converge"] = draw(st.booleans())
    elif kind == "panorama_steps":
        out.update(sigma_z=draw(_num(0.0005, 0.005)), focal_mm=draw(_num(6, 16)), pixel_pitch_um=draw(_num(2, 6)),
                   step=draw(_num(0.1, 0.5)), object_width=draw(_num(0.1, 0.4)), rings=draw(st.integers(1, 2)),
                   resolution=[draw(st.integers(200, 640)), draw(st.integers(150, 480))])
    elif kind == "focus_sequence":
        out.update(pose=draw(poses()), focal_mm=draw(_num(20, 60)), f_number=draw(_num(1.4, 8)),
                   pixel_pitch_um=draw(_num(5, 20)), near=draw(_num(0.7, 0.9)), far=draw(_num(1.0, 1.6)),
                   count=draw(st.integers(2, 3)), spacing=draw(st.sampled_from(["depth", "diopters"])),
                   breathing=draw(st.booleans()), all_in_focus=draw(st.booleans()))
    if kind != "photometric" and draw(st.booleans()):
        lights = ids["ambient"] if kind == "turntable" else ids["lights"]
        sub = dict(ids, lights=lights, projectors=ids["projectors"] if kind != "turntable" else [])
        out["shots"] = _with_ids("shot", draw(st.lists(shot_groups(sub, cameras=False), min_size=1, max_size=2)))
    return out


def _with_ids(prefix: str, items: list[dict]) -> list[dict]:
    return [{"id": f"{prefix}{i}", **item} for i, item in enumerate(items)]


@st.composite
def schema_cases(draw) -> Case:
    """A whole document from the sections above: plausible, mostly valid, small."""
    files: dict[str, bytes] = {**MESH_FILES, **RECIPE_FILES, **IMAGE_FILES}
    name, text = draw(recipes())
    files[name] = text
    objects = _with_ids("obj", draw(st.lists(shapes, min_size=1, max_size=4)))
    lights = _with_ids("light", draw(lights_))
    projs = _with_ids("proj", draw(st.lists(projectors(), max_size=2)))
    ids = {"objects": [o["id"] for o in objects], "lights": [x["id"] for x in lights],
           "projectors": [p["id"] for p in projs],
           "point": [x["id"] for x in lights if x["type"] == "point"],
           "ambient": [x["id"] for x in lights if x["type"] == "ambient"]}
    cameras = []
    for i in range(draw(st.integers(0, 2))):
        cam = {"id": f"cam{i}", "intrinsics": draw(small_intrinsics()), "pose": draw(poses())}
        if draw(st.integers(0, 3)) == 0:
            cam["lens"] = draw(lenses)
        if draw(st.integers(0, 2)) == 0:
            cam["sensor"] = draw(sensors())
        cameras.append(cam)
    ids["cameras"] = [c["id"] for c in cameras]
    acquisition = _with_ids("block", draw(st.lists(blocks(ids), min_size=0 if cameras else 1, max_size=2)))
    doc: dict[str, Any] = {"name": draw(st.sampled_from(["fuzz", "fuzz-scene", "f.1"])), "objects": objects}
    if draw(st.integers(0, 4)) == 0:
        doc["schema"] = 1
    if draw(st.booleans()):
        doc["description"] = draw(st.sampled_from(["a fuzzed scene", "ünïcödé ✓", LONG]))
    for key, value in (("lights", lights), ("projectors", projs), ("cameras", cameras), ("acquisition", acquisition)):
        if value or draw(st.booleans()):
            doc[key] = value
    if cameras and draw(st.booleans()):
        doc["shots"] = _with_ids("shot", draw(st.lists(shot_groups(ids, cameras=True), min_size=1, max_size=2)))
    if draw(st.booleans()):
        sampler = draw(st.sampled_from(["ldsampler", "independent", "stratified", "multijitter"]))
        spp = {"ldsampler": 4, "stratified": 4}.get(sampler, draw(st.sampled_from([1, 4])))
        doc["render"] = {"spp": spp, "max_depth": draw(st.integers(1, 4)), "seed": draw(st.integers(0, 9)),
                         "sampler": sampler, "pack_channels": draw(st.booleans())}
    return doc, files


# Where a typed-random section may go: (key of the list at the top level, or None for render).
_SECTIONS = {"objects": "Object", "lights": "Light", "projectors": "ProjectorConfig", "cameras": "CameraConfig",
             "shots": "ShotConfig", "acquisition": "Block"}


@st.composite
def typed_sections(draw, case: Case) -> Case:
    """``case`` with one section item (or the render settings) replaced by typed-random data."""
    from generator.scene import blocks as blocks_mod
    from generator.scene import lights as lights_mod
    from generator.scene import model, objects, optics

    classes = {"Object": objects.Object, "Light": lights_mod.Light, "ProjectorConfig": optics.ProjectorConfig,
               "CameraConfig": optics.CameraConfig, "ShotConfig": blocks_mod.ShotConfig, "Block": blocks_mod.Block}
    doc, files = copy.deepcopy(case[0]), case[1]
    key = draw(st.sampled_from([*_SECTIONS, "render"]))
    if key == "render":
        doc["render"] = draw(typed_value(model.RenderSettings))
        return doc, files
    item = draw(typed_value(classes[_SECTIONS[key]]))
    items = doc.get(key) if isinstance(doc.get(key), list) else []
    if items and draw(st.booleans()):
        index = draw(st.integers(0, len(items) - 1))
        if isinstance(item, dict) and isinstance(items[index], dict) and "id" in items[index]:
            item.setdefault("id", items[index]["id"])
        items[index] = item
    else:
        items.append(item)
    doc[key] = items
    return doc, files


# --------------------------------------------------------------------------------------------
# Mutations


def node_paths(node: Any, prefix: tuple = ()) -> list[tuple]:
    """Every key path below ``node`` (dict keys and list indices), ``()`` not included."""
    out = []
    if isinstance(node, dict):
        items = node.items()
    elif isinstance(node, list):
        items = enumerate(node)
    else:
        return out
    for k, v in items:
        out.append((*prefix, k))
        out.extend(node_paths(v, (*prefix, k)))
    return out


def _ids_in(doc: Any) -> list[str]:
    return sorted({v for p in node_paths(doc) if p[-1] == "id" for v in [_get(doc, p)] if isinstance(v, str)})


def _get(doc: Any, path: tuple) -> Any:
    for key in path:
        doc = doc[key]
    return doc


def _like(draw, old: Any) -> Any:
    """A value of the same kind as ``old``, but odd: an edge number, an odd string, an empty list."""
    if isinstance(old, bool):
        return not old
    if isinstance(old, (int, float)):
        choice = draw(st.integers(0, 3))
        if choice == 0:
            return -old
        if choice == 1:
            return old * draw(st.sampled_from([1e-300, 1e300, 10.0, 0.1, 0.0]))
        return draw(odd_numbers)
    if isinstance(old, str):
        return draw(odd_strings)
    if isinstance(old, list):
        choice = draw(st.integers(0, 3))
        if choice == 0:
            return []
        if choice == 1:
            return old[:-1]
        if choice == 2:
            return [*old, copy.deepcopy(old[-1])] if old else [draw(weird)]
        return [draw(odd_numbers) for _ in old] if old else [None]
    if isinstance(old, dict):
        return {} if draw(st.booleans()) else draw(weird)
    return draw(weird)


@st.composite
def mutated(draw, case: Case, max_mutations: int = 3) -> Case:
    """``case`` with 1..max_mutations edits: delete, replace (same kind but odd, or any type),
    insert an unknown key, duplicate a list item, or swap in an id from elsewhere."""
    doc, files = copy.deepcopy(case[0]), case[1]
    for _ in range(draw(st.integers(1, max_mutations))):
        paths = node_paths(doc)
        if not paths:
            break
        path = draw(st.sampled_from(paths))
        try:
            parent = _get(doc, path[:-1])
        except (KeyError, IndexError, TypeError):
            continue
        key = path[-1]
        op = draw(st.sampled_from(["like", "any", "delete", "like", "insert", "duplicate", "id"]))
        if op == "delete":
            del parent[key]
        elif op == "like":
            parent[key] = _like(draw, parent[key])
        elif op == "any":
            parent[key] = draw(weird)
        elif op == "insert" and isinstance(parent, dict):
            parent[draw(odd_strings | st.sampled_from(["id", "extra", "type", "shape", "pattern"]))] = draw(weird)
        elif op == "insert" and isinstance(parent, list):
            parent.insert(draw(st.integers(0, len(parent))), draw(weird))
        elif op == "duplicate" and isinstance(parent, list):
            parent.append(copy.deepcopy(parent[key]))
        elif op == "id":
            ids = _ids_in(doc)
            parent[key] = draw(st.sampled_from(ids)) if ids else draw(odd_strings)
    return doc, files


SHIPPED_TEXT = {p.stem: p.read_bytes() for p in sorted(SCENES.glob("*.yaml"))}
# YAML the plain-data mutations cannot make: complex keys, deep nesting, tags, anchors, odd bytes.
YAML_SNIPPETS = [
    b"? [a, b]\n: 1\n", b"? {a: 1}\n: 1\n", b"[" * 3000, b"{" * 3000 + b"}" * 3000, b"\t", b"&a ", b"*nope ",
    b"!!python/object:os.system x", b"<<: 5\n", b"<<: *nope\n", b"\x00", b"\xef\xbb\xbf", b"\xff\xfe", b"---\n",
    b"...\n", b"%YAML 9.9\n", b": : :", b"- - -", b'"unterminated', b"'", b"#", b"\r\n", b"key: !!binary AAAA\n",
    b"x: 2001-12-14t21:59:43.10-05:00\n", b"x: 0x1F\n", b"x: 1_000\n", b"x: .inf\n", b"x: ~\n",
]


@st.composite
def yaml_text_cases(draw) -> tuple[bytes, dict]:
    """A shipped scene's YAML text, cut short or with a snippet inserted at a random place."""
    text = SHIPPED_TEXT[draw(st.sampled_from(sorted(SHIPPED_TEXT)))]
    at = draw(st.integers(0, len(text)))
    if draw(st.integers(0, 3)) == 0:
        return text[:at], {}
    snippet = draw(st.sampled_from(YAML_SNIPPETS) | st.binary(max_size=8))
    if draw(st.booleans()):  # at the start of a line, where a key would be
        at = text.rfind(b"\n", 0, at) + 1
    return text[:at] + snippet + text[at:], {}


def shipped_cases() -> st.SearchStrategy[Case]:
    """One of the shipped scenes, unchanged (the mutation strategies take it from here)."""
    return st.sampled_from(sorted(SHIPPED)).map(lambda name: (copy.deepcopy(SHIPPED[name]), {}))


def validate_cases() -> st.SearchStrategy[Case]:
    """The mix the validate fuzz runs: shipped scenes (mutated, with a typed-random section, or as
    damaged YAML text) and schema documents (as built, cleaned, mutated, or with a typed-random
    section)."""
    return st.one_of(
        shipped_cases().flatmap(mutated),
        shipped_cases().flatmap(mutated),
        shipped_cases().flatmap(typed_sections),
        schema_cases(),
        schema_cases().map(clean),
        schema_cases().map(clean),
        schema_cases().flatmap(mutated),
        schema_cases().flatmap(typed_sections),
        yaml_text_cases(),
    )


# --------------------------------------------------------------------------------------------
# Render candidates: small enough to render in well under a second at resolution scale 0.05


def shrink(doc: dict) -> dict:
    """A shipped scene cut down to a few shots: one texture per group, few stations, no sequences."""
    doc = copy.deepcopy(doc)
    for block in doc.get("acquisition") or []:
        if not isinstance(block, dict):
            continue
        for key, n in (("poses", 2), ("count", 2), ("steps", 2), ("distances", 1), ("lights", 2)):
            if isinstance(block.get(key), list):
                block[key] = block[key][:n]
            elif isinstance(block.get(key), int) and not isinstance(block.get(key), bool):
                block[key] = min(block[key], n)
        if isinstance(block.get("shots"), list):
            block["shots"] = [_shrink_shot(s) for s in block["shots"][:2]]
        if isinstance(block.get("objects"), list):
            block["objects"] = block["objects"][:3]
    doc["acquisition"] = (doc.get("acquisition") or [])[:2]
    if isinstance(doc.get("shots"), list):
        doc["shots"] = [_shrink_shot(s) for s in doc["shots"] if s.get("id") != "graycode"][:2]
    for p in doc.get("projectors") or []:
        p["intrinsics"] = {"width": 64, "height": 48, "fx": 110.0, "fy": 110.0, "cx": 31.5, "cy": 23.5}
        if p.get("pattern") in ("graycode", "graycode_inverse", "color_spectrum", "phase_shift"):
            p["pattern"] = "noise_4px"
    return doc


def _shrink_shot(shot: dict) -> dict:
    shot = dict(shot)
    if isinstance(shot.get("patterns"), list):
        shot["patterns"] = shot["patterns"][:2]
    if shot.get("pattern") in ("graycode", "graycode_inverse", "color_spectrum", "phase_shift"):
        shot["pattern"] = "checker_8px"
    return shot


_UNRENDERABLE = {*RECIPE_FILES, *IMAGE_FILES, "pat_random.yaml", "no_such_pattern", "x.png"} - {"pat_uniform.yaml"}


def clean(case: Case) -> Case:
    """``case`` with its references to garbage side files (and missing ones) made good: the
    validate fuzz sees those; a render candidate should mostly be valid."""
    doc = copy.deepcopy(case[0])
    for path in node_paths(doc):
        try:
            parent, value = _get(doc, path[:-1]), _get(doc, path)
        except (KeyError, IndexError, TypeError):
            continue
        if isinstance(value, str) and value in _UNRENDERABLE:
            parent[path[-1]] = "noise_4px"
        elif path[-1] == "file" and isinstance(value, str) and value != "tetra.obj":
            parent[path[-1]] = "tetra.obj"
    return doc, case[1]


def render_cases() -> st.SearchStrategy[Case]:
    """Candidates for the render fuzz: shrunk shipped scenes (as shrunk, or with one edit), and
    schema documents (as built, or with one edit). Most are valid; the caller skips the rest."""
    shrunk = st.sampled_from(sorted(SHIPPED)).map(lambda name: (shrink(SHIPPED[name]), {}))
    return st.one_of(
        shrunk,
        shrunk.flatmap(lambda c: mutated(c, max_mutations=1)),
        schema_cases().map(clean),
        schema_cases().map(clean),
        schema_cases().map(clean).flatmap(lambda c: mutated(c, max_mutations=1)),
    )


# --------------------------------------------------------------------------------------------
# Running


def write_case(case: Case, folder: Path) -> Path:
    """Write the document (plain data, or YAML bytes as they are) as ``folder/scene.yaml`` and its
    side files beside it; return its path."""
    doc, files = case
    folder.mkdir(parents=True, exist_ok=True)
    for name, data in files.items():
        (folder / name).write_bytes(data)
    path = folder / "scene.yaml"
    if isinstance(doc, bytes):
        path.write_bytes(doc)
        return path
    dumper = getattr(yaml, "CSafeDumper", yaml.SafeDumper)  # libyaml: the same YAML, several times faster
    path.write_text(yaml.dump(doc, Dumper=dumper, allow_unicode=True, sort_keys=False), encoding="utf-8")
    return path


def run_cli(argv: list[str]) -> tuple[int, str, str]:
    """``generator.cli.app.main(argv)`` in this process: (exit status, stdout, stderr).

    An exception (what a user would see as a traceback) propagates to the caller."""
    from generator.cli import app

    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = app.main(argv)
    return code, out.getvalue(), err.getvalue()


def one_error_line(err: str) -> bool:
    """stderr ends in exactly one ``error: ...`` line, the message on that one line."""
    lines = err.splitlines()
    return bool(lines) and lines[-1].startswith("error: ") and sum(x.startswith("error:") for x in lines) == 1 \
        and "Traceback" not in err
