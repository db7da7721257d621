"""Type stubs of exosynth._native, the compiled half of the package (see exosynth/__init__.py)."""

from os import PathLike
from typing import Any, Callable, Dict, List, Optional, Sequence, Union

import numpy as np
import numpy.typing as npt

_Path = Union[str, PathLike[str]]
_Progress = Optional[Callable[[int], Any]]

__version__: str

class InputError(ValueError):
    """Bad input (the CLI's exit code 2)."""

    file: str
    key: Optional[str]
    line: Optional[int]
    reason: str

class SolverError(RuntimeError):
    """A failed search, fit, read or write, or an internal error (exit code 1)."""

class Design:
    @property
    def name(self) -> str: ...
    @property
    def topology(self) -> str: ...
    @property
    def values(self) -> Dict[str, float]: ...
    def analyse(
        self,
        samples: int = 360,
        height_mm: Optional[float] = None,
        thigh_mm: Optional[float] = None,
        shank_mm: Optional[float] = None,
        gait: Optional[Sequence[_Path]] = None,
        side: Optional[str] = None,
        patient: Optional[Dict[str, float]] = None,
    ) -> Dict[str, Any]:
        """`patient` may give the sizes as a dict ({"height_mm": 1750}). `metrics` (the CLI's --json), `crank_deg`, `t_s`, `trace` (n x 2), `hip_deg`,
        `knee_deg`, `transmission_deg` (n x dyads), `crank_torque_nm`, and for a leg with a
        patient `ankle` and `target_ankle` (gait samples x 2)."""
        ...

class ProblemFile:
    @property
    def name(self) -> str: ...
    @property
    def topology(self) -> str: ...
    @property
    def seed(self) -> int: ...
    @property
    def evaluations(self) -> int: ...

class Ranked:
    @property
    def evaluations(self) -> int: ...
    @property
    def termination(self) -> str: ...
    def designs(self) -> List[Dict[str, Any]]: ...
    def save(self, dir: _Path) -> str: ...

class FamilyFile:
    @property
    def name(self) -> str: ...
    @property
    def patients(self) -> List[str]: ...

class FamilyRun:
    def settings(self) -> List[Dict[str, Any]]: ...
    def save(self, dir: _Path) -> str: ...

class SweepFile:
    @property
    def name(self) -> str: ...
    @property
    def jobs(self) -> int: ...

class Device:
    @property
    def name(self) -> str: ...
    @property
    def frames(self) -> List[Optional[str]]: ...
    def fit(
        self,
        height_mm: Optional[float] = None,
        thigh_mm: Optional[float] = None,
        shank_mm: Optional[float] = None,
        gait: Optional[Sequence[_Path]] = None,
        side: Optional[str] = None,
        seed: int = 1,
        patient: Optional[Dict[str, float]] = None,
    ) -> Dict[str, Any]:
        """`frame`, `values`, `offsets_mm`, `metrics`, `violation`, `centre` (the same with
        every adjustment at its centre), and the fitted design's `ankle`, `target_ankle`,
        `path` (n x 2), `hip_deg` and `knee_deg`."""
        ...

def load_design(path: _Path) -> Design: ...
def load_problem(path: _Path) -> ProblemFile: ...
def load_family(path: _Path) -> FamilyFile: ...
def load_sweep(path: _Path) -> SweepFile: ...
def load_device(path: _Path) -> Device: ...
def optimise(
    problem: ProblemFile,
    seed: Optional[int] = None,
    evaluations: Optional[int] = None,
    threads: Optional[int] = None,
    progress: _Progress = None,
) -> Ranked: ...
def family(
    family: FamilyFile,
    evaluations: Optional[int] = None,
    threads: Optional[int] = None,
    progress: _Progress = None,
) -> FamilyRun: ...
def sweep(
    sweep: SweepFile,
    out: _Path,
    resume: bool = False,
    threads: Optional[int] = None,
    progress: _Progress = None,
) -> List[Dict[str, Any]]: ...
def import_lab(paths: Sequence[_Path], side: str = "right", samples: int = 50) -> Dict[str, Any]: ...
def _panic_for_test() -> None: ...
def _wait_for_test(seconds: float, progress: _Progress = None) -> bool: ...
def _analyse_unconverted(design: Design, samples: int = 360) -> None: ...
