"""The two model variants: the thesis as printed, and the physically consistent default.

``"thesis"`` reproduces the equations of the thesis exactly as printed (eq. 3.10-3.21 and
3.28-3.31), for reproducing its figures; ``"physical"`` corrects them (ERRATA 5-8) and is what
the detectors use. ``docs/model.md`` derives the physical variant and lists every difference.
"""

from __future__ import annotations

from typing import Final, Literal

from rimless.errors import ParameterError

__all__ = ["DEFAULT_VARIANT", "VARIANTS", "Variant", "check_variant"]

Variant = Literal["physical", "thesis"]

#: The model variants, the default first.
VARIANTS: Final[tuple[Variant, ...]] = ("physical", "thesis")

#: The variant every function uses unless told otherwise.
DEFAULT_VARIANT: Final[Variant] = "physical"


def check_variant(variant: str) -> Variant:
    """Return ``variant`` if it names a model variant; else a :class:`ParameterError`."""
    if variant == "physical":
        return "physical"
    if variant == "thesis":
        return "thesis"
    raise ParameterError(f"variant: must be one of {list(VARIANTS)}, got {variant!r}")
