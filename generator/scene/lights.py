"""The scene's lights: isotropic point lights and uniform ambient light (radiometric units)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from generator.scene.fields import Color, Vec3, check_id, check_nonnegative_colour


@dataclass(frozen=True, kw_only=True)
class PointLight:
    """An isotropic point light; ``intensity`` in W/sr (one number or [r, g, b])."""

    id: str
    type: Literal["point"]
    position: Vec3
    intensity: Color

    def _check(self, fail) -> None:
        check_id(fail, self.id)
        check_nonnegative_colour(fail, "intensity", self.intensity)


@dataclass(frozen=True, kw_only=True)
class AmbientLight:
    """Uniform light from every direction; ``radiance`` in W/(m²·sr).

    ``visible``: the background (where no object is) shows the light's radiance; false gives a
    black background (a dark laboratory) while the light still lights the objects.
    """

    id: str
    type: Literal["ambient"]
    radiance: Color
    visible: bool = True

    def _check(self, fail) -> None:
        check_id(fail, self.id)
        check_nonnegative_colour(fail, "radiance", self.radiance)


Light = PointLight | AmbientLight
