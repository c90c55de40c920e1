# The benchmark's synthetic focus sequence: 20 images of the plaster objects from one station
# with the focus stepped through the objects' depth range, plus an all-in-focus pinhole
# reference with its depth — once with a fixed principal distance, once with focus breathing
# (the principal distance follows the image distance v = f·s/(s − f), so every image has its
# own K in cameras/<id>.json). The lens: 50 mm at f/2.8 on the benchmark camera (1360×904,
# principal distance 2909.1 px, i.e. 17.19 µm pixels on the scaled sensor).
# Ground truth per image: truth/<camera>/coc.exr — circle-of-confusion diameter in pixels
# (channel coc) and its signed version (coc_signed, + behind the sharp plane), from the exact
# depth: c = A·f_px·(1/s − 1/z) with A = f/N (docs/conventions.md).
name: focus-sequence
objects:
  - {id: table, shape: plane, center: [0.0, 0.05, 0.0], size: [1.2, 0.9]}
  - {id: dome, shape: sphere, center: [0.07, 0.04, 0.06], radius: 0.06}
  - {id: block, shape: box, center: [-0.11, 0.07, 0.05], size: [0.10, 0.08, 0.10], rotation: [0, 0, 25]}
  - {id: column, shape: cylinder, center: [0.0, 0.16, 0.08], radius: 0.035, height: 0.16}
  - {id: protruding_sine, shape: protruding_sine, position: [0.10, -0.16, 0.0], rotation: [0, 0, 5]}
lights:
  - {id: key, type: point, position: [0.6, -0.8, 1.6], intensity: 8.0}
  - {id: room, type: ambient, radiance: 0.05, visible: false}
projectors:
  - id: lcd
    intrinsics: {width: 1024, height: 768, fx: 1950.0, fy: 1950.0, cx: 511.5, cy: 383.5}
    pose: {position: [0.35, -1.1, 1.05], look_at: [0.0, 0.02, 0.05]}
    pattern: speckle_jennings
    brightness: 3.0
acquisition:
  - &focus
    id: focus
    type: focus_sequence
    intrinsics: {preset: isprs_benchmark}
    pose: {position: [0.0, -0.75, 0.45], look_at: [0.0, 0.05, 0.05]}
    focal_mm: 50.0
    f_number: 2.8
    pixel_pitch_um: 17.19
    near: 0.70
    far: 1.05
    count: 20
    spacing: depth
    shots:
      - {id: texture, projector: lcd, lights: [room]}
  - <<: *focus
    id: focus_breathing
    breathing: true
render: {spp: 64, max_depth: 3, seed: 0}
