"""Output files: refused before the work when they could not be written, and written
under a temporary name that is renamed into place, so a result is whole or absent.

The temporary sits beside its destination, as ``.<name>.<host>.<pid>.soilsph-tmp``: on
the same file system, so the rename is atomic, and named for what it is.  A process
killed outright (SIGKILL) cannot remove its temporary; the next write to the same path
removes those whose process has ended.  Only this host's: on a shared file system
(a cluster's) another host's process IDs say nothing here.

Missing parent directories are created when the file is written, for every output.
"""

from __future__ import annotations

import errno
import os
import re
import signal
import socket
import stat
from contextlib import contextmanager, suppress
from pathlib import Path

from .errors import STOP_SIGNALS, OutputError, Stopped, WriteError

TEMPORARY_SUFFIX = ".soilsph-tmp"
_HOST = re.sub(r"[^A-Za-z0-9_-]", "_", socket.gethostname().split(".")[0]) or "host"


def temporary(path: str | os.PathLike) -> Path:
    """The name ``path`` is written under until it is complete (this process's)."""
    path = Path(path)
    return path.with_name(f".{path.name}.{_HOST}.{os.getpid()}{TEMPORARY_SUFFIX}")


def check(outputs, inputs=()) -> None:
    """Refuse (OutputError, one line naming the path) an output that the write at the end
    of a run could not make.

    Refused: an empty path; a directory; anything but a regular file, devices such as
    /dev/null included (the result is renamed into place, which would replace the
    device); one of ``inputs``; a path named twice; a name too long for its temporary;
    a directory in which no file can be created (tried, since permission bits say
    nothing to root and nothing about read-only file systems).
    """
    seen = []
    for out in outputs:
        name = os.fspath(out)
        reason = _refusal(name, inputs, probe=True)
        if reason is None and any(_same(name, other) for other in seen):
            reason = "it is named twice"
        if reason:
            raise OutputError(f"cannot write {name or repr(name)}: {reason}")
        seen.append(name)


def _refusal(name: str, inputs=(), probe: bool = False) -> str | None:
    if not name:
        return "the path is empty"
    if name.endswith(("/", os.sep)):
        return "it names a directory (it ends in a slash)"
    path = Path(name)
    try:
        st = path.stat()
    except OSError as err:
        if err.errno not in (errno.ENOENT, errno.ENOTDIR, errno.ENAMETOOLONG):
            return err.strerror  # e.g. a symbolic link loop
        st = None  # told apart below, with the directory or the lengths named
    if st is not None:
        if stat.S_ISDIR(st.st_mode):
            return "it is a directory"
        if not stat.S_ISREG(st.st_mode):
            return ("it is not a regular file but a device, pipe or socket (a result is renamed into place, "
                    "which would replace it)")
    for source in inputs:
        if _same(name, source):
            return f"it is also an input ({os.fspath(source)})"
    directory, missing = _existing_ancestor(path.parent)
    if directory is None:
        return "none of its parent directories exists"
    if not directory.is_dir():
        return f"{directory} is not a directory"
    longest = _name_max(directory)
    for part in missing:
        if len(os.fsencode(part)) > longest:
            return f"the directory name {part[:24]}... is longer than the {longest} bytes {directory} allows"
    tmp = temporary(path).name
    if len(os.fsencode(tmp)) > longest:
        return (f"its name is {len(os.fsencode(path.name))} bytes, and its temporary name {tmp[:12]}...{tmp[-24:]} "
                f"{len(os.fsencode(tmp))}, more than the {longest} bytes {directory} allows")
    if probe:
        trial = directory / (tmp if not missing else temporary(directory / missing[-1]).name)
        try:
            os.close(os.open(trial, os.O_WRONLY | os.O_CREAT, 0o600))
        except OSError as err:
            return f"no file can be created in {directory} ({err.strerror})"
        with suppress(OSError):
            os.unlink(trial)
    return None


def _existing_ancestor(directory: Path) -> tuple[Path | None, list[str]]:
    """The nearest directory above (or at) ``directory`` that exists, and the names below
    it that do not yet (the nearest one last)."""
    missing = []
    while not os.path.lexists(directory):
        if directory.parent == directory:
            return None, missing
        missing.append(directory.name)
        directory = directory.parent
    return directory, missing


def _name_max(directory: Path) -> int:
    try:
        return os.pathconf(directory, "PC_NAME_MAX")
    except (OSError, ValueError):
        return 255


def _same(a, b) -> bool:
    try:
        return os.path.samefile(a, b)
    except OSError:
        return os.path.abspath(a) == os.path.abspath(b)


@contextmanager
def replacing(path: str | os.PathLike):
    """``with replacing(path) as tmp: <write tmp>``: on success ``tmp`` is renamed onto
    ``path``; on any failure it is removed and an existing ``path`` is left as it was.

    SIGINT, SIGTERM and SIGHUP are held while the writer runs (``HeldSignals``); one
    that came discards the finished temporary and is then delivered.  An OSError or
    RuntimeError from the writer (netCDF reports HDF errors as RuntimeError) becomes a
    WriteError naming the path and, where it can be told, the cause: a full disk or
    the file-size limit.
    """
    path = Path(path)
    reason = _refusal(os.fspath(path))
    if reason:
        raise OutputError(f"cannot write {path}: {reason}")
    tmp = temporary(path)
    held = HeldSignals()
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        remove_stale(path)
        tmp.unlink(missing_ok=True)  # only an ended process with this PID can have left it
        yield tmp
        if held.caught:  # delivered below, once the temporary is gone; if its handler returns, this stands
            raise Stopped(held.caught[0])
        os.replace(tmp, path)
    except BaseException as err:
        cause = _cause(err, tmp) if isinstance(err, (OSError, RuntimeError)) else None
        with suppress(OSError):
            tmp.unlink(missing_ok=True)
        held.release()
        if cause is None or isinstance(err, WriteError):
            raise
        kept = "the existing file is unchanged" if path.exists() else "nothing was written"
        raise WriteError(f"cannot write {path}: {cause}; {kept}") from err
    held.release()


class HeldSignals:
    """Hold SIGINT, SIGTERM and SIGHUP from now until ``release``, which delivers the first
    that came to the handler that was in place (raising KeyboardInterrupt, or ending the
    process).  An exception raised from a signal handler inside xarray's netCDF code can
    leave its file lock held, and the writer's own clean-up then waits on it for ever;
    so files are read and written whole, and a stop takes effect after.  Outside the main
    thread, where handlers cannot be set, nothing is held."""

    def __init__(self):
        self.caught: list[int] = []
        self._previous = {}
        try:
            for signum in STOP_SIGNALS:
                handler = signal.getsignal(signum)
                if handler not in (signal.SIG_IGN, None):
                    self._previous[signum] = signal.signal(signum, self._hold)
        except ValueError:
            pass

    def _hold(self, signum, frame):
        self.caught.append(signum)

    def release(self) -> None:
        previous, self._previous = self._previous, {}
        for signum, handler in previous.items():
            signal.signal(signum, handler)
        if self.caught and previous:
            signal.raise_signal(self.caught[0])


@contextmanager
def signals_held():
    """``HeldSignals`` for the length of a block."""
    held = HeldSignals()
    try:
        yield held
    finally:
        held.release()


def _cause(err: BaseException, tmp: Path) -> str:
    """Why writing ``tmp`` failed, read before it is removed (its size, the free space)."""
    import resource

    try:
        size = tmp.stat().st_size
    except OSError:
        size = 0
    limit = resource.getrlimit(resource.RLIMIT_FSIZE)[0]
    if limit != resource.RLIM_INFINITY and size >= limit:
        return f"the file-size limit of {limit} bytes was reached (RLIMIT_FSIZE, ulimit -f)"
    if isinstance(err, OSError) and err.strerror:
        return err.strerror
    try:
        fs = os.statvfs(tmp.parent)
        free = (fs.f_bfree if os.geteuid() == 0 else fs.f_bavail) * fs.f_frsize
    except OSError:
        free = None
    if free is not None and free < 2**20:
        return f"no space left on the device ({free} bytes free)"
    return str(err) or type(err).__name__


def remove_stale(path: str | os.PathLike) -> list[Path]:
    """Remove the temporaries of ``path`` left by this host's processes that have ended."""
    path = Path(path)
    head, removed = f".{path.name}.{_HOST}.", []
    try:
        entries = os.listdir(path.parent)
    except OSError:
        return removed
    for entry in entries:
        if not (entry.startswith(head) and entry.endswith(TEMPORARY_SUFFIX)):
            continue
        pid = entry[len(head):-len(TEMPORARY_SUFFIX)]
        if pid.isdigit() and not _alive(int(pid)):
            with suppress(FileNotFoundError):
                os.unlink(path.parent / entry)
                removed.append(path.parent / entry)
    return removed


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # another user's process
        return True
    return True


def write_text(path: str | os.PathLike, text: str) -> Path:
    """Write ``text`` to ``path`` through a temporary (see ``replacing``)."""
    with replacing(path) as tmp:
        tmp.write_text(text)
    return Path(path)
