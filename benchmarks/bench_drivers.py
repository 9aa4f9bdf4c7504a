"""Device driver latencies against the protocol emulators on loopback: medians, p99, ratios.

Usage: python benchmarks/bench_drivers.py [--samples N] [--sections arm,...] [--json PATH]
Each entry of SECTIONS runs one device kind and returns a flat dict of figures (ms, counts).
"""

from __future__ import annotations

import argparse
import json
import logging
import socket
import sys
import time
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from drivers.arm.arm import JointTarget  # noqa: E402
from drivers.arm.motoros_arm import MotorosArm  # noqa: E402
from drivers.arm.motoros_config import MotorosConfig  # noqa: E402
from drivers.arm.motoros_emulator import MotorosEmulator  # noqa: E402
from drivers.arm.motoros_protocol import (  # noqa: E402
    Command,
    FrameReader,
    JointTrajPtFull,
    MotoMotionCtrl,
    MotoMotionReply,
    Result,
    encode,
)
from drivers.glove import axis_studio_protocol as glove_protocol  # noqa: E402
from drivers.glove import bvh_file  # noqa: E402
from drivers.glove.axis_studio_glove import AxisStudioGlove  # noqa: E402
from drivers.hand.hand import PulseCommand  # noqa: E402
from drivers.hand.modbus_bus import ModbusBus  # noqa: E402
from drivers.hand.modbus_emulator import DHandEmulator  # noqa: E402
from drivers.hand.modbus_hand import ModbusHand  # noqa: E402
from drivers.hand.modbus_hand_config import ModbusHandConfig  # noqa: E402
from drivers.hand.register_map import encode_counts  # noqa: E402

logger = logging.getLogger("bench_drivers")


def _summary(name: str, samples_s: list[float]) -> dict[str, float]:
    """p50/p99/mean in ms and the sample count of `samples_s` (s)."""
    ms = np.asarray(samples_s, dtype=np.float64) * 1e3
    return {
        f"{name}_p50_ms": float(np.percentile(ms, 50)),
        f"{name}_p99_ms": float(np.percentile(ms, 99)),
        f"{name}_mean_ms": float(ms.mean()),
        f"{name}_samples": float(ms.size),
    }


def _reply(sock: socket.socket, reader: FrameReader) -> MotoMotionReply:
    while True:
        for msg in reader.feed(sock.recv(4096)):
            if isinstance(msg, MotoMotionReply):
                return msg


def _point_reply_rtt(emu: MotorosEmulator, samples: int) -> dict[str, float]:
    """JOINT_TRAJ_PT_FULL sent -> MOTO_MOTION_REPLY received, raw codec client."""
    reader = FrameReader()
    q = [0.0] * 7
    rtts: list[float] = []
    busy = 0
    with socket.create_connection(("127.0.0.1", emu.motion_port), timeout=2.0) as sock:
        sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        sock.sendall(encode(MotoMotionCtrl(0, 1, Command.START_TRAJ_MODE)))
        _reply(sock, reader)
        sock.sendall(encode(JointTrajPtFull(0, 0, 7, 0.0, q)))
        _reply(sock, reader)
        seq, t = 1, 0.0
        while len(rtts) < samples:
            q[0] = 1e-5 * (seq % 2)  # tiny alternating step, 0.1 ms segments
            t_next = t + 1e-4
            msg = JointTrajPtFull(0, seq, 7, t_next, q, [0.1] + [0.0] * 6)
            t0 = time.perf_counter()
            sock.sendall(encode(msg))
            reply = _reply(sock, reader)
            rtts.append(time.perf_counter() - t0)
            if reply.result == Result.BUSY:
                busy += 1
                continue
            seq, t = seq + 1, t_next
        sock.sendall(encode(MotoMotionCtrl(0, 2, Command.STOP_MOTION)))
        _reply(sock, reader)
    out = _summary("point_reply_rtt", rtts)
    out["point_reply_busy_share"] = busy / len(rtts)
    return out


def _command_to_feedback(emu: MotorosEmulator, samples: int) -> dict[str, float]:
    """Driver send_joint_target call time, and command -> first feedback showing the move.

    "locked": each command is sent right after a feedback frame arrived (a loop driven by
    feedback); "random_phase": after a seeded random delay of 0..1 state period.
    """
    arm = MotorosArm(
        MotorosConfig(host="127.0.0.1", motion_port=emu.motion_port, state_port=emu.state_port)
    )
    rng = np.random.default_rng(20240601)
    step = 1e-3
    sends: list[float] = []
    latencies: dict[str, list[float]] = {"locked": [], "random_phase": []}
    with arm:
        arm.send_joint_target(JointTarget((0.0,) * 7))  # start the trajectory
        for mode, values in latencies.items():
            for i in range(samples):
                if mode == "random_phase":
                    time.sleep(float(rng.uniform(0.0, emu.state_period)))
                before = arm.read_state().positions
                goal = ((step if i % 2 == 0 else 0.0),) + before[1:]
                t0 = time.monotonic()
                target = JointTarget(goal, time_from_start=arm.trajectory_time + 0.002)
                arm.send_joint_target(target)
                sends.append(time.monotonic() - t0)
                after = t0
                while True:
                    state = arm.wait_for_state(after, timeout=1.0)
                    if abs(state.positions[0] - before[0]) >= 0.5 * step:
                        values.append(state.stamp - t0)
                        break
                    after = state.stamp
    out = _summary("driver_send", sends)
    for mode, values in latencies.items():
        out.update(_summary(f"command_to_feedback_{mode}", values))
    out["driver_busy_retries"] = float(arm.stats.busy_retries)
    return out


def bench_arm(samples: int) -> dict[str, float]:
    """MotoROS1 arm: emulator on loopback, little-endian, 25 ms state period."""
    emu = MotorosEmulator(motion_port=0, state_port=0, servo_on=True).start()
    try:
        figures = {"state_period_ms": emu.state_period * 1e3}
        figures.update(_point_reply_rtt(emu, samples))
        figures.update(_command_to_feedback(emu, samples))
    finally:
        emu.stop()
    for mode in ("locked", "random_phase"):
        figures[f"command_to_feedback_{mode}_p50_over_state_period"] = (
            figures[f"command_to_feedback_{mode}_p50_ms"] / figures["state_period_ms"]
        )
    figures["point_reply_rtt_p99_over_p50"] = (
        figures["point_reply_rtt_p99_ms"] / figures["point_reply_rtt_p50_ms"]
    )
    return figures


def _hand_latencies(wire_timing: bool, samples: int) -> dict[str, float]:
    """One station's target write -> ack, a full 7-station command -> ack, a state read."""
    emu = DHandEmulator(pulse_rate=60000.0, wire_timing=wire_timing).start()
    station, command, read = [], [], []
    try:
        bus = ModbusBus(emu.port, replace(emu.map.port, timeout_s=0.2))
        bus.open()
        thumb = emu.map.actuators[0]
        for i in range(samples):
            regs = encode_counts(thumb.sign * (i % 2) * 1000, thumb.words)
            t0 = time.perf_counter()
            bus.write_registers(thumb.slave_id, thumb.target_register, regs)
            station.append(time.perf_counter() - t0)
        bus.close()
        hand = ModbusHand(ModbusHandConfig(port=emu.port, max_rate_hz=1000.0, timeout_s=0.2))
        with hand:
            for i in range(samples):
                cmd = PulseCommand.from_sequence([(i % 2) * 1000] * 5 + [(i % 2) * 500] * 2)
                t0 = time.perf_counter()
                hand.send_pulses(cmd)
                hand.flush()
                command.append(time.perf_counter() - t0)
            for _ in range(samples):
                t0 = time.perf_counter()
                hand.read_state()
                read.append(time.perf_counter() - t0)
            timeouts = hand.stats.timeouts
    finally:
        emu.stop()
    tag = "wire" if wire_timing else "pty"
    out = _summary(f"{tag}_station_write_ack", station)
    out.update(_summary(f"{tag}_command_write_ack", command))
    out.update(_summary(f"{tag}_read_state", read))
    out[f"{tag}_timeouts"] = float(timeouts)
    return out


def bench_hand(samples: int) -> dict[str, float]:
    """D-Hand 5ST over Modbus RTU on a pty: "wire" = emulator delays replies by the wire time
    at the map's baud (115200), "pty" = no delay (software overhead only)."""
    n = max(samples, 500)
    emu_map = DHandEmulator().map
    byte_s = emu_map.port.byte_time_s()
    figures = {
        "baud": float(emu_map.port.baudrate),
        "stations": float(len(emu_map.slave_ids())),
        "fc16_2reg_wire_time_ms": (13 + 8) * byte_s * 1e3,  # request 13 B + reply 8 B
    }
    figures.update(_hand_latencies(True, n))
    figures.update(_hand_latencies(False, n))
    figures["wire_station_write_ack_p50_over_wire_time"] = (
        figures["wire_station_write_ack_p50_ms"] / figures["fc16_2reg_wire_time_ms"]
    )
    figures["wire_command_over_station_p50"] = (
        figures["wire_command_write_ack_p50_ms"] / figures["wire_station_write_ack_p50_ms"]
    )
    return figures


def bench_glove(samples: int) -> dict[str, float]:
    """Axis Studio BVH broadcast parsing on one core: packets/s per format (demo recording),
    and the receiver's datagram -> GloveFrame path (parse + theta_h), no socket."""
    n = max(samples, 20_000)
    bvh = bvh_file.read(bvh_file.default_demo_bvh_path())
    packets = [
        glove_protocol.BvhPacket(0, "Avatar00", i, bvh.motion[i], False, False)
        for i in range(0, bvh.n_frames, max(1, bvh.n_frames // 200))
    ]
    datagrams = {
        "binary": [glove_protocol.encode_binary(p) for p in packets],
        "string": [glove_protocol.encode_string(p) for p in packets],
    }
    decoders = {"binary": glove_protocol.decode_binary, "string": glove_protocol.decode_string}
    figures: dict[str, float] = {"stream_rate_hz": bvh.frame_rate}
    for fmt, data in datagrams.items():
        figures[f"{fmt}_datagram_bytes"] = float(len(data[0]))
        receiver = AxisStudioGlove().handle_datagram
        for stage, run in (("parse", decoders[fmt]), ("receiver", receiver)):
            done = 0
            t0 = time.perf_counter()
            while done < n:
                for d in data:
                    run(d)
                done += len(data)
            rate = done / (time.perf_counter() - t0)
            figures[f"{fmt}_{stage}_packets_per_s"] = rate
            figures[f"{fmt}_{stage}_packets"] = float(done)
            figures[f"{fmt}_{stage}_over_stream_rate"] = rate / bvh.frame_rate
    return figures


SECTIONS: dict[str, Callable[[int], dict[str, float]]] = {
    "arm": bench_arm,
    "hand": bench_hand,
    "glove": bench_glove,
}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=1000, help="samples per figure")
    parser.add_argument(
        "--sections",
        default=",".join(SECTIONS),
        help=f"comma-separated subset of {sorted(SECTIONS)}",
    )
    parser.add_argument("--json", type=Path, help="also write the figures to this JSON file")
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.WARNING)
    names = [n for n in args.sections.split(",") if n]
    unknown = sorted(set(names) - set(SECTIONS))
    if unknown:
        parser.error(f"unknown sections {unknown} (accepted: {sorted(SECTIONS)})")
    results: dict[str, dict[str, float]] = {}
    for name in names:
        t0 = time.monotonic()
        results[name] = SECTIONS[name](args.samples)
        results[name]["section_wall_s"] = time.monotonic() - t0
        sys.stdout.write(f"[{name}]\n")
        for key, value in results[name].items():
            sys.stdout.write(f"  {key:56s} {value:12.4f}\n")
    if args.json:
        args.json.write_text(json.dumps(results, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
