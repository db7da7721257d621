"""Gait data: the mean cycle of gait-lab trials (C3D with Plug-in Gait angles, OpenSim
.mot/.sto), as ``exosynth gait import`` computes it."""

from __future__ import annotations

from os import PathLike
from typing import Any, Dict, Sequence, Union

from . import _native

__all__ = ["import_lab"]


def import_lab(
    paths: Union[str, "PathLike[str]", Sequence[Union[str, "PathLike[str]"]]],
    side: str = "right",
    samples: int = 50,
) -> Dict[str, Any]:
    """The mean gait cycle of one side over every stride of ``paths``.

    Returns a dict of numpy arrays (``phase``, ``hip_deg``, ``knee_deg``, and where the files
    give them ``hip_sd_deg``, ``knee_sd_deg``, ``pelvic_tilt_deg``) and figures (``strides``,
    ``median_stride_s``, ``thigh_mm`` and ``shank_mm`` from the joint centres, ``mass_kg``,
    ``height_mm``, ``notes``). A file that is not a gait cycle raises ``InputError``.
    """
    if isinstance(paths, (str, PathLike)):
        paths = [paths]
    return _native.import_lab(list(paths), side, samples)
