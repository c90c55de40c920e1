"""The Mitsuba work of a plan's jobs: the scenes (one per lighting condition), a render unit's
radiance and a camera's truth. Mitsuba comes in as the ``mi, dr`` arguments (render.backend).

A turntable lit from the room has one condition per step (its shots' ``room``: the lights,
projector and static objects turned into the orbit frame), so its scenes are rebuilt per step
rather than moved in place with ``mi.traverse``: a build of scenes/turntable_lit.yaml's scene
takes 0.02–0.11 s against 38–70 s for one of its 1360×904, 64 spp renders (llvm_ad_rgb, 2
cores), so moving would save under 0.3 %. Only the latest few per-step scenes are kept."""

from __future__ import annotations

import ctypes
import ctypes.util
from dataclasses import replace

import numpy as np

from generator.cameras.acquisition import camera_rooms
from generator.cameras.camera import PinholeCamera
from generator.cameras.distortion import distorted_sample_positions, oversampled_camera, resample_to_distorted
from generator.cameras.projector import projector_texture
from generator.pipeline.pattern_cache import mono
from generator.pipeline.plan import Plan
from generator.render import subsurface
from generator.render.image import render_image
from generator.render.scene import build_scene, load_sensor, set_projector_texture
from generator.truth.cast import cast_truth
from generator.truth.layers import truth_outputs


def _libc_malloc_trim():
    """glibc's ``malloc_trim`` (None elsewhere: musl, macOS, Windows return freed memory themselves
    or have no such call)."""
    try:
        return ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6").malloc_trim
    except (OSError, AttributeError):
        return None


_MALLOC_TRIM = _libc_malloc_trim()


def release_memory(dr) -> None:
    """Give the memory a job freed back to the system, so the next job starts from the same
    footprint: drjit's cache of freed buffers (``dr.flush_malloc_cache``) and glibc's free heap
    (``malloc_trim``; numpy's arrays of a camera are below glibc's mmap threshold, so freed ones
    stay in the heap otherwise). Values are untouched; bench/bench_overhead.py measures the RSS."""
    dr.flush_malloc_cache()
    if _MALLOC_TRIM is not None:
        _MALLOC_TRIM(0)


# Scenes of turntable steps (a condition with a room) kept at once: a step's truth and its
# shots come in runs, so two suffice; older ones are dropped to bound the memory.
KEEP_TURNED = 2


class MitsubaScenes:
    """The Mitsuba scenes of a plan, one per lighting condition (built once; a turntable step lit
    from the room is a condition of its own, and only the latest KEEP_TURNED of those are kept),
    with the projector texture of the unit being rendered set in place."""

    def __init__(self, plan: Plan, mi, dr):
        self.plan, self.mi, self.dr = plan, mi, dr
        self.scenes: dict[tuple, object] = {}
        self.current: dict[tuple, tuple] = {}  # condition → the pattern frames its texture shows
        self.traversals: dict = {}  # lives as long as `scenes`, so the ids it is keyed by stay unique
        self.positions: dict[str, np.ndarray] = {}  # camera id → its distorted sample positions
        self.rooms = camera_rooms(plan.scene)  # turntable camera id → its step's RoomTurn
        self.turned: list[tuple] = []  # conditions with a room, oldest first
        self.kernels = subsurface.scene_kernels(plan.scene)  # label → diffusion kernel, radius
        self.surfaces: dict[str, tuple] = {}  # camera id → its rendered pixels' surface (latest few)

    def _forget(self, condition: tuple) -> None:
        """Drop a scene and what is keyed by it (its traversal, by id, goes with it)."""
        scene = self.scenes.pop(condition)
        self.traversals.pop(id(scene), None)
        self.current.pop(condition, None)

    def _texture(self, unit) -> np.ndarray:
        """The projector texture of a unit: its frame, or one monochrome frame per channel."""
        shot, patterns = unit[0], self.plan.patterns
        p = next(p for p in self.plan.scene.projectors if p.id == shot.projector)
        if len(unit) == 1:
            image = patterns.image(shot)
        else:
            frames = [mono(patterns.image(s)) for s in unit]
            frames += [np.zeros_like(frames[0])] * (3 - len(frames))
            image = np.stack(frames, axis=-1)
        return projector_texture(image, p.fill_factor)

    def get(self, unit=None, objects: tuple[str, ...] | None = None, room=None):
        """The scene of a unit's condition with its projector frame(s) set; without a unit, the
        scene without lights and projector that sees ``objects`` (None: all), with the static
        objects placed for turntable step ``room`` (a RoomTurn, or None), for truth."""
        plan, mi, dr = self.plan, self.mi, self.dr
        shot = unit[0] if unit else None
        condition = shot.condition if shot is not None else ((), None, objects, room)
        texture, key = None, None
        if shot is not None and shot.projector is not None:
            texture = self._texture(unit)
            key = tuple((s.pattern, s.frame.index) for s in unit)
        if condition not in self.scenes:
            if condition[3] is not None:
                self.turned.append(condition)
                while len(self.turned) > KEEP_TURNED:
                    self._forget(self.turned.pop(0))
            proj = (shot.projector, plan.projectors[shot.projector], texture) if texture is not None else None
            self.scenes[condition] = build_scene(mi, dr, plan.scene, plan.geometry, lights=list(condition[0]),
                                                 projector=proj, objects=condition[2], room=condition[3])
        elif texture is not None and self.current.get(condition) != key:
            set_projector_texture(mi, self.scenes[condition], shot.projector, texture, self.traversals)
        if texture is not None:
            self.current[condition] = key
        return self.scenes[condition]


def rendered_camera(plan: Plan, camera_id: str) -> PinholeCamera:
    """The pinhole camera Mitsuba renders for ``camera_id``: the camera itself, or for a camera
    with lens distortion the oversampled pinhole covering its whole distorted frame
    (generator.cameras.distortion.oversampled_camera, ``sensor.oversample`` times finer)."""
    cam = plan.cameras[camera_id]
    if cam.distortion is None:
        return cam
    K_over, (w, h) = oversampled_camera(cam.K, cam.width, cam.height, cam.distortion,
                                        plan.sensors[camera_id].oversample)
    return replace(cam, width=w, height=h, K=K_over, distortion=None)


# Cameras whose rendered pixels' surface points (for the subsurface diffusion) are kept at once:
# a camera's shots come in runs, and one camera of 1360×904 holds about 25 MB.
KEEP_SURFACES = 2


def _surface(plan: Plan, scenes: MitsubaScenes, camera_id: str, pinhole: PinholeCamera) -> tuple:
    """(position, labels, areas) of the pixels Mitsuba renders for ``camera_id`` (``pinhole``):
    ray-cast as its truth is, in the truth's scene of the objects it sees."""
    if camera_id not in scenes.surfaces:
        mi_scene = scenes.get(None, plan.objects_in_view(camera_id), scenes.rooms.get(camera_id))
        maps = cast_truth(scenes.mi, scenes.dr, mi_scene, pinhole, len(plan.scene.objects))
        areas = subsurface.pixel_areas(maps["depth"], maps["normal_camera"], pinhole.K)
        while len(scenes.surfaces) >= KEEP_SURFACES:
            scenes.surfaces.pop(next(iter(scenes.surfaces)))
        scenes.surfaces[camera_id] = (maps["position"], maps["objects"], areas)
    return scenes.surfaces[camera_id]


def diffuse_subsurface(plan: Plan, scenes: MitsubaScenes, camera_id: str, pinhole: PinholeCamera,
                       image: np.ndarray) -> np.ndarray:
    """``image`` (rendered for ``pinhole``) with the subsurface diffusion of the objects whose
    material has ``subsurface_model: diffusion`` (generator.render.subsurface); unchanged if none."""
    if not scenes.kernels:
        return image
    position, labels, areas = _surface(plan, scenes, camera_id, pinhole)
    seen = {k: v for k, v in scenes.kernels.items() if np.any(labels == k)}
    if not seen:
        return image
    kernels = {label: kernel for label, (kernel, _) in seen.items()}
    radius = subsurface.window({label: r for label, (_, r) in seen.items()}, areas, labels)
    return subsurface.diffuse(scenes.mi, scenes.dr, image, position, labels, areas, kernels, radius)


def render_unit(plan: Plan, scenes: MitsubaScenes, unit) -> np.ndarray:
    """(H, W, 3) float32 linear radiance of one render unit, with the subsurface diffusion of
    ``subsurface_model: diffusion`` materials applied (:func:`diffuse_subsurface`).

    A camera with lens distortion is rendered as an oversampled pinhole image covering the whole
    distorted frame (:func:`rendered_camera`), then resampled exactly into the distorted pixels
    (area average of oversample² sub-positions per pixel, each undistorted exactly:
    generator.cameras.distortion).
    """
    first = unit[0]
    s = plan.scene.render
    cam, pinhole = plan.cameras[first.camera], rendered_camera(plan, first.camera)
    sensor = load_sensor(scenes.mi, scenes.dr, pinhole, s.spp, s.sampler)
    image = render_image(scenes.mi, scenes.get(unit), sensor, s.spp, plan.seeds[first.id])
    del sensor  # its film and sampler state: released with the drjit cache below
    image = diffuse_subsurface(plan, scenes, first.camera, pinhole, image)
    release_memory(scenes.dr)
    if cam.distortion is None:
        return image
    factor, size = plan.sensors[cam.id].oversample, (cam.width, cam.height)
    if cam.id not in scenes.positions:
        scenes.positions[cam.id] = distorted_sample_positions(pinhole.K, cam.K, cam.distortion, size, factor)
    return resample_to_distorted(image, pinhole.K, cam.K, cam.distortion, size, factor,
                                 positions=scenes.positions[cam.id]).astype(np.float32)


def camera_truth(plan: Plan, scenes: MitsubaScenes, camera_id: str, layers: dict[str, str]) -> list:
    """Ray-cast the truth of one camera into ``layers`` (truth.layers.truth_outputs), in the
    scene of the objects it sees (a rectified camera: those its original sees). A turntable
    camera lit from the room sees the room at its step: static objects, point lights and the
    projector (unless it follows the objects) turned into the orbit frame (RoomTurn)."""
    cam = plan.cameras[camera_id]
    room = scenes.rooms.get(camera_id)
    mi_scene = scenes.get(None, plan.objects_in_view(camera_id), room)
    projectors, point_lights = plan.projectors, plan.point_lights
    if room is not None:
        point_lights = {lid: room.point(position) for lid, position in point_lights.items()}
        if room.projector:
            projectors = {pid: room.pose(proj) for pid, proj in projectors.items()}
    outputs = truth_outputs(scenes.mi, scenes.dr, mi_scene, cam, len(plan.scene.objects), projectors,
                            point_lights, layers)
    release_memory(scenes.dr)
    return outputs
