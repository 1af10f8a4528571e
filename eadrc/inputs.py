"""The user's input files: opened and decoded in one place, so that a file that cannot be read is reported the
same way by every command and every reader (TOML files of ``tune``, ``robust``, ``codegen --config``, plant
files, the measured-response and signal CSV files).

Every failure is an :class:`~eadrc.design.InputError` of one line that starts with the name of the input (the
flag, ``FILE`` or the TOML key that named the file) and shows the path as given::

    FILE: cannot read 'spec.toml': No such file or directory
    --plant: cannot read 'plants/': Is a directory
    --config: 'c.toml' is not valid TOML: Expected '=' after a key in a key/value pair (at line 1, column 4)

Examples
--------
>>> read_toml("--config", "no/such.toml")
Traceback (most recent call last):
...
eadrc.errors.InputError: --config: cannot read 'no/such.toml': No such file or directory
"""

from __future__ import annotations

import tomllib
from pathlib import Path
from typing import IO

from .design import InputError

__all__ = ["cannot_read", "open_input", "read_toml"]


def cannot_read(name: str, path: str | Path, exc: OSError) -> InputError:
    """The error for an input ``path`` that the system refused to open (missing, a directory, no permission)."""
    return InputError(f"{name}: cannot read {str(path)!r}: {exc.strerror or exc}")


def open_input(name: str, path: str | Path, mode: str = "rb", **kwargs) -> IO:
    """``open(path, mode, **kwargs)`` for reading; an :class:`OSError` becomes :func:`cannot_read`'s error."""
    try:
        return open(path, mode, **kwargs)
    except OSError as exc:
        raise cannot_read(name, path, exc) from None


def read_toml(name: str, path: str | Path) -> dict:
    """The TOML document of the input ``name`` (a flag, ``FILE``); a file that cannot be read, is not UTF-8 text
    or is not valid TOML is a one-line :class:`~eadrc.design.InputError` naming ``name`` and the path."""
    with open_input(name, path) as fh:
        try:
            return tomllib.load(fh)
        except UnicodeDecodeError:
            raise InputError(f"{name}: {str(path)!r} is not a UTF-8 text file") from None
        except tomllib.TOMLDecodeError as exc:
            raise InputError(f"{name}: {str(path)!r} is not valid TOML: {str(exc).splitlines()[0]}") from None
