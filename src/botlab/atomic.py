"""Writes that are all-or-nothing: an interrupted job never leaves half a file.

A file is written to a temporary name in its own directory, flushed to disk and
renamed over the target (``os.replace`` is atomic on POSIX and Windows when both
names are on one file system, which a sibling guarantees).  A directory is built
as a temporary sibling and swapped in whole.  On any exception, Ctrl-C included,
the temporary is removed and the previous file or directory is left as it was.
"""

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

__all__ = ["atomic_write_bytes", "atomic_write_text", "atomic_directory"]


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


def atomic_write_bytes(path: str | os.PathLike[str], data: bytes | Iterable[bytes]) -> Path:
    """Replace `path` with `data`, or leave it untouched if anything fails.

    `data` is bytes, or an iterable of byte chunks (a generator may stream a
    large file; if it raises, the half-written temporary is removed).  The new
    file keeps the old file's permissions, or gets the usual 0666 & ~umask for
    a new file (mkstemp alone would make it 0600).

    A symbolic link is kept: the file it points to is replaced.  A target
    that is not a regular file (a device such as /dev/stdout, a FIFO) has
    nothing to swap: it is written to directly, never replaced by a file.
    """
    target = Path(os.path.realpath(path)) if os.path.islink(path) else Path(path)
    directory = target.parent
    try:
        st = target.stat()
    except FileNotFoundError:
        st = None
    if st is not None and stat.S_ISDIR(st.st_mode):
        raise _named(IsADirectoryError(errno.EISDIR, os.strerror(errno.EISDIR)), target)
    if st is not None and not stat.S_ISREG(st.st_mode):
        return _write_through(target, data)
    mode = st.st_mode & 0o7777 if st is not None else 0o666 & ~_umask()
    try:
        fd, tmp_name = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=directory)
    except OSError as error:
        # the error would name the hidden temporary: name the user's file
        raise _named(error, target) from None
    try:
        with os.fdopen(fd, "wb") as tmp:
            for chunk in _chunks(data):
                tmp.write(chunk)
            tmp.flush()
            os.fsync(tmp.fileno())
        os.chmod(tmp_name, mode)
        os.replace(tmp_name, target)
    except BaseException as error:
        try:
            os.unlink(tmp_name)
        except FileNotFoundError:
            pass
        if isinstance(error, OSError) and error.errno is not None:
            # the OS names the hidden temporary, or nothing: name the user's file
            raise _named(error, target) from error
        raise
    _fsync_directory(directory)
    return target


def _chunks(data: bytes | Iterable[bytes]) -> Iterable[bytes]:
    return (data,) if isinstance(data, (bytes, bytearray, memoryview)) else data


def _named(error: OSError, target: Path) -> OSError:
    """The same error, its message naming the user's file (not a temporary)."""
    return type(error)(error.errno, f"cannot write {target}: {error.strerror}")


def _write_through(target: Path, data: bytes | Iterable[bytes]) -> Path:
    try:
        with open(target, "wb") as stream:
            for chunk in _chunks(data):
                stream.write(chunk)
    except OSError as error:
        raise _named(error, target) from None
    return target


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
    temporary directory is removed and `final_dir` is not touched.
    """
    final = Path(os.path.abspath(final_dir))  # "." and "x/.." have no usable name or parent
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
