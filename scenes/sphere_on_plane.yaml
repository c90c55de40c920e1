name: sphere-on-plane
objects:
  - id: ball
    shape: sphere
    center: [0.0, 0.0, 0.1]
    radius: 0.1
    material: plaster
  - id: ground
    shape: plane
    center: [0.0, 0.0, 0.0]
    normal: [0.0, 0.0, 1.0]
    size: [1.0, 1.0]
    material: plaster
lights:
  - id: key
    type: point
    position: [0.5, -0.5, 1.5]
    intensity: 50.0
  - id: fill
    type: ambient
    radiance: 0.05
cameras:
  - id: cam0
    intrinsics: {width: 320, height: 240, fx: 400.0, fy: 400.0, cx: 150.3, cy: 110.7}
    pose: {position: [0.0, -1.2, 0.9], look_at: [0.0, 0.0, 0.05], up: [0.0, 0.0, 1.0]}
render: {spp: 16, max_depth: 3, seed: 0}
