"""LeRobotDataset v3.0 export of recorded episodes: layout, column types and shapes against the
format's schema, values from the recording, the video decoded frame by frame (PyAV)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from server.demos import episode_data
from server.demos.errors import DemoError
from server.demos.export_request import export, parse_episode_ids
from server.demos.lerobot_export import CAMERA, STATE_NAMES
from server.demos.recorder import EpisodeRecorder
from server.demos.video import count_frames
from server.storage import NotFoundError, Store
from server.storage.episode_store import EpisodeStore
from server.teleop.frames import encode_frame
from server.teleop.records import CycleSample

pa = pytest.importorskip("pyarrow")
pq = pytest.importorskip("pyarrow.parquet")
av = pytest.importorskip("av")
FPS = 20


@pytest.fixture
def store(tmp_path):
    store = Store(f"sqlite:///{tmp_path / 'db.sqlite'}", tmp_path / "data")
    yield store
    store.close()


def _record(store: Store, name: str, seconds: float, with_frames: bool) -> int:
    """An episode of `seconds` at 100 cycles/s: the arm commanded to q = t (all joints), the
    hand to 10 * cycle, measured one cycle behind; a frame every 0.1 s whose grey level
    counts up."""
    episodes = EpisodeStore(store)
    record = episodes.open_episode(f"episodes/{name}", "console-1", None, component="B")
    recorder = EpisodeRecorder(store.data_dir / record.directory, {"episode_id": record.id})
    recorder.start()
    cycles = int(seconds * 100) + 1
    for i in range(cycles):
        t = 100.0 + i / 100
        q = (i / 100,) * 7
        measured = ((i - 1) / 100,) * 7 if i else q
        sample = CycleSample(t, "camera", None, None, q, (10 * i,) * 7, measured, None, None,
                             {"safety": 1e-5}, t, t)  # fmt: skip
        recorder.offer_cycle(sample)
        if with_frames and i % 10 == 0:
            image = np.full((48, 64, 3), min(250, 5 * (i // 10)), np.uint8)
            recorder.offer_frame(t, i, encode_frame(image, 32))
        if i % 5 == 0:
            recorder.offer_measured(t, measured, (10 * max(0, i - 1),) * 7)
    summary = recorder.close()
    episodes.close_episode(record.id, samples=summary.samples, frames=summary.frames,
                           duration_s=summary.duration_s, counts=summary.counts, complete=True,
                           outcome="success")  # fmt: skip
    return record.id


def test_export_layout_types_and_values_follow_the_v3_schema(store, tmp_path) -> None:
    first = _record(store, "a", 1.0, with_frames=True)
    second = _record(store, "b", 0.5, with_frames=False)
    out = tmp_path / "dataset"
    result = export(EpisodeStore(store), store.data_dir, out, [first, second], fps=FPS)
    assert result.episodes == 2 and result.video

    info = json.loads((out / "meta/info.json").read_text())
    assert info["codebase_version"] == "v3.0" and info["fps"] == FPS
    rows_per_episode = [int(1.0 * FPS) + 1, int(0.5 * FPS) + 1]
    assert info["total_episodes"] == 2 and info["total_frames"] == sum(rows_per_episode)
    features = info["features"]
    assert features["observation.state"] == {"dtype": "float32", "shape": [14],
                                             "names": STATE_NAMES}  # fmt: skip
    assert features["action"]["shape"] == [14] and features["action"]["dtype"] == "float32"
    assert features[CAMERA]["dtype"] == "video" and features[CAMERA]["shape"] == [24, 32, 3]
    assert features[CAMERA]["info"]["video.fps"] == FPS
    for name in ("frame_index", "episode_index", "index", "task_index"):
        assert features[name] == {"dtype": "int64", "shape": [1], "names": None}
    assert features["timestamp"]["dtype"] == "float32"

    data = pq.read_table(out / info["data_path"].format(chunk_index=0, file_index=0))
    schema = data.schema
    for name in ("observation.state", "action"):
        assert schema.field(name).type == pa.list_(pa.float32(), 14)
    assert schema.field("timestamp").type == pa.float32()
    for name in ("frame_index", "episode_index", "index", "task_index"):
        assert schema.field(name).type == pa.int64()
    columns = data.to_pydict()
    assert columns["index"] == list(range(sum(rows_per_episode)))
    assert columns["episode_index"] == [0] * rows_per_episode[0] + [1] * rows_per_episode[1]
    assert columns["frame_index"][: rows_per_episode[0]] == list(range(rows_per_episode[0]))
    timestamps = np.array(columns["timestamp"][: rows_per_episode[0]])
    assert timestamps == pytest.approx(np.arange(rows_per_episode[0]) / FPS)
    # At tick k the newest command is the one of cycle 100 k / FPS: q = k / FPS on every joint.
    action = np.array(columns["action"][: rows_per_episode[0]])
    assert action[:, :7] == pytest.approx(np.repeat(timestamps[:, None], 7, axis=1), abs=1e-6)
    assert action[:, 7:] == pytest.approx(np.repeat(timestamps[:, None] * 1000, 7, axis=1))
    state = np.array(columns["observation.state"][: rows_per_episode[0]])
    assert state[1:, :7] == pytest.approx(np.repeat(timestamps[1:, None] - 0.01, 7, axis=1),
                                          abs=1e-6)  # fmt: skip

    episodes = pq.read_table(out / "meta/episodes/chunk-000/file-000.parquet").to_pylist()
    assert [e["episode_index"] for e in episodes] == [0, 1]
    assert [e["length"] for e in episodes] == rows_per_episode
    assert [(e["dataset_from_index"], e["dataset_to_index"]) for e in episodes] == [
        (0, rows_per_episode[0]), (rows_per_episode[0], sum(rows_per_episode))]  # fmt: skip
    assert episodes[1][f"videos/{CAMERA}/from_timestamp"] == pytest.approx(
        rows_per_episode[0] / FPS
    )
    assert episodes[0]["tasks"] == ["extract component B with an enveloping grasp"]
    assert episodes[0]["atconsole/outcome"] == "success"
    assert len(episodes[0]["stats/observation.state/mean"]) == 14

    tasks = pq.read_table(out / "meta/tasks.parquet")
    assert tasks.to_pydict() == {"task_index": [0], "task": [episodes[0]["tasks"][0]]}
    assert json.loads(tasks.schema.metadata[b"pandas"])["index_columns"] == ["task"]

    stats = json.loads((out / "meta/stats.json").read_text())
    assert stats["observation.state"]["count"] == [sum(rows_per_episode)]
    assert np.array(stats[CAMERA]["mean"]).shape == (3, 1, 1)
    assert stats["action"]["max"][0] == pytest.approx(1.0, abs=1e-6)

    video = out / info["video_path"].format(video_key=CAMERA, chunk_index=0, file_index=0)
    assert count_frames(video) == sum(rows_per_episode)
    with av.open(str(video)) as container:
        frames = [f.to_ndarray(format="rgb24") for f in container.decode(video=0)]
    # The grey level of the frame shown at each tick of episode 0 (one frame per 0.1 s).
    levels = [int(np.median(f)) for f in frames[: rows_per_episode[0]]]
    expected = [5 * int(k / FPS * 10 + 1e-9) for k in range(rows_per_episode[0])]
    assert max(abs(a - b) for a, b in zip(levels, expected, strict=True)) <= 3
    assert all(int(np.max(f)) <= 3 for f in frames[rows_per_episode[0] :])  # no camera: black


def test_lerobot_loads_the_export_when_installed(store, tmp_path) -> None:
    lerobot_dataset = pytest.importorskip("lerobot.datasets.lerobot_dataset")
    first = _record(store, "a", 0.5, with_frames=True)
    second = _record(store, "b", 0.3, with_frames=True)
    out = tmp_path / "dataset"
    export(EpisodeStore(store), store.data_dir, out, [first, second], fps=FPS)
    # PyAV decodes the video (lerobot's default, torchcodec, needs system FFmpeg libraries).
    dataset = lerobot_dataset.LeRobotDataset("local/atconsole", root=out, video_backend="pyav")
    rows = [int(0.5 * FPS) + 1, int(0.3 * FPS) + 1]
    assert len(dataset) == sum(rows) and dataset.num_episodes == 2 and dataset.fps == FPS
    last = dataset[len(dataset) - 1]  # the second episode's frame, from the shared video
    assert int(last["episode_index"]) == 1 and int(last["frame_index"]) == rows[1] - 1
    assert tuple(last["observation.state"].shape) == (14,) and tuple(last["action"].shape) == (14,)
    assert last["observation.images.camera"].shape[0] == 3


def test_bad_episode_ids_are_clear_errors(store, tmp_path) -> None:
    episodes = EpisodeStore(store)
    for text in ("", " , ", "x", "1,-2", "0", str(2**63), "\u00b2", "+3"):
        with pytest.raises(DemoError, match="episode id"):
            parse_episode_ids(text)
    assert parse_episode_ids("3, 5,3") == [3, 5]
    with pytest.raises(NotFoundError, match=r"\[404\]"):
        export(episodes, store.data_dir, tmp_path / "out", [404])
    with pytest.raises(DemoError, match="no recorded episodes"):
        export(episodes, store.data_dir, tmp_path / "out", None)
    empty = episodes.open_episode("episodes/empty", "api", None)
    with pytest.raises(DemoError, match="still being recorded"):
        export(episodes, store.data_dir, tmp_path / "out", [empty.id])
    episodes.close_episode(empty.id, samples=0, frames=0, duration_s=0, counts={},
                           complete=True)  # fmt: skip
    (store.data_dir / empty.directory).mkdir(parents=True)
    (store.data_dir / empty.directory / "episode.json").write_text("{}")
    with pytest.raises(DemoError, match="no recorded samples"):
        export(episodes, store.data_dir, tmp_path / "out", [empty.id])
    full = _record(store, "full", 0.2, with_frames=False)
    (tmp_path / "taken").mkdir()
    (tmp_path / "taken" / "x").write_text("")
    with pytest.raises(DemoError, match="not empty"):
        export(episodes, store.data_dir, tmp_path / "taken", [full])
    with pytest.raises(DemoError, match="format"):
        export(episodes, store.data_dir, tmp_path / "out", [full], fmt="rlds")
    result = export(episodes, store.data_dir, tmp_path / "noframes", [full], fps=FPS)
    assert not result.video and not (tmp_path / "noframes" / "videos").exists()
    info = json.loads((tmp_path / "noframes/meta/info.json").read_text())
    assert CAMERA not in info["features"] and info["video_path"] is None
    assert episode_data.load(store.data_dir / "episodes/full").samples == 21
    assert isinstance(Path(result.out), Path)
