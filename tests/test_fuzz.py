"""Property-based: random scene documents never end in a traceback — valid, or a clear error (2)."""

from __future__ import annotations

import copy
import math

import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from generator.cli import app as cli

from .conftest import SCENES

BASE = yaml.safe_load((SCENES / "sphere_on_plane.yaml").read_text())

WEIRD = st.one_of(
    st.none(), st.booleans(), st.integers(-10**12, 10**12), st.just(0), st.just(-1),
    st.floats(allow_nan=True, allow_infinity=True), st.just(math.nan), st.just(math.inf), st.just(1e300),
    st.text(max_size=8), st.just(""), st.lists(st.floats(-1e3, 1e3), max_size=5),
    st.dictionaries(st.text(max_size=5), st.integers(), max_size=3), st.just([0.0, 0.0, 0.0]),
)


def _paths(node, prefix=()):
    yield prefix
    if isinstance(node, dict):
        for k, v in node.items():
            yield from _paths(v, prefix + (k,))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            yield from _paths(v, prefix + (i,))


ALL_PATHS = [p for p in _paths(BASE) if p]


@st.composite
def scenes(draw):
    doc = copy.deepcopy(BASE)
    for _ in range(draw(st.integers(1, 3))):
        path = draw(st.sampled_from(ALL_PATHS))
        node = doc
        try:
            for key in path[:-1]:
                node = node[key]
            if draw(st.booleans()) and isinstance(node, dict):
                node.pop(path[-1], None)  # a missing key
            else:
                node[path[-1]] = draw(WEIRD)
        except (KeyError, IndexError, TypeError):
            pass  # an earlier change removed or replaced this part
    # degenerate geometry the schema must catch
    extra = draw(st.sampled_from(["none", "zero_radius", "look_at_is_position", "camera_inside", "huge"]))
    if extra == "zero_radius" and isinstance(doc.get("objects"), list) and doc["objects"] \
            and isinstance(doc["objects"][0], dict):
        doc["objects"][0]["radius"] = 0.0
    elif extra == "look_at_is_position":
        doc["cameras"] = [{"id": "c", "intrinsics": {"width": 8, "height": 6, "fx": 8.0, "fy": 8.0, "cx": 3.5,
                                                      "cy": 2.5},
                           "pose": {"position": [0, 0, 1], "look_at": [0, 0, 1]}}]
    elif extra == "camera_inside":  # inside the ball: a legal, if odd, render
        doc["cameras"] = [{"id": "c", "intrinsics": {"width": 8, "height": 6, "fx": 8.0, "fy": 8.0, "cx": 3.5,
                                                      "cy": 2.5},
                           "pose": {"position": [0, 0, 0.1], "look_at": [0, 1, 0.1]}}]
    elif extra == "huge":
        doc["cameras"] = [{"id": "c", "intrinsics": {"width": 10**9, "height": 10**9, "fx": 8.0, "fy": 8.0,
                                                      "cx": 3.5, "cy": 2.5},
                           "pose": {"position": [0, -1, 1], "look_at": [0, 0, 0]}}]
    return doc


def test_too_large_a_render_is_refused_up_front(tmp_path, capsys):
    doc = copy.deepcopy(BASE)
    doc["cameras"][0]["intrinsics"].update(width=65536, height=65536)
    path = tmp_path / "scene.yaml"
    path.write_text(yaml.safe_dump(doc))
    assert cli.main(["render", str(path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert "camera 'cam0' (65536×65536 px) needs about" in err and "GiB is available" in err
    assert not (tmp_path / "out").exists()


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(doc=scenes())
def test_validate_never_tracebacks(doc, tmp_path_factory):
    path = tmp_path_factory.mktemp("fuzz") / "scene.yaml"
    path.write_text(yaml.safe_dump(doc))
    assert cli.main(["validate", str(path)]) in (0, 2)


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(doc=scenes())
def test_render_never_tracebacks(doc, tmp_path_factory, mitsuba):
    tmp = tmp_path_factory.mktemp("fuzzr")
    path = tmp / "scene.yaml"
    path.write_text(yaml.safe_dump(doc))
    code = cli.main(["render", str(path), "--out", str(tmp / "out"), "--spp", "4", "--resolution-scale", "0.1",
                     "--quiet"])
    assert code in (0, 2)
