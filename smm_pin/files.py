"""Output files: which destinations may be written, and the one atomic write every writer uses.

The rule (every file smm_pin writes goes through :func:`atomic_write`: ``--out``,
``--html``, ``--report``, ``smm plot --out``, a map folder's chunks and spec, …):

- a **regular file** or a **new path** is replaced atomically: the content is written to a
  temporary file beside it, which is then renamed over it (readers see the old file or the
  new one, never half of one; on any failure the destination is untouched and the temporary
  file removed);
- a **symlink is written through**: it is resolved (all the way, like ``realpath``) and its
  target is replaced atomically by the same rule; the link itself stays a link. A link whose
  target is not a regular file or a new path is refused like that target;
- a **folder, character or block device, FIFO or socket** is refused with one line
  (:class:`~smm_pin.exceptions.OutputFileError`), never replaced: ``--out /dev/null`` is
  refused rather than turning the device into a regular file (as root, a rename over it
  would succeed);
- a destination that is **one of the command's own inputs** (the same file, compared with
  :func:`os.path.samefile`, through links and hard links) is refused: ``smm animate F.npz
  --html F.npz`` keeps ``F.npz``. The command line passes every file named on it as an input
  (:func:`smm_pin.cli.common.input_files`); API callers pass ``inputs=``.
"""

from __future__ import annotations

import os
import signal
import stat
import tempfile
import threading
from collections.abc import Callable, Iterable
from pathlib import Path

from .exceptions import OutputFileError, SmmError

__all__ = [
    "atomic_savefig",
    "atomic_write",
    "atomic_write_text",
    "check_output_path",
    "resolve_output",
]

#: What a file's mode says it is, for the refusal message.
_KINDS = (
    (stat.S_ISDIR, "a folder; give a file name"),
    (stat.S_ISCHR, "a character device, not a regular file; smm_pin never writes over a device"),
    (stat.S_ISBLK, "a block device, not a regular file; smm_pin never writes over a device"),
    (stat.S_ISFIFO, "a FIFO (named pipe), not a regular file; give a file name"),
    (stat.S_ISSOCK, "a socket, not a regular file; give a file name"),
)


def resolve_output(path: str | Path, *, inputs: Iterable[str | Path] = ()) -> Path:
    """The file that writing ``path`` replaces, after the checks of the module's rule.

    Args:
        path: the destination as given.
        inputs: files the command reads; the destination may not be one of them.

    Returns:
        The real path to replace: ``path`` itself, or a symlink's final target.

    Raises:
        OutputFileError: a folder, device, FIFO or socket (or a link to one), one of
            ``inputs``, a missing or read-only parent folder, or a link loop.
    """
    given = str(path)
    try:
        real = Path(os.path.realpath(path, strict=False))
    except OSError as err:  # a symlink loop (Python ≥ 3.13 raises on it)
        raise OutputFileError(given, err.strerror or str(err)) from err
    via = "" if os.path.abspath(given) == str(real) else f" (the link's target {str(real)!r})"
    try:
        mode = os.stat(real).st_mode
    except FileNotFoundError:
        mode = None
    except OSError as err:  # ELOOP, EACCES on a parent, …
        raise OutputFileError(given, err.strerror or str(err)) from err
    if mode is not None and not stat.S_ISREG(mode):
        for test, reason in _KINDS:
            if test(mode):
                raise OutputFileError(given, f"it is{via} {reason}")
        raise OutputFileError(given, f"it is{via} not a regular file")
    if mode is not None:
        for source in inputs:
            try:
                same = os.path.samefile(real, source)
            except OSError:
                continue
            if same:
                raise OutputFileError(
                    given, f"it is this command's input {str(source)!r}; give another file name"
                )
    parent = real.parent
    if not parent.is_dir():
        raise OutputFileError(given, f"folder {str(parent)!r} does not exist")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise OutputFileError(given, f"folder {str(parent)!r} is not writable")
    return real


def check_output_path(path: str | Path, *, inputs: Iterable[str | Path] = ()) -> Path:
    """Refuse, before any work, an output path that :func:`atomic_write` would refuse.

    Args:
        path: the file to be written.
        inputs: files the command reads (see the module's rule).

    Returns:
        The path, as given.

    Raises:
        OutputFileError: see :func:`resolve_output`.
    """
    resolve_output(path, inputs=inputs)
    return Path(path)


def _mode_for(real: Path) -> int:
    """Permissions of the new file: the replaced file's, else 0666 less the umask."""
    try:
        return stat.S_IMODE(os.stat(real).st_mode)
    except FileNotFoundError:
        umask = os.umask(0)
        os.umask(umask)
        return 0o666 & ~umask


class _Terminated(SystemExit):
    """SIGTERM arrived while a file was being written (exit status 128 + 15)."""


def _on_sigterm(signum: int, frame: object) -> None:
    raise _Terminated(128 + signal.SIGTERM)


def atomic_write(
    path: str | Path, write: Callable[[str], object], *, inputs: Iterable[str | Path] = ()
) -> Path:
    """Write a file atomically by the module's rule: ``write(tmp_path)``, then rename.

    The temporary file (``.NAME.*.tmp`` beside the real destination) is removed on any
    failure, on Ctrl-C and on SIGTERM (while writing, in the main thread, SIGTERM's default
    action is replaced by an exception that unwinds through the cleanup; the process then
    exits with status 143 as it would have).

    Args:
        path: destination (a regular file, a new path, or a symlink to one of these).
        write: a callable that writes the whole file to the path it is given.
        inputs: files the command reads; the destination may not be one of them.

    Returns:
        The destination path as given. A replaced file keeps its permissions; a new one
        gets the usual 0666 less the umask (``mkstemp`` would leave 0600). On failure
        the destination is left untouched.

    Raises:
        OutputFileError: the path may not or cannot be written (a folder, device, FIFO,
            socket, an input, no such folder, read-only, disk full, …).
    """
    inputs = list(inputs)
    real = resolve_output(path, inputs=inputs)
    guard = (
        threading.current_thread() is threading.main_thread()
        and signal.getsignal(signal.SIGTERM) is signal.SIG_DFL
    )
    if guard:
        signal.signal(signal.SIGTERM, _on_sigterm)
    tmp = None
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{real.name}.", suffix=".tmp", dir=real.parent)
        os.close(fd)
        write(tmp)
        os.chmod(tmp, _mode_for(real))
        resolve_output(path, inputs=inputs)  # the destination may have changed meanwhile
        os.replace(tmp, real)
    except BaseException as err:
        if tmp is not None and os.path.lexists(tmp):
            os.unlink(tmp)
        if isinstance(err, OSError) and not isinstance(err, SmmError):
            raise OutputFileError(str(path), err.strerror or str(err)) from err
        raise
    finally:
        if guard:
            signal.signal(signal.SIGTERM, signal.SIG_DFL)
    return Path(path)


def atomic_write_text(path: str | Path, text: str, *, inputs: Iterable[str | Path] = ()) -> Path:
    """Write ``text`` (UTF-8) to ``path`` by :func:`atomic_write`'s rule; returns the path."""

    def write(tmp: str) -> None:
        Path(tmp).write_text(text, encoding="utf-8")

    return atomic_write(path, write, inputs=inputs)


def atomic_savefig(fig: object, path: str | Path, *, dpi: float, fmt: str | None = None) -> Path:
    """Save a Matplotlib figure to ``path`` by :func:`atomic_write`'s rule; returns the path.

    Args:
        fig: the ``matplotlib.figure.Figure``.
        path: the image file.
        dpi: resolution [dots per inch].
        fmt: image format (``png``, ``svg``, …); default: the path's suffix, else png.
    """
    fmt = fmt or Path(path).suffix.lstrip(".").lower() or "png"
    return atomic_write(path, lambda tmp: fig.savefig(tmp, dpi=dpi, format=fmt))
