"""What an exporter returns: the material, the text of its file, and how it differs."""

from __future__ import annotations

from dataclasses import dataclass

from ._measure import Difference


class ExportWarning(UserWarning):
    """An export that is the closest equivalent, not an exact one (the message says how far)."""


@dataclass(frozen=True)
class Exported:
    """A material for a renderer, and how far it is from the model.

    Attributes:
        target: ``"mitsuba"``, ``"pbrt"`` or ``"gltf"``.
        material: the renderer's description: Mitsuba 3's ``load_dict`` dict, the glTF
            document (a dict), or pbrt-v4's scene-file lines (a string).
        differences: what the renderer's definition does differently, one phrase each;
            empty for an exact export.
        measured: the RMS difference of ``f ci co`` between the model and the renderer's
            definition (:func:`brdffit.export.difference`); about 1e-16 when exact.
        notes: facts a user should know that do not change ``f`` (pbrt's spectral
            upsampling of RGB values, for one).
    """

    target: str
    material: object
    differences: tuple[str, ...]
    measured: Difference
    notes: tuple[str, ...] = ()

    @property
    def exact(self) -> bool:
        """The renderer evaluates the model's own formula (no approximation)."""
        return not self.differences

    def warning(self) -> str | None:
        """The message of an approximate export (``None`` when exact)."""
        if self.exact:
            return None
        return (
            f"the {self.target} material is the closest equivalent, not exact: "
            + "; ".join(self.differences)
            + f". {self.measured.describe()}"
        )
