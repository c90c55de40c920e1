"""Property-based: no scene document ends in a traceback — it is valid (exit 0), or one clear
error line (exit 2). The documents come from tests/fuzz_strategies.py (every section and block
type of the schema, mutations of every shipped scene), derandomized so that CI is stable;
bench/fuzz.py runs thousands more. Every bug the fuzzing found is pinned below by name."""

from __future__ import annotations

import collections
import copy

import pytest
import yaml
from hypothesis import HealthCheck, Phase, given, settings

from generator import api
from generator.errors import UserError
from generator.scene.patterns import load_pattern

from . import fuzz_strategies as fs
from .conftest import SCENES

BASE = yaml.safe_load((SCENES / "sphere_on_plane.yaml").read_text())
STRUCTURED = yaml.safe_load((SCENES / "structured_light.yaml").read_text())
BENCHMARK = yaml.safe_load((SCENES / "benchmark.yaml").read_text())

FUZZ = dict(derandomize=True, database=None, deadline=None, phases=[Phase.generate],
            suppress_health_check=list(HealthCheck))
BLOCK_TYPES = {"stations", "linear", "triplet", "turntable", "photometric", "baseline_sweep", "distance_sweep",
               "panorama_steps", "focus_sequence"}
SHAPES = {"sphere", "plane", "box", "cylinder", "cone", "torus", "mesh", "gentle_sine", "protruding_sine",
          "angular_planes"}


def validate(doc, tmp_path, files=None) -> tuple[int, str]:
    """(exit status, stderr) of `plasterbench validate` on ``doc``; stderr must be one error line."""
    path = fs.write_case((doc, files or {}), tmp_path)
    code, _, err = fs.run_cli(["validate", str(path)])
    assert code in (0, 2)
    if code == 2:
        assert fs.one_error_line(err), err
    return code, err.strip().removeprefix(f"error: {path}: ")


def test_too_large_a_render_is_refused_up_front(tmp_path, capsys):
    doc = copy.deepcopy(BASE)
    doc["cameras"][0]["intrinsics"].update(width=65536, height=65536)
    path = fs.write_case((doc, {}), tmp_path)
    code, _, err = fs.run_cli(["render", str(path), "--out", str(tmp_path / "out")])
    assert code == 2
    assert "camera 'cam0' (65536×65536 px) needs about" in err and "GiB is available" in err
    assert not (tmp_path / "out").exists()


# --------------------------------------------------------------------------------------------
# Named examples: the bugs fuzzing found, each once a traceback


def _projector_pattern(value):
    doc = copy.deepcopy(STRUCTURED)
    doc["projectors"][0]["pattern"] = value
    return doc


def _shot_patterns(value):
    doc = copy.deepcopy(BENCHMARK)
    doc["acquisition"][2]["shots"][0]["patterns"][3] = value  # the rail's textures, fourth one
    return doc


def _mesh_file(value):
    doc = copy.deepcopy(BASE)
    doc["objects"][0] = {"id": "m", "shape": "mesh", "file": value}
    return doc


@pytest.mark.parametrize("doc, expected", [
    # the bug: OSError [Errno 36] File name too long, looking up patterns/<300 a>.yaml
    (_projector_pattern("a" * 300), "projectors[0].pattern: a pattern name or file is too long for the file system: "
                                    "a name of 300 bytes ('aaaaaaaaaaaaaaaaaaaa'...), at most 250 (it is looked up as "
                                    "NAME.yaml)"),
    (_projector_pattern("a" * 300 + ".png"), "projectors[0].pattern: a pattern name or file is too long for the file "
                                             "system: a name of 304 bytes ('aaaaaaaaaaaaaaaaaaaa'...), at most 255"),
    (_projector_pattern("d/" * 2100 + "x.png"), "projectors[0].pattern: a pattern name or file is too long for the "
                                                "file system: 4205 bytes, at most 4096"),
    (_projector_pattern("nul\x00byte"), "projectors[0].pattern: a pattern name or file must not contain a NUL "
                                        "character"),
    (_shot_patterns("z" * 251), "acquisition[2].shots[0].patterns[3]: a pattern name or file is too long for the file "
                                "system: a name of 251 bytes ('zzzzzzzzzzzzzzzzzzzz'...), at most 250 (it is looked up "
                                "as NAME.yaml)"),
    # ValueError: embedded null byte (resolving the mesh path)
    (_mesh_file("nul\x00.obj"), "objects[0].file: a file name must not contain a NUL character"),
    (_mesh_file("m" * 300 + ".obj"), "objects[0].file: a file name is too long for the file system: a name of 304 "
                                     "bytes ('mmmmmmmmmmmmmmmmmmmm'...), at most 255"),
], ids=["long_pattern_name", "long_image_name", "long_image_path", "nul_in_pattern", "long_name_in_shot_patterns",
        "nul_in_mesh_file", "long_mesh_file"])
def test_file_names_the_file_system_refuses_are_named(doc, expected, tmp_path):
    assert validate(doc, tmp_path) == (2, expected)


def test_a_pattern_name_just_within_the_limit_is_looked_up(tmp_path):
    # 250 bytes + ".yaml" = 255: the file system takes it; the error names the shot's key, not the projector's
    code, err = validate(_shot_patterns("z" * 250), tmp_path)
    assert code == 2
    assert err.startswith("acquisition[2].shots[0].patterns[3]: unknown pattern 'zzzzzzzzz")
    assert "zzz...'" in err and "z" * 58 not in err  # the name is shortened in the message


def test_load_pattern_refuses_a_long_name_with_a_user_error():
    with pytest.raises(UserError, match="at most 250"):
        load_pattern("a" * 300)
    with pytest.raises(UserError, match="NUL"):
        load_pattern("x\x00.png")


def test_an_integer_beyond_float_range_is_an_error(tmp_path):
    # OverflowError: int too large to convert to float
    doc = copy.deepcopy(BASE)
    doc["cameras"][0]["intrinsics"]["fy"] = -(10**400)
    assert validate(doc, tmp_path) == (2, "cameras[0].intrinsics.fy: expected a finite number, got an integer of "
                                          "401 digits")


@pytest.mark.parametrize("name, data", [("empty.exr", b""), ("garbage.exr", b"\x76\x2f\x31\x01 not an exr"),
                                        ("garbage.png", b"\x89PNG\r\n\x1a\n garbage")])
def test_an_unreadable_pattern_image_is_an_error(name, data, tmp_path):
    # RuntimeError: Unable to open '.../empty.exr' for read (OpenEXR)
    code, err = validate(_projector_pattern(name), tmp_path, files={name: data})
    assert code == 2
    assert err.startswith(f"error: {tmp_path / name}: projectors[0].pattern: cannot read image: ")


def test_two_ambient_lights_on_in_one_shot_are_an_error(tmp_path):
    # RuntimeError from Mitsuba at render time: "Only one environment emitter can be specified per scene"
    doc = copy.deepcopy(BASE)
    doc["lights"].append({"id": "sky", "type": "ambient", "radiance": 0.02})
    assert validate(doc, tmp_path) == (2, "shots: ambient lights ['fill', 'sky'] would be on together, and a render "
                                          "takes one ambient light: name each shot's lights (lights: [...]) with one "
                                          "ambient light, or merge them into one (radiances add)")
    doc["shots"] = [{"id": "a", "lights": ["key", "fill"]}, {"id": "b", "lights": ["sky", "fill"]}]
    assert validate(doc, tmp_path) == (2, "shots[1].lights: ambient lights ['fill', 'sky'] would be on together, and "
                                          "a render takes one ambient light: name each shot's lights (lights: [...]) "
                                          "with one ambient light, or merge them into one (radiances add)")
    doc["shots"][1]["lights"] = ["sky"]  # one each: valid
    assert validate(doc, tmp_path)[0] == 0


@pytest.mark.parametrize("text, expected", [
    # TypeError: unhashable type: 'list' / 'dict' (the duplicate-key check of the YAML loader)
    (b"name: x\n? [a, b]\n: 1\n", "line 2: a key must be a name or a number, got a list"),
    (b"name: x\n? {a: 1}\n: 1\n", "line 2: a key must be a name or a number, got a mapping"),
    # RecursionError in PyYAML's parser
    (b"name: " + b"[" * 3000 + b"]" * 3000 + b"\n", "the YAML nests too deeply to read"),
    # the ReaderError's message has two lines ('...not allowed\n  in "<unicode string>", position 8')
    (b"name: x\nobj\x00ects: []\n", "line 2, column 4: YAML syntax error: unacceptable character #x0000: special "
                                     "characters are not allowed"),
], ids=["list_key", "mapping_key", "deep_nesting", "nul_in_yaml"])
def test_yaml_the_loader_chokes_on_is_an_error(text, expected, tmp_path):
    assert validate(text, tmp_path) == (2, expected)


def test_an_unknown_key_with_a_newline_stays_on_one_line(tmp_path):
    # the message printed the key raw: two lines on stderr
    doc = copy.deepcopy(BASE)
    doc["render"]["new\nline"] = 1
    assert validate(doc, tmp_path) == (2, "render: unknown key 'new\\nline'; allowed keys: spp, max_depth, seed, "
                                          "sampler, pack_channels")


def test_list_types_are_named_plainly(tmp_path):
    # was "expected a list of mapping or a mapping or a mapping ..." and "a list of list of 2 numberss"
    doc = copy.deepcopy(BASE)
    doc["objects"] = "ball"
    assert validate(doc, tmp_path) == (2, "objects: expected a list of mappings, got 'ball'")
    doc = copy.deepcopy(BASE)
    doc["objects"].append({"id": "ap", "shape": "angular_planes", "profile": "steep"})
    assert validate(doc, tmp_path) == (2, "objects[2].profile: expected a list, each item a list of 2 numbers, "
                                          "got 'steep'")


# --------------------------------------------------------------------------------------------
# The fuzz: a few hundred documents through validate, a dozen valid ones through render


def _kinds(doc) -> set[str]:
    """What a valid document exercises: its block types and object shapes (and a few options)."""
    out = set()
    if not isinstance(doc, dict):  # YAML text
        return out
    for block in doc.get("acquisition") or []:
        out.add(f"block:{block['type']}")
    for obj in doc.get("objects") or []:
        out.add(f"shape:{obj['shape']}")
    text = str(doc)
    out.update(f"has:{key}" for key in ("sensor", "lens", "projectors", "shots") if f"'{key}'" in text)
    return out


def test_validate_never_tracebacks(tmp_path):
    counts: collections.Counter = collections.Counter()
    seen: set[str] = set()

    @settings(max_examples=900, **FUZZ)
    @given(case=fs.validate_cases())
    def check(case):
        counts["documents"] += 1
        path = fs.write_case(case, tmp_path / str(counts["documents"]))
        code, _, err = fs.run_cli(["validate", str(path)])
        assert code in (0, 2)
        if code == 2:
            assert fs.one_error_line(err), err
            try:  # the kinds of a malformed document may not be readable
                kinds = _kinds(case[0])
            except (TypeError, KeyError, AttributeError):
                kinds = []
            for kind in kinds:
                refused.setdefault(kind, err.strip().splitlines()[-1])
        else:
            seen.update(_kinds(case[0]))
        counts[code] += 1

    refused: dict[str, str] = {}
    check()
    assert counts["documents"] == 900
    # both outcomes are common, and the valid ones reach every block type and shape (900 cases:
    # with 300, and in the whole suite after a schema field was added with 600, a kind was
    # sometimes left without a valid one: the draws are derandomized, yet they differ between a
    # run of this file alone and one after the other test files — not explained)
    assert counts[0] >= 90 and counts[2] >= 450, counts
    expected = {f"block:{b}" for b in BLOCK_TYPES} | {f"shape:{s}" for s in SHAPES}
    assert expected <= seen, {kind: refused.get(kind) for kind in sorted(expected - seen)}


def test_render_never_tracebacks(tmp_path, mitsuba):
    rendered: list[str] = []
    counts: collections.Counter = collections.Counter()
    seen: set[frozenset] = set()

    @settings(max_examples=200, **FUZZ)
    @given(case=fs.render_cases())
    def check(case):
        if len(rendered) >= 12:
            return
        counts["candidates"] += 1
        folder = tmp_path / str(counts["candidates"])
        path = fs.write_case(case, folder)
        try:
            plan = api.plan(path, spp=4, resolution_scale=0.05)
            api.validate(path)
        except UserError:
            return
        if len(plan.shots) > 6 or any(c.width * c.height > 160 * 120 for c in plan.cameras.values()):
            return
        kinds = frozenset(_kinds(case[0]))
        if kinds in seen:  # a dozen renders: each of another kind
            return
        seen.add(kinds)
        code, _, err = fs.run_cli(["render", str(path), "--out", str(folder / "out"), "--spp", "4",
                                   "--resolution-scale", "0.05", "--quiet", "--no-report"])
        assert code == 0, err  # validate said it is valid: it renders
        ds = api.open_dataset(folder / "out")
        assert ds.manifest.complete
        assert ds.verify() == []
        assert {s.id for s in ds.shots} >= {s.id for s in plan.shots}
        rendered.append(str(path))

    check()
    assert len(rendered) == 12, counts
