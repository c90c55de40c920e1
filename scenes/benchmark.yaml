# The default scene: the ISPRS WG III/2 surface-reconstruction benchmark, synthesised.
#
# A plaster table with objects mixing curved and piecewise-planar surfaces with moderate
# occlusions (a dome, a block, a column, a cone, a ring and the three test articles of the
# texture-photogrammetry study), five reference spheres for registration, the benchmark's LCD
# projector (1024×768) with the 23 texture patterns, three slide-projector lights and the room
# light, and every camera network of the benchmark with its camera (1360×904, principal
# distance 2909.1 px, principal point (748.4, 408.7)):
#
#   reference   one view: speckle, key-lit, the 10 + 9 Gray code and colour spectrum   (42 images)
#   robot       13 robot-arm stations, speckle and key-lit                             (26)
#   rail        linear motion, 11 stations × 23 textures                               (253)
#   narrow      convergent triplet 10 cm + 10 cm × 23 textures, rectified pairs        (69)
#   wide        convergent triplet 1 m + 0.5 m × 23 textures, rectified pairs          (69)
#   photometric the 3 light positions, projector off                                   (3)
#   turntable   40 × 9° under the room light, no texture, exact silhouettes            (40)
#
# Full set: `plasterbench render` (about an hour on 2 cores at 64 spp). `make demo` renders a
# preview (`plasterbench render --preview`: quarter resolution, 16 spp) in a few minutes.
# Shot ids: <camera>__<pattern or group>; cameras: <block>_<nn|left|center|top>.
name: benchmark
description: ISPRS WG III/2-like plaster table with every acquisition design of the benchmark
objects:
  - {id: table, shape: plane, center: [0.0, 0.05, 0.0], normal: [0.0, 0.0, 1.0], size: [1.2, 0.9]}
  - {id: dome, shape: sphere, center: [0.07, 0.04, 0.06], radius: 0.06}
  - {id: block, shape: box, center: [-0.11, 0.07, 0.05], size: [0.10, 0.08, 0.10], rotation: [0, 0, 25]}
  - {id: column, shape: cylinder, center: [0.0, 0.16, 0.08], radius: 0.035, height: 0.16}
  - {id: cone, shape: cone, center: [0.18, -0.04, 0.0], radius: 0.045, height: 0.11}
  - {id: ring, shape: torus, center: [-0.03, -0.11, 0.018], major_radius: 0.05, minor_radius: 0.018}
  - {id: gentle_sine, shape: gentle_sine, position: [-0.21, -0.06, 0.0], rotation: [0, 0, 80]}
  - {id: angular_planes, shape: angular_planes, position: [0.17, 0.13, 0.0], rotation: [0, 0, -10]}
  - {id: protruding_sine, shape: protruding_sine, position: [0.10, -0.16, 0.0], rotation: [0, 0, 5]}
  # the five reference spheres the benchmark registered its scans with
  - {id: ref_sphere_1, shape: sphere, center: [-0.30, -0.22, 0.02], radius: 0.02}
  - {id: ref_sphere_2, shape: sphere, center: [0.32, -0.22, 0.02], radius: 0.02}
  - {id: ref_sphere_3, shape: sphere, center: [-0.32, 0.30, 0.02], radius: 0.02}
  - {id: ref_sphere_4, shape: sphere, center: [0.30, 0.32, 0.02], radius: 0.02}
  - {id: ref_sphere_5, shape: sphere, center: [0.00, 0.40, 0.02], radius: 0.02}
lights:
  # the slide projector at its three positions (point lights), and the room light
  - {id: key, type: point, position: [0.6, -0.8, 1.6], intensity: 8.0}
  - {id: light_2, type: point, position: [-0.7, -0.7, 1.5], intensity: 8.0}
  - {id: light_3, type: point, position: [0.1, 0.9, 1.6], intensity: 8.0}
  - {id: room, type: ambient, radiance: 0.05, visible: false}  # a dark laboratory
projectors:
  - id: lcd
    intrinsics: {width: 1024, height: 768, fx: 1950.0, fy: 1950.0, cx: 511.5, cy: 383.5}
    pose: {position: [0.35, -1.1, 1.05], look_at: [0.0, 0.02, 0.05]}
    pattern: speckle_jennings
    brightness: 3.0
acquisition:
  - id: reference
    type: stations
    intrinsics: {preset: isprs_benchmark}
    poses:
      - {position: [0.0, -1.2, 0.85], look_at: [0.0, 0.02, 0.05]}
    shots:
      - {id: texture, projector: lcd, lights: [room]}
      - {id: lit, lights: [key, room]}
      - {id: graycode, projector: lcd, pattern: graycode, lights: []}
      - {id: spectrum, projector: lcd, pattern: color_spectrum, lights: []}
  - id: robot
    type: stations
    intrinsics: {preset: isprs_benchmark}
    pairs: true
    poses:
      - {position: [-1.065, -0.595, 0.818], look_at: [0.0, 0.02, 0.05]}
      - {position: [-0.851, -0.694, 0.982], look_at: [0.0, 0.02, 0.05]}
      - {position: [-0.790, -0.922, 0.818], look_at: [0.0, 0.02, 0.05]}
      - {position: [-0.555, -0.942, 0.982], look_at: [0.0, 0.02, 0.05]}
      - {position: [-0.421, -1.136, 0.818], look_at: [0.0, 0.02, 0.05]}
      - {position: [-0.193, -1.074, 0.982], look_at: [0.0, 0.02, 0.05]}
      - {position: [0.000, -1.210, 0.818], look_at: [0.0, 0.02, 0.05]}
      - {position: [0.193, -1.074, 0.982], look_at: [0.0, 0.02, 0.05]}
      - {position: [0.421, -1.136, 0.818], look_at: [0.0, 0.02, 0.05]}
      - {position: [0.555, -0.942, 0.982], look_at: [0.0, 0.02, 0.05]}
      - {position: [0.790, -0.922, 0.818], look_at: [0.0, 0.02, 0.05]}
      - {position: [0.851, -0.694, 0.982], look_at: [0.0, 0.02, 0.05]}
      - {position: [1.065, -0.595, 0.818], look_at: [0.0, 0.02, 0.05]}
    shots:
      - {id: texture, projector: lcd, lights: [room]}
      - {id: lit, lights: [key, room]}
  - id: rail
    type: linear
    intrinsics: {preset: isprs_benchmark}
    start: {position: [-0.25, -1.2, 0.85], look_at: [-0.25, 0.02, 0.05]}
    step: 0.05
    count: 11
    pairs: true
    shots:
      - &textures
        id: textures
        projector: lcd
        lights: [room]
        patterns: [speckle_jennings, speckle_fine, speckle_coarse, speckle_xcoarse, speckle_sparse,
                   speckle_dense, speckle_small_dots, speckle_large_dots, speckle_positive, speckle_offset2,
                   speckle_binary, noise_1px, noise_2px, noise_4px, noise_8px, noise_16px, noise_binary_2px,
                   noise_4px_blur, noise_smooth, noise_color_4px, color_stripes_n63, sine_col_16px, checker_8px]
  - id: narrow
    type: triplet
    intrinsics: {preset: isprs_benchmark}
    baselines: [0.10, 0.10]
    center: {position: [0.0, -1.2, 0.85], look_at: [0.0, 0.02, 0.05]}
    shots: [*textures]
  - id: wide
    type: triplet
    intrinsics: {preset: isprs_benchmark}
    baselines: [1.0, 0.5]
    center: {position: [0.5, -1.15, 0.85], look_at: [0.0, 0.02, 0.05]}
    shots: [*textures]
  - id: photometric
    type: photometric
    intrinsics: {preset: isprs_benchmark}
    pose: {position: [0.0, -1.2, 0.85], look_at: [0.0, 0.02, 0.05]}
    lights: [key, light_2, light_3]
  - id: turntable
    type: turntable
    intrinsics: {preset: isprs_benchmark}
    camera: {position: [0.0, -1.25, 0.65], look_at: [0.0, 0.02, 0.05]}
    axis_point: [0.0, 0.02, 0.0]
    steps: 40
    step_deg: 9.0
    objects: [dome, block, column, cone, ring, gentle_sine, angular_planes, protruding_sine, ref_sphere_1,
              ref_sphere_2, ref_sphere_3, ref_sphere_4, ref_sphere_5]
render: {spp: 64, max_depth: 3, seed: 0}
