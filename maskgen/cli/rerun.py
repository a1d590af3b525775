"""Clean reruns of ``maskgen frames --force``: the previous run's frames go, nothing else.

A file of the output folder is removed only if the previous ``manifest.json`` (schema
``maskgen-frames``) lists it under ``frames -> file`` and

* the name is a bare frame name, ``frame_NNNN.png`` (no folder, no ``..``, not absolute);
* it is a regular file directly in the folder (not a link, not a folder);
* it still holds the bytes the manifest recorded (its ``sha256``).

Everything else is kept; entries kept for a reason worth knowing (a hostile name, a
changed file) are reported.  A ``manifest.json`` that is not a maskgen-frames manifest
removes nothing.

Order, in :func:`maskgen.cli.frames.frames`: the previous manifest is read before anything
is written; the new manifest, listing no frame yet, replaces it; the old frames are
removed; then the new frames are written one by one, the manifest after each.  So the
manifest on disk only ever lists frames that exist with the bytes it records: an
interrupted rerun never leaves it pointing at a missing or stale frame.
"""
from __future__ import annotations

import hashlib
import json
import re
import stat
from dataclasses import dataclass
from pathlib import Path

#: Names ``maskgen.projector.manifest.pack_images`` gives frames (prefix ``frame``).
FRAME_NAME = re.compile(r"frame_[0-9]{4,}\.png")
MANIFEST_SCHEMA = "maskgen-frames"  # maskgen.projector.manifest.SCHEMA


@dataclass(frozen=True)
class PreviousFrames:
    """What the previous run left: frame names safe to remove, and why others are kept."""

    removable: tuple[str, ...] = ()
    notes: tuple[str, ...] = ()


def previous_frames(folder: str | Path) -> PreviousFrames:
    """Frames of the previous run in ``folder`` that a rerun may remove (see module doc)."""
    folder = Path(folder)
    path = folder / "manifest.json"
    if not path.is_file():
        return PreviousFrames()
    try:
        body = json.loads(path.read_bytes())
    except (OSError, UnicodeDecodeError, ValueError):
        body = None
    if not (isinstance(body, dict) and body.get("schema") == MANIFEST_SCHEMA
            and isinstance(body.get("frames"), list)):
        return PreviousFrames((), (f"{path} is not a maskgen-frames manifest; no old frame removed",))
    removable, notes = [], []
    for entry in body["frames"]:
        name = entry.get("file") if isinstance(entry, dict) else None
        sha = entry.get("sha256") if isinstance(entry, dict) else None
        if not isinstance(name, str) or not FRAME_NAME.fullmatch(name):
            notes.append(f"previous manifest lists {name!r}, not a frame name in {folder}; kept")
            continue
        target = folder / name
        try:
            mode = target.lstat().st_mode
        except FileNotFoundError:
            continue
        if not stat.S_ISREG(mode):
            notes.append(f"{target} is not a plain file; kept")
        elif hashlib.sha256(target.read_bytes()).hexdigest() != sha:
            notes.append(f"{target} changed since the previous run (sha256 differs); kept")
        elif name not in removable:
            removable.append(name)
    return PreviousFrames(tuple(removable), tuple(notes))


def remove_frames(folder: str | Path, names: tuple[str, ...]) -> list[str]:
    """Remove the frames :func:`previous_frames` found; returns the names removed."""
    folder = Path(folder)
    removed = []
    for name in names:
        if not FRAME_NAME.fullmatch(name):  # never trust a caller with a path
            continue
        target = folder / name
        try:
            if stat.S_ISREG(target.lstat().st_mode):
                target.unlink()
                removed.append(name)
        except FileNotFoundError:
            continue
    return removed
