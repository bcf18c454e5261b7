"""The pipeline through the SLURM profile (config/slurm) on a one-node cluster started here:
every job goes through sbatch, and the results are bit for bit those of the local run.

Needs root and Debian's slurmctld, slurmd, slurm-client and munge, plus the `cluster`
extra; run with `python -m pytest -q -m slurm` (deselected by default, since it writes
/etc/slurm/slurm.conf and starts daemons).  Skipped where it cannot run, unless
SOILSPH_REQUIRE_SLURM is set (CI), where that is a failure."""

import importlib.util
import os
import shutil
import socket
import subprocess
import tempfile
import time
from pathlib import Path

import pytest
import xarray as xr

from conftest import reduced_workflow, snakemake

pytestmark = pytest.mark.slurm

# The executor plugin's job step clears SLURM_CONF, so the jobs find only this path.
SLURM_CONF = Path("/etc/slurm/slurm.conf")
PROGRAMS = ["munged", "munge", "unmunge", "slurmctld", "slurmd", "sinfo", "squeue", "sbatch", "srun", "scancel"]


def unavailable(reason: str):
    if os.environ.get("SOILSPH_REQUIRE_SLURM"):
        pytest.fail(reason)
    pytest.skip(reason)


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def slurm_conf(run: Path, node: str) -> str:
    """One node, this machine as `slurmd -C` reports it (name, CPUs, memory), reached on the
    loopback; all state, sockets and pid files in ``run``, so nothing of an earlier run is read."""
    name = node.split()[0].removeprefix("NodeName=")
    return "\n".join([
        "ClusterName=soilsphtest",
        f"SlurmctldHost={name}(127.0.0.1)",
        f"SlurmctldPort={free_port()}",
        f"SlurmdPort={free_port()}",
        "AuthType=auth/munge",
        "CredType=cred/munge",
        f"AuthInfo=socket={run / 'munge.socket'}",  # our own munged, not the host's
        "SlurmUser=root",  # no slurm user's directories to prepare
        f"StateSaveLocation={run / 'state'}",
        f"SlurmdSpoolDir={run / 'spool'}",
        f"SlurmctldPidFile={run / 'slurmctld.pid'}",
        f"SlurmdPidFile={run / 'slurmd.pid'}",
        "ProctrackType=proctrack/linuxproc",  # no cgroups needed
        "TaskPlugin=task/none",
        "MpiDefault=none",
        "SelectType=select/cons_tres",
        "SelectTypeParameters=CR_Core_Memory",  # one core and the rule's memory per job
        "AccountingStorageType=accounting_storage/none",  # as on a cluster where sacct fails
        "JobAcctGatherType=jobacct_gather/none",
        "MinJobAge=3600",  # squeue, the profile's status command, sees finished jobs this long
        "ReturnToService=2",
        f"{node} NodeAddr=127.0.0.1 State=UNKNOWN",
        "PartitionName=test Nodes=ALL Default=YES MaxTime=INFINITE State=UP",
        "",
    ])


def wait_for(check, seconds: float) -> bool:
    deadline = time.monotonic() + seconds
    while not check():
        if time.monotonic() > deadline:
            return False
        time.sleep(0.5)
    return True


def log_tails(run: Path) -> str:
    return "\n".join(f"--- {p.name}\n" + "\n".join(p.read_text(errors="replace").splitlines()[-15:])
                     for p in sorted(run.glob("*.log")))


def output(*cmd: str) -> str:
    return subprocess.run(cmd, capture_output=True, text=True, timeout=30).stdout.strip()


@pytest.fixture(scope="session")
def cluster():
    """slurmctld, slurmd and munged started by hand (no systemd), stopped by their PIDs.  Session
    scope and first in the test's arguments, so a machine that cannot run it skips before the
    local run."""
    if os.geteuid() != 0:
        unavailable("the SLURM test needs root (it starts slurmctld and slurmd and writes /etc/slurm)")
    missing = [p for p in PROGRAMS if shutil.which(p) is None]
    if missing:
        unavailable(f"SLURM or munge not installed (missing {', '.join(missing)}): "
                    "apt-get install slurmctld slurmd slurm-client munge")
    if importlib.util.find_spec("snakemake_executor_plugin_slurm") is None:
        unavailable("the SLURM executor plugin is not installed: pip install -e '.[cluster]'")
    backup = SLURM_CONF.read_bytes() if SLURM_CONF.exists() else None
    if backup is not None and subprocess.run(["scontrol", "ping"], capture_output=True, timeout=60).returncode == 0:
        unavailable(f"a SLURM controller of {SLURM_CONF} is running here; the test would replace its configuration")
    # munged wants every directory above its socket searchable by all; pytest's tmp_path is not.
    run = Path(tempfile.mkdtemp(prefix="soilsph-slurm-"))
    run.chmod(0o755)
    (run / "state").mkdir()
    (run / "spool").mkdir()
    key = run / "munge.key"
    key.write_bytes(os.urandom(1024))
    key.chmod(0o600)
    daemons = []
    with pytest.MonkeyPatch.context() as env:
        for name in [k for k in os.environ if k.startswith("SLURM")]:
            env.delenv(name)  # an outer SLURM_CONF or job would point the clients elsewhere

        def start(name, *cmd):
            log = open(run / f"{name}.log", "w")
            daemons.append(subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT))
            log.close()

        try:
            start("munged", "munged", "--foreground", f"--socket={run / 'munge.socket'}",
                  f"--key-file={key}", f"--pid-file={run / 'munged.pid'}", f"--seed-file={run / 'munged.seed'}")
            socket_path = run / "munge.socket"
            wait_for(lambda: socket_path.exists() or daemons[0].poll() is not None, 10)
            cred = subprocess.run(["munge", "-n", "-S", str(socket_path)], capture_output=True, text=True, timeout=10)
            check = subprocess.run(["unmunge", "-S", str(socket_path)], input=cred.stdout,
                                   capture_output=True, text=True, timeout=10)
            if check.returncode != 0:
                unavailable("munge fails: " + (cred.stderr + check.stderr).strip()
                            + " / " + (run / "munged.log").read_text().strip()[-500:])
            SLURM_CONF.parent.mkdir(parents=True, exist_ok=True)
            SLURM_CONF.write_text(slurm_conf(run, output("slurmd", "-C").splitlines()[0]))
            start("slurmctld", "slurmctld", "-D")
            start("slurmd", "slurmd", "-D")
            if not wait_for(lambda: output("sinfo", "-h", "-o", "%T") == "idle", 60):
                pytest.fail("the node is not idle after 60 s\n" + log_tails(run))
            yield run
        finally:
            if len(daemons) == 3:
                subprocess.run(["scancel", "--full", "--user", "root"], capture_output=True, timeout=30)
                wait_for(lambda: not output("squeue", "-h", "-t", "running,completing", "-o", "%i"), 60)
            for proc in reversed(daemons):  # slurmd, slurmctld, then munged, which they need
                proc.terminate()
                try:
                    proc.wait(timeout=30)
                except subprocess.TimeoutExpired:
                    proc.kill()
                    proc.wait()
            if backup is None:
                SLURM_CONF.unlink(missing_ok=True)
            else:
                SLURM_CONF.write_bytes(backup)
            shutil.rmtree(run, ignore_errors=True)


def netcdf_files(work: Path) -> list[Path]:
    return sorted(p.relative_to(work) for p in (work / "results").rglob("*.nc"))


def timeless(ds: xr.Dataset) -> tuple[xr.Dataset, dict]:
    """The dataset and its attributes without the wall times, which differ from run to run."""
    return (ds.drop_vars([v for v in ds.data_vars if v.endswith("_wall_time")]),
            {k: v for k, v in ds.attrs.items() if not k.endswith("_wall_time")})


def assert_same_numbers(local: Path, slurm: Path):
    """Equal data variables, coordinates and attributes, wall times aside (the runs are
    deterministic and independent of the thread count, so equal means bit for bit)."""
    with xr.open_dataset(local) as a, xr.open_dataset(slurm) as b:
        (a, a_attrs), (b, b_attrs) = timeless(a), timeless(b)
        xr.testing.assert_equal(a, b)
        assert a_attrs == b_attrs, local


def test_profile_runs_the_pipeline_on_slurm_with_the_local_results(cluster, workflow, tmp_path):
    work = reduced_workflow(tmp_path)
    # The first status check after 2 s instead of the plugin's 40 s keeps the run short; the
    # one-node cluster has no accounts to give.  Each job starts Snakemake twice (batch script,
    # then job step), so the run takes several times the local one.
    proc = snakemake(work, "--profile", str(work / "config" / "slurm"),
                     "--slurm-init-seconds-before-status-checks", "2", "--slurm-no-account", timeout=1800)
    assert proc.returncode == 0, proc.stderr[-3000:]
    # The plugin names each job's rule in its comment.
    jobs = [line.split("|") for line in output("squeue", "-h", "-t", "all", "-o", "%k|%T").splitlines()]
    assert {comment.removeprefix("rule_").split("_wildcards")[0] for comment, _ in jobs} >= {
        "run_scene", "sweep_point", "gather_sweep", "figure_atlas"}
    assert {state for _, state in jobs} == {"COMPLETED"}
    assert netcdf_files(work) == netcdf_files(workflow)
    for name in netcdf_files(workflow):
        assert_same_numbers(workflow / name, work / name)
