"""An export as the CLI and the HTTP route ask for it: which episodes, into a folder or a zip."""

from __future__ import annotations

import shutil
import tempfile
from collections.abc import Sequence
from pathlib import Path

from server.demos.errors import DemoError
from server.demos.lerobot_export import ExportResult, export_lerobot
from server.storage.episode_store import EpisodeRecord, EpisodeStore

FORMATS = ("lerobot",)
MAX_IDS = 10_000
MAX_ID = 2**63 - 1  # SQLite's integers


def parse_episode_ids(text: str | None) -> list[int] | None:
    """ "3,5,8" -> [3, 5, 8]; None -> None (every episode). DemoError for an empty or
    malformed list (ids are positive integers, comma-separated)."""
    if text is None:
        return None
    parts = [p.strip() for p in text.split(",")]
    if not any(parts):
        raise DemoError("no episode ids given: name them like 3,5,8 (or leave the option out)")
    ids = []
    for part in parts:
        if not (part.isascii() and part.isdigit()) or not 0 < int(part) <= MAX_ID:
            raise DemoError(f"episode id {part!r} is not a positive integer: give ids like 3,5,8")
        ids.append(int(part))
    if len(ids) > MAX_IDS:
        raise DemoError(f"at most {MAX_IDS} episode ids per export, got {len(ids)}")
    return list(dict.fromkeys(ids))


def select_episodes(
    episodes: EpisodeStore, data_dir: Path, ids: Sequence[int] | None
) -> list[tuple[EpisodeRecord, Path]]:
    """The named episodes (NotFoundError naming unknown ids), or every closed episode with
    samples, oldest first; DemoError if one named is still being recorded."""
    if ids is None:
        records = [r for r in reversed(episodes.list_episodes()) if not r.open and r.samples]
        if not records:
            raise DemoError("no recorded episodes with samples to export")
    else:
        records = episodes.get_episodes(list(ids))
        still_open = [r.id for r in records if r.open]
        if still_open:
            raise DemoError(f"episodes {still_open} are still being recorded: stop first")
    return [(r, data_dir / r.directory) for r in records]


def export(
    episodes: EpisodeStore,
    data_dir: Path,
    out: Path,
    ids: Sequence[int] | None = None,
    fmt: str = "lerobot",
    fps: int = 30,
) -> ExportResult:
    if fmt not in FORMATS:
        raise DemoError(f"export format {fmt!r} is not known: use one of {', '.join(FORMATS)}")
    return export_lerobot(select_episodes(episodes, data_dir, ids), out, fps)


def export_zip(
    episodes: EpisodeStore, data_dir: Path, ids: Sequence[int] | None, fps: int = 30
) -> Path:
    """The export as a zip file in a new temporary folder (the caller removes its parent)."""
    work = Path(tempfile.mkdtemp(prefix="atconsole-export-"))
    try:
        export(episodes, data_dir, work / "dataset", ids, fps=fps)
        return Path(shutil.make_archive(str(work / "lerobot_dataset"), "zip", work / "dataset"))
    except BaseException:
        shutil.rmtree(work, ignore_errors=True)
        raise
