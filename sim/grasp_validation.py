"""Dynamic validation of a grasp in PyBullet: does the hand hold the part under gravity and
carry it out of the appliance? The protocol is docs/grasp_validation.md."""

from __future__ import annotations

from collections.abc import Callable
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from sim.transforms import invert
from sim.validation_types import (
    CHECK_EVERY_STEPS,
    GRAVITY,
    GRAVITY_DIRECTIONS,
    GraspValidation,
    PartSpec,
    ValidationConfig,
)
from sim.validation_world import ValidationWorld, inertia_about_com


class _Settled(NamedTuple):
    """The part after the squeeze: its pose in the palm frame (4x4) and how far the squeeze
    moved it from the AT's pose (m, rad)."""

    palm_T_part: NDArray[np.float64]
    translation_m: float
    rotation_rad: float


# Per gravity direction: held, largest translation (m), largest rotation (rad)
_GravityResults = tuple[dict[str, bool], dict[str, float], dict[str, float]]
# The extraction: extracted, part travel (m), largest displacement (m, rad)
_ExtractionResult = tuple[bool, float, float, float]


def _result(
    settled: _Settled, gravity: _GravityResults, extraction: _ExtractionResult
) -> GraspValidation:
    holds, translations, rotations = gravity
    extracted, travel, translation, rotation = extraction
    return GraspValidation(
        holds=holds,
        translation_m=translations,
        rotation_rad=rotations,
        extracted=extracted,
        extraction_translation_m=translation,
        extraction_rotation_rad=rotation,
        extraction_travel_m=travel,
        settle_translation_m=settled.translation_m,
        settle_rotation_rad=settled.rotation_rad,
    )


class ValidationScene(ValidationWorld):
    """One per worker and scene: `validate` runs the whole protocol for one grasp in a freshly
    built world, so its result does not depend on what the client simulated before (worker
    count, order)."""

    def validate(
        self,
        world_T_palm: NDArray[np.float64],
        contact_q: NDArray[np.float64],
        target_q: NDArray[np.float64],
    ) -> GraspValidation:
        """Run the six gravity tests and the extraction for the hand at `world_T_palm` (4x4),
        starting at its contact posture `contact_q` (17,) rad and commanded to `target_q` (17,)
        rad (ALL_JOINT_NAMES order).

        Each test starts from the grasp as the squeeze left it; the part is held if, from
        there, it never moves `max_translation_m` / `max_rotation_rad` relative to the palm
        (a test stops as soon as it has), and the squeeze itself moved it less than that from
        the AT's pose."""
        settled = self._squeeze(world_T_palm, contact_q, target_q)
        if isinstance(settled, GraspValidation):
            return settled
        gravity = self._gravity_tests(world_T_palm, target_q, settled)
        return _result(settled, gravity, self._extract(world_T_palm, contact_q, target_q))

    def validate_if_extracted(
        self,
        world_T_palm: NDArray[np.float64],
        contact_q: NDArray[np.float64],
        target_q: NDArray[np.float64],
    ) -> GraspValidation | None:
        """What `validate` returns when the grasp extracts the part, else None: the extraction
        runs first and the gravity tests only after it succeeded. Each phase starts from a
        freshly built world, so the result equals `validate`'s."""
        extraction = self._extract(world_T_palm, contact_q, target_q)
        if not extraction[0]:
            return None
        settled = self._squeeze(world_T_palm, contact_q, target_q)
        if isinstance(settled, GraspValidation):
            return None  # the squeeze alone pushed the part out of the AT
        return _result(settled, self._gravity_tests(world_T_palm, target_q, settled), extraction)

    def _squeeze(
        self,
        world_T_palm: NDArray[np.float64],
        contact_q: NDArray[np.float64],
        target_q: NDArray[np.float64],
    ) -> _Settled | GraspValidation:
        """Build the world and squeeze: how the part settled in the hand, or the failed
        validation if the squeeze alone pushed the part out of the AT."""
        c = self.config
        self._build()
        palm_T_part_at = invert(world_T_palm) @ self.part.target.world_T_body
        # The part does not touch the housing (its fixtures are the extraction's resistance);
        # the housing stays solid for the hand.
        self._reset(world_T_palm, contact_q, target_q)
        for _ in range(self._steps(c.squeeze_s)):
            self._step()
        settle_translation, settle_rotation = self._displacement(palm_T_part_at)
        if settle_translation < c.max_translation_m and settle_rotation < c.max_rotation_rad:
            palm_T_part = invert(self._palm_pose()) @ self._part_pose()
            return _Settled(palm_T_part, settle_translation, settle_rotation)
        return GraspValidation(
            holds=dict.fromkeys(GRAVITY_DIRECTIONS, False),
            translation_m=dict.fromkeys(GRAVITY_DIRECTIONS, settle_translation),
            rotation_rad=dict.fromkeys(GRAVITY_DIRECTIONS, settle_rotation),
            extracted=False,
            extraction_translation_m=settle_translation,
            extraction_rotation_rad=settle_rotation,
            extraction_travel_m=0.0,
            settle_translation_m=settle_translation,
            settle_rotation_rad=settle_rotation,
        )

    def _gravity_tests(
        self,
        world_T_palm: NDArray[np.float64],
        target_q: NDArray[np.float64],
        settled: _Settled,
    ) -> _GravityResults:
        """The six gravity tests, each from the state the squeeze (just run) left."""
        p, c = self._p, self.config
        squeezed = p.saveState(physicsClientId=self.client)
        holds, translations, rotations = {}, {}, {}
        for name, direction in GRAVITY_DIRECTIONS.items():
            p.restoreState(stateId=squeezed, physicsClientId=self.client)
            self._drive_fingers(target_q)
            self._hold_palm(world_T_palm)
            p.setGravity(*(GRAVITY * np.asarray(direction)), physicsClientId=self.client)
            kept, translations[name], rotations[name] = self._run_while_held(
                self._steps(c.gravity_s), settled.palm_T_part, lambda _: self._step()
            )
            holds[name] = kept
        p.removeState(squeezed, physicsClientId=self.client)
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

    def _extract(
        self,
        world_T_palm: NDArray[np.float64],
        contact_q: NDArray[np.float64],
        target_q: NDArray[np.float64],
    ) -> _ExtractionResult:
        """The hand pulls the part out along the extraction direction against a constant
        resistance; returns (extracted, part travel m, largest displacement m, rad)."""
        p, c = self._p, self.config
        direction = np.asarray(self.part.extraction_direction, dtype=np.float64)
        resistance = (-c.resistance_weights * self.part.mass * GRAVITY * direction).tolist()
        self._build()
        self._reset(world_T_palm, contact_q, target_q)

        def pulled_step() -> None:
            position = p.getBasePositionAndOrientation(self.part_id, physicsClientId=self.client)[0]
            p.applyExternalForce(
                self.part_id, -1, resistance, position, p.WORLD_FRAME, physicsClientId=self.client
            )
            self._step()

        for _ in range(self._steps(c.squeeze_s)):
            pulled_step()
        start = self._part_pose()[:3, 3]
        palm_T_part_settled = invert(self._palm_pose()) @ self._part_pose()
        moves = self._steps(c.extraction_s)

        def move(k: int) -> None:
            if k < moves:
                s = (k + 1) / moves
                progress = s * s * s * (10.0 - 15.0 * s + 6.0 * s * s)  # minimum-jerk profile
                pose = world_T_palm.copy()
                pose[:3, 3] += progress * c.extraction_distance_m * direction
                self._hold_palm(pose)
            pulled_step()

        kept, translation, rotation = self._run_while_held(
            moves + self._steps(c.squeeze_s), palm_T_part_settled, move
        )
        travel = float((self._part_pose()[:3, 3] - start) @ direction)
        extracted = bool(kept and travel >= c.min_extraction_travel * c.extraction_distance_m)
        return extracted, travel, translation, rotation


__all__ = [
    "GRAVITY_DIRECTIONS",
    "GraspValidation",
    "PartSpec",
    "ValidationConfig",
    "ValidationScene",
    "inertia_about_com",
]
