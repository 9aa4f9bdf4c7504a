"""A recording process killed mid-episode (SIGKILL): its episode loads up to the last complete
sample and the next start closes it as incomplete."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from server.demos import episode_data, episode_file
from server.demos.service import DemoService
from server.storage import Store
from tests.teleop.waiting import wait_until

ROOT = Path(__file__).resolve().parents[2]
pytestmark = pytest.mark.both_backends
RECORDING = textwrap.dedent(
    """
    import sys, time
    from server.demos.recorder import EpisodeRecorder
    from server.storage import Store
    from server.storage.episode_store import EpisodeStore
    from server.teleop.records import CycleSample

    store = Store(sys.argv[1], sys.argv[2])
    record = EpisodeStore(store).open_episode("episodes/killed", "console-5", None)
    recorder = EpisodeRecorder(store.data_dir / record.directory, {"episode_id": record.id})
    recorder.start()
    i = 0
    while True:  # until killed
        q = (i / 1000,) * 7
        recorder.offer_cycle(CycleSample(time.monotonic(), "glove", None, None, q, (i,) * 7,
                                         q, None, None, {}, None, None))
        i += 1
        time.sleep(0.0005)
    """
)


def test_a_killed_recorder_leaves_an_incomplete_episode_up_to_its_last_sample(
    tmp_path, database_url
) -> None:
    url, data_dir = database_url, tmp_path / "data"
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    child = subprocess.Popen([sys.executable, "-c", RECORDING, url, str(data_dir)], env=env)
    samples = data_dir / "episodes/killed" / episode_file.SAMPLES
    try:
        assert wait_until(lambda: samples.exists() and samples.stat().st_size > 40_000, 60.0)
    finally:
        child.send_signal(signal.SIGKILL)
        child.wait(timeout=10)
    assert child.returncode == -signal.SIGKILL
    data = episode_data.load(samples.parent)
    lines = samples.read_bytes().count(b"\n")
    assert data.samples == lines > 50  # every newline-terminated line is a whole sample
    # The records are the ones offered, in order, none lost before the last one written.
    assert list(data.hand_command[:, 0]) == list(range(data.samples))
    store = Store(url, data_dir)
    try:
        assert DemoService(store).recover() == [1]
        record = DemoService(store).episodes.get_episode(1)
        assert not record.complete and record.samples == data.samples
        assert record.duration_s == data.duration_s > 0
    finally:
        store.close()
