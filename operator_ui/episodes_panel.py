"""The Episodes panel: recorded demonstrations, and the controls of their replay in the scene.

The panel does no I/O: its buttons, slider and switches call `ReplayActions`; the console
shows the episodes, the replay time and the camera frame through its `show_*` methods.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass

import numpy as np
import viser
from numpy.typing import NDArray

SPEEDS = {"0.25x": 0.25, "0.5x": 0.5, "1x": 1.0, "2x": 2.0, "4x": 4.0}
NO_EPISODE = "(no episodes yet)"
BLANK = np.zeros((24, 32, 3), np.uint8)


@dataclass(frozen=True)
class EpisodeRow:
    """One episode as the panel lists it (duration in s; outcome None: no trial recorded)."""

    id: int
    at_key: str | None
    component: str | None
    outcome: str | None
    duration_s: float
    note: str
    complete: bool
    recording: bool

    @property
    def label(self) -> str:
        return f"#{self.id} {self.at_key or 'no AT'} {self.outcome or '-'} {self.duration_s:.1f} s"


@dataclass(frozen=True)
class ReplayActions:
    """What the panel asks of the console: list, replay an episode (by id), stop, seek to a
    time (s), play or pause, set the speed (x real time)."""

    refresh: Callable[[], None]
    replay: Callable[[int], None]
    stop: Callable[[], None]
    seek: Callable[[float], None]
    play: Callable[[bool], None]
    speed: Callable[[float], None]


def format_episodes(rows: Sequence[EpisodeRow]) -> str:
    """A markdown table of the episodes (newest first)."""
    if not rows:
        return "No episodes recorded yet: every teleoperation session records one."
    lines = [f"{len(rows)} episodes, newest #{rows[0].id}:", "",
             "| # | AT | outcome | s | note |", "|---|---|---|---|---|"]  # fmt: skip
    for r in rows:
        outcome = "recording" if r.recording else (r.outcome or "-")
        if not r.complete and not r.recording:
            outcome += " (incomplete)"
        note = r.note.replace("|", "/").replace("\n", " ")[:40]
        at = f"{r.component or ''} {r.at_key or '-'}".strip()
        lines.append(f"| {r.id} | {at} | {outcome} | {r.duration_s:.1f} | {note} |")
    return "\n".join(lines)


class EpisodesPanel:
    """An "Episodes" folder in the GUI shared by every console."""

    def __init__(
        self, server: viser.ViserServer, actions: ReplayActions, notify: Callable[[str], None]
    ) -> None:
        gui = server.gui
        self._actions, self._notify = actions, notify
        self._quiet = False
        self._ids: dict[str, int] = {}
        with gui.add_folder("Episodes", expand_by_default=False):
            self.list_markdown = gui.add_markdown(format_episodes(()))
            self.refresh_button = gui.add_button("Refresh episodes")
            self.episode_dropdown = gui.add_dropdown("Episode", (NO_EPISODE,))
            self.replay_button = gui.add_button("Replay")
            self.stop_button = gui.add_button("Stop replay")
            self.time_slider = gui.add_slider("Time (s)", min=0.0, max=1.0, step=0.05,
                                              initial_value=0.0)  # fmt: skip
            self.play_checkbox = gui.add_checkbox("Play", False)
            self.speed_dropdown = gui.add_dropdown("Speed", tuple(SPEEDS), initial_value="1x")
            self.status_markdown = gui.add_markdown("Not replaying.")
            self.camera_image = gui.add_image(BLANK, label="camera at that time", format="jpeg")
            self.download_markdown = gui.add_markdown("")
        self.refresh_button.on_click(lambda _: self._run(actions.refresh))
        self.replay_button.on_click(lambda _: self._replay())
        self.stop_button.on_click(lambda _: self._run(actions.stop))
        self.time_slider.on_update(lambda _: self._quiet or self._run(self._seek))
        self.play_checkbox.on_update(
            lambda _: self._quiet or self._run(lambda: actions.play(self.play_checkbox.value))
        )
        self.speed_dropdown.on_update(
            lambda _: self._run(lambda: actions.speed(SPEEDS[self.speed_dropdown.value]))
        )

    def _run(self, action: Callable[[], None]) -> None:
        try:
            action()
        except Exception as e:  # refused (recording, missing files): the operator is told
            self._notify(str(e))

    def _seek(self) -> None:
        self._actions.seek(float(self.time_slider.value))

    def _replay(self) -> None:
        episode = self._ids.get(self.episode_dropdown.value)
        if episode is None:
            self._notify("no episode chosen: record one by teleoperating, then refresh")
            return
        self._run(lambda: self._actions.replay(episode))

    # -- shown by the console ------------------------------------------------------------------

    def show_episodes(self, rows: Sequence[EpisodeRow]) -> None:
        """List `rows` (newest first) and choose the newest finished one."""
        self.list_markdown.content = format_episodes(rows)
        self._ids = {r.label: r.id for r in rows if not r.recording}
        options = tuple(self._ids) or (NO_EPISODE,)
        self.episode_dropdown.options = options
        self.episode_dropdown.value = options[0]  # the newest

    def show_replay(self, episode_id: int | None, duration_s: float) -> None:
        """Replaying `episode_id` (None: stopped), `duration_s` long."""
        with self._silenced():
            self.time_slider.max = max(duration_s, 0.05)
            self.time_slider.value = 0.0
            self.play_checkbox.value = False
        if episode_id is None:
            self.status_markdown.content = "Not replaying."
            self.download_markdown.content = ""
            self.camera_image.image = BLANK
            return
        self.download_markdown.content = (
            f"[Download episode {episode_id} as a LeRobotDataset (zip)]"
            f"(/api/demos/export.zip?episodes={episode_id})"
        )

    def show_time(self, t: float, text: str, playing: bool) -> None:
        with self._silenced():
            self.time_slider.value = round(t / 0.05) * 0.05
            self.play_checkbox.value = playing
        self.status_markdown.content = text

    def show_frame(self, image: NDArray[np.uint8] | None) -> None:
        self.camera_image.image = BLANK if image is None else image

    @contextmanager
    def _silenced(self) -> Iterator[None]:
        """Values set here are the console's display, not the operator's input."""
        self._quiet = True
        try:
            yield
        finally:
            self._quiet = False
