"""Dynamic validation of a grasp in PyBullet: squeezed by the tendon-driven hand with the part in
its fixture, is it pulled out against its retention, does it stay in the hand under gravity, by
what margin, and how often under perturbation? The protocol is docs/grasp_validation.md."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from sim.part_body import inertia_about_com
from sim.retention import Retention
from sim.transforms import invert
from sim.validation_robustness import extraction_margin, perturbed_runs
from sim.validation_types import (
    CHECK_EVERY_STEPS,
    GRAVITY,
    GRAVITY_DIRECTIONS,
    GraspValidation,
    PartSpec,
    ValidationConfig,
    validation_parameters,
)
from sim.validation_world import ValidationWorld

SHORTEST_PULL_M = 0.03  # a short pull (margin, perturbed runs) is never shorter than this


class Settled(NamedTuple):
    """The part after the squeeze: its pose in the palm frame (4x4) and how far the squeeze
    moved it from the AT's pose (m, rad)."""

    palm_T_part: NDArray[np.float64]
    translation_m: float
    rotation_rad: float


class Pulled(NamedTuple):
    """An extraction: the part stayed in the hand and cleared its fixture; its travel along the
    extraction direction (m) and largest displacement relative to the palm (m, rad)."""

    extracted: bool
    travel_m: float
    translation_m: float
    rotation_rad: float


def _rejected(settled: Settled) -> GraspValidation:
    """The squeeze alone moved the part out of the AT's pose: nothing else is tested."""
    return GraspValidation(
        holds=dict.fromkeys(GRAVITY_DIRECTIONS, False),
        translation_m=dict.fromkeys(GRAVITY_DIRECTIONS, settled.translation_m),
        rotation_rad=dict.fromkeys(GRAVITY_DIRECTIONS, settled.rotation_rad),
        extracted=False,
        extraction_translation_m=settled.translation_m,
        extraction_rotation_rad=settled.rotation_rad,
        extraction_travel_m=0.0,
        settle_translation_m=settled.translation_m,
        settle_rotation_rad=settled.rotation_rad,
    )


class ValidationScene(ValidationWorld):
    """One per worker and scene: `validate` runs the whole protocol for one grasp in a freshly
    built world, so its result does not depend on what the client simulated before (worker
    count, order)."""

    @property
    def weight_n(self) -> float:
        return self.part.mass * GRAVITY

    def validate(
        self,
        world_T_palm: NDArray[np.float64],
        contact_q: NDArray[np.float64],
        target_q: NDArray[np.float64],
    ) -> GraspValidation:
        """The protocol for the hand at `world_T_palm` (4x4), starting at its contact posture
        `contact_q` (17,) rad and commanded to `target_q` (17,) rad (ALL_JOINT_NAMES order):
        squeeze in the fixture, extraction against the declared retention plus
        `resistance_weights` part weights, and for a grasp that extracts, the six gravity tests
        on the part in the hand, and the same squeeze and extraction at each weaker grip of
        `verdict_grips` (extracted = at all of them; `characterize` adds the margin and the
        perturbed runs)."""
        c = self.config
        settled = self.squeeze(world_T_palm, contact_q, target_q, c.grip)
        if not self.settled_in_place(settled):
            return _rejected(settled)
        pulled = self.pull(world_T_palm, settled, c.resistance_weights * self.weight_n)
        holds = dict.fromkeys(GRAVITY_DIRECTIONS, False)
        translations = dict.fromkeys(GRAVITY_DIRECTIONS, pulled.translation_m)
        rotations = dict.fromkeys(GRAVITY_DIRECTIONS, pulled.rotation_rad)
        if pulled.extracted:
            holds, translations, rotations = self._gravity_tests(world_T_palm)
        if pulled.extracted and not self._extracts_at_weaker_grips(
            world_T_palm, contact_q, target_q
        ):
            pulled = pulled._replace(extracted=False)
            holds = dict.fromkeys(GRAVITY_DIRECTIONS, False)
        return GraspValidation(
            holds=holds,
            translation_m=translations,
            rotation_rad=rotations,
            extracted=pulled.extracted,
            extraction_translation_m=pulled.translation_m,
            extraction_rotation_rad=pulled.rotation_rad,
            extraction_travel_m=pulled.travel_m,
            settle_translation_m=settled.translation_m,
            settle_rotation_rad=settled.rotation_rad,
        )

    def characterize(
        self,
        world_T_palm: NDArray[np.float64],
        contact_q: NDArray[np.float64],
        target_q: NDArray[np.float64],
        validation: GraspValidation,
    ) -> GraspValidation:
        """`validation` (of this grasp, by `validate`) with its extraction margin and perturbed
        runs' pass rate, for a grasp that extracted (unchanged otherwise): what an offered AT
        carries. Run for the offered ATs only: it costs some twenty short extractions."""
        c, p = self.config, self._p
        if not validation.extracted:
            return validation
        settled = self.squeeze(world_T_palm, contact_q, target_q, c.grip)
        squeezed = p.saveState(physicsClientId=self.client)
        margin = extraction_margin(self, world_T_palm, settled, (squeezed, self.retention_state))
        p.removeState(squeezed, physicsClientId=self.client)
        runs = c.robustness_runs
        pass_rate = perturbed_runs(self, world_T_palm, contact_q, target_q) if runs else None
        return replace(
            validation,
            extraction_margin_n=margin,
            robustness_pass_rate=pass_rate,
            robustness_runs=runs if pass_rate is not None else 0,
        )

    def _extracts_at_weaker_grips(
        self,
        world_T_palm: NDArray[np.float64],
        contact_q: NDArray[np.float64],
        target_q: NDArray[np.float64],
    ) -> bool:
        """The grasp also settles and extracts (full pull) at each of `verdict_grips` below the
        protocol's grip: a verdict that does not need the drives at their rating."""
        c = self.config
        for grip in c.verdict_grips:
            if grip >= c.grip:
                continue
            settled = self.squeeze(world_T_palm, contact_q, target_q, grip)
            if not self.settled_in_place(settled):
                return False
            if not self.pull(world_T_palm, settled, c.resistance_weights * self.weight_n).extracted:
                return False
        return True

    def validate_if_extracted(
        self,
        world_T_palm: NDArray[np.float64],
        contact_q: NDArray[np.float64],
        target_q: NDArray[np.float64],
    ) -> GraspValidation | None:
        """What `validate` returns when the grasp extracts the part, else None (the protocol
        already runs the extraction before anything that costs more)."""
        validation = self.validate(world_T_palm, contact_q, target_q)
        return validation if validation.extracted else None

    # --- the phases ----------------------------------------------------------------------
    def squeeze(
        self,
        world_T_palm: NDArray[np.float64],
        contact_q: NDArray[np.float64],
        target_q: NDArray[np.float64],
        grip: float,
        mass_scale: float = 1.0,
        friction_scale: float = 1.0,
        squeeze_s: float | None = None,
    ) -> Settled:
        """Build the world, put the hand at the grasp and let the drives press for `squeeze_s`,
        the part in its fixture under gravity: how far that moved it from the AT's pose."""
        self._build(mass_scale, friction_scale)
        palm_T_part_at = invert(world_T_palm) @ self.part.target.world_T_body
        self._reset(world_T_palm, contact_q, target_q, grip)
        for _ in range(self._steps(self.config.squeeze_s if squeeze_s is None else squeeze_s)):
            self._step()
        translation, rotation = self._displacement(palm_T_part_at)
        palm_T_part = invert(self._palm_pose()) @ self._part_pose()
        return Settled(palm_T_part, translation, rotation)

    def settled_in_place(self, settled: Settled) -> bool:
        c = self.config
        return (
            settled.translation_m <= c.settle_max_translation_m
            and settled.rotation_rad <= c.settle_max_rotation_rad
        )

    def clear_distance_m(self) -> float:
        """The part's travel after which it is out of its fixture (0 for a free part)."""
        retention: Retention | None = self.part.retention
        return 0.0 if retention is None else retention.clear_m

    def pull(
        self,
        world_T_palm: NDArray[np.float64],
        settled: Settled,
        extra_resistance_n: float,
        distance_m: float | None = None,
        hold_s: float | None = None,
    ) -> Pulled:
        """From the squeezed state: the hand moves `distance_m` (default `extraction_distance_m`)
        along the extraction direction, a minimum-jerk profile at the protocol's pace, against
        the retention and `extra_resistance_n` (N, where the retention acts), then holds still
        for `squeeze_s`. Extracted = the part stayed in the hand, made `min_extraction_travel`
        of the hand's travel and cleared its fixture."""
        c = self.config
        distance = c.extraction_distance_m if distance_m is None else distance_m
        direction = np.asarray(self.part.extraction_direction, dtype=np.float64)
        self.extra_resistance_n = extra_resistance_n
        start = self.travel()
        moves = self._steps(c.extraction_s * distance / c.extraction_distance_m)

        def move(k: int) -> None:
            if k < moves:
                s = (k + 1) / moves
                progress = s * s * s * (10.0 - 15.0 * s + 6.0 * s * s)  # minimum-jerk profile
                pose = world_T_palm.copy()
                pose[:3, 3] += progress * distance * direction
                self._hold_palm(pose)
            self._step()

        kept, translation, rotation = self._run_while_held(
            moves + self._steps(c.squeeze_s if hold_s is None else hold_s),
            settled.palm_T_part,
            move,
        )
        self.extra_resistance_n = 0.0
        travel = self.travel() - start
        extracted = bool(
            kept
            and travel >= c.min_extraction_travel * distance
            and self.travel() >= self.clear_distance_m()
        )
        return Pulled(extracted, travel, translation, rotation)

    def short_pull(
        self, world_T_palm: NDArray[np.float64], settled: Settled, extra_resistance_n: float
    ) -> Pulled:
        """The pull of the margin search and the perturbed runs: until the part is
        `short_pull_past_clear_m` past its fixture, at the full pull's pace, then `short_hold_s`
        still."""
        c = self.config
        distance = min(
            c.extraction_distance_m,
            max(self.clear_distance_m() + c.short_pull_past_clear_m, SHORTEST_PULL_M),
        )
        return self.pull(world_T_palm, settled, extra_resistance_n, distance, c.short_hold_s)

    def _gravity_tests(
        self, world_T_palm: NDArray[np.float64]
    ) -> tuple[dict[str, bool], dict[str, float], dict[str, float]]:
        """The six gravity tests, each from the part as the extraction (just run) left it, out
        of its fixture and in the hand: held if it never moves `max_translation_m` /
        `max_rotation_rad` relative to the palm in `gravity_s`."""
        p, c = self._p, self.config
        extracted = p.saveState(physicsClientId=self.client)
        palm_T_part = invert(self._palm_pose()) @ self._part_pose()
        holds, translations, rotations = {}, {}, {}
        self.retention_active = False  # out of the fixture
        for name, direction in GRAVITY_DIRECTIONS.items():
            p.restoreState(stateId=extracted, physicsClientId=self.client)
            self.hand.disable_motors()
            p.setGravity(*(GRAVITY * np.asarray(direction)), physicsClientId=self.client)
            holds[name], translations[name], rotations[name] = self._run_while_held(
                self._steps(c.gravity_s), palm_T_part, lambda _: self._step()
            )
        p.setGravity(0.0, 0.0, -GRAVITY, physicsClientId=self.client)
        self.retention_active = True
        p.removeState(extracted, physicsClientId=self.client)
        return holds, translations, rotations

    def _run_while_held(
        self,
        steps: int,
        palm_T_part_reference: NDArray[np.float64],
        step: Callable[[int], None],
    ) -> tuple[bool, float, float]:
        """Run `step(k)` for k < steps while the part stays within the hold limits of
        `palm_T_part_reference`; returns (held throughout, largest translation m, rotation rad)."""
        c = self.config
        worst_translation = worst_rotation = 0.0
        for k in range(steps):
            step(k)
            if k % CHECK_EVERY_STEPS == CHECK_EVERY_STEPS - 1 or k == steps - 1:
                translation, rotation = self._displacement(palm_T_part_reference)
                worst_translation = max(worst_translation, translation)
                worst_rotation = max(worst_rotation, rotation)
                if worst_translation >= c.max_translation_m or worst_rotation >= c.max_rotation_rad:
                    return False, worst_translation, worst_rotation
        return True, worst_translation, worst_rotation


__all__ = [
    "GRAVITY_DIRECTIONS",
    "GraspValidation",
    "PartSpec",
    "Retention",
    "ValidationConfig",
    "ValidationScene",
    "inertia_about_com",
    "validation_parameters",
]
