# The ideal and the realistic laboratory side by side (generator/scene/realism.py,
# docs/conventions.md "The realistic laboratory"): the same scene twice, once with
# realism: realistic — delivered calibration with a bundle adjustment's error, the 12-bit
# Bayer sensor with shot and read noise and vignetting, diffraction at f/5.6, subsurface
# plaster, 3-D print layers and roughness on the test articles, a defocused projector lens.
# The truth is the same geometry in both (except where the print finish changes it), so the
# two datasets score the same reconstruction method under both conditions.
#
#   plasterbench plan   scenes/benchmark.yaml --variants scenes/variants/realism.yaml
#   plasterbench render scenes/benchmark.yaml --variants scenes/variants/realism.yaml --preview
#
# Subsurface scattering is the noise-free diffusion model (a kernel over each Lambertian
# render: about 1 s more per 1360×904 view; docs/conventions.md, "Subsurface scattering").
axes:
  realism: {path: realism, values: [ideal, realistic]}
