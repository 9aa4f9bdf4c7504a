"""Deployment settings of the console server, read from `ATCONSOLE_*` environment variables."""

from __future__ import annotations

import os
from functools import lru_cache
from pathlib import Path

from pydantic import Field, ValidationInfo, field_validator
from pydantic_settings import BaseSettings, SettingsConfigDict

from server.core.origins import normalize_origin, split_origins
from sim.executors import ExecutorConfig, ExecutorKind


class Settings(BaseSettings):
    """Where the server listens, where it keeps its data, which drivers it runs, generation size.

    Every field is read from `ATCONSOLE_<FIELD>` (e.g. `ATCONSOLE_DATA_DIR=/var/lib/atconsole`);
    an empty variable counts as unset. `database_url` defaults to a SQLite file in `data_dir`;
    any SQLAlchemy URL works (e.g. `postgresql+psycopg://user:pw@host/atconsole`).
    """

    model_config = SettingsConfigDict(
        env_prefix="ATCONSOLE_", env_ignore_empty=True, frozen=True, extra="ignore"
    )

    host: str = "127.0.0.1"
    port: int = Field(8000, ge=1, le=65535)
    data_dir: Path = Path("./atconsole-data")
    database_url: str = Field("", validate_default=True)
    arm_driver: str = Field("sim", description='a type name or a JSON config ({"type": ...})')
    hand_driver: str = Field("sim", description="a type name or a JSON config")
    glove_driver: str = Field(
        "replay", description="teleoperation glove (default: the shipped recording, looping)"
    )
    camera_driver: str = Field(
        "", description="teleoperation camera, e.g. opencv / a replay JSON config (empty = none)"
    )
    finger_lut: str = Field("", description="lookup-table file (empty = the shipped default)")
    camera_intrinsics: str = Field(
        "", description="intrinsics file from `atconsole calibrate camera` (empty = estimated)"
    )
    camera_size: str = Field("640x480", description="frame size the estimate is made for")
    workspace_calibration: str = Field("", description="camera -> arm base file (empty = default)")
    cell: str = Field(
        "", description="cell file: robot base, appliance, torso angle (empty = the shipped one)"
    )
    floor_z: float = Field(
        0.0, ge=-10.0, le=10.0, description="cell-world height (m) no arm link may go below"
    )
    tracked_hand: str = Field("any", description="Left, Right or any (mapping/hand_landmarks.py)")
    hand_model: str = Field("lite", description="landmark model: lite (about 2x faster) or full")
    motion_scale: float = Field(1.0, gt=0, description="robot m per operator m, about the clutch")
    generation_trials: int = Field(1500, ge=1, description="grasp trials per component")
    generation_keep: int = Field(20, ge=1, description="most ATs kept per component")
    generation_candidates: int = Field(
        48, ge=1, le=1000, description="caging trials validated dynamically per component"
    )
    generation_preview_trials: int = Field(
        200, ge=0, description="trials of a quick first pass shown at once (0 = none)"
    )
    generation_workers: int | None = Field(None, ge=1, description="None = all cores")
    generation_executor: ExecutorKind = Field(
        "process",
        description="where trials and validations run: process (a pool on this machine) or ray "
        "(Ray tasks; needs the extra atconsole[ray])",
    )
    ray_address: str = Field(
        "",
        description="Ray cluster of the ray executor, e.g. auto or ray://head:10001 (empty = a "
        "local Ray with generation_workers CPUs)",
    )
    demo_motion: bool = Field(
        True, description="sway the simulated arm and hand while idle (never on real drivers)"
    )
    auth_token: str = Field("", description="shared token required by every request (empty = none)")
    allowed_origins: str = Field(
        "",
        description="origins besides the console's own that may change state and open the "
        "viewer, comma-separated (e.g. https://console.lab.example); their hosts are accepted too",
    )
    registration_max_shift_m: float = Field(
        0.2, gt=0, description="a registration moving the appliance further needs confirm (m)"
    )
    registration_max_turn_deg: float = Field(
        20.0, gt=0, le=180, description="a registration turning it further needs confirm (deg)"
    )
    max_upload_mb: float = Field(50, gt=0)
    upload_inflight_mb: float = Field(
        200, gt=0, description="upload bodies received at once, together (then 503)"
    )
    upload_parse_cpu_s: float = Field(30, gt=0, description="CPU time one mesh parse may use")
    upload_parse_memory_mb: int = Field(1024, gt=0, description="memory one mesh parse may add")
    upload_parse_workers: int | None = Field(
        None, ge=1, le=64, description="mesh parses at once (None = the number of cores)"
    )
    upload_parse_queue: int = Field(32, ge=0, description="uploads waiting beyond those (then 503)")
    record_demos: bool = Field(True, description="record every teleoperation episode")
    demo_frame_width: int = Field(
        160, ge=0, le=1920, description="recorded camera frames' width in px (0 = no frames)"
    )
    demo_frame_every: int = Field(3, ge=1, description="record every n-th camera frame")
    demo_queue: int = Field(4096, ge=16, description="samples waiting for the episode writer")
    demo_fps: int = Field(30, ge=1, le=240, description="rate of an exported LeRobotDataset")

    @field_validator("database_url")
    @classmethod
    def _default_database_url(cls, value: str, info: ValidationInfo) -> str:
        if value:
            return value
        data_dir = info.data.get("data_dir")
        if data_dir is None:  # data_dir itself failed validation; that error is reported
            return value
        return f"sqlite:///{Path(data_dir) / 'atconsole.db'}"

    @field_validator("allowed_origins")
    @classmethod
    def _origins(cls, value: str) -> str:
        for origin in split_origins(value):
            normalize_origin(origin)  # raises ValueError naming the bad one
        return value

    @property
    def max_upload_bytes(self) -> int:
        return int(self.max_upload_mb * 1024 * 1024)

    @property
    def upload_inflight_bytes(self) -> int:
        return int(self.upload_inflight_mb * 1024 * 1024)

    @property
    def extra_origins(self) -> frozenset[str]:
        """`allowed_origins`, normalised (scheme://host[:port], default ports dropped)."""
        return frozenset(normalize_origin(o) for o in split_origins(self.allowed_origins))

    @property
    def generation_executor_config(self) -> ExecutorConfig:
        return ExecutorConfig(self.generation_executor, self.ray_address or None)

    @property
    def parse_workers(self) -> int:
        return self.upload_parse_workers or os.cpu_count() or 1


@lru_cache(maxsize=1)
def get_settings() -> Settings:
    """The process-wide settings (read once from the environment)."""
    return Settings()


__all__ = ["Settings", "get_settings"]
