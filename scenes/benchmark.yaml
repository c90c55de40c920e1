# The default scene: a first version of the ISPRS WG III/2 benchmark table.
# White plaster objects mixing curved and piecewise-planar surfaces, with moderate occlusions,
# on a plaster table, seen by the benchmark's camera (1360×904, principal distance 2909.1 px,
# principal point (748.4, 408.7)) from three robot-arm stations about 1.45 m away.
# The benchmark's 1024×768 LCD projector stands beside the stations and projects the texture-
# photogrammetry study's speckle; as in the study it is the primary light of the textured
# shots (the room's ambient light stays on). A second shot per station is lit by the key light
# with the projector off. Shot ids: <station>__speckle_jennings and <station>__lit.
# Later issues add the reference spheres and the acquisition blocks (rail, triplets, ...).
name: benchmark
description: ISPRS-like plaster table, three stations of the benchmark camera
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
lights:
  - {id: key, type: point, position: [0.6, -0.8, 1.6], intensity: 8.0}
  - {id: ambient, type: ambient, radiance: 0.05}
projectors:
  - id: lcd
    intrinsics: {width: 1024, height: 768, fx: 1950.0, fy: 1950.0, cx: 511.5, cy: 383.5}
    pose: {position: [0.35, -1.1, 1.05], look_at: [0.0, 0.02, 0.05]}
    pattern: speckle_jennings
    brightness: 3.0
cameras:
  - id: station_left
    intrinsics: {preset: isprs_benchmark}
    pose: {position: [-0.25, -1.18, 0.85], look_at: [0.0, 0.02, 0.05]}
  - id: station_centre
    intrinsics: {preset: isprs_benchmark}
    pose: {position: [0.0, -1.2, 0.85], look_at: [0.0, 0.02, 0.05]}
  - id: station_right
    intrinsics: {preset: isprs_benchmark}
    pose: {position: [0.25, -1.18, 0.85], look_at: [0.0, 0.02, 0.05]}
shots:
  - {id: texture, projector: lcd, lights: [ambient]}
  - {id: lit, lights: [key, ambient]}
render: {spp: 64, max_depth: 3, seed: 0}
