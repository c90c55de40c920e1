# Structured light: the benchmark's coded-light capture (ISPRS WG III/2, seed 000 "Structured Light").
#
# A plaster ball and the protruding-sine test article (study seed 003, article (c)) on a
# plaster table, lit by the benchmark's 1024×768 LCD projector standing 0.3 m to the right of
# a stereo pair of benchmark cameras (1360×904, principal distance 2909.1 px). The projector
# plays two coded sequences with every point light and the room light off, so that it is the
# only source:
#
# - `graycode_inverse`: 10 column + 9 row Gray-code bit images (finest column stripes 1 px,
#   finest row stripes 2 px), each followed by its inverse, columns first, most significant
#   bit first (OpenCV's GrayCodePattern order), then a white and a black reference image:
#   40 shots per camera, ids `<camera>__graycode_inverse_col_03`, `..._col_03_inv`, …,
#   `..._white`, `..._black`. Decode a bit as regular > inverse; the row code of projector
#   row v is v // 2 (the manifest's `shots[].projector` gives pattern, frame, index, bit,
#   axis and inverse of every shot).
# - `color_spectrum`: the benchmark's colour-spectrum stripes S_R, S_G, S_B with n = 2^k − 1
#   stripes, k = 1 … 10 along columns and 1 … 9 along rows: 19 shots per camera.
# - `lit`: one reference image per camera under the key light and the room light, projector off.
#
# Ground truth per camera holds `projector_lcd_uv.exr` (the projector pixel lighting each
# camera pixel centre, NaN where the projector does not reach) and `shadow_lcd.png`, which a
# decoder's output is compared with. Renders are linear in the EXR images; the PNGs of one
# camera's sequence share one exposure (manifest `exposure`), as a real capture does, so a
# frame and its inverse compare directly in the PNGs too.
#
# A full render is 2 × 60 shots at 1360×904 and 16 spp (raise with --spp 64 for cleaner bit
# images); preview it with `plasterbench render scenes/structured_light.yaml
# --resolution-scale 0.25 --spp 4`. max_depth 3 keeps one interreflection between the ball
# and the table, as a real capture has; use max_depth 2 for direct light only.
name: structured-light
description: Gray-code and colour-spectrum sequences of the LCD projector on plaster, stereo pair
objects:
  - {id: table, shape: plane, center: [0.0, 0.05, 0.0], normal: [0.0, 0.0, 1.0], size: [1.2, 0.9]}
  - {id: ball, shape: sphere, center: [-0.07, 0.04, 0.07], radius: 0.07}
  - {id: protruding_sine, shape: protruding_sine, position: [0.08, -0.03, 0.0], rotation: [0, 0, 10]}
lights:
  - {id: key, type: point, position: [0.6, -0.8, 1.6], intensity: 8.0}
  - {id: room, type: ambient, radiance: 0.05}
projectors:
  - id: lcd
    # 1024×768 LCD, throw ratio 1.76 (principal distance 1800 px): a 0.84 m × 0.63 m image
    # (perpendicular to its axis) 1.47 m away at the table centre, covering the cameras' views.
    intrinsics: {width: 1024, height: 768, fx: 1800.0, fy: 1800.0, cx: 511.5, cy: 383.5}
    pose: {position: [0.3, -1.12, 0.9], look_at: [0.0, 0.02, 0.03]}
    pattern: graycode_inverse
    # A white texel gives π·1.5/1.47² ≈ 2.2 W/m² (perpendicular) at the table centre, what
    # the key light gives there (8 W/sr at 1.89 m).
    brightness: 1.5
    filter: nearest
cameras:
  - id: left
    intrinsics: {preset: isprs_benchmark}
    pose: {position: [-0.12, -1.19, 0.85], look_at: [0.0, 0.02, 0.03]}
  - id: right
    intrinsics: {preset: isprs_benchmark}
    pose: {position: [0.12, -1.19, 0.85], look_at: [0.0, 0.02, 0.03]}
shots:
  - {id: graycode, projector: lcd, pattern: graycode_inverse, lights: []}
  - {id: spectrum, projector: lcd, pattern: color_spectrum, lights: []}
  - {id: lit, lights: [key, room]}
render: {spp: 16, max_depth: 3, seed: 0}
