"""One console's Ghosts panel: the legend naming the colour's metric, the set's validation and
reachable count, the filters, the colour mode and Top N (the operator's choice, kept across
sets), next/previous and the caging grasps that do not hold. It reads out a `GhostFilter`;
what the ghosts draw is its `ComponentPanel`'s business."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import viser

from operator_ui.ghost_legend import (
    COLOR_MODE_LABELS,
    format_reach,
    format_validation,
    legend,
    legend_image,
)
from operator_ui.ghost_style import NOT_HOLDING_TEXT, GhostFilter
from sim.affordance_template import QUALITY_LEVELS, ATSet

DEFAULT_TOP_N = 3  # the best few ghosts by default; the rest on demand


class GhostControls:
    """The Ghosts panel's elements of one console, added to the current GUI folder of `gui`.
    `on_filter()` fires when the operator changes what is drawn, `on_step(offset)` on Next /
    Previous, `on_not_holding()` on the caging grasps' checkbox."""

    def __init__(
        self,
        gui: viser.GuiApi,
        on_filter: Callable[[], None],
        on_step: Callable[[int], None],
        on_not_holding: Callable[[], None],
    ) -> None:
        self._on_filter = on_filter
        self._quiet = False
        self._count = 0  # ATs in the shown set
        self.chosen_top_n = DEFAULT_TOP_N
        """The operator's Top N: a set shows min(it, its size), the slider's max its size."""
        labels = tuple(COLOR_MODE_LABELS)
        self.legend_markdown = gui.add_markdown(legend(COLOR_MODE_LABELS[labels[0]]))
        self.validation_markdown = gui.add_markdown(format_validation(None))
        self.reach_markdown = gui.add_markdown("")
        image = gui.add_image(legend_image(), label="best (red) → worst (blue)", format="png")
        self.color_mode_dropdown = gui.add_dropdown("Colour by", labels, initial_value=labels[0])
        self.quality_checkboxes = {q: gui.add_checkbox(q, True) for q in QUALITY_LEVELS}
        self.top_n_slider = gui.add_slider(
            "Top N", min=1, max=20, step=1, initial_value=DEFAULT_TOP_N
        )
        self.previous_button = gui.add_button("Previous AT")
        self.next_button = gui.add_button("Next AT")
        self.show_ghosts_checkbox = gui.add_checkbox("Show ghosts", True)
        self.others_checkbox = gui.add_checkbox("Show the others while locked", False)
        self.not_holding_checkbox = gui.add_checkbox(
            "Show caging grasps that do not hold",
            False,
            disabled=True,
            hint="A part no grasp holds: its best caging grasps, grey, labelled "
            f"'{NOT_HOLDING_TEXT}'; never targets",
        )
        self.handles: list[Any] = [
            self.legend_markdown, self.validation_markdown, self.reach_markdown, image,
            self.color_mode_dropdown, *self.quality_checkboxes.values(), self.top_n_slider,
            self.previous_button, self.next_button, self.show_ghosts_checkbox,
            self.others_checkbox, self.not_holding_checkbox,
        ]  # fmt: skip
        self.next_button.on_click(lambda _: on_step(+1))
        self.previous_button.on_click(lambda _: on_step(-1))
        self.not_holding_checkbox.on_update(lambda _: on_not_holding())
        self.top_n_slider.on_update(self._top_n_changed)
        self.color_mode_dropdown.on_update(self._color_mode_changed)
        for handle in (
            *self.quality_checkboxes.values(),
            self.show_ghosts_checkbox,
            self.others_checkbox,
        ):
            handle.on_update(self._changed)

    @property
    def color_by(self) -> str:
        return COLOR_MODE_LABELS[self.color_mode_dropdown.value]

    def ghost_filter(self) -> GhostFilter:
        """What the operator asked to see of the shown set."""
        top_n = int(self.top_n_slider.value)
        return GhostFilter(
            qualities=frozenset(q for q, box in self.quality_checkboxes.items() if box.value),
            top_n=None if top_n >= self._count else top_n,
            visible=bool(self.show_ghosts_checkbox.value),
            color_by=self.color_by,
            others_when_locked=bool(self.others_checkbox.value),
        )

    def show_set(self, at_set: ATSet | None, note: str, has_not_holding: bool) -> None:
        """A new set: its validation, the slider fitted to it (the operator's Top N kept)."""
        self._count = len(at_set.templates) if at_set else 0
        self.validation_markdown.content = format_validation(at_set, note)
        self.reach_markdown.content = ""
        top = max(self._count, 1)
        self._quiet = True
        try:
            self.top_n_slider.max = top
            self.top_n_slider.value = min(self.chosen_top_n, top)
        finally:
            self._quiet = False
        self.not_holding_checkbox.disabled = not has_not_holding

    def show_reach(self, checked: int | None, unreachable: int) -> None:
        """The shown set's reachable count: `checked` ATs known (None: not checked)."""
        self.reach_markdown.content = format_reach(self._count, checked, unreachable)

    def _top_n_changed(self, event: viser.GuiEvent) -> None:
        if not self._quiet:
            self.chosen_top_n = int(self.top_n_slider.value)
        self._changed(event)

    def _color_mode_changed(self, event: viser.GuiEvent) -> None:
        self.legend_markdown.content = legend(self.color_by)
        self._changed(event)

    def _changed(self, _: viser.GuiEvent) -> None:
        if not self._quiet:
            self._on_filter()
