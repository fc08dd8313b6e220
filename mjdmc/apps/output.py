"""Output folders and files that are complete or absent, never half-written, and never anyone else's.

An output folder is staged as a temporary sibling (`.NAME.XXXXXXXX`), with a
marker file `MARKER` in it, and renamed into place when complete.  An
existing folder is replaced only when it carries that marker (an earlier
mjdmc output) or is empty; the old folder is renamed aside first, the new
one renamed in, and only then is the old one removed, so one of them is
always there.  Everything is checked when staging, before a simulation:
the folder is not a file, not the current folder or one of its ancestors,
does not contain a protected file (the scenario), an existing folder is
writable (it is moved aside and removed), and its parent can be created and
written.  A recording or a video (`StagedFile`) is staged the same way as
`.NAME.XXXXXXXX.partial` beside its target, and replaces an existing file
only if that is a file of its kind (`FILE_MAGIC`).

Commits to the same folder from several processes take turns: each holds
an exclusive lock (`flock`) on the sibling `.NAME.lock` for its renames, and
removes that file when done.  New folders and files get the modes that the
process' umask gives a new folder or file (0777 or 0666 without the umask's
bits), also when they replace an existing one.
"""

from __future__ import annotations

import errno
import fcntl
import os
import shutil
import signal
import tempfile
import threading
import time
from collections.abc import Iterable, Iterator
from contextlib import contextmanager
from pathlib import Path

from mjdmc import interrupt
from mjdmc.apps import strict_json
from mjdmc.errors import ConfigError, MjdmcError

MARKER = ".mjdmc-output"
MARKER_TEXT = "Written by mjdmc: the next run writing to this folder replaces it whole.\n"
RRD_MAGIC = b"RRF"  # the first bytes of every Rerun recording (.rrd)
#: what an existing output file must start with to be replaced, by suffix: (offset, bytes, what it is)
FILE_MAGIC = {".rrd": (0, RRD_MAGIC, "a Rerun recording"), ".mp4": (4, b"ftyp", "an MP4 video")}
LOCK_WAIT = 60.0  # [s] a commit waits at most this long for another process' commit to the same folder
LOCK_POLL = 0.05  # [s] between its attempts to take the lock


def umask() -> int:
    """The process' umask (on Linux read from /proc, without changing it even for a moment)."""
    try:
        with open("/proc/self/status", encoding="ascii") as status:
            for line in status:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError):
        pass
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def new_mode(folder: bool) -> int:
    """The permission bits the umask gives a new folder (0777 without its bits) or file (0666 without)."""
    return (0o777 if folder else 0o666) & ~umask()


def _inside(path: Path, folder: Path) -> bool:
    """Whether `path` is `folder` or below it (both resolved)."""
    return path == folder or folder in path.parents


def check_output_folder(path: Path, protected: Iterable[Path] = (), key: str = "--out") -> Path:
    """`path` resolved, if replacing it with a new output folder destroys nothing; else a one-line ConfigError."""
    given = Path(path)
    if str(path) == "":
        raise ConfigError(f"{key}: expected a folder, got ''")
    try:
        resolved = given.resolve()
        if _inside(Path.cwd().resolve(), resolved):
            raise ConfigError(f"{key} {given}: is the current folder or contains it; expected a folder of its own")
        for file in protected:
            if _inside(Path(file).resolve(), resolved):
                raise ConfigError(f"{key} {given}: contains {file}, which the run reads; "
                                  f"expected a folder of its own")
        if given.is_symlink():
            raise ConfigError(f"{key} {given}: is a symbolic link; expected a folder (or a path that does not exist)")
        if given.exists() and not given.is_dir():
            raise ConfigError(f"{key} {given}: is an existing file; expected a folder (or a path that does not "
                              f"exist)")
        if given.is_dir() and not (given / MARKER).is_file() and any(given.iterdir()):
            raise ConfigError(f"{key} {given}: exists and is not an mjdmc output folder (no {MARKER} in it), so "
                              f"it is not replaced; choose a new folder, or remove this one yourself")
        if given.is_dir() and not writable(given):
            raise ConfigError(f"{key} {given}: is read-only, so it cannot be replaced (it is moved aside and "
                              f"removed); make it writable, or choose another folder")
    except (OSError, RuntimeError) as err:  # RuntimeError: a symbolic link loop
        raise ConfigError(f"{key} {given}: cannot be checked ({getattr(err, 'strerror', None) or err})") from None
    return resolved


def writable(folder: Path) -> bool:
    """Whether this process may add, remove and rename entries in `folder` and move it to another
    parent (write and search permission on it; `os.access`, so root may write in any folder)."""
    mode = os.W_OK | os.X_OK
    if os.access in os.supports_effective_ids:
        return os.access(folder, mode, effective_ids=True)
    return os.access(folder, mode)


def _make_parents(folder: Path, key: str, given: Path) -> list[Path]:
    """Create `folder` and its missing ancestors; returns those created, deepest first."""
    missing = []
    at = folder
    while not at.exists() and not at.is_symlink():
        missing.append(at)
        at = at.parent
    for created in reversed(missing):
        try:
            created.mkdir()
        except OSError as err:
            _remove_empty(missing[missing.index(created) + 1:])
            raise ConfigError(f"{key} {given}: cannot create {created} ({err.strerror or err})") from None
    return missing


def _remove_empty(folders: list[Path]) -> None:
    """Remove the folders (deepest first) that are still empty."""
    for folder in folders:
        try:
            folder.rmdir()
        except OSError:
            return


_STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)
_held: list[list[int]] = []  # per open `signals_deferred` block: the signals it caught, in order


@contextmanager
def signals_deferred() -> Iterator[None]:
    """SIGINT and SIGTERM wait until the block is done (a rename pair is never cut in two).

    Inside the block the two signals are caught by a handler that only notes
    them; on leaving, the handlers of before are put back and each noted
    signal is raised again, so it reaches them then.  (Blocking the signals
    with `pthread_sigmask` would not do: it masks the calling thread only, and
    a process with another thread alive (a process pool's manager, tqdm's
    monitor) has the signal delivered there, and Python runs its handler in
    the main thread at once, inside the block.)  Python runs signal handlers
    in the main thread only, so a block in another thread has nothing to
    defer.  A signal that is ignored stays ignored.  Inside
    `mjdmc.interrupt.catch_stop_signals` there is nothing to defer either:
    its handler only notes the signal."""
    if threading.current_thread() is not threading.main_thread() or interrupt.catching():
        yield
        return
    caught: list[int] = []

    def note(signum, frame):
        caught.append(signum)

    previous = {}
    for s in _STOP_SIGNALS:
        handler = signal.getsignal(s)
        if handler is not signal.SIG_IGN and handler is not None:  # None: installed outside Python
            previous[s] = signal.signal(s, note)
    _held.append(caught)
    try:
        yield
    finally:
        _held.pop()
        for s, handler in previous.items():
            signal.signal(s, handler)
        for s in dict.fromkeys(caught):
            signal.raise_signal(s)  # the handler of before runs now (an enclosing block notes it again)


def signal_pending() -> bool:
    """Whether SIGINT or SIGTERM arrived inside the open `signals_deferred` blocks."""
    return any(_held)


class FolderLock:
    """An exclusive lock of the output folder `path` between processes: `flock` on the sibling
    `.NAME.lock`, created for the lock and removed on release.

    A process that opened the file just before its holder removed it finds, once it has the lock,
    that the name leads to another file than the one it locked, and tries again.  Waiting longer than
    LOCK_WAIT is a one-line MjdmcError naming the contention."""

    def __init__(self, path: Path, key: str = "--out"):
        self.path = Path(path)
        self.key = key
        self.file = self.path.parent / f".{self.path.name}.lock"
        self.fd: int | None = None

    def __enter__(self) -> FolderLock:
        deadline = time.monotonic() + LOCK_WAIT
        while True:
            try:
                fd = os.open(self.file, os.O_RDWR | os.O_CREAT, new_mode(folder=False))
            except OSError as err:
                raise MjdmcError(f"{self.key} {self.path}: cannot create its lock {self.file} "
                                 f"({err.strerror or err})") from None
            try:
                self._lock(fd, deadline)
                if self._still_named(fd):
                    self.fd = fd
                    return self
            except BaseException:
                os.close(fd)
                raise
            os.close(fd)  # its holder removed it meanwhile: lock the file that has the name now

    def _lock(self, fd: int, deadline: float) -> None:
        """Wait for the lock on `fd` until `deadline` (then a one-line MjdmcError naming the contention)."""
        while True:
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                return
            except OSError as err:
                if err.errno not in (errno.EAGAIN, errno.EACCES):
                    raise MjdmcError(f"{self.key} {self.path}: cannot lock {self.file} ({err.strerror or err})") \
                        from None
            if time.monotonic() > deadline:
                raise MjdmcError(f"{self.key} {self.path}: another process has been putting its output in place "
                                 f"for over {LOCK_WAIT:g} s (it holds {self.file}); try again once it is done")
            time.sleep(LOCK_POLL)

    def _still_named(self, fd: int) -> bool:
        """Whether `self.file` still names the file open as `fd`."""
        try:
            named = os.stat(self.file)
        except FileNotFoundError:
            return False
        held = os.fstat(fd)
        return (named.st_dev, named.st_ino) == (held.st_dev, held.st_ino)

    def __exit__(self, *exc) -> None:
        fd, self.fd = self.fd, None
        try:
            os.unlink(self.file)  # while holding it: a waiter then sees the name gone and starts over
        except OSError:
            pass
        os.close(fd)


class StagedFolder:
    """A new output folder built in a temporary sibling of `path`, then put in its place by `commit()`.

    Creating one checks `path` (`check_output_folder`) and creates the
    stage, so that a bad target fails before any simulation; `discard()`
    removes the stage and any parent folder created for it."""

    def __init__(self, path: Path, protected: Iterable[Path] = (), key: str = "--out"):
        self.path = Path(path)
        self.key = key
        check_output_folder(self.path, protected, key)
        parent = self.path.parent
        self._created = _make_parents(parent, key, self.path)
        try:
            self.tmp = Path(tempfile.mkdtemp(prefix=f".{self.path.name}.", dir=parent))
            self.tmp.chmod(new_mode(folder=True))  # as a new folder (mkdtemp's are private)
            (self.tmp / MARKER).write_text(MARKER_TEXT)
        except OSError as err:
            if hasattr(self, "tmp"):
                shutil.rmtree(self.tmp, ignore_errors=True)
            _remove_empty(self._created)
            raise ConfigError(f"{key} {self.path}: cannot write in {parent} ({err.strerror or err})") from None

    def commit(self) -> None:
        """Put the stage in place of `path`: old aside, new in (signals deferred, the folder's lock held),
        then the old removed."""
        with signals_deferred(), FolderLock(self.path, self.key):
            check_output_folder(self.path, key=self.key)  # nothing of the user's appeared there meanwhile
            aside = None
            try:
                if self.path.exists():
                    aside = Path(tempfile.mkdtemp(prefix=f".{self.path.name}.old.", dir=self.path.parent))
                    self.path.rename(aside / self.path.name)
                self.tmp.rename(self.path)
            except OSError as err:
                kept = ""
                if aside is not None:
                    try:
                        if (aside / self.path.name).exists():
                            (aside / self.path.name).rename(self.path)
                        aside.rmdir()
                    except OSError:
                        kept = f"; the earlier folder is in {aside / self.path.name}"
                raise MjdmcError(f"{self.key} {self.path}: could not be put in place ({err.strerror or err}){kept}") \
                    from None
        if aside is not None:
            shutil.rmtree(aside, ignore_errors=True)

    def discard(self) -> None:
        """Remove the stage (and the parents created for it)."""
        shutil.rmtree(self.tmp, ignore_errors=True)
        _remove_empty(self._created)


def check_output_file(path: Path, suffix: str, key: str) -> Path:
    """`path` resolved, if it may be (over)written by a recording or a video: it ends in `suffix`
    (one of `FILE_MAGIC`) and is absent or a file of that kind; else a one-line ConfigError."""
    given = Path(path)
    if str(path) == "" or given.suffix != suffix or given.name == suffix:
        raise ConfigError(f"{key}: expected a file name ending in {suffix}, got {str(path)!r}")
    if given.is_dir():
        raise ConfigError(f"{key} {given}: is a folder; expected a {suffix} file")
    if given.exists():
        offset, magic, kind = FILE_MAGIC[suffix]
        try:
            with open(given, "rb") as f:
                head = f.read(offset + len(magic))[offset:]
        except OSError as err:
            raise ConfigError(f"{key} {given}: cannot be read to check it ({err.strerror or err})") from None
        if head != magic:
            raise ConfigError(f"{key} {given}: exists and is not {kind}, so it is not replaced")
    return given.resolve()


class StagedFile:
    """A new file written as `.NAME.XXXXXXXX.partial` beside `path`, renamed into place by `commit()`."""

    def __init__(self, path: Path, key: str, suffix: str = ".rrd"):
        self.path = Path(path)
        self.key = key
        check_output_file(self.path, suffix, key)
        self._created = _make_parents(self.path.parent, key, self.path)
        try:
            fd, name = tempfile.mkstemp(prefix=f".{self.path.name}.", suffix=".partial", dir=self.path.parent)
        except OSError as err:
            _remove_empty(self._created)
            raise ConfigError(f"{key} {self.path}: cannot write in {self.path.parent} "
                              f"({err.strerror or err})") from None
        os.close(fd)
        os.chmod(name, new_mode(folder=False))  # as a new file (mkstemp's are private)
        self.tmp = Path(name)

    def commit(self) -> None:
        try:
            self.tmp.replace(self.path)
        except OSError as err:
            raise MjdmcError(f"{self.key} {self.path}: could not be put in place ({err.strerror or err})") from None

    def discard(self) -> None:
        self.tmp.unlink(missing_ok=True)
        _remove_empty(self._created)


def check_distinct(folder: Path, files: dict[str, Path]) -> None:
    """No output file is the output folder, inside it, contains it, or is another output (ConfigError)."""
    folder = Path(folder).resolve()
    seen: dict[Path, str] = {}
    for key, file in files.items():
        resolved = Path(file).resolve()
        if _inside(resolved, folder) or _inside(folder, resolved):
            raise ConfigError(f"{key} {file}: overlaps the output folder {folder} (which is replaced whole); "
                              f"expected a path outside it")
        if resolved in seen:
            raise ConfigError(f"{key} {file}: is also {seen[resolved]}; expected two different paths")
        seen[resolved] = key


@contextmanager
def atomic_output_dir(path: Path, protected: Iterable[Path] = ()) -> Iterator[Path]:
    """Yield a staged folder (`StagedFolder`); on success it replaces `path`, on error it is removed."""
    staged = StagedFolder(path, protected, key="output folder")
    try:
        yield staged.tmp
        staged.commit()
    except BaseException:
        staged.discard()
        raise


def write_json(path: Path, payload: dict) -> None:
    Path(path).write_text(strict_json.dumps(payload, indent=2) + "\n")
