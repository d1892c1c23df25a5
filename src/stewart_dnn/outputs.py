"""Writing results safely: one writer per output directory, no half-written file under its
final name, and OS errors in words.

* :func:`lock_directory` — an OS file lock (``fcntl.flock``) on ``.stewart-dnn.lock`` inside
  the directory, holding the writer's pid and command. A second writer, in another process
  or another thread, is refused with an :class:`~stewart_dnn.errors.OutputError` naming the
  holder; the kernel drops the lock when its process ends, however it ends, so a lock file
  left by a killed process never blocks. Re-entrant within one thread (``Result.save``
  inside a CLI command that holds the lock already).
* :func:`output_directory` — what a ``--out`` option means: the path checked (not empty,
  not a file, writable), created, locked; an existing non-empty directory refused unless
  ``overwrite`` (or ``resume``) is asked for.
* :func:`staged` — files written to temporary names in their directory, flushed to disk,
  and renamed over their final names (``os.replace``) only when every one of them is
  complete; on an error (or Ctrl-C) the temporary files are removed and the old files, if
  any, are untouched. A final name that is a symbolic link or a special file (a device, a
  FIFO) is refused, never written through or replaced; :func:`check_output_file` checks a
  single output file's option the same way, before any work. :func:`atomic_path`,
  :func:`write_text`, :func:`write_bytes`: one file.
* :func:`os_error_message` — ``"PATH: the name is too long for the file system"``, not
  ``[Errno 36] File name too long``.
"""

from __future__ import annotations

import contextlib
import errno
import os
import shlex
import stat
import sys
import tempfile
import threading
from collections.abc import Iterator
from pathlib import Path

from .errors import OutputError

try:  # POSIX; where there is no fcntl (Windows) directories are not locked
    import fcntl
except ImportError:  # pragma: no cover
    fcntl = None  # type: ignore[assignment]

__all__ = ["LOCK_NAME", "INCOMPLETE_NAME", "lock_directory", "output_directory", "staged",
           "atomic_path", "write_text", "write_bytes", "os_error_message", "check_path",
           "check_output_file", "check_complete", "is_partial"]

LOCK_NAME = ".stewart-dnn.lock"
# Present while a command writes a directory, removed when every file is complete.
INCOMPLETE_NAME = ".stewart-dnn.incomplete"
# Temporary names: ".<stem>.<random>.partial<suffix>" (the suffix kept last, so that writers
# which choose the format by it, or append it — numpy's savez — write the right thing).
_PARTIAL = ".partial"

_WORDS = {
    errno.EEXIST: "exists already and is not a directory",
    errno.ENAMETOOLONG: "the name is too long for the file system",
    errno.ENOTDIR: "a part of the path is a file, not a directory",
    errno.EISDIR: "is a directory",
    errno.ENOENT: "no such file or directory",
    errno.EACCES: "permission denied",
    errno.EPERM: "not permitted",
    errno.EROFS: "the file system is read-only",
    errno.ENOSPC: "no space left on the device",
    errno.EDQUOT: "the disk quota is exhausted",
    errno.ELOOP: "too many levels of symbolic links",
    errno.EINVAL: "not a valid path here",
}


def os_error_message(exc: OSError, path: object = None) -> str:
    """``"PATH: what is wrong, in words"`` for an ``OSError`` (``path`` defaults to the
    error's own file name)."""
    where = path if path is not None else (exc.filename if exc.filename is not None else "")
    what = _WORDS.get(exc.errno or 0) or (exc.strerror or str(exc)).lower() or "cannot write"
    return f"{where}: {what}" if where != "" else what


def check_path(path: object, flag: str) -> Path:
    """``path`` as a :class:`Path`; an empty one (``--out ""``) is an error naming ``flag``."""
    text = os.fspath(path) if isinstance(path, (str, os.PathLike)) else None
    if text is None or not str(text).strip():
        raise OutputError(f"{flag}: expected a path, got {path!r}")
    return Path(text)


def is_partial(name: str) -> bool:
    """Whether a file name is one of :func:`staged`'s temporary names (or the lock)."""
    return name in (LOCK_NAME, INCOMPLETE_NAME) or (name.startswith(".") and _PARTIAL in name)


# ---------------------------------------------------------------------- the lock
_held: dict[tuple[str, int], list] = {}  # (directory, thread) -> [file object, depth]
_held_guard = threading.Lock()


def _command() -> str:
    argv = list(sys.argv) or ["python"]
    name = Path(argv[0]).name
    if name in ("__main__.py", "cli.py") or name.startswith("stewart-dnn"):
        argv[0] = "stewart-dnn"
    return shlex.join(argv)


def _holder(lock_path: Path) -> str:
    try:
        text = lock_path.read_text(encoding="utf-8", errors="replace").strip()
    except OSError:
        text = ""
    return text or "a process that has not written its name yet"


@contextlib.contextmanager
def lock_directory(directory: str | Path, flag: str = "output directory",
                   command: str | None = None) -> Iterator[Path]:
    """Hold the writer's lock on ``directory`` (which must exist) for the ``with`` block.

    Raises :class:`OutputError` (``"FLAG DIR: being written by pid N (COMMAND); ..."``)
    when another process or thread holds it. ``command`` is what the lock file says about
    this writer (default: this process's command line)."""
    d = Path(directory)
    key = (os.path.realpath(d), threading.get_ident())
    with _held_guard:
        entry = _held.get(key)
        if entry is not None:
            entry[1] += 1
    if entry is not None:  # this thread holds it already
        try:
            yield d
        finally:
            with _held_guard:
                entry[1] -= 1
        return
    fh = _acquire(d, flag, command or _command())
    with _held_guard:
        _held[key] = [fh, 1]
    try:
        yield d
    finally:
        with _held_guard:
            del _held[key]
        _release(d / LOCK_NAME, fh)


def _open_lock(path: Path, flag: str, d: Path):
    """The lock file, opened for writing without following a link and only if it is this
    module's own: a new file (``O_CREAT | O_EXCL``), or a regular file with one name that a
    killed writer left. A symbolic link, a special file or a second name of another file at
    the lock's name is refused: writing the holder's pid there would overwrite its target."""
    flags = os.O_RDWR | getattr(os, "O_NOFOLLOW", 0) | getattr(os, "O_CLOEXEC", 0)
    try:
        try:
            fd = os.open(path, flags | os.O_CREAT | os.O_EXCL, 0o644)
        except FileExistsError:
            fd = os.open(path, flags | getattr(os, "O_NONBLOCK", 0))  # a FIFO must not block
    except OSError as exc:
        if path.is_symlink():
            raise OutputError(f"{flag} {d}: {path.name} is a symbolic link; refusing to "
                              "write through it (remove it)") from None
        raise OutputError(f"{flag} {d}: cannot write there "
                          f"({os_error_message(exc, path)})") from None
    st = os.fstat(fd)
    if not stat.S_ISREG(st.st_mode) or st.st_nlink != 1:
        os.close(fd)
        what = "is not a regular file" if not stat.S_ISREG(st.st_mode) else (
            "is another name of a file (a hard link)")
        raise OutputError(f"{flag} {d}: {path.name} {what}; refusing to write into it "
                          "(remove it)")
    return os.fdopen(fd, "r+", encoding="utf-8")


def _acquire(d: Path, flag: str, command: str):
    path = d / LOCK_NAME
    if fcntl is None:  # pragma: no cover
        return None
    while True:
        fh = _open_lock(path, flag, d)
        try:
            fcntl.flock(fh.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            fh.close()
            raise OutputError(
                f"{flag} {d}: being written by {_holder(path)}; wait for it to finish, or "
                "write elsewhere") from None
        except OSError as exc:  # a file system without locks
            fh.close()
            raise OutputError(f"{flag} {d}: cannot lock it "
                              f"({os_error_message(exc, path)})") from None
        # The previous holder unlinks the file as it releases it: a lock taken on the
        # unlinked file is no lock, so take it again on the file now at the path.
        try:
            same = os.path.samestat(os.fstat(fh.fileno()), os.lstat(path))
        except FileNotFoundError:
            same = False
        if same:
            break
        fh.close()
    fh.seek(0)
    fh.truncate()
    fh.write(f"pid {os.getpid()} ({command})\n")
    fh.flush()
    return fh


def _release(path: Path, fh) -> None:
    if fh is None:  # pragma: no cover
        return
    with contextlib.suppress(OSError):
        path.unlink()  # while still locked: nobody can be holding it but us
    fh.close()  # closing drops the flock


# ---------------------------------------------------------------------- directories
@contextlib.contextmanager
def output_directory(path: str | Path, flag: str = "--out", *, overwrite: bool = False,
                     resume: bool = False, command: str | None = None,
                     hint: str = "add --overwrite to replace its files") -> Iterator[Path]:
    """The output directory of a command, checked, created and locked for the ``with``
    block (every check before any work, so that no result is lost to a bad path).

    An existing directory that holds anything but this module's own lock and temporary
    files is refused unless ``overwrite`` (files of the same name are replaced, nothing
    else is removed) or ``resume`` (the command continues what is there). A directory
    created here, and the parents created for it, are removed again if the block fails
    before writing anything into it. ``--out`` itself may not be a symbolic link. While the
    block runs the directory holds :data:`INCOMPLETE_NAME`, removed when the block ends
    normally: a directory that still has it after its writer died is half-written
    (:func:`check_complete`).
    ``hint`` ends the message of a non-empty directory (what the command offers instead)."""
    d = check_path(path, flag)
    created_dirs: list[Path] = []  # what this call creates, deepest last
    try:
        if d.is_symlink():
            raise OutputError(f"{flag} {d}: is a symbolic link; refusing to write through "
                              f"it (give the directory it names, {os.path.realpath(d)})")
        if d.exists() and not d.is_dir():
            raise OutputError(f"{flag} {d}: exists and is not a directory")
        created_dirs = _missing_dirs(d)
        d.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=d):  # a probe: the directory takes files
            pass
    except OSError as exc:
        _remove_empty(created_dirs)
        raise OutputError(f"{flag} {d}: cannot write there ({os_error_message(exc)})") from None
    except OutputError:
        _remove_empty(created_dirs)
        raise
    created = bool(created_dirs)
    marker = d / INCOMPLETE_NAME
    try:
        with lock_directory(d, flag, command):
            _clean_partials(d)
            if not (created or overwrite or resume) and any(
                    not is_partial(p.name) for p in d.iterdir()):
                raise OutputError(f"{flag} {d}: exists and is not empty; {hint}, or choose "
                                  "another directory")
            _write_marker(marker, flag, d)
            yield d
            marker.unlink(missing_ok=True)  # every file of the command is complete
    except BaseException:
        # a directory made here that holds nothing of the command's goes again, with the
        # directories made for it; one with files keeps its marker: it is half-written
        if created and all(is_partial(q.name) for q in d.iterdir()):
            marker.unlink(missing_ok=True)
            _remove_empty(created_dirs)
        raise


def _missing_dirs(d: Path) -> list[Path]:
    """The directories ``d.mkdir(parents=True)`` would create, outermost first."""
    out = []
    for q in (d, *d.parents):
        if q.exists() or q.is_symlink():
            break
        out.append(q)
    return out[::-1]


def _remove_empty(dirs: list[Path]) -> None:
    """Remove the directories a refused command created (deepest first), if still empty."""
    for q in reversed(dirs):
        try:
            q.rmdir()
        except OSError:
            return


def _write_marker(marker: Path, flag: str, d: Path) -> None:
    """Mark ``d`` as being written: removed when the command has written every file, so a
    directory that still has it was left half-written (a killed writer; see
    :func:`check_complete`)."""
    try:
        fd = os.open(marker, os.O_WRONLY | os.O_CREAT | os.O_TRUNC
                     | getattr(os, "O_NOFOLLOW", 0), 0o644)
    except OSError as exc:
        raise OutputError(f"{flag} {d}: cannot write there "
                          f"({os_error_message(exc, marker)})") from None
    with os.fdopen(fd, "w", encoding="utf-8") as fh:
        fh.write(f"being written by pid {os.getpid()} ({_command()}); if no process is, "
                 "the writer was stopped before it finished\n")


def check_complete(directory: str | Path) -> None:
    """Raise :class:`OutputError` if ``directory`` was left half-written: its writer was
    killed between two of its files (e.g. the series of a new run beside the figures of an
    old one), so what it holds may not belong together."""
    d = Path(directory)
    if (d / INCOMPLETE_NAME).exists() and not _locked(d):
        raise OutputError(f"{d}: half-written (its writer stopped before it finished, and "
                          f"left {INCOMPLETE_NAME}); write the run again")


def _locked(d: Path) -> bool:
    """Whether a writer holds ``d``'s lock now (its marker is then no leftover)."""
    if fcntl is None:  # pragma: no cover
        return False
    try:
        fd = os.open(d / LOCK_NAME, os.O_RDONLY | getattr(os, "O_NOFOLLOW", 0))
    except OSError:
        return False
    try:
        fcntl.flock(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)
    except OSError:
        return True
    finally:
        os.close(fd)
    return False


def _clean_partials(d: Path) -> None:
    """Remove temporary files that a killed writer left (we hold the lock: none is live)."""
    for p in d.glob(f".*{_PARTIAL}*"):
        with contextlib.suppress(OSError):
            p.unlink()


# ---------------------------------------------------------------------- files
def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


class _Stage:
    """The temporary files of one :func:`staged` block."""

    def __init__(self) -> None:
        self.files: list[tuple[Path, Path]] = []  # (temporary, final)

    def path(self, final: str | Path) -> Path:
        """A new temporary path in ``final``'s directory, renamed to ``final`` at the end."""
        final = Path(final)
        _check_replaceable(final)
        try:
            final.parent.mkdir(parents=True, exist_ok=True)
            fd, tmp = tempfile.mkstemp(dir=final.parent, prefix=f".{final.stem}.",
                                       suffix=f"{_PARTIAL}{final.suffix}")
        except OSError as exc:
            raise OutputError(f"{final}: cannot write it ({os_error_message(exc)})") from None
        try:
            mode = final.stat().st_mode & 0o7777 if final.exists() else 0o666 & ~_umask()
            os.fchmod(fd, mode)  # mkstemp's 0600 would make every result private
        finally:
            os.close(fd)
        self.files.append((Path(tmp), final))
        return Path(tmp)

    def commit(self) -> None:
        for tmp, _ in self.files:
            with open(tmp, "rb+") as fh:
                os.fsync(fh.fileno())
        dirs = set()
        for tmp, final in self.files:
            os.replace(tmp, final)
            dirs.add(final.parent)
        for d in dirs:  # the renames themselves on disk
            with contextlib.suppress(OSError):
                fd = os.open(d, os.O_RDONLY)
                try:
                    os.fsync(fd)
                finally:
                    os.close(fd)

    def discard(self) -> None:
        for tmp, _ in self.files:
            with contextlib.suppress(OSError):
                tmp.unlink()


def _check_replaceable(final: Path) -> None:
    """Refuse to stage ``final`` when it is a symbolic link (the rename would replace the
    link, a write through it its target) or exists as anything but a regular file (a
    device, a FIFO, a socket, a directory)."""
    try:
        st = os.lstat(final)
    except FileNotFoundError:
        return
    except OSError as exc:
        raise OutputError(f"{final}: cannot write it ({os_error_message(exc)})") from None
    if stat.S_ISLNK(st.st_mode):
        raise OutputError(f"{final}: is a symbolic link; refusing to write through it")
    if not stat.S_ISREG(st.st_mode):
        raise OutputError(f"{final}: exists and is not a regular file; refusing to "
                          "replace it")


def check_output_file(path: str | Path, flag: str, *, overwrite: bool = False) -> Path:
    """What an option naming one output file (``--doc``, ``-o``, ``--animate``) means,
    checked before any work: not empty, not a symbolic link, not a special file or a
    directory; an existing file only with ``overwrite``; its directory existing and
    writable (a probe file)."""
    p = check_path(path, flag)
    try:
        _check_replaceable(p)
    except OutputError as exc:
        raise OutputError(f"{flag} {exc}") from None
    if p.exists() and not overwrite:
        raise OutputError(f"{flag} {p}: exists; add --overwrite to replace it, or choose "
                          "another name")
    parent = p.parent
    if not parent.is_dir():
        raise OutputError(f"{flag} {p}: no such directory {str(parent)!r}")
    try:
        with tempfile.TemporaryFile(dir=parent):
            pass
    except OSError as exc:
        raise OutputError(f"{flag} {p}: cannot write there ({os_error_message(exc)})") \
            from None
    return p


@contextlib.contextmanager
def staged() -> Iterator[_Stage]:
    """``with staged() as stage: write(stage.path(final))…``: every file is written to a
    temporary name beside its final one; when the block ends normally all of them are
    flushed and then renamed over their final names, one after the other (a reader sees
    each file either old or new, never half-written); when it raises (Ctrl-C included),
    the temporary files are deleted and the final names keep what they held."""
    stage = _Stage()
    try:
        yield stage
        stage.commit()
    except BaseException:
        stage.discard()
        raise


@contextlib.contextmanager
def atomic_path(final: str | Path) -> Iterator[Path]:
    """One file of :func:`staged`: yields the temporary path to write."""
    with staged() as stage:
        yield stage.path(final)


def write_text(final: str | Path, text: str, encoding: str = "utf-8") -> Path:
    """Write ``text`` to ``final`` atomically (temporary name, fsync, rename)."""
    with atomic_path(final) as tmp:
        tmp.write_text(text, encoding=encoding)
    return Path(final)


def write_bytes(final: str | Path, data: bytes) -> Path:
    """Write ``data`` to ``final`` atomically (temporary name, fsync, rename)."""
    with atomic_path(final) as tmp:
        tmp.write_bytes(data)
    return Path(final)
