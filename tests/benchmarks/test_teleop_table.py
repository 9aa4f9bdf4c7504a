"""The README's teleoperation tables are built from bench_teleop's JSON, figure for figure."""

from __future__ import annotations

from benchmarks.bench_teleop import markdown_table
from server.teleop.latency import CAMERA_STAGES


def test_the_tables_show_each_path_and_camera_stage_from_the_json() -> None:
    figures: dict[str, float | str] = {
        "loop_lite_glove_glove_to_hand_p50_ms": 1.03,
        "loop_lite_glove_glove_to_hand_p99_ms": 1.99,
        "loop_lite_camera_camera_to_arm_p50_ms": 15.04,
        "loop_lite_camera_camera_to_arm_p99_ms": 21.7,
        "loop_lite_camera_landmarks_p50_ms": 8.53,
        "loop_lite_camera_landmarks_p99_ms": 11.92,
        "load_average_1min": "not a figure",
    }
    table = markdown_table(figures)
    assert "| glove -> hand (Modbus), camera running, lite model | 1.03 | 1.99 |" in table
    assert "| camera -> arm (MotoROS), lite model | 15.04 | 21.70 |" in table
    assert "| landmarks | 8.53 / 11.92 |" in table
    assert "| grab | - |" in table  # a stage the JSON lacks is shown as missing, not as 0
    assert "full model" not in table  # paths the run did not measure are left out
    assert [line.split(" |")[0][2:] for line in table.splitlines()[-len(CAMERA_STAGES) :]] == list(
        CAMERA_STAGES
    )
