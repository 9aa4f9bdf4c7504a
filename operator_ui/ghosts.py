"""Ghost hands of ATs: one batched mesh per hand link, one instance per AT, with a label
(rank and scores) per drawn ghost. While an AT is locked only it is drawn, unless asked."""

from __future__ import annotations

import logging
from collections.abc import Callable, Collection, Sequence

import numpy as np
import viser
from numpy.typing import NDArray

from operator_ui.ghost_style import (
    GHOST_OPACITY,
    NOT_HOLDING_RGB,
    GhostFilter,
    ghost_colors,
    ghost_label,
)
from operator_ui.hand_geometry import HandGeometry
from operator_ui.urdf_model import wxyz_positions
from sim.affordance_template import AffordanceTemplate

logger = logging.getLogger(__name__)

LOCKED_GHOST_OPACITY = 0.45
"""The locked ghost's opacity: the live (solid, grey) hand reads through it as it aligns."""

GhostsHost = viser.ViserServer | viser.ClientHandle
"""Where ghosts are drawn: one console (a viser client's own scene) or every console."""


class GhostLayer:
    """The ghosts of one component at a time, under `root` (e.g. /ats/<component>/<link>), in
    the scene of `server` (a viser client: that console only; the server: every console).

    `on_click(at_id)` is called when a ghost is clicked; the caller decides what it means.
    `label(rank, template)` gives each ghost's label; with `grey` every ghost is drawn in
    NOT_HOLDING_RGB (the caging grasps that do not hold, shown on request).
    """

    def __init__(
        self,
        server: GhostsHost,
        hand: HandGeometry,
        on_click: Callable[[str], None],
        root: str = "/ats",
        label: Callable[[int, AffordanceTemplate], str] = ghost_label,
        grey: bool = False,
    ) -> None:
        self._server = server
        self._hand = hand
        self.on_click = on_click
        self._root = root
        self._label = label
        self._grey = grey
        self._component: str | None = None
        self._templates: tuple[AffordanceTemplate, ...] = ()
        self._vis_T_links = np.empty((0, len(hand.link_names), 4, 4))
        self._filter = GhostFilter()
        self._locked: str | None = None
        self._shown: list[int] = []  # indices into _templates, in instance order
        self._unreachable: frozenset[str] = frozenset()
        self.handles: dict[str, viser.BatchedMeshHandle] = {}
        self._labels: dict[str, viser.LabelHandle] = {}  # AT id -> its label, in drawn order

    @property
    def component(self) -> str | None:
        return self._component

    @property
    def labels(self) -> list[viser.LabelHandle]:
        """The drawn ghosts' labels, in instance order."""
        return list(self._labels.values())

    @property
    def shown_ids(self) -> tuple[str, ...]:
        """AT ids of the drawn ghosts, in instance order (instance i of every link batch)."""
        return tuple(self._templates[i].id for i in self._shown)

    @property
    def locked(self) -> str | None:
        return self._locked

    def template(self, at_id: str) -> AffordanceTemplate | None:
        return next((t for t in self._templates if t.id == at_id), None)

    def set_templates(
        self,
        component: str,
        vis_T_object: NDArray[np.float64],
        templates: Sequence[AffordanceTemplate],
    ) -> None:
        """Replace the ghosts by `templates` of `component`, placed by `vis_T_object` (4x4)."""
        self._component = component
        self._templates = tuple(templates)  # the set's rank order
        if self._locked is not None and self.template(self._locked) is None:
            self._locked = None
        if self._templates:
            vis_T_palm = vis_T_object @ np.stack([t.object_T_palm for t in self._templates])
            palm_T_links = self._hand.palm_T_links_by_name(
                [t.joint_positions for t in self._templates]
            )
            self._vis_T_links = vis_T_palm[:, None] @ palm_T_links
        else:
            self._vis_T_links = np.empty((0, len(self._hand.link_names), 4, 4))
        self.render()

    def set_unreachable(self, at_ids: Collection[str]) -> None:
        """Hook for the cell's reachability: these ATs are drawn dark grey (and redrawn now)."""
        self._unreachable = frozenset(at_ids)
        self._redraw_instances()

    @property
    def unreachable(self) -> frozenset[str]:
        return self._unreachable

    def set_filter(self, ghost_filter: GhostFilter) -> None:
        self._filter = ghost_filter
        self._redraw_instances()

    def set_locked(self, at_id: str | None) -> None:
        """Draw `at_id` alone (or, with `others_when_locked`, with the others greyed); None
        shows the filtered ghosts again. With the others drawn only colours change, which is
        cheap for the browser to apply."""
        if at_id is not None and self.template(at_id) is None:
            raise KeyError(f"no AT {at_id!r} among the ghosts of {self._component!r}")
        previous, self._locked = self._locked, at_id
        if previous == at_id:
            return
        self._redraw_instances()

    def ranked_ids(self) -> tuple[str, ...]:
        """AT ids of the quality levels shown, in rank order (what next/previous steps)."""
        return tuple(t.id for t in self._templates if t.quality in self._filter.qualities)

    def step(self, offset: int) -> str | None:
        """The AT `offset` places from the locked one in `ranked_ids` (wrapping), or the first
        (offset > 0) or last (offset < 0) when none is locked; None without ATs."""
        ranked = self.ranked_ids()
        if not ranked:
            return None
        if self._locked not in ranked:
            return ranked[0] if offset > 0 else ranked[-1]
        return ranked[(ranked.index(self._locked) + offset) % len(ranked)]

    def clear(self) -> None:
        with self._server.atomic():
            for handle in (*self.handles.values(), *self._labels.values()):
                handle.remove()
        self.handles = {}
        self._labels = {}
        self._shown = []

    def forget(self) -> None:
        """Drop the ghosts' handles without removing them (their console has disconnected)."""
        self.handles = {}
        self._labels = {}
        self._shown = []
        self._templates = ()
        self._vis_T_links = np.empty((0, len(self._hand.link_names), 4, 4))

    def _select(self) -> list[int]:
        f = self._filter
        if not f.visible:
            chosen = []
        else:
            chosen = [i for i, t in enumerate(self._templates) if t.quality in f.qualities]
            if f.top_n is not None:
                chosen = chosen[: max(f.top_n, 0)]
        if self._locked is not None:
            locked = self._templates.index(self.template(self._locked))  # type: ignore[arg-type]
            if not f.others_when_locked:
                return [locked]
            if locked not in chosen:
                chosen = sorted(chosen + [locked])
        return chosen

    def _opacity(self) -> float:
        """Solid ghosts; a translucent one once locked, so the live hand shows through it
        where the two overlap."""
        return GHOST_OPACITY if self._locked is None else LOCKED_GHOST_OPACITY

    def _appearance(self) -> NDArray[np.uint8]:
        """RGB (N, 3) of the drawn ghosts, in instance order."""
        if self._grey:
            return np.tile(np.array(NOT_HOLDING_RGB, dtype=np.uint8), (len(self._shown), 1))
        return ghost_colors(
            self._templates, self._shown, self._filter.color_by, self._locked, self._unreachable
        )

    def render(self) -> None:
        """Redraw the ghosts from the current templates, filter and lock."""
        self.clear()
        self._shown = self._select()
        if not self._shown or self._component is None:
            return
        colors = self._appearance()
        poses = self._vis_T_links[self._shown]
        with self._server.atomic():
            for k, visual in enumerate(self._hand.visuals):
                wxyzs, positions = wxyz_positions(poses[:, k])
                handle = self._server.scene.add_batched_meshes_simple(
                    f"{self._root}/{self._component}/{visual.link}",
                    visual.vertices,
                    visual.faces,
                    batched_wxyzs=wxyzs,
                    batched_positions=positions,
                    batched_colors=colors,
                    opacity=self._opacity(),
                    lod="off",
                    cast_shadow=False,
                    receive_shadow=False,
                )
                handle.on_click(self._click)
                self.handles[visual.link] = handle
            self._sync_labels(poses)
        logger.debug("%d ghosts of %s drawn", len(self._shown), self._component)

    def _redraw_instances(self) -> None:
        """Draw what the filter and lock select by giving the drawn batches new instances (poses,
        colours) and adding or removing labels: the browser keeps its meshes, where `render`
        sends every link's geometry again and the browser rebuilds them."""
        shown = self._select()
        if not self.handles or not shown:
            self.render()
            return
        moved, self._shown = shown != self._shown, shown
        colors = self._appearance()
        poses = self._vis_T_links[shown]
        with self._server.atomic():
            for k, visual in enumerate(self._hand.visuals):
                handle = self.handles[visual.link]
                if moved:
                    wxyzs, positions = wxyz_positions(poses[:, k])
                    handle.batched_wxyzs = wxyzs
                    handle.batched_positions = positions
                handle.batched_colors = colors
                if handle.opacity != self._opacity():
                    handle.opacity = self._opacity()  # the material only: no rebuild
            self._sync_labels(poses)  # the lock may have changed with the same ghosts drawn

    def _sync_labels(self, poses: NDArray[np.float64]) -> None:
        """A label for the locked ghost only, or for every ghost of a grey layer (at its palm,
        `poses` (N, links, 4, 4) in instance order; the others' ranks and scores are in the
        panel, so labels do not pile up over the part): a label no longer wanted removed, a new
        one added, a kept one left."""
        wanted = [  # a grey layer (never a target) labels each ghost: "does not hold ..."
            self._templates[i].id
            for i in self._shown
            if self._grey or self._templates[i].id == self._locked
        ]
        for at_id in [a for a in self._labels if a not in wanted]:
            self._labels.pop(at_id).remove()
        labels = {}
        for row, i in enumerate(self._shown):
            template = self._templates[i]
            if template.id not in wanted:
                continue
            label = self._labels.get(template.id)
            if label is None:
                text = self._label(i + 1, template)
                if not self._grey:  # the locked target's: it names its part (whose label gives way)
                    text = f"{self._component} · {text}"
                label = self._server.scene.add_label(
                    f"{self._root}/{self._component}/labels/{template.id}",
                    text,
                    position=tuple(poses[row, 0, :3, 3]),
                    font_screen_scale=0.8,
                    anchor="top-left",  # below the palm: clear of the parts' labels above them
                )
            labels[template.id] = label
        self._labels = labels

    def at_of_instance(self, instance_index: int | None) -> str | None:
        """AT id of instance `instance_index` of any link batch (None if out of range)."""
        if instance_index is None or not 0 <= instance_index < len(self._shown):
            return None
        return self._templates[self._shown[instance_index]].id

    def _click(self, event: viser.SceneNodePointerEvent) -> None:
        if not any(event.target is h for h in self.handles.values()):
            return  # a click on ghosts that have since been replaced
        at_id = self.at_of_instance(event.instance_index)
        if at_id is not None:
            self.on_click(at_id)
