# The sensor model: the sphere on the plane seen by a camera that delivers what a real one
# would — a 12-bit sensor with photon shot noise (full well 20 000 e−), 6 e− read noise, a dark
# offset, cos⁴ vignetting, barrel lens distortion (OpenCV k1 k2 p1 p2 k3; the truth maps are in
# the distorted pixels too) and an RGGB Bayer mosaic, demosaiced and sRGB-encoded, exposed so that
# the 99.9th percentile just reaches full scale. The linear, noiseless radiance stays in
# images/<shot>.exr; the PNG is what this sensor delivers (12-bit codes left-aligned in 16 bit).
# A second camera keeps the raw mosaic (linear DN, one channel per pixel). docs/conventions.md
# gives the photon-transfer model; generator/sensor_model.py every option.
name: sensor-model
objects:
  - {id: ball, shape: sphere, center: [0.0, 0.0, 0.1], radius: 0.1}
  - {id: ground, shape: plane, center: [0.0, 0.0, 0.0], size: [1.0, 1.0]}
lights:
  - {id: key, type: point, position: [0.5, -0.5, 1.5], intensity: 50.0}
  - {id: fill, type: ambient, radiance: 0.05}
cameras:
  - id: delivered
    intrinsics: {width: 320, height: 240, fx: 400.0, fy: 400.0, cx: 150.3, cy: 110.7}
    pose: {position: [0.0, -1.2, 0.9], look_at: [0.0, 0.0, 0.05]}
    sensor:
      exposure: {mode: percentile, percentile: 99.9}
      full_well: 20000
      read_noise: 6.0
      dark_offset: 64
      bit_depth: 12
      encoding: srgb
      vignetting: {model: cos4, strength: 1.0}
      bayer: RGGB
      distortion: [-0.2, 0.05, 0.001, -0.0005, 0.0]
  - id: raw
    intrinsics: {width: 320, height: 240, fx: 400.0, fy: 400.0, cx: 150.3, cy: 110.7}
    pose: {position: [0.0, -1.2, 0.9], look_at: [0.0, 0.0, 0.05]}
    sensor:
      exposure: {mode: percentile, percentile: 99.9}
      full_well: 20000
      read_noise: 6.0
      dark_offset: 64
      bit_depth: 14
      encoding: raw
      bayer: RGGB
render: {spp: 16, max_depth: 3, seed: 0}
