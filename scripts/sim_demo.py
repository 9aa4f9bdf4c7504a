"""End-to-end check of the simulated arm and hand: build from the registry, move, grasp, report."""

from __future__ import annotations

import argparse
import logging
import sys
import time
from collections.abc import Callable
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # run from a checkout

from drivers import DriverError, build_driver  # noqa: E402
from drivers.arm import JointTarget  # noqa: E402
from drivers.arm.sim_arm import SimArm  # noqa: E402
from drivers.hand import PulseCommand  # noqa: E402
from drivers.hand.sim_hand import SimHand  # noqa: E402

logger = logging.getLogger("sim_demo")

# A reach-forward pose (rad, S..T) and a power grasp (pulses, eq. 3 order).
ARM_TARGET = (0.2, 0.6, 0.0, 1.0, 0.0, 0.5, 0.0)
HAND_CLOSE = (2200, 2600, 2600, 2600, 2600, 1200, 900)


def _wait_until(predicate: Callable[[], bool], timeout: float, what: str) -> None:
    deadline = time.monotonic() + timeout
    while not predicate():
        if time.monotonic() > deadline:
            raise DriverError(f"{what} not reached within {timeout:.1f} s")
        time.sleep(0.01)


def run(arm_target: tuple[float, ...], hand_pulses: tuple[int, ...], timeout: float) -> None:
    """Connect both sim drivers, move the arm, close the hand, log the states, disconnect."""
    arm = build_driver("arm", {"type": "sim", "velocity_scale": 1.0})
    hand = build_driver("hand", {"type": "sim", "full_stroke_s": 0.5})
    if not (isinstance(arm, SimArm) and isinstance(hand, SimHand)):
        raise DriverError(f"registry built {type(arm).__name__} and {type(hand).__name__}")
    with arm, hand:
        t0 = time.monotonic()
        arm.send_joint_target(JointTarget(arm_target))
        hand.send_pulses(PulseCommand.from_sequence(hand_pulses, hand.pulse_ranges))

        def arm_there() -> bool:
            state = arm.read_state()
            return not state.in_motion and all(
                abs(q - g) < 1e-6 for q, g in zip(state.positions, arm_target, strict=True)
            )

        def hand_there() -> bool:
            state = hand.read_state()
            return not any(state.moving) and state.pulses == hand_pulses

        _wait_until(arm_there, timeout, "arm target")
        _wait_until(hand_there, timeout, "hand pulses")
        elapsed = time.monotonic() - t0
        arm_state, hand_state = arm.read_state(), hand.read_state()
        position = arm.base_T_tool0()[:3, 3]
        logger.info("arm at %s rad", ", ".join(f"{q:.3f}" for q in arm_state.positions))
        logger.info("tool0 at (%.3f, %.3f, %.3f) m in the arm base frame", *position)
        logger.info("hand at %s pulses", hand_state.pulses)
        logger.info("both targets reached %.2f s after sending", elapsed)


def main(argv: list[str] | None = None) -> int:
    """Run the demo; exit status 0 on success, 1 if a driver fails."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--timeout", type=float, default=5.0, help="per target, s")
    parser.add_argument("-v", "--verbose", action="store_true", help="debug logging")
    args = parser.parse_args(argv)
    logging.basicConfig(
        level=logging.DEBUG if args.verbose else logging.INFO,
        format="%(asctime)s %(levelname)s %(name)s: %(message)s",
    )
    try:
        run(ARM_TARGET, HAND_CLOSE, args.timeout)
    except DriverError as e:
        logger.error("sim demo failed: %s", e)
        return 1
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
