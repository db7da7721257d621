"""exosynth from Python: dimensional synthesis of one-crank leg exoskeletons.

The Rust library does the work; this package only converts. Files are read, searched, fitted
and written exactly as the ``exosynth`` command line does, and answers come back as numpy
arrays, dicts and lists.

>>> import exosynth
>>> design = exosynth.load_design("results/paper-leg-synthesis/design-1.toml")  # doctest: +SKIP
>>> a = design.analyse(height_mm=1750)                                            # doctest: +SKIP
>>> a["metrics"]["patient"]["path_rms_mm"]                                        # doctest: +SKIP

Errors: bad input raises :class:`InputError` (a ``ValueError`` with ``.file``, ``.key`` and
``.line``); a failed search, fit, read or write raises :class:`SolverError` (a
``RuntimeError``), and so does an internal error: nothing crashes the interpreter.
"""

from __future__ import annotations

from os import PathLike
from typing import Any, Callable, Dict, List, Optional, Union

from . import _native, gait
from ._native import (
    Design,
    Device,
    FamilyFile,
    InputError,
    ProblemFile,
    SolverError,
    SweepFile,
    __version__,
    load_design,
    load_device,
    load_family,
    load_problem,
    load_sweep,
)

Path = Union[str, "PathLike[str]"]
Progress = Optional[Callable[[int], Any]]

__all__ = [
    "Design",
    "Device",
    "FamilyFile",
    "FamilyResult",
    "InputError",
    "OptimiseResult",
    "ProblemFile",
    "SolverError",
    "SweepFile",
    "__version__",
    "family",
    "gait",
    "load_design",
    "load_device",
    "load_family",
    "load_problem",
    "load_sweep",
    "optimise",
    "sweep",
]


def _frame(rows: List[Dict[str, Any]]):
    """A pandas DataFrame of flat rows (pandas is optional: imported only here)."""
    try:
        import pandas as pd
    except ImportError as e:  # pragma: no cover - depends on the environment
        raise ImportError("to_pandas needs pandas: pip install pandas") from e
    return pd.DataFrame(rows)


def _flat(prefix: str, d: Dict[str, Any], out: Dict[str, Any]) -> Dict[str, Any]:
    for k, v in d.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict):
            _flat(f"{key}.", v, out)
        else:
            out[key] = v
    return out


class OptimiseResult:
    """The ranked designs of one :func:`optimise` run.

    ``designs`` is a list of dicts, best first, with the keys of ``exosynth optimise --json``.
    """

    def __init__(self, native: "_native.Ranked"):
        self._native = native
        self.designs: List[Dict[str, Any]] = native.designs()
        self.evaluations: int = native.evaluations
        self.termination: str = native.termination

    def to_pandas(self):
        """One row per design, nested keys joined by dots (``metrics.path_rms_mm``)."""
        return _frame([_flat("", d, {}) for d in self.designs])

    def save(self, dir: Path) -> str:
        """Writes ``<dir>/<name>/`` with the CLI's bytes (manifest.json aside); returns it."""
        return str(self._native.save(dir))

    def __repr__(self) -> str:
        return f"OptimiseResult({len(self.designs)} designs, {self.evaluations} evaluations)"


class FamilyResult:
    """One :func:`family` search: the device and each patient's settings."""

    def __init__(self, native: "_native.FamilyRun"):
        self._native = native
        self.settings: List[Dict[str, Any]] = native.settings()

    def to_pandas(self):
        """One row per patient, nested keys joined by dots (``metrics.path_rms_mm``)."""
        rows = []
        for s in self.settings:
            row = _flat("", {k: v for k, v in s.items() if k != "offsets_mm"}, {})
            for j, v in enumerate(s["offsets_mm"]):
                row[f"offset_{j}_mm"] = v
            rows.append(row)
        return _frame(rows)

    def save(self, dir: Path) -> str:
        """Writes ``<dir>/<name>/`` with the CLI's bytes (manifest.json aside); returns it."""
        return str(self._native.save(dir))

    def __repr__(self) -> str:
        served = sum(1 for s in self.settings if s["served"])
        return f"FamilyResult({len(self.settings)} patients, {served} served)"


def optimise(
    problem: ProblemFile,
    seed: Optional[int] = None,
    evaluations: Optional[int] = None,
    threads: Optional[int] = None,
    progress: Progress = None,
) -> OptimiseResult:
    """Searches ``problem`` as ``exosynth optimise`` does.

    ``seed`` and ``evaluations`` override the file's. The GIL is released while the search
    runs; ``progress(evaluations_so_far)`` is called about ten times a second; Ctrl-C stops
    the search at its next check and raises ``KeyboardInterrupt``.
    """
    return OptimiseResult(_native.optimise(problem, seed, evaluations, threads, progress))


def family(
    family: FamilyFile,
    evaluations: Optional[int] = None,
    threads: Optional[int] = None,
    progress: Progress = None,
) -> FamilyResult:
    """Searches a family file as ``exosynth family`` does (GIL released, progress, Ctrl-C)."""
    return FamilyResult(_native.family(family, evaluations, threads, progress))


def sweep(
    sweep: SweepFile,
    out: Path,
    resume: bool = False,
    threads: Optional[int] = None,
    progress: Progress = None,
) -> List[Dict[str, Any]]:
    """Runs a sweep into ``<out>/<name>/`` as ``exosynth sweep`` does; returns each job's
    record (job.json's keys), in job order. ``progress(jobs_done)``; Ctrl-C stops after the
    running job and raises ``KeyboardInterrupt`` (run again with ``resume=True``)."""
    return _native.sweep(sweep, out, resume, threads, progress)
