"""plasterbench: a synthetic benchmark generator for shape-from-X with Mitsuba 3.

Import pieces from their modules (``generator.config``, ``generator.camera``,
``generator.dataset`` ...); importing the package itself loads no renderer.
"""

__version__ = "0.1.0"
