"""Cluster choice: local workers x threads fitted to the cores; dask-jobqueue's SLURM script."""

import sys

import pytest

from taichigran.errors import InputError
from taichigran.sweep.cluster import fit_local, jobqueue_cluster


def test_local_workers_and_threads_fit_the_cores():
    assert fit_local(16, 100) == (16, 1)
    assert fit_local(16, 4) == (4, 4)
    assert fit_local(16, 100, threads=4) == (4, 4)
    assert fit_local(16, 100, workers=2) == (2, 8)
    assert fit_local(2, 1) == (1, 2)
    assert fit_local(2, 5, workers=3, threads=2) == (3, 2)
    with pytest.raises(InputError):
        fit_local(2, 5, workers=0)


def test_slurm_job_script_runs_one_member_per_job_with_the_requested_resources(tmp_path):
    pytest.importorskip("dask_jobqueue")
    with jobqueue_cluster("slurm", cores=8, memory="16GB", walltime="24:00:00", queue="long",
                          log_directory=str(tmp_path / "logs")) as cluster:
        script = cluster.job_script()
    lines = script.splitlines()
    assert lines[0].startswith("#!")
    assert "#SBATCH -J taichigran-sweep" in lines
    assert "#SBATCH -p long" in lines
    assert "#SBATCH -n 1" in lines and "#SBATCH --cpus-per-task=8" in lines
    assert any(line.startswith("#SBATCH --mem=") and line.endswith("G") for line in lines)
    assert "#SBATCH -t 24:00:00" in lines
    assert any(line.startswith(f"#SBATCH -e {tmp_path / 'logs'}") for line in lines)
    command = next(line for line in lines if "distributed.cli.dask_worker" in line)
    assert command.startswith(sys.executable)
    assert "--nworkers" not in command  # one worker process per job
    assert "--nthreads 8" in command and "--resources member=1" in command


def test_jobqueue_needs_cores_and_memory_and_a_known_system():
    pytest.importorskip("dask_jobqueue")
    with pytest.raises(InputError, match="needs --cores"):
        jobqueue_cluster("slurm", cores=None, memory="4GB")
    with pytest.raises(InputError, match="must be one of"):
        jobqueue_cluster("lsf", cores=4, memory="4GB")
