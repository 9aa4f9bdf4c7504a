"""`atconsole demos export`: recorded demonstrations as a LeRobotDataset v3.0 folder."""

from __future__ import annotations

import argparse
import logging
from pathlib import Path

logger = logging.getLogger(__name__)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--format", default="lerobot", choices=("lerobot",), help="dataset format")
    parser.add_argument("--out", required=True, help="new (or empty) folder for the dataset")
    parser.add_argument(
        "--episodes", default=None, help="episode ids, comma-separated (default: all recorded)"
    )
    parser.add_argument(
        "--fps", type=int, default=None, help="rows per second (default ATCONSOLE_DEMO_FPS, 30)"
    )


def run(args: argparse.Namespace) -> int:
    """Exit 0 on success, 2 for bad or unknown episode ids or an unusable folder."""
    from server.core.settings import get_settings
    from server.demos.errors import DemoError
    from server.demos.export_request import export, parse_episode_ids
    from server.storage import NotFoundError, Store
    from server.storage.episode_store import EpisodeStore

    settings = get_settings()
    try:
        ids = parse_episode_ids(args.episodes)
        store = Store.from_settings(settings)
    except DemoError as e:
        logger.error("atconsole demos export: %s", e)
        return 2
    try:
        fps = args.fps or settings.demo_fps
        result = export(EpisodeStore(store), store.data_dir, Path(args.out), ids, args.format, fps)
    except (DemoError, NotFoundError) as e:
        logger.error("atconsole demos export: %s", e)
        return 2
    finally:
        store.close()
    logger.info("wrote %d episodes (%d frames%s) to %s", result.episodes, result.frames,
                ", with video" if result.video else ", no camera frames", result.out)  # fmt: skip
    return 0
