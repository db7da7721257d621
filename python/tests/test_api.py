"""The Python package against the CLI it wraps: the same inputs give the same files and
numbers, the same seed the same designs, every error its exception, and long work releases
the GIL and stops on Ctrl-C.

The CLI binary is target/release/exosynth (``EXOSYNTH`` overrides it); .ci/run builds it
before these run. Run from the repository root: ``python -m pytest python/tests``.
"""

from __future__ import annotations

import csv
import os
import signal
import subprocess
import threading
import time
from pathlib import Path

import numpy as np
import pytest

import exosynth

ROOT = Path(__file__).resolve().parents[2]
BIN = Path(os.environ.get("EXOSYNTH", ROOT / "target" / "release" / "exosynth"))
TRIAL = ROOT / "tests" / "data" / "c3d" / "PiG_Motion-FlatFoot-Full.c3d"


def cli(*args: str, cwd: Path = ROOT) -> subprocess.CompletedProcess:
    out = subprocess.run([str(BIN), *args], cwd=cwd, capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    return out


def files_below(folder: Path) -> dict:
    return {
        p.relative_to(folder).as_posix(): p.read_bytes()
        for p in sorted(folder.rglob("*"))
        if p.is_file()
    }


def same_files_but_manifest(a: Path, b: Path) -> None:
    fa, fb = files_below(a), files_below(b)
    assert sorted(fa) == sorted(fb)
    assert "manifest.json" in fa
    for name in fa:
        if name != "manifest.json":
            assert fa[name] == fb[name], name


def table(path: Path) -> list:
    with open(path, newline="") as f:
        return list(csv.DictReader(line for line in f if not line.startswith("#")))


# --- the same results as the CLI ------------------------------------------------------------


def test_optimise_saves_the_cli_files_byte_for_byte(tmp_path):
    cli("optimise", "leg-synthesis.toml", "--evaluations", "40000", "--quiet",
        "--out", str(tmp_path / "cli"), cwd=ROOT / "problems")
    # the CLI ran in problems/, so the Python run reads the file from there too: the
    # provenance names the file as given and the seed-design path relative to it
    os.chdir(ROOT / "problems")
    try:
        p = exosynth.load_problem("leg-synthesis.toml")
        r = exosynth.optimise(p, evaluations=40000)
        folder = Path(r.save(tmp_path / "py"))
    finally:
        os.chdir(ROOT)
    assert folder == tmp_path / "py" / "leg-synthesis"
    same_files_but_manifest(tmp_path / "cli" / "leg-synthesis", folder)
    # and the numbers returned are those of designs.csv
    rows = table(folder / "designs.csv")
    assert len(rows) == len(r.designs) > 0
    for row, d in zip(rows, r.designs):
        assert float(row["path_rms_mm"]) == d["metrics"]["path_rms_mm"]


def test_analyse_gives_the_cli_curves_and_metrics(tmp_path):
    design = ROOT / "results" / "leg-synthesis" / "design-1.toml"
    cli("analyse", str(design), "--out", str(tmp_path))
    a = exosynth.load_design(design).analyse(samples=360)
    folder = tmp_path / exosynth.load_design(design).name
    curves = table(folder / "curves.csv")
    assert len(curves) == 360 == a["trace"].shape[0]
    # curves.csv prints 6 decimals
    m = np.array([[float(r["M_x_mm"]), float(r["M_y_mm"])] for r in curves])
    assert np.max(np.abs(m - a["trace"])) <= 5e-7
    hip = np.array([float(r["hip_flexion_deg"]) for r in curves])
    assert np.max(np.abs(hip - a["hip_deg"])) <= 5e-7
    torque = np.array([float(r["crank_torque_nm"]) for r in curves])
    assert np.max(np.abs(torque - a["crank_torque_nm"])) <= 5e-7
    check = {r["metric"]: float(r["value"]) for r in table(folder / "check.csv")}
    fit = a["metrics"]["fit"]
    d = np.linalg.norm(a["ankle"] - a["target_ankle"], axis=1)
    assert np.sqrt(np.mean(d**2)) == pytest.approx(fit["path_rms_mm"], rel=1e-12)
    assert check["path_rms_mm"] == fit["path_rms_mm"]
    # every transmission angle is one of the dyads' at that sample, within 0..90 deg
    assert a["transmission_deg"].shape == (360, 2)
    assert np.all((a["transmission_deg"] >= 0) & (a["transmission_deg"] <= 90))
    # the metric is the minimum over the turn, found between the samples: at or just below
    # the smallest sampled angle
    lowest = a["transmission_deg"].min()
    assert fit["min_transmission_deg"] <= lowest <= fit["min_transmission_deg"] + 0.01


def test_family_saves_the_cli_files_byte_for_byte(tmp_path):
    cli("family", "family-1500-1900.toml", "--evaluations", "3000", "--quiet",
        "--out", str(tmp_path / "cli"), cwd=ROOT / "problems")
    os.chdir(ROOT / "problems")
    try:
        fam = exosynth.load_family("family-1500-1900.toml")
        run = exosynth.family(fam, evaluations=3000)
        folder = Path(run.save(tmp_path / "py"))
    finally:
        os.chdir(ROOT)
    same_files_but_manifest(tmp_path / "cli" / "family-1500-1900", folder)
    rows = table(folder / "settings.csv")
    assert [r["patient"] for r in rows] == [s["patient"] for s in run.settings] == fam.patients
    for row, s in zip(rows, run.settings):
        assert float(row["path_rms_mm"]) == s["metrics"]["path_rms_mm"]
        assert float(row["AF"]) == s["values"]["AF"]
    frame = run.to_pandas()
    assert list(frame["patient"]) == fam.patients


def test_fit_gives_the_cli_settings(tmp_path):
    device = ROOT / "results" / "family-1500-1900-adjustable"
    cli("fit", str(device), "--height-mm", "1725", "--quiet", "--out", str(tmp_path))
    (row,) = table(tmp_path / "family-1500-1900-adjustable-fit-h1725" / "settings.csv")
    f = exosynth.load_device(device).fit(height_mm=1725)
    assert float(row["path_rms_mm"]) == f["metrics"]["path_rms_mm"]
    for name in ["AF", "FM", "AB", "FG", "D.x", "D.y"]:
        assert float(row[name]) == f["values"][name], name
    assert f["frame"] is None
    assert exosynth.load_device(device).fit(patient={"height_mm": 1725})["values"] == f["values"]
    # the curves returned give the path RMS again, recomputed here from the arrays
    d = np.linalg.norm(f["ankle"] - f["target_ankle"], axis=1)
    assert np.sqrt(np.mean(d**2)) == pytest.approx(f["metrics"]["path_rms_mm"], rel=1e-12)


def test_import_lab_gives_the_cli_cycle(tmp_path):
    out = tmp_path / "trial.csv"
    cli("gait", "import", str(TRIAL), "-o", str(out), "--side", "left")
    rows = table(out)
    g = exosynth.gait.import_lab(TRIAL, side="left")
    assert len(rows) == len(g["phase"]) == 50
    hip = np.array([float(r["hip_flexion_deg"]) for r in rows])
    knee = np.array([float(r["knee_flexion_deg"]) for r in rows])
    assert np.max(np.abs(hip - g["hip_deg"])) <= 5e-7
    assert np.max(np.abs(knee - g["knee_deg"])) <= 5e-7
    patient = (tmp_path / "trial.patient.toml").read_text()
    assert f"thigh_mm = {g['thigh_mm']:.1f}" in patient
    assert g["strides"] == 2


def test_sweep_runs_the_cli_jobs(tmp_path):
    sweep_file = tmp_path / "small.toml"
    sweep_file.write_text(
        f'name = "small"\nproblem = "{(ROOT / "problems" / "leg-synthesis.toml").as_posix()}"\n'
        "seeds = [1]\nevaluations = 20000\n[patients]\n"
        "heights_mm = { from = 1600.0, to = 1800.0, step = 200.0 }\n"
    )
    seen = []
    records = exosynth.sweep(exosynth.load_sweep(sweep_file), tmp_path / "py", progress=seen.append)
    cli("sweep", str(sweep_file), "--quiet", "--out", str(tmp_path / "cli"))
    assert [r["patient"] for r in records] == ["h1600", "h1800"]
    for r in records:
        job = tmp_path / "py" / "small" / r["dir"]
        assert (job / "job.json").read_bytes() == (tmp_path / "cli" / "small" / r["dir"] / "job.json").read_bytes()
    assert max(seen, default=0) <= 2


# --- determinism ------------------------------------------------------------------------------


def test_the_same_seed_gives_the_same_designs_on_one_and_two_threads():
    p = exosynth.load_problem(ROOT / "problems" / "leg-synthesis.toml")
    a = exosynth.optimise(p, seed=3, evaluations=30000, threads=1)
    b = exosynth.optimise(p, seed=3, evaluations=30000, threads=2)
    c = exosynth.optimise(p, seed=4, evaluations=30000, threads=2)
    assert a.designs == b.designs
    assert a.designs != c.designs


# --- errors ----------------------------------------------------------------------------------


def test_a_bad_problem_raises_input_error_with_file_key_and_line(tmp_path):
    bad = tmp_path / "bad.toml"
    text = (ROOT / "problems" / "leg-synthesis.toml").read_text()
    bad.write_text(text.replace('DE = [5.0, 150.0]', 'DE = [150.0, 5.0]'))
    with pytest.raises(exosynth.InputError) as e:
        exosynth.load_problem(bad)
    assert isinstance(e.value, ValueError)
    assert e.value.file == str(bad)
    assert e.value.key is not None and "DE" in e.value.key
    assert isinstance(e.value.line, int) and e.value.line > 0


def test_every_input_error_path():
    missing = ROOT / "problems" / "no-such-file.toml"
    for load in [exosynth.load_design, exosynth.load_problem, exosynth.load_family,
                 exosynth.load_sweep, exosynth.load_device]:
        with pytest.raises(exosynth.InputError) as e:
            load(missing)
        assert "no-such-file.toml" in str(e.value)
    with pytest.raises(exosynth.InputError, match="samples"):
        exosynth.gait.import_lab(TRIAL, side="left", samples=3)
    with pytest.raises(exosynth.InputError, match="side"):
        exosynth.gait.import_lab(TRIAL, side="middle")
    with pytest.raises(exosynth.InputError, match="C3D") as e:
        exosynth.gait.import_lab([TRIAL, ROOT / "problems" / "leg-synthesis.toml"])
    assert e.value.file.endswith("leg-synthesis.toml")
    device = exosynth.load_device(ROOT / "results" / "family-1500-1900")
    with pytest.raises(exosynth.InputError, match="patient"):
        device.fit()
    with pytest.raises(exosynth.InputError):
        device.fit(height_mm=-5.0)
    design = exosynth.load_design(ROOT / "results" / "leg-synthesis" / "design-1.toml")
    with pytest.raises(exosynth.InputError):
        design.analyse(height_mm=1e6)
    with pytest.raises(exosynth.InputError, match="samples"):
        design.analyse(samples=2)
    with pytest.raises(exosynth.InputError, match="patient.weight_kg"):
        design.analyse(patient={"weight_kg": 70})
    with pytest.raises(exosynth.InputError, match="patient.height_mm"):
        design.analyse(patient={"height_mm": "tall"})


def test_a_solver_failure_and_a_panic_raise_solver_error(tmp_path):
    with pytest.raises(exosynth.SolverError, match="panic"):
        exosynth._native._panic_for_test()
    assert issubclass(exosynth.SolverError, RuntimeError)
    # a results folder that cannot be written: a file stands where the folder would go
    r = exosynth.optimise(exosynth.load_problem(ROOT / "problems" / "leg-synthesis.toml"),
                          evaluations=2000)
    blocker = tmp_path / "leg-synthesis"
    blocker.write_text("a file, not a folder")
    with pytest.raises((exosynth.SolverError, exosynth.InputError)):
        r.save(tmp_path)
    assert blocker.read_text() == "a file, not a folder"


def test_a_progress_callback_that_raises_stops_the_search():
    p = exosynth.load_problem(ROOT / "problems" / "leg-synthesis.toml")

    def stop(done):
        raise RuntimeError(f"enough at {done}")

    started = time.monotonic()
    with pytest.raises(RuntimeError, match="enough"):
        exosynth.optimise(p, evaluations=50_000_000, progress=stop)
    assert time.monotonic() - started < 30


# --- the GIL and Ctrl-C ------------------------------------------------------------------------


def test_the_gil_is_released_while_optimise_runs():
    p = exosynth.load_problem(ROOT / "problems" / "leg-synthesis.toml")
    ticks = []
    running = threading.Event()
    done = threading.Event()

    def count():
        running.set()
        while not done.is_set():
            ticks.append(time.monotonic())
            time.sleep(0.001)

    t = threading.Thread(target=count)
    t.start()
    running.wait()
    before = len(ticks)
    started = time.monotonic()
    exosynth.optimise(p, evaluations=200000, threads=1)
    spent = time.monotonic() - started
    during = len(ticks) - before
    done.set()
    t.join()
    # a thread sleeping 1 ms a tick makes hundreds of ticks a second when the GIL is free
    assert spent > 0.3
    assert during > 50 * spent, (during, spent)


def test_ctrl_c_stops_the_search_and_raises_keyboard_interrupt():
    p = exosynth.load_problem(ROOT / "problems" / "leg-synthesis.toml")
    timer = threading.Timer(1.0, lambda: os.kill(os.getpid(), signal.SIGINT))
    timer.start()
    started = time.monotonic()
    with pytest.raises(KeyboardInterrupt):
        exosynth.optimise(p, evaluations=50_000_000)
    # stopped at the search's next check, not after 50 million evaluations (~2 minutes)
    assert time.monotonic() - started < 20
