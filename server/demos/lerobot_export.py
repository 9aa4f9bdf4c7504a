"""Recorded episodes as a LeRobotDataset v3.0 folder (pyarrow tables, a PyAV mp4).

Layout: meta/info.json, meta/stats.json, meta/tasks.parquet,
meta/episodes/chunk-000/file-000.parquet, data/chunk-000/file-000.parquet (every episode, one
row per tick at `fps`) and videos/observation.images.camera/chunk-000/file-000.mp4 (one frame
per row, episodes one after another). Rows hold the recording at each tick (episode_data.py):
`observation.state` = measured arm joints (7, rad) + hand pulses (7), `action` = commanded arm
+ hand. Without any recorded camera frame there is no camera feature and no video.
"""

from __future__ import annotations

import json
import logging
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from server.demos import dataset_stats, episode_data
from server.demos.errors import DemoError
from server.demos.video import encode_video
from server.storage.episode_store import EpisodeRecord
from server.teleop.frames import decode_frame
from sim.arm_limits import SDA5F_JOINT_NAMES
from sim.hand_spec import ACTUATOR_NAMES

logger = logging.getLogger(__name__)

CODEBASE_VERSION = "v3.0"
CAMERA = "observation.images.camera"
CHUNK = "chunk-000/file-000"
DATA_PATH = "data/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet"
VIDEO_PATH = "videos/{video_key}/chunk-{chunk_index:03d}/file-{file_index:03d}.mp4"
STATE_NAMES = [*(f"arm.{n}" for n in SDA5F_JOINT_NAMES), *(f"hand.{n}" for n in ACTUATOR_NAMES)]
ROBOT_TYPE = "sda5f_dhand5st"


@dataclass(frozen=True)
class ExportResult:
    """Where the dataset went, its episodes and rows (ticks), and whether it has a video."""

    out: Path
    episodes: int
    frames: int
    video: bool


def task_of(record: EpisodeRecord) -> str:
    """The task text of an episode (LeRobot's language instruction)."""
    part = f"component {record.component}" if record.component else "the locked component"
    return f"extract {part} with an enveloping grasp"


def _check_out(out: Path) -> None:
    if out.exists() and (not out.is_dir() or any(out.iterdir())):
        raise DemoError(f"export folder {out} exists and is not empty: give a new or empty one")


def _features(size: tuple[int, int] | None, video_info: dict[str, Any] | None) -> dict:
    vector = {"dtype": "float32", "shape": [len(STATE_NAMES)], "names": STATE_NAMES}
    scalar = {"shape": [1], "names": None}
    features: dict[str, Any] = {"observation.state": dict(vector), "action": dict(vector)}
    if size is not None:
        features[CAMERA] = {
            "dtype": "video",
            "shape": [size[1], size[0], 3],
            "names": ["height", "width", "channels"],
            "info": video_info,
        }
    features["timestamp"] = {"dtype": "float32", **scalar}
    for name in ("frame_index", "episode_index", "index", "task_index"):
        features[name] = {"dtype": "int64", **scalar}
    return features


def _frame_size(loaded: Sequence[episode_data.EpisodeData]) -> tuple[int, int] | None:
    for data in loaded:
        if data.frame_files:
            image = decode_frame(data.frame_files[0].read_bytes())
            return image.shape[1], image.shape[0]
    return None


def _images(data: episode_data.EpisodeData, timeline: episode_data.Timeline,
            size: tuple[int, int]) -> NDArray[np.uint8]:  # fmt: skip
    """The camera image of each tick (black before the episode's first frame)."""
    import cv2

    decoded: dict[int, NDArray[np.uint8]] = {}
    black = np.zeros((size[1], size[0], 3), np.uint8)
    out = np.empty((len(timeline.t), size[1], size[0], 3), np.uint8)
    for k, index in enumerate(timeline.frame):
        if index < 0:
            out[k] = black
            continue
        if index not in decoded:
            image = decode_frame(data.frame_files[index].read_bytes())
            if (image.shape[1], image.shape[0]) != size:
                image = cv2.resize(image, size, interpolation=cv2.INTER_AREA)
            decoded = {index: image}  # ticks only move forward: keep one
        out[k] = decoded[index]
    return out


def export_lerobot(
    episodes: Sequence[tuple[EpisodeRecord, Path]], out: Path, fps: int = 30
) -> ExportResult:
    """Write `episodes` (record, its directory) as a LeRobotDataset v3.0 under `out` (new or
    empty). DemoError if there is nothing to export or an episode has no samples."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    if not episodes:
        raise DemoError("no episodes to export: record one, or name existing episode ids")
    out = Path(out)
    _check_out(out)
    loaded = [episode_data.load(directory) for _, directory in episodes]
    empty = [r.id for (r, _), d in zip(episodes, loaded, strict=True) if d.samples == 0]
    if empty:
        raise DemoError(f"episodes {empty} have no recorded samples: leave them out")
    timelines = [episode_data.resample(d, fps) for d in loaded]
    size = _frame_size(loaded)
    tasks = list(dict.fromkeys(task_of(r) for r, _ in episodes))
    columns: dict[str, list[Any]] = {k: [] for k in (
        "observation.state", "action", "timestamp", "frame_index", "episode_index", "index",
        "task_index")}  # fmt: skip
    episode_rows: list[dict[str, Any]] = []
    per_episode_stats: list[dict[str, dict[str, Any]]] = []
    videos: list[NDArray[np.uint8]] = []
    start = 0
    for index, ((record, _), data, timeline) in enumerate(
        zip(episodes, loaded, timelines, strict=True)
    ):
        length = len(timeline.t)
        task_index = tasks.index(task_of(record))
        frame_index = np.arange(length, dtype=np.int64)
        values = {
            "observation.state": timeline.state.astype(np.float32),
            "action": timeline.action.astype(np.float32),
            "timestamp": timeline.t.astype(np.float32),
            "frame_index": frame_index,
            "episode_index": np.full(length, index, np.int64),
            "index": frame_index + start,
            "task_index": np.full(length, task_index, np.int64),
        }
        for name, column in values.items():
            columns[name].extend(column.tolist())
        stats = {name: dataset_stats.feature_stats(column) for name, column in values.items()}
        row: dict[str, Any] = {
            "episode_index": index, "tasks": [task_of(record)], "length": length,
            "data/chunk_index": 0, "data/file_index": 0,
            "dataset_from_index": start, "dataset_to_index": start + length,
        }  # fmt: skip
        if size is not None:
            images = _images(data, timeline, size)
            videos.append(images)
            stats[CAMERA] = dataset_stats.image_stats(images)
            row |= {
                f"videos/{CAMERA}/chunk_index": 0, f"videos/{CAMERA}/file_index": 0,
                f"videos/{CAMERA}/from_timestamp": start / fps,
                f"videos/{CAMERA}/to_timestamp": (start + length) / fps,
            }  # fmt: skip
        row |= {"meta/episodes/chunk_index": 0, "meta/episodes/file_index": 0}
        for feature, feature_stats in stats.items():
            for stat, value in feature_stats.items():
                row[f"stats/{feature}/{stat}"] = np.asarray(value).reshape(-1).tolist()
        row |= {
            "atconsole/episode_id": record.id, "atconsole/outcome": record.outcome or "",
            "atconsole/operator": record.operator, "atconsole/at_key": record.at_key or "",
            "atconsole/note": record.note, "atconsole/complete": record.complete,
        }  # fmt: skip
        episode_rows.append(row)
        per_episode_stats.append(stats)
        start += length

    video_info = None
    if size is not None:
        path = out / VIDEO_PATH.format(video_key=CAMERA, chunk_index=0, file_index=0)
        info = encode_video(path, (image for v in videos for image in v), size, fps)
        video_info = info.as_feature_info()
    features = _features(size, video_info)
    width = len(STATE_NAMES)
    schema = pa.schema(
        [(name, pa.list_(pa.float32(), width)) for name in ("observation.state", "action")]
        + [("timestamp", pa.float32())]
        + [(n, pa.int64()) for n in ("frame_index", "episode_index", "index", "task_index")]
    )
    data_path = out / DATA_PATH.format(chunk_index=0, file_index=0)
    data_path.parent.mkdir(parents=True, exist_ok=True)
    pq.write_table(pa.table(columns, schema=schema), data_path)
    _write_episodes(out, episode_rows)
    _write_tasks(out, tasks)
    stats_all = {
        feature: dataset_stats.to_json(dataset_stats.merge([s[feature] for s in per_episode_stats]))
        for feature in per_episode_stats[0]
    }
    (out / "meta" / "stats.json").write_text(json.dumps(stats_all, indent=1))
    info_json = {
        "codebase_version": CODEBASE_VERSION, "robot_type": ROBOT_TYPE,
        "total_episodes": len(episodes), "total_frames": start, "total_tasks": len(tasks),
        "chunks_size": 1000, "data_files_size_in_mb": 100, "video_files_size_in_mb": 200,
        "fps": fps, "splits": {"train": f"0:{len(episodes)}"},
        "data_path": DATA_PATH, "video_path": VIDEO_PATH if size is not None else None,
        "features": features,
    }  # fmt: skip
    (out / "meta" / "info.json").write_text(json.dumps(info_json, indent=1))
    logger.info("exported %d episodes (%d rows) to %s", len(episodes), start, out)
    return ExportResult(out, len(episodes), start, size is not None)


def _write_episodes(out: Path, rows: list[dict[str, Any]]) -> None:
    import pyarrow as pa
    import pyarrow.parquet as pq

    path = out / "meta" / "episodes" / f"{CHUNK}.parquet"
    path.parent.mkdir(parents=True, exist_ok=True)
    pq.write_table(pa.Table.from_pylist(rows), path)


def _write_tasks(out: Path, tasks: list[str]) -> None:
    """meta/tasks.parquet: task text as the (pandas) index, `task_index` the column, as
    LeRobot reads it back with pandas."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    table = pa.table({"task_index": pa.array(range(len(tasks)), pa.int64()), "task": tasks})
    pandas_meta = {
        "index_columns": ["task"],
        "column_indexes": [],
        "columns": [
            {
                "name": "task_index",
                "field_name": "task_index",
                "pandas_type": "int64",
                "numpy_type": "int64",
                "metadata": None,
            },
            {
                "name": "task",
                "field_name": "task",
                "pandas_type": "unicode",
                "numpy_type": "object",
                "metadata": None,
            },
        ],  # fmt: skip
        "creator": {"library": "pyarrow", "version": pa.__version__},
        "pandas_version": "2.2.0",
    }
    table = table.replace_schema_metadata({b"pandas": json.dumps(pandas_meta).encode()})
    path = out / "meta" / "tasks.parquet"
    path.parent.mkdir(parents=True, exist_ok=True)
    pq.write_table(table, path)
