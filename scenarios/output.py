"""Output folders that a command owns: checked and locked before any work, published at the end.

A command that writes ``--out DIR`` opens it with :func:`claim_output` before it simulates
anything:

1. ``DIR`` is checked: not an existing file, every name within the file system's limit, its
   parent creatable and writable, and, when ``DIR`` already exists and is not empty, holding
   a previous firebench output (the marker file :data:`MARKER`). firebench replaces a whole
   output folder, so it refuses a folder with anything else in it rather than delete it.
2. A lock beside it (``.<hash>.firebench.lock`` in the parent, holding the owner's pid) is
   taken with ``flock``: a second command into the same ``DIR`` fails at once with the first
   one's pid. The kernel releases the lock when its process dies, so no lock is ever stale.
3. The command writes into a fresh staging folder beside ``DIR`` (a short, unique name).
   :meth:`OutputClaim.publish` checks ``DIR`` again and renames the staging folder to it
   (the previous output, if any, moved aside and removed; SIGINT and SIGTERM held back
   between the renames): readers see the old output or the new one, never a mixture, and a
   folder that someone filled while the command ran is refused, never removed. A symbolic
   link as ``DIR`` is refused.
4. An exception, SIGINT or SIGTERM before publishing removes the staging folder and the lock:
   ``DIR`` is left as it was.

Every failure of the checks is an :class:`OutputError` naming ``--out`` and the reason.
"""

from __future__ import annotations

import contextlib
import errno
import fcntl
import hashlib
import json
import os
import shutil
import signal
import stat
import threading
import time
import uuid
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

MARKER = ".firebench-output"
"""The file that marks a folder as written by firebench (JSON: command, pid, time)."""


CRASH_LOG = "firebench-error.log"
"""The traceback of an internal error (exit 3), written into ``--out``."""


class OutputError(ValueError):
    """An unusable ``--out``: names the folder and the reason."""


def write_json(path: str | Path, data: Any) -> None:
    """Write JSON atomically: a uniquely named temporary file beside it, renamed over it.

    NaN and infinities are refused (``allow_nan=False``): metrics.json is strict JSON.
    """
    path = Path(path)
    tmp = path.with_name(f".{path.name}.{os.getpid()}-{uuid.uuid4().hex[:8]}.tmp")
    try:
        tmp.write_text(json.dumps(data, indent=2, allow_nan=False))
        tmp.replace(path)
    finally:
        with contextlib.suppress(FileNotFoundError):
            tmp.unlink()


@dataclass
class OutputClaim:
    """A claimed output folder: write into :attr:`staging`, then :meth:`publish`."""

    target: Path
    staging: Path
    lock: Path
    command: str
    published: bool = False

    def publish(self) -> Path:
        """Move the staged output to the target folder (replacing a previous output).

        The target is checked again (a folder filled by someone else while the command ran
        is refused, never removed), and SIGINT / SIGTERM are held back between the two
        renames, so that an interrupt never leaves the target missing.

        Raises:
            OutputError: the target changed into something firebench does not own.
        """
        (self.staging / MARKER).write_text(
            json.dumps({"command": self.command, "pid": os.getpid(), "time_unix_s": time.time()})
        )
        _check_replaceable(self.target, "--out", _ascii(str(self.target), 120))
        # SIGINT / SIGTERM are deferred (Python runs signal handlers in the main thread,
        # whichever thread the kernel chose, so masking one thread would not do): a signal
        # that arrives during the renames undoes them and is then delivered, so --out ends
        # as it was, the contract of an interrupt.
        pending: list[int] = []
        handlers = {}
        if threading.current_thread() is threading.main_thread():
            for sig in (signal.SIGINT, signal.SIGTERM):
                if signal.getsignal(sig) in (signal.SIG_IGN, None):
                    continue  # ignored (nohup, a background job): it cannot interrupt
                handlers[sig] = signal.signal(sig, lambda signum, frame: pending.append(signum))
        try:
            old = self._swap(undo_if=pending)
        finally:
            for sig, handler in handlers.items():
                signal.signal(sig, handler)
        if pending:
            signal.raise_signal(pending[0])  # the restored handler raises (KeyboardInterrupt)
            old = self._swap(undo_if=[])  # it did not raise: the command goes on, so publish
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)
        return self.target

    def _swap(self, undo_if: list[int]) -> Path | None:
        """The two renames; undone when ``undo_if`` is non-empty by then. The old folder."""
        old = None
        if self.target.exists():
            old = self.target.with_name(f".firebench-old-{uuid.uuid4().hex[:12]}")
            self.target.rename(old)
        try:
            self.staging.rename(self.target)
        except OSError:
            if old is not None:  # put the previous output back
                old.rename(self.target)
            raise
        if undo_if:  # interrupted meanwhile: undo, the signal is delivered by the caller
            self.target.rename(self.staging)
            if old is not None:
                old.rename(self.target)
            return None
        self.published = True
        return old


def _check_replaceable(target: Path, option: str, shown: str) -> None:
    """``target`` may be replaced: absent, an empty folder, or a firebench output."""
    if target.is_symlink():
        raise OutputError(
            f"{option} {shown}: a symbolic link; name the folder itself (firebench replaces "
            "its output folder, and would replace the link)"
        )
    if not _exists(target):
        return
    if not target.is_dir():
        raise OutputError(f"{option} {shown}: is a file, not a folder")
    try:
        entries = [e.name for e in target.iterdir()]
    except OSError as exc:
        raise OutputError(f"{option} {shown}: cannot list the folder: {exc.strerror}") from None
    log = target / CRASH_LOG
    only_log = entries == [CRASH_LOG] and log.is_file() and not log.is_symlink()
    if MARKER not in entries and entries and not only_log:
        listed = ", ".join(_ascii(e, 30) for e in sorted(entries)[:3])
        raise OutputError(
            f"{option} {shown}: the folder holds files firebench did not write "
            f"({listed}{', ...' if len(entries) > 3 else ''}); firebench replaces its whole "
            "output folder, so name a new or empty one"
        )


def _ascii(text: str, limit: int = 80) -> str:
    """A path or name for a message: printable ASCII, cut to ``limit`` characters."""
    out = "".join(
        c if c.isprintable() and c.isascii() else c.encode("unicode_escape").decode("ascii")
        for c in text[: limit * 2]
    )
    return out if len(out) <= limit else out[: limit - 3] + "..."


def _name_max(folder: Path) -> int:
    try:
        return os.pathconf(folder, "PC_NAME_MAX")
    except (OSError, ValueError):
        return 255


def _exists(p: Path) -> bool:
    try:
        return p.exists()
    except OSError:  # e.g. a name too long to stat
        return False


def _existing_ancestor(p: Path) -> Path:
    while not _exists(p) and p != p.parent:
        p = p.parent
    return p


PATH_MAX_BYTES = 4000
"""Longest output path accepted, bytes (Linux's PATH_MAX is 4096, less room for file names)."""


def check_output(path: str | Path, option: str = "--out") -> Path:
    """The checks of step 1 without side effects; the absolute target folder.

    Raises:
        OutputError: naming ``option``, the folder and the reason.
    """
    text = str(path)
    shown = _ascii(text, 120)
    if not text.strip():
        raise OutputError(f"{option}: empty path")
    if "\x00" in text:
        raise OutputError(f"{option}: a NUL character in the path")
    try:
        text.encode("utf-8")
    except UnicodeEncodeError:
        raise OutputError(f"{option} {shown}: the path is not valid Unicode text") from None
    target = Path(os.path.abspath(text))
    if len(str(target).encode("utf-8")) > PATH_MAX_BYTES:
        raise OutputError(f"{option} {shown}: a path longer than {PATH_MAX_BYTES} bytes")
    ancestor = _existing_ancestor(target)
    limit = _name_max(ancestor if ancestor.is_dir() else ancestor.parent)
    for part in target.parts:
        if len(part.encode("utf-8")) > limit:
            raise OutputError(
                f"{option}: the name {_ascii(part, 40)!r} is {len(part.encode())} bytes, more "
                f"than the file system's {limit}"
            )
    if ancestor.is_file():
        raise OutputError(
            f"{option} {shown}: {_ascii(str(ancestor))} is a file, so no folder can be made in it"
        )
    if target == Path(target.anchor):
        raise OutputError(f"{option} {shown}: the root folder cannot be an output folder")
    try:
        here = Path.cwd()
    except OSError:
        here = None
    if here is not None and (here == target or target in here.parents):
        raise OutputError(
            f"{option} {shown}: the folder you are in (or one above it); firebench replaces its "
            "output folder, so name a folder below the current one"
        )
    _check_replaceable(target, option, shown)
    return target


def check_output_file(path: str | Path, option: str) -> Path:
    """Check an output *file* before any work; its absolute path.

    Not a folder, every name within the file system's limit, in a folder that exists or can
    be made, and writable.

    Raises:
        OutputError: naming ``option``, the file and the reason.
    """
    raw = str(path)
    shown = _ascii(raw, 120)
    if not raw.strip() or "\x00" in raw:
        raise OutputError(f"{option}: need a file path, got {shown!r}")
    target = Path(os.path.abspath(raw))
    if len(str(target).encode("utf-8", "surrogateescape")) > PATH_MAX_BYTES:
        raise OutputError(f"{option} {shown}: a path longer than {PATH_MAX_BYTES} bytes")
    ancestor = _existing_ancestor(target.parent)
    limit = _name_max(ancestor)
    for part in target.parts:
        if len(part.encode("utf-8", "surrogateescape")) > limit:
            raise OutputError(f"{option} {shown}: a name longer than {limit} bytes")
    if _exists(target) and target.is_dir():
        raise OutputError(f"{option} {shown}: is a folder, not a file")
    if not ancestor.is_dir():
        raise OutputError(
            f"{option} {shown}: {_ascii(str(ancestor))} is a file, so no folder can be made in it"
        )
    if not os.access(ancestor, os.W_OK | os.X_OK):
        raise OutputError(f"{option} {shown}: {_ascii(str(ancestor))} is not writable")
    if _exists(target) and not os.access(target, os.W_OK):
        raise OutputError(f"{option} {shown}: the file is not writable")
    return target


def _take_lock(lock: Path, option: str, shown: str) -> int:
    """An exclusive ``flock`` on ``lock`` (its file holds the owner's pid); the open fd.

    The kernel releases a flock when its process dies, so no lock is ever stale. After
    locking, the path must still name the locked file (another command may have removed
    it and made a new one in between); else lock again.
    """
    for _ in range(20):
        try:
            fd = os.open(lock, os.O_CREAT | os.O_RDWR | os.O_NOFOLLOW, 0o644)
        except OSError as exc:
            why = "a symbolic link" if exc.errno == errno.ELOOP else exc.strerror or exc
            raise OutputError(
                f"{option} {shown}: cannot lock in {_ascii(str(lock.parent))}: {why}"
            ) from None
        if not stat.S_ISREG(os.fstat(fd).st_mode):
            os.close(fd)
            raise OutputError(f"{option} {shown}: the lock {_ascii(str(lock))} is not a file")
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError as exc:
            if not isinstance(exc, BlockingIOError):
                os.close(fd)
                raise OutputError(
                    f"{option} {shown}: the file system cannot lock files here "
                    f"({exc.strerror or exc}); choose a local folder"
                ) from None
            try:
                raw = os.read(fd, 32).decode("ascii", "replace")
                pid = "".join(c for c in raw if c.isdigit())[:10] or "unknown"
            finally:
                os.close(fd)
            raise OutputError(
                f"{option} {shown}: another firebench command (pid {pid}) is writing this "
                f"folder; wait for it, or choose another"
            ) from None
        try:
            same = os.fstat(fd).st_ino == os.stat(lock).st_ino
        except FileNotFoundError:
            same = False
        if same:
            os.ftruncate(fd, 0)
            os.write(fd, str(os.getpid()).encode("ascii"))
            return fd
        os.close(fd)  # the file was replaced while we waited: lock the new one
    raise OutputError(f"{option} {shown}: could not take the lock {lock}")


def _release_lock(lock: Path, fd: int) -> None:
    """Remove the lock file, then release the flock (in that order: see ``_take_lock``)."""
    with contextlib.suppress(FileNotFoundError):
        lock.unlink()
    os.close(fd)


@contextlib.contextmanager
def claim_output(path: str | Path, command: str, option: str = "--out") -> Iterator[OutputClaim]:
    """Check and lock ``path`` and yield the claim; clean up on the way out.

    The command writes into the claim's :attr:`~OutputClaim.staging` folder; the staging
    folder and the lock are removed on the way out.

    The caller publishes with :meth:`OutputClaim.publish`; leaving the block without
    publishing (an error, an interrupt) leaves ``path`` as it was.

    Raises:
        OutputError: the folder fails the checks, cannot be written, or is locked.
    """
    shown = _ascii(str(path), 120)
    target = check_output(path, option)
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputError(
            f"{option} {shown}: cannot create {_ascii(str(target.parent))}: {exc.strerror or exc}"
        ) from None
    digest = hashlib.sha256(target.name.encode("utf-8")).hexdigest()[:16]
    lock = target.parent / f".{digest}.firebench.lock"
    fd = _take_lock(lock, option, shown)
    staging = target.parent / f".firebench-staging-{os.getpid()}-{uuid.uuid4().hex[:8]}"
    try:
        try:
            staging.mkdir()
        except OSError as exc:
            raise OutputError(
                f"{option} {shown}: cannot write in {_ascii(str(target.parent))}: "
                f"{exc.strerror or exc}"
            ) from None
        claim = OutputClaim(target=target, staging=staging, lock=lock, command=command)
        try:
            yield claim
        except OSError as exc:
            if exc.errno in (errno.ENOSPC, errno.EDQUOT, errno.EROFS, errno.EACCES):
                raise OutputError(
                    f"{option} {shown}: writing the output failed: {exc.strerror or exc}; "
                    "nothing was published"
                ) from None
            raise
    finally:
        shutil.rmtree(staging, ignore_errors=True)
        _release_lock(lock, fd)
