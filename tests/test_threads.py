"""soilsph.threads: where the thread count comes from, when a second thread is used, how
idle threads wait, and that none of it changes a result."""

import os
import re
import subprocess
import sys

import numba
import numpy as np
import pytest

from soilsph import simulate, threads
from soilsph.cli import main

from conftest import ROOT, cylinder

POOL = numba.config.NUMBA_NUM_THREADS


@pytest.fixture
def clean_env(monkeypatch):
    for name in ("SOILSPH_THREADS", "OMP_NUM_THREADS"):
        monkeypatch.delenv(name, raising=False)
    return monkeypatch


def test_the_count_comes_from_the_argument_then_the_environment_then_the_pool(clean_env):
    assert threads.requested() == POOL
    clean_env.setenv("OMP_NUM_THREADS", "1")
    assert threads.requested() == 1
    clean_env.setenv("SOILSPH_THREADS", str(POOL))
    assert threads.requested() == POOL  # SOILSPH_THREADS before OMP_NUM_THREADS
    assert threads.requested(1) == 1  # the argument before both
    assert threads.requested(POOL + 7) == POOL  # never more than numba's pool


@pytest.mark.parametrize("bad", ["0", "-1", "two", "1.5", "1e3", True])
def test_a_count_that_is_not_a_whole_number_of_threads_is_refused(clean_env, bad):
    with pytest.raises(threads.ThreadsError, match="whole number"):
        threads.requested(bad)
    if isinstance(bad, str):
        clean_env.setenv("SOILSPH_THREADS", bad)
        with pytest.raises(threads.ThreadsError, match="SOILSPH_THREADS"):
            threads.requested()


def test_small_operators_run_on_one_thread():
    assert threads.for_entries(threads.PARALLEL_ENTRIES - 1, 2) == 1
    assert threads.for_entries(threads.PARALLEL_ENTRIES, 2) == 2
    assert threads.for_entries(10 * threads.PARALLEL_ENTRIES, 1) == 1


def _wait_policy(env):
    code = "import os, soilsph; print(os.environ.get('OMP_WAIT_POLICY'))"
    return subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                          check=True).stdout.strip()


def test_idle_threads_sleep_unless_the_user_chose_otherwise():
    env = {k: v for k, v in os.environ.items() if k != "OMP_WAIT_POLICY"}
    assert _wait_policy(env) == "PASSIVE"
    assert _wait_policy({**env, "OMP_WAIT_POLICY": "ACTIVE"}) == "ACTIVE"


def test_the_run_records_its_threads_and_they_change_no_bit(clean_env):
    # About 31,000 particles (R/10 on a 5 m disk): above the one-thread size.
    sc = cylinder(time={"end": 7200.0, "outputs": [3600.0, 7200.0], "integrator": "euler", "step": None})
    one = simulate(sc, threads_requested=1)
    assert one.attrs["threads"] == 1 and one.attrs["neighbour_entries"] >= threads.PARALLEL_ENTRIES
    many = simulate(sc, threads_requested=POOL)
    assert many.attrs["threads"] == POOL
    np.testing.assert_array_equal(one.temperature.values, many.temperature.values)
    np.testing.assert_array_equal(one.moisture.values, many.moisture.values)
    assert numba.get_num_threads() == POOL  # the caller's count is restored


def test_a_small_run_uses_one_thread_whatever_was_asked(short_cylinder):
    assert simulate(short_cylinder, threads_requested=POOL).attrs["threads"] == 1


@pytest.mark.parametrize("args, env", [(["--threads", "0"], {}), ([], {"SOILSPH_THREADS": "lots"})])
def test_the_cli_refuses_a_bad_count_in_one_line(tmp_path, capsys, clean_env, args, env):
    for name, value in env.items():
        clean_env.setenv(name, value)
    out = tmp_path / "x.nc"
    assert main(["run", str(ROOT / "config" / "scenes" / "rod.yaml"), "-o", str(out), *args]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "threads" in err.lower() and not out.exists()


def test_every_snakemake_rule_declares_its_threads_and_passes_them_on():
    text = (ROOT / "Snakefile").read_text()
    rules = re.split(r"\nrule ", text)[1:]
    for rule in rules:
        name = rule.split(":", 1)[0]
        if name == "all":
            continue
        assert re.search(r"\n    threads: \d", rule), f"rule {name} declares no threads"
        if re.search(r"soilsph (run|sweep-run)|soilsph\.catalogue", rule):
            assert "--threads {threads}" in rule, f"rule {name} does not pass its threads on"
