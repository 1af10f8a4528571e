"""The files a command writes: every output path checked before any work, written under temporary names, renamed
at the end (a failing command leaves no file behind). :class:`Outputs` is re-exported by :mod:`eadrc.cli`."""

from __future__ import annotations

import os
import tempfile
from collections.abc import Sequence
from pathlib import Path

from eadrc.errors import CliError

__all__ = ["Outputs"]


def _plot_suffixes() -> tuple[str, ...]:
    from matplotlib.backend_bases import FigureCanvasBase

    return tuple(sorted(FigureCanvasBase.get_supported_filetypes()))


def _probe_dir(flag: str, d: Path, shown: str) -> None:
    """Raise unless a file can be created in the existing directory ``d`` (tried: root ignores permissions)."""
    try:
        fd, tmp = tempfile.mkstemp(dir=d, prefix=".eadrc-probe-")
    except OSError as exc:
        raise CliError(f"{flag}: cannot write {shown!r}: {exc.strerror or exc} ({str(d)!r})") from None
    os.close(fd)
    os.unlink(tmp)


class Outputs:
    """The files one command writes: checked before any work, written under temporary names, renamed at the end.

    ``file()`` and ``directory()`` validate an output path (called before the work); ``stage(path)`` returns the
    temporary name (same directory, same suffix) to write to; ``with outputs:`` around the writing renames every
    staged file to its final name on success, and removes them (and the directories it created) on any error,
    so a failing command leaves no file behind.
    """

    def __init__(self) -> None:
        self._staged: list[tuple[Path, Path]] = []
        self._made: list[Path] = []

    @staticmethod
    def file(flag: str, path: str, *, plot: bool = False) -> Path:
        """Check an output file: not a directory, in an existing writable directory, a figure suffix for plots."""
        p = Path(path)
        if str(path) == "" or p.name in ("", ".", ".."):
            raise CliError(f"{flag} must be a file name, got {path!r}")
        if p.is_dir() or str(path).endswith(("/", os.sep)):
            raise CliError(f"{flag}: {path!r} is a directory, not a file")
        if plot:
            allowed = _plot_suffixes()
            suffix = p.suffix.lower().removeprefix(".")
            if suffix not in allowed:
                raise CliError(f"{flag}: the file name must end in one of .{', .'.join(allowed)}, got {path!r}")
        parent = p.parent
        if not parent.is_dir():
            raise CliError(f"{flag}: the directory of {path!r} does not exist")
        _probe_dir(flag, parent, path)
        return p

    @staticmethod
    def directory(flag: str, path: str, names: Sequence[str] = (), *, parents: bool = False) -> Path:
        """Check an output directory and the ``names`` it will receive: created at the end if missing, but its
        parent must exist and be writable (``--out a/b/c`` with no ``a/b`` is refused, as ``--csv`` and ``--plot``
        refuse a file in a missing directory); ``parents=True`` creates missing parents too (a command's own
        default, such as ``build/demo``)."""
        p = Path(path)
        if str(path) == "":
            raise CliError(f"{flag} must be a directory name, got {path!r}")
        if p.exists() and not p.is_dir():
            raise CliError(f"{flag}: {path!r} is a file, not a directory")
        for name in names:
            if (p / name).is_dir():
                raise CliError(f"{flag}: {str(p / name)!r} is a directory, not a file")
        q = p
        if not q.exists():
            q = q.parent
            if parents:
                while not q.exists() and q.parent != q:
                    q = q.parent
            elif not q.exists():
                raise CliError(f"{flag}: cannot create {path!r}: its parent directory {str(q)!r} does not exist")
        if not q.is_dir():
            raise CliError(f"{flag}: cannot create {path!r}: {str(q)!r} is not a directory")
        _probe_dir(flag, q, path)
        return p

    def stage(self, final: str | Path) -> Path:
        """The temporary name to write ``final`` to (its directory is created if missing)."""
        final = Path(final)
        missing = []
        d = final.parent
        while not d.exists():
            missing.append(d)
            d = d.parent
        for d in reversed(missing):
            d.mkdir()
            self._made.append(d)
        fd, tmp = tempfile.mkstemp(dir=final.parent, prefix=f".{final.stem}.", suffix=f".tmp{final.suffix}")
        os.close(fd)
        mask = os.umask(0o022)
        os.umask(mask)
        os.chmod(tmp, 0o666 & ~mask)  # the permissions of a file written the ordinary way
        self._staged.append((Path(tmp), final))
        return Path(tmp)

    def __enter__(self) -> Outputs:
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is None:
            try:
                while self._staged:
                    tmp, final = self._staged[0]
                    os.replace(tmp, final)
                    self._staged.pop(0)
                return
            except OSError:
                self._discard()
                raise
        self._discard()

    def _discard(self) -> None:
        for tmp, _ in self._staged:
            tmp.unlink(missing_ok=True)
        for d in reversed(self._made):
            try:
                d.rmdir()
            except OSError:
                pass
        self._staged.clear()
