"""Writes that are all-or-nothing: an interrupted job never leaves half a file.

Every file botlab writes goes through ``AtomicFile`` (``atomic_write_bytes`` and
``atomic_write_text`` are its one-call forms): written to a temporary sibling,
flushed to disk and renamed over the target (``os.replace``); a directory is built
as a sibling and swapped in whole.  On any exception, Ctrl-C included, the
previous file or directory is left as it was.  What is at the target's name is
never destroyed: a symbolic link is kept (what it points to is replaced), a device
or a FIFO is written through.  docs/report.md, "Writing safely"."""

from __future__ import annotations

import errno
import os
import secrets
import shutil
import stat
import tempfile
from collections.abc import Iterable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import BinaryIO

__all__ = ["AtomicFile", "atomic_write_bytes", "atomic_write_text", "atomic_directory", "output_target"]

#: bytes per read when a finished temporary is copied through to a device or FIFO
COPY_CHUNK_BYTES = 1 << 20


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def _fsync_directory(directory: Path) -> None:
    """Make a rename durable; a no-op where directories cannot be opened (Windows)."""
    try:
        fd = os.open(directory, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def output_target(path: str | os.PathLike[str]) -> Path:
    """Where a write to `path` lands: the file a symbolic link points to (the
    link is kept), else `path` itself."""
    return Path(os.path.realpath(path)) if os.path.islink(path) else Path(path)


def _named(error: OSError, target: Path) -> OSError:
    """The same error, its message naming the user's file (not a temporary)."""
    return type(error)(error.errno, f"cannot write {target}: {error.strerror}")


class AtomicFile:
    """One output file, written under a temporary name and put in place whole.

        output = AtomicFile("run.mcap")
        output.file.write(b"...")     # a seekable binary file, or let another
        ...                           # writer open output.temporary by its name
        output.commit()               # the target now holds it all; or output.discard()

    The temporary is a hidden sibling of the target (``.NAME.XXXX.tmp``), so the
    final rename stays on one file system; the new file keeps the old file's
    permissions, or gets the usual 0666 & ~umask (mkstemp alone would make it
    0600).  For a target that is not a regular file (device, FIFO) the
    temporary is in the system's temporary directory and its content is copied
    through to the target at commit.  Used as a context manager it commits on
    success and discards on any exception.
    """

    def __init__(self, path: str | os.PathLike[str]) -> None:
        self.path = Path(path)
        self.target = output_target(path)
        try:
            st = self.target.stat()
        except FileNotFoundError:
            st = None
        if st is not None and stat.S_ISDIR(st.st_mode):
            raise _named(IsADirectoryError(errno.EISDIR, os.strerror(errno.EISDIR)), self.target)
        #: the target is a device or a FIFO: written through, never replaced
        self.through = st is not None and not stat.S_ISREG(st.st_mode)
        self._mode = None if self.through else (st.st_mode & 0o7777 if st is not None else 0o666 & ~_umask())
        directory = None if self.through else self.target.parent
        try:
            fd, name = tempfile.mkstemp(prefix=f".{self.target.name}.", suffix=".tmp", dir=directory)
        except OSError as error:
            # the error would name the hidden temporary: name the user's file
            raise _named(error, self.target) from None
        self.temporary = Path(name)
        self.file: BinaryIO = os.fdopen(fd, "w+b")
        self.done = False

    def commit(self) -> Path:
        """Puts the content in place (renamed over the target, or copied
        through to it); on any failure the target is as it was and the
        temporary gone.  Returns the target written."""
        if self.done:
            raise ValueError(f"{self.target}: this output was already committed or discarded")
        try:
            self._sync()
            if self.through:
                self._copy_through()
                self.temporary.unlink()
            else:
                os.chmod(self.temporary, self._mode)
                os.replace(self.temporary, self.target)
        except BaseException as error:
            self.discard()
            if isinstance(error, OSError) and error.errno is not None:
                # the OS names the hidden temporary, or nothing: name the user's file
                raise _named(error, self.target) from error
            raise
        self.done = True
        if not self.through:
            _fsync_directory(self.target.parent)
        return self.target

    def discard(self) -> None:
        """Removes the temporary; the target is left as it was."""
        self.done = True
        try:
            self.file.close()
        except OSError:
            pass
        try:
            self.temporary.unlink()
        except FileNotFoundError:
            pass

    def _sync(self) -> None:
        """The temporary's content on disk, whoever wrote it (this object's
        file, or another writer that opened the temporary by name and closed it)."""
        if not self.file.closed:
            self.file.flush()
            os.fsync(self.file.fileno())
            self.file.close()
        elif not self.through:
            fd = os.open(self.temporary, os.O_RDONLY)
            try:
                os.fsync(fd)
            finally:
                os.close(fd)

    def _copy_through(self) -> None:
        with open(self.temporary, "rb") as source, open(self.target, "wb") as stream:
            shutil.copyfileobj(source, stream, COPY_CHUNK_BYTES)

    def __enter__(self) -> "AtomicFile":
        return self

    def __exit__(self, exc_type, _exc, _tb) -> None:
        if exc_type is None:
            self.commit()
        elif not self.done:
            self.discard()


def atomic_write_bytes(path: str | os.PathLike[str], data: bytes | Iterable[bytes]) -> Path:
    """Replace `path` with `data`, or leave it untouched if anything fails.

    `data` is bytes, or an iterable of byte chunks (a generator may stream a
    large file; if it raises, the half-written temporary is removed).  A
    symbolic link is kept, a device or FIFO written through (``AtomicFile``).
    """
    with AtomicFile(path) as output:
        try:
            for chunk in _chunks(data):
                output.file.write(chunk)
        except OSError as error:
            if error.errno is None:
                raise
            raise _named(error, output.target) from error
    return output.target


def _chunks(data: bytes | Iterable[bytes]) -> Iterable[bytes]:
    return (data,) if isinstance(data, (bytes, bytearray, memoryview)) else data


def atomic_write_text(path: str | os.PathLike[str], text: str, encoding: str = "utf-8") -> Path:
    """`atomic_write_bytes` of `text` encoded (UTF-8 by default, newlines kept as given)."""
    return atomic_write_bytes(path, text.encode(encoding))


@contextmanager
def atomic_directory(final_dir: str | os.PathLike[str]) -> Iterator[Path]:
    """Build a directory under a temporary sibling name; swap it in on success.

        with atomic_directory("report") as tmp:
            (tmp / "index.html").write_text(html)

    On success the old `final_dir` (if any) is renamed aside, the new one renamed
    in and the old one deleted, so `final_dir` is at every instant either the
    complete old or the complete new directory (between the two renames it is
    briefly absent).  On an exception or KeyboardInterrupt inside the block the
    temporary directory is removed and `final_dir` is not touched.  A symbolic
    link at `final_dir` is kept: the directory it points to is the one swapped.
    """
    # "." and "x/.." have no usable name or parent
    final = Path(os.path.abspath(output_target(final_dir)))
    if final.exists() and not final.is_dir():
        raise NotADirectoryError(f"{final}: exists and is not a directory")
    parent = final.parent
    try:
        parent.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(prefix=f".{final.name}.", suffix=".tmp", dir=parent))
    except OSError as error:
        raise _named(error, final) from None
    try:
        try:
            mode = final.stat().st_mode & 0o7777
        except FileNotFoundError:
            mode = 0o777 & ~_umask()
        os.chmod(tmp, mode)
        yield tmp
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    old: Path | None = None
    try:
        if final.exists():
            old = parent / f".{final.name}.{secrets.token_hex(6)}.old"
            os.rename(final, old)
        os.rename(tmp, final)
    except BaseException:
        if old is not None and not final.exists():
            os.rename(old, final)
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    _fsync_directory(parent)
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)
