"""``mpiexec -n 2 modalink sweep``: the positions shared between two processes (docs/cli.md §2.7).

The reference of every comparison is the serial run of the same command: the two runs solve
the same certified eigenproblems, and only the start vectors of the iterations differ (each
process warm-starts within its own arc of positions).
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from modalink.analyses import parallel

ROOT = Path(__file__).resolve().parents[1]
SCENE = str(ROOT / "examples" / "paper_linkage.toml")
MPIEXEC = shutil.which(
    "mpiexec", path=str(Path(sys.executable).parent) + os.pathsep + os.environ.get("PATH", "")
)


def _serial_env() -> dict[str, str]:
    """The environment without any MPI launcher's variables."""
    launcher = (*parallel.SIZE_VARIABLES, *parallel.RANK_VARIABLES)
    return {k: v for k, v in os.environ.items() if k not in launcher}


def _mpi_available() -> str | None:
    """Why the MPI tests cannot run here, or None."""
    try:
        import mpi4py  # noqa: F401
    except ImportError:
        return "mpi4py is not installed (pip install -e '.[mpi]')"
    if MPIEXEC is None:
        return "no mpiexec on PATH (pip install -e '.[mpi]' brings MPICH's)"
    return None


needs_mpi = pytest.mark.skipif(_mpi_available() is not None, reason=str(_mpi_available()))


def _run(command: list[str], env: dict[str, str] | None = None) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        command, capture_output=True, text=True, cwd=ROOT, env=env, timeout=300, check=False
    )


def test_launched_size_reads_the_launchers_variables() -> None:
    assert parallel.launched_size({}) == 1
    assert parallel.launched_size({"PMI_SIZE": "4"}) == 4
    assert parallel.launched_size({"OMPI_COMM_WORLD_SIZE": "3", "PMI_SIZE": "x"}) == 3
    assert parallel.launched_rank({}) == 0
    assert parallel.launched_rank({"PMI_RANK": "1"}) == 1


def test_collectively_without_mpi_is_the_work_itself() -> None:
    assert parallel.collectively(None, lambda: 7) == 7


def test_a_serial_sweep_never_imports_mpi4py() -> None:
    code = textwrap.dedent(
        f"""
        import sys
        from modalink.cli.main import main
        status = main(["sweep", {SCENE!r}, "--stop-deg", "6", "--json"])
        print("STATUS", status, "mpi4py" in sys.modules)
        """
    )
    done = _run([sys.executable, "-c", code], env=_serial_env())
    assert done.returncode == 0, done.stderr
    last = done.stdout.strip().splitlines()[-1]
    assert last == "STATUS 0 False"
    doc = json.loads(done.stdout.strip().splitlines()[-2])
    assert doc["processes"] == 1


def _close(a: Any, b: Any, rtol: float) -> None:
    np.testing.assert_allclose(np.asarray(b), np.asarray(a), rtol=rtol, atol=0.0)


@needs_mpi
def test_two_processes_give_the_serial_sweep() -> None:
    assert MPIEXEC is not None
    serial = _run([sys.executable, "-m", "modalink", "sweep", SCENE, "--json"], env=_serial_env())
    shared = _run([MPIEXEC, "-n", "2", sys.executable, "-m", "modalink", "sweep", SCENE, "--json"])
    assert serial.returncode == 0, serial.stderr
    assert shared.returncode == 0, shared.stderr
    s, p = json.loads(serial.stdout), json.loads(shared.stdout)  # one document: rank 0 prints
    assert (s["processes"], p["processes"]) == (1, 2)
    # each solve is certified to an eigenvalue tolerance of 1e-10 (frequency 5e-11): two
    # certified solutions differ by at most 1e-10 (measured 5e-11)
    _close(s["frequencies_hz"], p["frequencies_hz"], rtol=1e-9)
    _close(s["sorted_frequencies_hz"], p["sorted_frequencies_hz"], rtol=1e-9)
    # slopes are first order in the shapes, whose accuracy the residual (1e-9) and the gaps
    # bound, not the eigenvalue tolerance: measured 1e-8 of each curve's largest slope
    # (1.8e-6 pointwise where a slope passes through zero); 100x that
    ds = np.abs(np.asarray(s["slopes_hz_per_deg"]) - np.asarray(p["slopes_hz_per_deg"]))
    scale = np.abs(np.asarray(s["slopes_hz_per_deg"])).max(axis=0)
    assert (ds / scale).max() < 1e-6
    assert s["track_order"] == p["track_order"]
    assert s["angles_deg"] == p["angles_deg"]
    assert len(s["events"]) == len(p["events"])
    for a, b in zip(s["events"], p["events"], strict=True):
        assert (a["kind"], a["modes"], a["angle_deg"]) == (b["kind"], b["modes"], b["angle_deg"])
        assert b["frequency_hz"] == pytest.approx(a["frequency_hz"], rel=1e-9)  # as above
    assert len(s["resonances"]) == len(p["resonances"])
    for a, b in zip(s["resonances"], p["resonances"], strict=True):
        assert (a["mode"], a["order"], a["kind"]) == (b["mode"], b["order"], b["kind"])
        # interpolated between positions with the slopes: measured 1.4e-7 deg; 100x that
        assert b["angle_deg"] == pytest.approx(a["angle_deg"], abs=2e-5)
    assert p["sturm_ok"]
    assert p["max_relative_residual"] < 1e-8


@needs_mpi
def test_a_failure_on_one_process_ends_both_alike(tmp_path: Path) -> None:
    assert MPIEXEC is not None
    code = textwrap.dedent(
        """
        import sys
        from pathlib import Path
        from modalink.analyses import parallel
        from modalink.exceptions import NumericalError

        comm = parallel.world()

        def work():
            if comm.Get_rank() == 1:
                raise NumericalError("singular at 42 deg")
            return 1

        try:
            parallel.collectively(comm, work)
            said = "no error"
        except NumericalError as exc:
            said = f"NumericalError {exc}"
        # one file per process: the launcher may interleave the processes' stdout
        Path(sys.argv[1], f"rank{comm.Get_rank()}").write_text(said)
        """
    )
    done = _run([MPIEXEC, "-n", "2", sys.executable, "-c", code, str(tmp_path)])
    assert done.returncode == 0, done.stderr
    said = [(tmp_path / f"rank{r}").read_text() for r in (0, 1)]
    assert said == ["NumericalError singular at 42 deg"] * 2


@needs_mpi
def test_bad_input_under_mpiexec_one_message_exit_2_no_output(tmp_path: Path) -> None:
    assert MPIEXEC is not None
    out = tmp_path / "out"
    command = ["sweep", SCENE, "--count", "100000", "--json", "-o", str(out)]
    done = _run([MPIEXEC, "-n", "2", sys.executable, "-m", "modalink", *command])
    assert done.returncode == 2
    doc = json.loads(done.stdout)  # one document: only rank 0 prints
    assert doc["exit"] == 2
    assert doc["key"] == "count"
    assert done.stderr.count("exceeds the") == 1
    assert not out.exists()


@needs_mpi
def test_an_argument_error_under_mpiexec_is_printed_once() -> None:
    assert MPIEXEC is not None
    command = ["sweep", SCENE, "--count", "many", "--json"]
    done = _run([MPIEXEC, "-n", "2", sys.executable, "-m", "modalink", *command])
    assert done.returncode == 2
    assert json.loads(done.stdout)["exit"] == 2  # one document, not one per process
    assert done.stderr.count("--count") == 1


@needs_mpi
def test_only_rank_0_prints_and_writes(tmp_path: Path) -> None:
    assert MPIEXEC is not None
    out = tmp_path / "out"
    command = ["sweep", SCENE, "--stop-deg", "30", "-o", str(out)]
    done = _run([MPIEXEC, "-n", "2", sys.executable, "-m", "modalink", *command])
    assert done.returncode == 0, done.stderr
    assert done.stdout.count("wrote") == 1  # one summary, not one per process
    written = json.loads((out / "sweep.json").read_text())
    assert written["processes"] == 2
    assert len(written["angles_deg"]) == 11  # 0, 3, ..., 30 deg
    assert not [p.name for p in out.iterdir() if p.name.startswith(".")]  # no temporary left
