"""The file system MAVLink FTP serves (I/O shell): a :class:`~autopilot.mavlink.ftp.FileStore` confined to one
directory.

Every path is taken relative to the root (a leading ``/`` too, as PX4 prefixes its root) and resolved with
``os.path.realpath``; anything whose real path is outside the root (a ``..``, an absolute escape, a symlink that
points out), or that contains NUL, is refused with FileProtected, and symlinks pointing out are not listed.
Writes, creates, removes and renames are allowed only strictly inside the ``writable`` subtree (none by default).
Only regular files are read (a FIFO or device is refused before it could block); files are opened per call and
closed at once, so no handle stays open between requests. OSError becomes :class:`FtpError`: ENOENT/ENOTDIR →
FileNotFound, EEXIST → FileExists, EACCES/EPERM/EROFS → FileProtected, anything else FailErrno with its errno.
"""
from __future__ import annotations

import errno
import logging
import os
import stat
from pathlib import Path
from typing import Callable

from autopilot.mavlink.ftp import Err, FtpError

log = logging.getLogger(__name__)

MAX_LIST_ENTRIES = 10_000  # a directory listing is cut after this many entries
_MAP = {errno.ENOENT: Err.FILE_NOT_FOUND, errno.ENOTDIR: Err.FILE_NOT_FOUND, errno.EEXIST: Err.FILE_EXISTS,
        errno.EACCES: Err.FILE_PROTECTED, errno.EPERM: Err.FILE_PROTECTED, errno.EROFS: Err.FILE_PROTECTED}
_NOFOLLOW = getattr(os, "O_NOFOLLOW", 0)
_NONBLOCK = getattr(os, "O_NONBLOCK", 0)


def _ftp_error(e: OSError) -> FtpError:
    code = _MAP.get(e.errno or 0, Err.FAIL_ERRNO)
    return FtpError(code, (e.errno or 0) & 0xFF if code == Err.FAIL_ERRNO else 0)


class RootedFileStore:
    """The files under ``root``; ``writable`` (a path relative to root, e.g. ``"storage"``) may be modified, and
    ``logs`` (relative to root) is what ``@MAV_LOG`` stands for."""

    def __init__(self, root: Path | str, writable: str | None = None, logs: str | None = "log") -> None:
        real = os.path.realpath(root)
        if real == os.path.realpath("/") or not os.path.isdir(real):
            raise ValueError(f"FTP root must be an existing directory other than '/': {root}")
        self.root = real
        self.writable = self._norm(writable) if writable else None
        self.logs = self._norm(logs) if logs else None

    # ------------------------------------------------------------------------------------------------ confinement
    @staticmethod
    def _norm(path: str) -> str:
        if "\0" in path:
            raise FtpError(Err.FILE_PROTECTED)
        parts = [p for p in path.split("/") if p not in ("", ".")]
        if ".." in parts:
            raise FtpError(Err.FILE_PROTECTED)
        return "/".join(parts)

    def _inside(self, real: str, top: str) -> bool:
        return real == top or real.startswith(top.rstrip(os.sep) + os.sep)

    def _real(self, path: str, follow: bool = True) -> str:
        """The real path of ``path`` under the root: fully resolved (``follow``), or with only its parent
        resolved (to act on a link itself: remove, rename, create). FileProtected if it leaves the root."""
        rel = self._norm(path)
        full = os.path.join(self.root, rel) if rel else self.root
        if follow or not rel:
            real = os.path.realpath(full)
        else:
            parent, name = os.path.split(full)
            real = os.path.join(os.path.realpath(parent), name)
        if not self._inside(real, self.root):
            log.warning("ftp: refused %r: resolves outside the root", path)
            raise FtpError(Err.FILE_PROTECTED)
        return real

    def log_dir(self) -> str | None:
        return self.logs

    def is_writable(self, path: str) -> bool:
        if self.writable is None:
            return False
        try:
            real, top = self._real(path, follow=False), os.path.realpath(os.path.join(self.root, self.writable))
        except FtpError:
            return False
        return real != top and self._inside(real, top) and self._inside(top, self.root)

    def _writable(self, path: str) -> str:
        if not self.is_writable(path):
            raise FtpError(Err.FILE_PROTECTED)
        return self._real(path, follow=False)

    # ------------------------------------------------------------------------------------------------ reading
    def listdir(self, path: str) -> list[tuple[str, bool, int, int]]:
        real = self._real(path)
        out: list[tuple[str, bool, int, int]] = []
        try:
            with os.scandir(real) as it:
                for e in it:
                    if len(out) >= MAX_LIST_ENTRIES:
                        log.warning("ftp: listing of %r cut at %d entries", path, MAX_LIST_ENTRIES)
                        break
                    try:
                        if e.is_symlink() and not self._inside(os.path.realpath(e.path), self.root):
                            continue  # points out of the root: not shown
                        if e.is_dir() or e.is_file():
                            st = e.stat()
                            out.append((e.name, e.is_dir(), 0 if e.is_dir() else st.st_size, int(st.st_mtime)))
                    except OSError:
                        continue  # vanished or unreadable meanwhile
        except OSError as e:
            raise _ftp_error(e) from None
        return out

    def _open_regular(self, path: str) -> int:
        real = self._real(path)
        try:
            fd = os.open(real, os.O_RDONLY | _NOFOLLOW | _NONBLOCK)
        except OSError as e:
            raise _ftp_error(e) from None
        mode = os.fstat(fd).st_mode
        if not stat.S_ISREG(mode):
            os.close(fd)
            raise FtpError(Err.FAIL_ERRNO, errno.EISDIR) if stat.S_ISDIR(mode) else FtpError(Err.FILE_PROTECTED)
        return fd

    def size(self, path: str) -> int:
        fd = self._open_regular(path)
        try:
            return os.fstat(fd).st_size
        finally:
            os.close(fd)

    def read(self, path: str, offset: int, count: int) -> bytes:
        fd = self._open_regular(path)
        try:
            return os.pread(fd, max(0, count), offset)
        except OSError as e:
            raise _ftp_error(e) from None
        finally:
            os.close(fd)

    # ------------------------------------------------------------------------------------------------ writing
    def create(self, path: str, truncate: bool) -> int:
        real = self._writable(path)
        try:
            fd = os.open(real, os.O_WRONLY | os.O_CREAT | (os.O_TRUNC if truncate else 0) | _NOFOLLOW | _NONBLOCK,
                         0o644)
        except OSError as e:
            raise _ftp_error(e) from None
        try:
            if not stat.S_ISREG(os.fstat(fd).st_mode):
                raise FtpError(Err.FILE_PROTECTED)
            return os.fstat(fd).st_size
        finally:
            os.close(fd)

    def write(self, path: str, offset: int, data: bytes) -> int:
        real = self._writable(path)
        try:
            fd = os.open(real, os.O_WRONLY | _NOFOLLOW | _NONBLOCK)
        except OSError as e:
            raise _ftp_error(e) from None
        try:
            if not stat.S_ISREG(os.fstat(fd).st_mode):
                raise FtpError(Err.FILE_PROTECTED)
            return os.pwrite(fd, data, offset)
        except OSError as e:
            raise _ftp_error(e) from None
        finally:
            os.close(fd)

    @staticmethod
    def _call(fn: Callable[..., object], *args: object) -> None:
        try:
            fn(*args)
        except OSError as e:
            raise _ftp_error(e) from None

    def remove(self, path: str) -> None:
        real = self._writable(path)
        if os.path.isdir(real) and not os.path.islink(real):
            raise FtpError(Err.FAIL_ERRNO, errno.EISDIR)
        self._call(os.unlink, real)

    def mkdir(self, path: str) -> None:
        self._call(os.mkdir, self._writable(path), 0o755)

    def rmdir(self, path: str) -> None:
        self._call(os.rmdir, self._writable(path))

    def truncate(self, path: str, length: int) -> None:
        real = self._writable(path)
        if os.path.islink(real) or not os.path.isfile(real):
            raise FtpError(Err.FILE_PROTECTED) if os.path.lexists(real) else FtpError(Err.FILE_NOT_FOUND)
        self._call(os.truncate, real, length)

    def rename(self, src: str, dst: str) -> None:
        self._call(os.rename, self._writable(src), self._writable(dst))
