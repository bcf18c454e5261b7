"""Output paths refused before the work; writes through a temporary that says what it is."""

import errno
import os
import signal
import subprocess
import sys

import pytest

from soilsph import files
from soilsph.errors import OutputError, Stopped, WriteError


def _immutable(path):
    """A directory no one can create files in, root included (chattr +i), or None."""
    path.mkdir()
    if os.geteuid() != 0:
        path.chmod(0o555)
        return path
    done = subprocess.run(["chattr", "+i", str(path)], capture_output=True).returncode == 0
    return path if done else None


@pytest.fixture
def read_only_dir(tmp_path):
    path = _immutable(tmp_path / "read-only")
    if path is None:
        pytest.skip("root, and chattr +i is not available here")
    yield path
    subprocess.run(["chattr", "-i", str(path)], capture_output=True)
    path.chmod(0o755)


@pytest.fixture
def scene(tmp_path):
    path = tmp_path / "scene.yaml"
    path.write_text("scene: rod\n")
    return path


# Each case: (a function of tmp_path and the input file giving the output path, words of the reason).
REFUSED = {
    "empty": (lambda tmp, scene: "", "the path is empty"),
    "directory": (lambda tmp, scene: str(tmp), "it is a directory"),
    "trailing-slash": (lambda tmp, scene: f"{tmp}/new/", "ends in a slash"),
    "the-input-itself": (lambda tmp, scene: str(scene), "it is also an input"),
    "the-input-by-another-name": (lambda tmp, scene: f"{tmp}/../{tmp.name}/scene.yaml", "it is also an input"),
    "dev-null": (lambda tmp, scene: os.devnull, "not a regular file"),
    "parent-is-a-file": (lambda tmp, scene: f"{scene}/out.nc", "is not a directory"),
    "name-too-long-for-its-temporary": (lambda tmp, scene: f"{tmp}/{'r' * 240}.nc", "more than the 255 bytes"),
    "directory-name-too-long": (lambda tmp, scene: f"{tmp}/{'d' * 300}/out.nc", "longer than the 255 bytes"),
    "sys": (lambda tmp, scene: "/sys/soilsph-test.nc", "no file can be created in /sys"),
    "under-sys": (lambda tmp, scene: "/sys/new/dir/out.nc", "no file can be created in /sys"),
}


@pytest.mark.parametrize("case", REFUSED)
def test_unwritable_outputs_are_refused_with_the_path_and_the_reason(case, tmp_path, scene):
    make, reason = REFUSED[case]
    out = make(tmp_path, scene)
    before = sorted(os.listdir(tmp_path))
    with pytest.raises(OutputError) as info:
        files.check([out], inputs=[scene])
    msg = str(info.value)
    assert "\n" not in msg and reason in msg
    assert msg.startswith(f"cannot write {out or repr(out)}: ")
    assert sorted(os.listdir(tmp_path)) == before  # the probe left nothing


def test_a_directory_no_one_can_write_is_refused(read_only_dir):
    with pytest.raises(OutputError, match=f"no file can be created in {read_only_dir}"):
        files.check([read_only_dir / "out.nc"])
    with pytest.raises(OutputError, match=f"no file can be created in {read_only_dir}"):
        files.check([read_only_dir / "missing" / "out.nc"])


def test_an_output_named_twice_is_refused(tmp_path):
    with pytest.raises(OutputError, match="it is named twice"):
        files.check([tmp_path / "a.nc", tmp_path / "b.csv", f"{tmp_path}/./a.nc"])


def test_missing_directories_are_fine_and_not_created_by_the_check(tmp_path):
    files.check([tmp_path / "new" / "deeper" / "out.nc", tmp_path / "out.nc"])
    assert os.listdir(tmp_path) == []


def test_a_write_creates_missing_directories_and_leaves_only_the_result(tmp_path):
    out = files.write_text(tmp_path / "new" / "deeper" / "table.csv", "a,b\n")
    assert out.read_text() == "a,b\n" and os.listdir(out.parent) == ["table.csv"]
    umask = os.umask(0)
    os.umask(umask)
    assert out.stat().st_mode & 0o777 == 0o666 & ~umask


@pytest.mark.parametrize("failure, cause", [
    (OSError(errno.ENOSPC, os.strerror(errno.ENOSPC)), "No space left on device"),
    (OSError(errno.EDQUOT, os.strerror(errno.EDQUOT)), "Disk quota exceeded"),
    (RuntimeError("NetCDF: HDF error"), "NetCDF: HDF error"),
])
def test_a_failed_write_keeps_the_old_file_and_names_the_cause(tmp_path, failure, cause):
    out = tmp_path / "result.nc"
    out.write_text("old")
    with pytest.raises(WriteError) as info:
        with files.replacing(out) as tmp:
            tmp.write_text("half")
            raise failure
    assert str(info.value) == f"cannot write {out}: {cause}; the existing file is unchanged"
    assert out.read_text() == "old" and os.listdir(tmp_path) == ["result.nc"]


@pytest.mark.parametrize("stop", [KeyboardInterrupt, SystemExit, ValueError])
def test_anything_else_that_stops_a_write_removes_the_temporary_and_passes_through(tmp_path, stop):
    with pytest.raises(stop):
        with files.replacing(tmp_path / "result.nc") as tmp:
            tmp.write_text("half")
            raise stop()
    assert os.listdir(tmp_path) == []


def test_the_temporary_says_what_it_is_and_whose_it_is(tmp_path):
    tmp = files.temporary(tmp_path / "rod.nc")
    assert tmp.parent == tmp_path
    assert tmp.name.startswith(".rod.nc.") and tmp.name.endswith(f".{os.getpid()}.soilsph-tmp")


def _dead_pid():
    proc = subprocess.Popen([sys.executable, "-c", "pass"])
    proc.wait()
    return proc.pid


def test_a_write_removes_this_hosts_temporaries_of_ended_processes_only(tmp_path):
    out = tmp_path / "rod.nc"
    live = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        here = files.temporary(out).name.removesuffix(f".{os.getpid()}.soilsph-tmp")  # ".rod.nc.<host>"
        dead = tmp_path / f"{here}.{_dead_pid()}.soilsph-tmp"
        alive = tmp_path / f"{here}.{live.pid}.soilsph-tmp"
        elsewhere = tmp_path / f".rod.nc.otherhost.{_dead_pid()}.soilsph-tmp"
        other_file = tmp_path / f".rod.nc.x.nc.{here.rsplit('.', 1)[1]}.{_dead_pid()}.soilsph-tmp"
        for path in (dead, alive, elsewhere, other_file):
            path.write_text("stale")
        files.write_text(out, "new")
        assert sorted(os.listdir(tmp_path)) == sorted(p.name for p in (out, alive, elsewhere, other_file))
    finally:
        live.kill()
        live.wait()


def test_a_stop_signal_waits_for_the_writer_and_then_discards_its_file(tmp_path):
    """The writer runs to its end (stopping inside netCDF can deadlock it), then the
    signal reaches the handler that was in place."""
    out = tmp_path / "result.nc"
    finished = []
    with pytest.raises(KeyboardInterrupt):
        with files.replacing(out) as tmp:
            os.kill(os.getpid(), signal.SIGINT)
            tmp.write_text("whole")
            finished.append(True)
    assert finished and os.listdir(tmp_path) == []
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler


def test_a_held_signal_whose_handler_returns_still_stops_the_write(tmp_path):
    seen = []
    previous = signal.signal(signal.SIGTERM, lambda signum, frame: seen.append(signum))
    try:
        with pytest.raises(Stopped):
            with files.replacing(tmp_path / "result.nc") as tmp:
                os.kill(os.getpid(), signal.SIGTERM)
                tmp.write_text("whole")
    finally:
        signal.signal(signal.SIGTERM, previous)
    assert seen == [signal.SIGTERM] and os.listdir(tmp_path) == []
