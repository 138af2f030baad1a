"""Output paths checked before anything runs, so a bad ``--out`` or ``--rerun`` fails at once
(one line, nothing written) instead of after the run with a traceback."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

from wheelchair_core.errors import ConfigError


def _existing_ancestor(path: Path) -> Path:
    p = path.absolute()
    while not p.exists() and p != p.parent:
        p = p.parent
    return p


def check_output_dir(option: str, path: str | Path, given: str | Path | None = None) -> Path:
    """``path`` as a folder that exists or can be created and written (nothing is left: a
    temporary file is made and removed in the first existing folder above it).

    Args:
        option: the command-line option, for the message.
        path: the folder.
        given: what the user typed, for the message (default ``path``).

    Raises:
        ConfigError: ``path`` or one of its parents is a file, or the first existing folder
            above it is not writable; names ``option`` and the path.
    """
    p = Path(path)
    shown = str(path if given is None else given)
    if not str(path).strip():
        raise ConfigError(option, shown, "a non-empty path")
    base = _existing_ancestor(p)
    if not base.is_dir():
        what = "is a file" if base == p.absolute() else f"is under {base}, a file"
        raise ConfigError(option, shown, f"a path in a folder ({p} {what})")
    if not os.access(base, os.W_OK | os.X_OK):
        raise ConfigError(option, shown, f"a folder this user can write ({base} is not)")
    try:  # os.access says yes to root everywhere (/proc, read-only mounts): try it for real
        with tempfile.TemporaryFile(dir=base):
            pass
    except OSError as e:
        raise ConfigError(option, shown, f"a folder files can be written in ({base}: "
                          f"{e.strerror})") from None
    return p


def check_output_file(option: str, path: str | Path) -> Path:
    """``path`` as a file that can be written: not a folder, its folder creatable/writable.

    Raises:
        ConfigError: naming ``option`` and the path (see :func:`check_output_dir`).
    """
    p = Path(path)
    if p.is_dir():
        raise ConfigError(option, str(path), f"a file path ({path} is a folder)")
    check_output_dir(option, p.parent, given=path)
    return p
