"""A command's output files, replaced together or not at all.

A run written into a folder that holds an earlier run's files, and interrupted while it
wrote them (Ctrl-C in reproduce's last second or two), left a folder that mixed the two
runs: the new results.json beside the old report.md. :func:`write_together` has the files
written into a hidden folder inside the output folder first, then renames each onto its
name (a rename within one file system replaces the old file at once), so an interrupted
writing leaves the folder as it was.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from collections.abc import Callable, Iterable
from pathlib import Path


class OutputFolderError(ValueError):
    """An output folder holds something in the way of a command's files (one line)."""


def check_output_folder(out: str | Path, files: Iterable[str],
                        folders: Iterable[str] = ()) -> None:
    """Before any work: raise :class:`OutputFolderError` if ``out`` holds a folder where one
    of ``files`` goes, or a file where one of ``folders`` goes (the sweep's ``stores``).
    Found only when writing, the run's results were lost after all its work."""
    out = Path(out)
    for name in files:
        if (out / name).is_dir():
            raise OutputFolderError(f"{out / name} is a folder, where this command writes its "
                                    f"file {name}: move it away or choose another folder")
    for name in folders:
        if (out / name).exists() and not (out / name).is_dir():
            raise OutputFolderError(f"{out / name} is a file, where this command keeps its "
                                    f"folder {name}/: move it away or choose another folder")


def write_together(out: str | Path,
                   write: Callable[[Path], dict[str, Path]]) -> dict[str, Path]:
    """``write(folder)`` into a fresh hidden folder in ``out``, then every file it wrote
    moved to the same place under ``out``; ``{name: path}`` as ``write`` returned it, with
    the paths under ``out``. If ``write`` fails (or is interrupted), ``out`` is unchanged."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    _remove_abandoned(out)
    staging = Path(tempfile.mkdtemp(prefix=f".writing-{os.getpid()}-", dir=out))
    try:
        written = write(staging)
        for path in sorted(staging.rglob("*")):
            if path.is_file():
                target = out / path.relative_to(staging)
                target.parent.mkdir(parents=True, exist_ok=True)
                os.replace(path, target)
        return {name: out / path.relative_to(staging) for name, path in written.items()}
    finally:
        shutil.rmtree(staging, ignore_errors=True)


def _remove_abandoned(out: Path) -> None:
    """Remove the hidden folders of writers that were killed (SIGKILL cannot be caught, so
    theirs were left): ``.writing-PID-*`` whose process is gone."""
    for folder in out.glob(".writing-*-*"):
        try:
            pid = int(folder.name.split("-")[1])
        except ValueError:
            continue
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            shutil.rmtree(folder, ignore_errors=True)
        except PermissionError:  # another user's live process
            pass
