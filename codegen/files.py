"""The file-writing step, kept apart from :func:`eadrc.codegen.emit` (which only returns text)."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

from ..design import InputError

__all__ = ["write"]


def write(files: Mapping[str, str], out_dir: str | Path) -> list[Path]:
    """Write ``{filename: text}`` into ``out_dir`` (created if missing); returns the written paths.

    File names must be plain names (no directory part), as :func:`~eadrc.codegen.emit` produces.
    """
    out = Path(out_dir)
    for fname in files:
        if Path(fname).name != fname or fname in ("", ".", ".."):
            raise InputError(f"files keys must be plain file names without a directory, got {fname!r}")
    if out.exists() and not out.is_dir():
        raise InputError(f"out_dir must be a directory, got the file {str(out)!r}")
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for fname, text in files.items():
        path = out / fname
        path.write_text(text, encoding="utf-8", newline="\n")
        paths.append(path)
    return paths
