"""Output files written whole or not at all (the CLI and the report write through it)."""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path


class OutputError(ValueError):
    """An output path that cannot be written (the CLI prints it as one line, exit 2)."""


def check_file(target: Path) -> Path:
    """``target`` as a file to be written: its folder must exist and it must not be a
    folder; raises :class:`OutputError` naming the problem."""
    target = Path(target)
    if target.is_dir():
        raise OutputError(f"--out: {target} is a folder; a file name is expected")
    if not target.parent.is_dir():
        raise OutputError(f"--out: the folder {target.parent} does not exist")
    return target


@contextlib.contextmanager
def atomic(target: Path) -> Iterator[Path]:
    """A temporary file beside ``target`` (same suffix) for the block to write; renamed onto
    ``target`` when the block ends normally, removed when it raises: a reader never sees a
    half-written file, and a failure leaves nothing behind."""
    target = check_file(target)
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=target.suffix,
                                   dir=target.parent)
    except OSError as exc:
        raise OutputError(f"--out: cannot write in {target.parent}: {exc.strerror}") from None
    os.close(fd)
    try:
        yield Path(tmp)
        os.replace(tmp, target)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


def output_dir(path: Path, option: str = "--out") -> Path:
    """``path`` as an output folder: made if missing (its parent must exist); an existing
    file there raises :class:`OutputError` (naming ``option``)."""
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise OutputError(f"{option}: {path} is a file; a folder is expected")
    if not path.parent.is_dir():
        raise OutputError(f"{option}: the folder {path.parent} does not exist")
    try:
        path.mkdir(exist_ok=True)
    except OSError as exc:
        raise OutputError(f"{option}: cannot make the folder {path}: {exc.strerror}") from None
    return path
