"""Output files written whole or not at all (the CLI and the report write through it)."""

from __future__ import annotations

import contextlib
import os
import secrets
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
    half-written file, and a failure leaves nothing behind. The file gets the permissions
    of any new file (0666 less the umask), not a temporary file's 0600, so that a report
    written for a review can be read by the review's team."""
    target = check_file(target)
    for _ in range(100):  # (a name taken is drawn again)
        tmp = target.parent / f".{target.name}.{secrets.token_hex(6)}{target.suffix}"
        try:
            os.close(os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666))
            break
        except FileExistsError:
            continue
        except OSError as exc:
            raise OutputError(f"--out: cannot write in {target.parent}: {exc.strerror}") \
                from None
    else:
        raise OutputError(f"--out: cannot make a temporary file in {target.parent}")
    try:
        yield tmp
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
