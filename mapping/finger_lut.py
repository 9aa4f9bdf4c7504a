"""Nearest-posture lookup tables T_f of section III-D: glove angles -> the 7 pulses of eq. (3).

Each actuator has a table of K entries (p_k, Theta_k): an integer pulse and the human posture
recorded while the robot held that pulse. Eq. (4) picks k* = argmin_k ||theta - Theta_k||
(Euclidean, rad) with a KD-tree (scipy.spatial.cKDTree), queried once per table and cycle.

Inputs per actuator (eq. 3 order):

* ``<finger>_flex`` (5 tables): theta_h row of that finger, (3,) rad, the flexion of joints
  1..3 (drivers/glove/glove.py).
* ``thumb_yaw``: a 1-D table on the thumb abduction (GloveFrame.thumb_abduction, rad, spread
  of Thumb1 in the palm plane).
* ``thumb_roll``: a 1-D table on the thumb rotation (GloveFrame.thumb_rotation, rad, rotation
  of Thumb1 about the hand's long axis).

Thumb yaw and roll are separate 1-D tables, not one 2-D table: each drives one robot joint
linearly (sim/hand_spec.py) and the glove exposes one angle for each, so the two are calibrated
one at a time like the flexions. The thumb's flexion table uses only its three flexion angles.

Hysteresis (optional, `hysteresis` rad >= 0): the previous entry of a table is kept unless the
new nearest entry is closer than it by more than `hysteresis`, i.e. switch iff
``||theta - Theta_prev|| - ||theta - Theta_k*|| > hysteresis``. A posture sitting on the boundary
between two entries therefore does not chatter between their pulses; the chosen entry is never
more than `hysteresis` rad farther than the true nearest one. With 0 it is plain eq. (4).
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial import cKDTree

from mapping.errors import MappingError
from sim.hand_spec import ACTUATORS, FINGER_NAMES, ActuatorSpec

logger = logging.getLogger(__name__)

ACTUATOR_BY_NAME: dict[str, ActuatorSpec] = {a.name: a for a in ACTUATORS}
FLEX_ACTUATORS: tuple[str, ...] = tuple(f"{f}_flex" for f in FINGER_NAMES)
THUMB_INPUTS: dict[str, str] = {"thumb_yaw": "thumb_abduction", "thumb_roll": "thumb_rotation"}
"""Glove quantity (rad) each thumb yaw/roll table is indexed by."""


class LutError(MappingError, ValueError):
    """Base error of the finger lookup: a malformed table or a malformed posture input."""


class LutInputError(LutError):
    """A posture given to the lookup is non-finite or has the wrong shape."""


def posture_dim(actuator: str) -> int:
    """Length of the posture vector of `actuator`'s table: 3 for flexion, 1 for yaw/roll."""
    if actuator in FLEX_ACTUATORS:
        return 3
    if actuator in THUMB_INPUTS:
        return 1
    raise LutError(f"unknown actuator {actuator!r}; accepted: {', '.join(ACTUATOR_BY_NAME)}")


def validate_entries(
    actuator: str, pulses: ArrayLike, postures: ArrayLike, where: str | None = None
) -> tuple[NDArray[np.int64], NDArray[np.float64]]:
    """Checked (K,) int64 pulses and (K, D) float64 postures (rad) of `actuator`'s table.

    Raises LutError naming `where` (default: the actuator) unless there are >= 2 entries,
    pulses are integers within the actuator's range and distinct, and postures are finite
    with D = posture_dim(actuator).
    """
    where = where or actuator
    spec = ACTUATOR_BY_NAME.get(actuator)
    if spec is None:
        raise LutError(f"{where}: unknown actuator {actuator!r}")
    dim = posture_dim(actuator)
    raw_p = np.asarray(pulses)
    if raw_p.ndim != 1 or raw_p.size < 2:
        raise LutError(f"{where}: a table needs at least 2 entries, got {raw_p.size}")
    if raw_p.dtype.kind not in "iu":
        if raw_p.dtype.kind != "f" or not np.all(np.isfinite(raw_p)) or np.any(raw_p % 1):
            raise LutError(f"{where}: pulses must be integers, got {raw_p.tolist()}")
    p = raw_p.astype(np.int64)
    bad = np.flatnonzero((p < spec.pulse_min) | (p > spec.pulse_max))
    if bad.size:
        k = int(bad[0])
        raise LutError(
            f"{where}: entry {k} pulse {int(p[k])} is outside {actuator}'s range "
            f"{spec.pulse_min}..{spec.pulse_max}"
        )
    unique, counts = np.unique(p, return_counts=True)
    if np.any(counts > 1):
        raise LutError(f"{where}: duplicate pulses {unique[counts > 1].tolist()}")
    try:
        q = np.asarray(postures, dtype=np.float64)
    except (TypeError, ValueError) as e:
        raise LutError(f"{where}: postures must be numbers (rad)") from e
    if q.ndim == 1 and dim == 1:
        q = q.reshape(-1, 1)
    if q.shape != (p.size, dim):
        raise LutError(f"{where}: postures must have shape ({p.size}, {dim}), got {q.shape}")
    bad = np.flatnonzero(~np.isfinite(q).all(axis=1))
    if bad.size:
        raise LutError(f"{where}: entry {int(bad[0])} posture {q[bad[0]].tolist()} is not finite")
    return p, q


EXHAUSTIVE_MAX = 2048
"""Tables with at most this many entries are searched exhaustively, larger ones by k-d tree."""


@dataclass(frozen=True, eq=False)
class PostureTable:
    """T_f of one actuator: pulses (K,) int64 and human postures (K, D) float64 rad, read-only."""

    actuator: str
    pulses: NDArray[np.int64]
    postures: NDArray[np.float64]
    tree: cKDTree = field(init=False, repr=False)

    def __post_init__(self) -> None:
        p, q = validate_entries(self.actuator, self.pulses, self.postures)
        p.setflags(write=False)
        q.setflags(write=False)
        object.__setattr__(self, "pulses", p)
        object.__setattr__(self, "postures", q)
        object.__setattr__(self, "tree", cKDTree(q))

    @classmethod
    def from_entries(cls, actuator: str, pulses: ArrayLike, postures: ArrayLike) -> PostureTable:
        """The table of raw entries (lists or arrays), checked as by `validate_entries`."""
        p, q = validate_entries(actuator, pulses, postures)
        return cls(actuator, p, q)

    def __len__(self) -> int:
        return int(self.pulses.size)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, PostureTable):
            return NotImplemented
        return (
            self.actuator == other.actuator
            and np.array_equal(self.pulses, other.pulses)
            and np.array_equal(self.postures, other.postures)
        )

    # None is the data model's "unhashable" marker; typeshed declares __hash__ a method only
    __hash__ = None  # type: ignore[assignment]

    def nearest(
        self, posture: ArrayLike, previous: int | None = None, hysteresis: float = 0.0
    ) -> int:
        """Entry index k* of eq. (4) for `posture` (D,) rad, with the hysteresis rule above."""
        x = _checked_posture(posture, self.postures.shape[1], self.actuator)
        return self._nearest(x, previous, hysteresis)

    def _nearest(self, x: NDArray[np.float64], previous: int | None, hysteresis: float) -> int:
        """`nearest` for an already validated posture (the per-cycle path). Tables up to
        EXHAUSTIVE_MAX entries are searched exhaustively (for a few dozen entries about ten
        times faster than the k-d tree's query, whose call overhead dominates)."""
        if len(self) <= EXHAUSTIVE_MAX:
            diff = self.postures - x
            squared = np.einsum("ij,ij->i", diff, diff)
            k = int(np.argmin(squared))
            distance = math.sqrt(float(squared[k]))
        else:
            found, index = self.tree.query(x, k=1)
            k, distance = int(index), float(found)
        if previous is None or previous == k or not 0 <= previous < len(self):
            return k
        d_prev = math.sqrt(float(np.dot(diff := x - self.postures[previous], diff)))
        return k if d_prev - distance > hysteresis else previous


def _checked_posture(posture: ArrayLike, dim: int, what: str) -> NDArray[np.float64]:
    try:
        x = np.asarray(posture, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError) as e:
        raise LutInputError(f"{what}: posture must be {dim} numbers (rad), got {posture!r}") from e
    if x.shape != (dim,):
        raise LutInputError(f"{what}: posture must have {dim} values (rad), got {x.size}")
    if not np.all(np.isfinite(x)):
        raise LutInputError(f"{what}: posture {x.tolist()} is not finite (NaN/inf rejected)")
    return x


@dataclass(frozen=True)
class FingerLookup:
    """The 7 tables in eq. (3) order: 5 flexions (thumb..pinky), thumb yaw, thumb roll."""

    tables: tuple[PostureTable, ...]
    hand_model: str = ""

    def __post_init__(self) -> None:
        names = tuple(t.actuator for t in self.tables)
        expected = FLEX_ACTUATORS + tuple(THUMB_INPUTS)
        if names != expected:
            raise LutError(f"FingerLookup needs tables {expected} in this order, got {names}")

    def table(self, actuator: str) -> PostureTable:
        """The table of `actuator` (e.g. "index_flex", "thumb_yaw")."""
        for t in self.tables:
            if t.actuator == actuator:
                return t
        raise LutError(f"no table for actuator {actuator!r}")


@dataclass(frozen=True)
class MappingState:
    """Entry index last chosen per table (eq. 3 order), None before the first frame."""

    indices: tuple[int | None, ...] = (None,) * 7


class PostureSource(Protocol):
    """What the mapping reads: a GloveFrame, or a HumanPosture built from arrays."""

    @property
    def theta_h(self) -> np.ndarray: ...
    @property
    def thumb_abduction(self) -> float: ...
    @property
    def thumb_rotation(self) -> float: ...


@dataclass(frozen=True)
class HumanPosture:
    """Glove-like input from plain arrays: theta_h (5, 3) rad, thumb abduction/rotation rad.

    Not validated on construction (the mapping rejects non-finite values with LutInputError).
    """

    theta_h: np.ndarray
    thumb_abduction: float = 0.0
    thumb_rotation: float = 0.0


def actuator_posture(source: PostureSource, actuator: str) -> NDArray[np.float64]:
    """The posture vector (D,) rad that `actuator`'s table is indexed by, read from `source`."""
    if actuator in FLEX_ACTUATORS:
        theta = np.asarray(source.theta_h, dtype=np.float64)
        if theta.shape != (5, 3):
            raise LutInputError(f"theta_h must have shape (5, 3) rad, got {theta.shape}")
        return np.asarray(theta[FLEX_ACTUATORS.index(actuator)], dtype=np.float64)
    if actuator in THUMB_INPUTS:
        value = getattr(source, THUMB_INPUTS[actuator])
        try:
            return np.array([float(value)])
        except (TypeError, ValueError) as e:
            raise LutInputError(f"{THUMB_INPUTS[actuator]} must be a number (rad)") from e
    raise LutError(f"unknown actuator {actuator!r}")


def map_glove_to_pulses(
    lookup: FingerLookup,
    source: PostureSource,
    state: MappingState | None = None,
    hysteresis: float = 0.0,
) -> tuple[tuple[int, ...], MappingState]:
    """u of eq. (3) (7 ints: 5 flexions thumb..pinky, thumb yaw, thumb roll) and the new state.

    Pure: every table is queried by eq. (4) with the hysteresis rule of this module
    (`hysteresis` in rad, >= 0). Raises LutInputError for any non-finite or malformed input.
    """
    if not (math.isfinite(hysteresis) and hysteresis >= 0.0):
        raise LutInputError(f"hysteresis must be a finite angle >= 0 rad, got {hysteresis!r}")
    previous = (state or MappingState()).indices
    if len(previous) != len(lookup.tables):
        raise LutInputError(f"MappingState needs {len(lookup.tables)} indices, got {len(previous)}")
    postures = [actuator_posture(source, t.actuator) for t in lookup.tables]
    for t, x in zip(lookup.tables, postures, strict=True):
        if x.shape != (t.postures.shape[1],) or not np.isfinite(x).all():
            raise LutInputError(
                f"{t.actuator}: input posture {x.tolist()} is not finite or not "
                f"{t.postures.shape[1]} angles (rad; NaN/inf rejected)"
            )
    indices = tuple(
        t._nearest(x, prev, hysteresis)
        for t, x, prev in zip(lookup.tables, postures, previous, strict=True)
    )
    u = tuple(int(t.pulses[k]) for t, k in zip(lookup.tables, indices, strict=True))
    logger.debug("glove -> pulses %s (entries %s)", u, indices)
    return u, MappingState(indices)
