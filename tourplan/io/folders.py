"""Output folders replaced as a whole: a reader sees the old folder or the new one, never a mix.

Every command writes into a staging folder made beside the destination (the same file system,
so the swap is a rename), and swaps it in only when everything was written. On Linux the swap
is one `renameat2(RENAME_EXCHANGE)`; elsewhere, two renames. Concurrent writers into one folder
take turns at the swap under a lock, so each folder arrives whole and the last one wins.
Staging folders of runs that were killed (SIGKILL leaves them behind) are removed by the next
run into the same place, once their process is gone.
"""

from __future__ import annotations

import contextlib
import ctypes
import fcntl
import os
import shutil
import tempfile
from collections.abc import Iterator
from pathlib import Path

from ..errors import InputError

__all__ = ["atomic_directory", "atomic_file"]

_RENAME_EXCHANGE = 2
_AT_FDCWD = -100


@contextlib.contextmanager
def atomic_directory(out_dir: str | Path) -> Iterator[Path]:
    """Yield an empty staging folder; when the block succeeds it replaces out_dir as a whole
    (files of the old folder that the new one lacks are gone with it); on any error, Ctrl-C
    or kill before the swap, out_dir is left as it was.

    Where no sibling can be made — a parent the user may not write to, out_dir a mount point,
    or out_dir the working directory or one of its parents (renaming it away would pull the
    shell's folder from under it) — the staging folder is made inside out_dir, and under a lock
    on out_dir the files an earlier tourplan run wrote there (listed in its MANIFEST) give way
    to the new ones; other files of the folder (the user's own) are left alone. The result is
    still one whole output, though a reader during those renames could see a mix.
    """
    if not os.fspath(out_dir).strip():
        raise InputError("the output folder's name is empty")
    target = Path(os.path.abspath(os.fspath(out_dir)))
    if target.exists() and not target.is_dir():
        raise InputError(f"{out_dir}: an existing file, not a folder")
    if _stage_inside(target):
        with _staged_in_place(target) as staging:
            yield staging
        return
    parent = target.parent
    parent.mkdir(parents=True, exist_ok=True)
    _remove_leftovers(parent, f".{target.name}.")
    staging = Path(tempfile.mkdtemp(prefix=f".{target.name}.tmp-{os.getpid()}-", dir=parent))
    try:
        yield staging
        with _locked(parent):
            if not target.exists():
                os.replace(staging, target)
            elif not _exchange(staging, target):  # no atomic exchange: two renames
                old = Path(tempfile.mkdtemp(prefix=f".{target.name}.old-{os.getpid()}-",
                                            dir=parent))
                os.replace(target, old / "folder")
                os.replace(staging, target)
                staging = old
            # after an exchange, staging holds the old folder: removed below
    finally:
        shutil.rmtree(staging, ignore_errors=True)


@contextlib.contextmanager
def atomic_file(path: str | Path) -> Iterator[Path]:
    """Yield a temporary path beside `path`; when the block succeeds it replaces `path` in one
    rename (for a file that lives among others, like a batch's results.csv next to its
    missions' folders); on any error it is removed and `path` is left as it was."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    descriptor, name = tempfile.mkstemp(prefix=f".{path.stem}.tmp-{os.getpid()}-",
                                        suffix=path.suffix, dir=path.parent)
    os.close(descriptor)
    try:
        yield Path(name)
        os.replace(name, path)
    finally:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(name)


def _stage_inside(target: Path) -> bool:
    """Whether out_dir must be staged inside itself (see atomic_directory)."""
    if not target.exists():
        return False
    resolved, cwd = target.resolve(), Path.cwd().resolve()
    if resolved == cwd or resolved in cwd.parents:
        return True
    parent = target.parent
    return (not os.access(parent, os.W_OK | os.X_OK)
            or os.stat(parent).st_dev != os.stat(target).st_dev)


MANIFEST = ".tourplan-outputs"


@contextlib.contextmanager
def _staged_in_place(target: Path) -> Iterator[Path]:
    prefix = ".tourplan."
    _remove_leftovers(target, prefix)
    staging = Path(tempfile.mkdtemp(prefix=f"{prefix}tmp-{os.getpid()}-", dir=target))
    try:
        yield staging
        with _locked(target):
            manifest = target / MANIFEST
            earlier = manifest.read_text().split("\n") if manifest.exists() else []
            old = Path(tempfile.mkdtemp(prefix=f"{prefix}old-{os.getpid()}-", dir=target))
            for name in filter(None, earlier):
                if (target / name).exists() and "/" not in name:
                    os.replace(target / name, old / name)
            names = sorted(item.name for item in staging.iterdir())
            for name in names:
                os.replace(staging / name, target / name)
            manifest.write_text("\n".join(names) + "\n")
            shutil.rmtree(old, ignore_errors=True)
    finally:
        shutil.rmtree(staging, ignore_errors=True)


def _remove_leftovers(folder: Path, prefix: str) -> None:
    """Staging and old folders `<prefix>tmp-<pid>-*` / `<prefix>old-<pid>-*` whose process no
    longer runs."""
    for item in folder.iterdir():
        for kind in ("tmp-", "old-"):
            if item.name.startswith(prefix + kind):
                pid = item.name[len(prefix + kind):].split("-", 1)[0]
                if pid.isdigit() and not _alive(int(pid)):
                    shutil.rmtree(item, ignore_errors=True)


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


@contextlib.contextmanager
def _locked(folder: Path) -> Iterator[None]:
    """An exclusive advisory lock (flock) on a folder, held for the swap."""
    descriptor = os.open(folder, os.O_RDONLY)
    try:
        fcntl.flock(descriptor, fcntl.LOCK_EX)
        yield
    finally:
        os.close(descriptor)


def _exchange(first: Path, second: Path) -> bool:
    """Swap two paths in one step (Linux renameat2); False where the system cannot."""
    try:
        renameat2 = ctypes.CDLL(None, use_errno=True).renameat2
    except (OSError, AttributeError):
        return False
    return renameat2(_AT_FDCWD, os.fsencode(first), _AT_FDCWD, os.fsencode(second),
                     _RENAME_EXCHANGE) == 0
