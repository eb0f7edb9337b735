"""Where ``brdffit fit`` writes, checked before the first table is read.

One table writes ``--out`` (default ``<stem>.fit.json`` in the working folder); any
number of tables with ``--out-dir DIR`` write ``DIR/<stem>.json`` and
``DIR/summary.csv``. A bad target (a folder where a file goes, a missing or
read-only folder, two tables with one stem) is bad input before any fit, and every
message names the path the user gave or implied, never the temporary file that the
atomic writer uses.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

SUMMARY = "summary.csv"


@dataclass(frozen=True)
class Outputs:
    """The JSON file of each table (in input order) and the summary CSV, if any."""

    json: tuple[str, ...]
    summary: str | None


def stem(path: str) -> str:
    return os.path.splitext(os.path.basename(path))[0]


def check_file_target(path: str, what: str) -> None:
    """Raise ``ValueError`` unless a file can be written (atomically) at ``path``."""
    if os.path.isdir(path):
        raise ValueError(f"{what} {path}: is a folder; give a file name")
    folder = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(folder):
        raise ValueError(f"{what} {path}: folder {os.path.dirname(path) or '.'} does not exist")
    # the atomic writer creates a temporary file beside the target, then renames it
    if not os.access(folder, os.W_OK | os.X_OK):
        raise ValueError(f"{what} {path}: folder {os.path.dirname(path) or '.'} is not writable")


def plan(tables: list[str], out: str | None, out_dir: str | None) -> Outputs:
    """The outputs of a run, after checking that each can be written."""
    if out is not None and out_dir is not None:
        raise ValueError("--out and --out-dir exclude each other")
    if len(tables) > 1 and out is not None:
        raise ValueError(f"--out takes one table; with {len(tables)} tables use --out-dir DIR")
    if out_dir is None:
        if len(tables) > 1:
            raise ValueError(f"{len(tables)} tables need --out-dir DIR")
        target = out if out is not None else f"{stem(tables[0])}.fit.json"
        check_file_target(target, "--out" if out is not None else "output")
        return Outputs((target,), None)

    if os.path.exists(out_dir) and not os.path.isdir(out_dir):
        raise ValueError(f"--out-dir {out_dir}: is a file, not a folder")
    try:
        os.makedirs(out_dir, exist_ok=True)
    except OSError as err:
        raise ValueError(f"--out-dir {out_dir}: cannot create it ({err.strerror})") from None
    seen: dict[str, str] = {}
    for t in tables:
        name = f"{stem(t)}.json"
        if name in seen and os.path.abspath(seen[name]) != os.path.abspath(t):
            raise ValueError(
                f"--out-dir {out_dir}: {seen[name]} and {t} would both write "
                f"{os.path.join(out_dir, name)}; fit them into separate folders"
            )
        seen[name] = t
    paths = tuple(os.path.join(out_dir, f"{stem(t)}.json") for t in tables)
    for p in (*dict.fromkeys(paths), os.path.join(out_dir, SUMMARY)):
        check_file_target(p, "--out-dir")
    return Outputs(paths, os.path.join(out_dir, SUMMARY))
