"""plasterbench: a synthetic benchmark generator for shape-from-X with Mitsuba 3.

Import pieces from their modules (``generator.scene.config``, ``generator.cameras.camera``,
``generator.dataset.reader`` ...); importing the package itself loads no renderer.
"""

__version__ = "0.1.0"
