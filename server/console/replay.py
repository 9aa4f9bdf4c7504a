"""Replay of recorded episodes in the console: the scene's robot moves along the recorded
motion, the episode's AT is drawn as a ghost and the camera frame of that time is shown.

Replay is a scene mode: while it runs the live robot view is paused (the console skips its
updates), and nothing is sent to any device. It is refused while teleoperation runs, and
teleoperation starting ends it.
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from operator_ui.episodes_panel import EpisodeRow, EpisodesPanel, ReplayActions
from server.demos import episode_data
from server.demos.errors import DemoError
from server.demos.service import DemoService
from server.errors import ConsoleError
from server.teleop.frames import decode_frame

logger = logging.getLogger(__name__)

REPLAY_FPS = 30
TICK_S = 1.0 / REPLAY_FPS
SEEK_ECHO_S = 0.06  # a slider value this close to the shown time is the display echoing back
LISTED = 50


class ReplayError(ConsoleError):
    """A replay cannot be done now (teleoperation running, episode still recording, ...)."""


class ConsoleReplay:
    """One replay at a time for the whole console (the scene is shared by every browser)."""

    def __init__(
        self,
        server: Any,
        demos: DemoService,
        show_robot: Callable[[Sequence[float], Sequence[int]], Any],
        ghost: Any,
        place_at: Callable[[int], tuple[str, Any, Any] | None],
        teleop_running: Callable[[], bool],
        notify: Callable[[str], None],
    ) -> None:
        """`show_robot(arm rad, pulses)` moves the scene's robot; `ghost` is a GhostLayer for
        the episode's AT; `place_at(at_id)` gives (component, template, vis_T_object) or None."""
        self.demos, self._show_robot, self._ghost = demos, show_robot, ghost
        self._place_at, self._teleop_running = place_at, teleop_running
        self._lock = threading.RLock()
        self._timeline: episode_data.Timeline | None = None
        self._data: episode_data.EpisodeData | None = None
        self._episode: int | None = None
        self._t = 0.0
        self._speed = 1.0
        self._playing = threading.Event()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._frame_cache: tuple[int, Any] | None = None
        actions = ReplayActions(self.refresh, self.replay, self.stop, self.seek, self.play,
                                self.set_speed)  # fmt: skip
        self.panel = EpisodesPanel(server, actions, notify)

    @property
    def active(self) -> bool:
        return self._timeline is not None

    @property
    def episode(self) -> int | None:
        return self._episode

    @property
    def time(self) -> float:
        return self._t

    def refresh(self) -> None:
        rows = [
            EpisodeRow(
                r.id, r.at_key, r.component, r.outcome, r.duration_s, r.note, r.complete, r.open
            )  # fmt: skip
            for r in self.demos.episodes.list_episodes(LISTED)
        ]
        self.panel.show_episodes(rows)

    def replay(self, episode_id: int) -> None:
        """Show episode `episode_id` at its start (ReplayError if it cannot be replayed now)."""
        if self._teleop_running():
            raise ReplayError("replay refused: stop teleoperation first (the scene shows it live)")
        record = self.demos.episodes.get_episode(episode_id)
        if record.open:
            raise ReplayError(f"episode {episode_id} is still being recorded")
        try:
            data = episode_data.load(self.demos.episode_dir(record))
        except DemoError as e:
            raise ReplayError(f"episode {episode_id} cannot be replayed: {e}") from e
        if data.samples == 0:
            raise ReplayError(f"episode {episode_id} has no recorded samples")
        with self._lock:
            self._playing.clear()
            self._data, self._timeline = data, episode_data.resample(data, REPLAY_FPS)
            self._episode, self._frame_cache = episode_id, None
            self._show_ghost(record.at_id)
            self.panel.show_replay(episode_id, data.duration_s)
            self._show(0.0)
        self._ensure_thread()
        logger.info("replaying episode %d (%.1f s)", episode_id, data.duration_s)

    def stop(self) -> None:
        """End the replay: the live robot view takes over again."""
        with self._lock:
            self._playing.clear()
            if self._timeline is None:
                return
            self._timeline = self._data = self._episode = None
            self._ghost.clear()
            self.panel.show_replay(None, 0.0)

    def seek(self, t: float) -> None:
        with self._lock:
            if self._timeline is None or abs(t - self._t) < SEEK_ECHO_S:
                return
            self._show(t)

    def play(self, playing: bool) -> None:
        with self._lock:
            if self._timeline is None:
                if playing:
                    raise ReplayError("choose an episode and press Replay first")
                return
            if playing:
                if self._t >= self._timeline.t[-1]:
                    self._show(0.0)  # at the end: play again from the start
                self._playing.set()
            else:
                self._playing.clear()

    def set_speed(self, speed: float) -> None:
        if not 0 < speed <= 16:
            raise ReplayError(f"replay speed must be in (0, 16], got {speed}")
        self._speed = float(speed)

    def close(self) -> None:
        self._stop.set()
        self._playing.set()  # wake the player
        if self._thread is not None:
            self._thread.join(timeout=2.0)

    # -- internals -------------------------------------------------------------------------------

    def _ensure_thread(self) -> None:
        if self._thread is None:
            self._thread = threading.Thread(target=self._play, name="replay", daemon=True)
            self._thread.start()

    def _play(self) -> None:
        last = time.monotonic()
        while not self._stop.is_set():
            if not self._playing.wait(0.5):
                last = time.monotonic()
                continue
            time.sleep(TICK_S)
            now = time.monotonic()
            with self._lock:
                timeline = self._timeline
                if timeline is None or not self._playing.is_set():
                    last = now
                    continue
                end = float(timeline.t[-1])
                t = min(end, self._t + (now - last) * self._speed)
                if t >= end:
                    self._playing.clear()
                try:
                    self._show(t)
                except Exception:  # the replay must survive one bad frame file
                    logger.exception("replay step failed")
            last = now

    def _show(self, t: float) -> None:
        timeline, data = self._timeline, self._data
        assert timeline is not None and data is not None
        k = int(np.clip(round(t * timeline.fps), 0, len(timeline.t) - 1))
        self._t = float(np.clip(t, 0.0, timeline.t[-1]))
        state = timeline.state[k]
        self._show_robot(state[:7].tolist(), [int(round(p)) for p in state[7:]])
        self._show_frame(data, int(timeline.frame[k]))
        hold = timeline.hold[k] if timeline.hold else None
        doing = "moving" if hold is None else f"holding ({hold})"
        text = (f"Replaying episode {self._episode}: {self._t:.2f} / {timeline.t[-1]:.2f} s, "
                f"{doing}. The robot shown is the recording; no device moves.")  # fmt: skip
        self.panel.show_time(self._t, text, self._playing.is_set())

    def _show_frame(self, data: episode_data.EpisodeData, index: int) -> None:
        if index < 0:
            self.panel.show_frame(None)
            return
        if self._frame_cache is None or self._frame_cache[0] != index:
            try:
                image = decode_frame(data.frame_files[index].read_bytes())
            except (OSError, ValueError) as e:
                logger.warning("replay: frame %d unreadable: %s", index, e)
                image = None
            self._frame_cache = (index, image)
            self.panel.show_frame(image)

    def _show_ghost(self, at_id: int | None) -> None:
        self._ghost.clear()
        placed = self._place_at(at_id) if at_id is not None else None
        if placed is None:
            return
        component, template, vis_T_object = placed
        self._ghost.set_templates(component, vis_T_object, [template])
        self._ghost.set_locked(template.id)
