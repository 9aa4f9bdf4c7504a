"""What can be checked of the Docker image and the install without Docker: its inputs exist,
the assets are packaged, and the image runs the console."""

from __future__ import annotations

import re
import subprocess
import sys
import zipfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_dockerfile_copies_existing_paths_and_runs_the_console() -> None:
    text = (ROOT / "Dockerfile").read_text()
    sources = [s for line in re.findall(r"^COPY (.+)$", text, re.M) for s in line.split()[:-1]]
    assert sources, "the Dockerfile copies nothing"
    for source in sources:
        assert (ROOT / source).exists(), f"Dockerfile copies {source}, which does not exist"
    assert "scripts/install --system" in text  # the one install step
    assert re.search(r'^CMD \["atconsole", "serve"\]', text, re.M)
    assert "ATCONSOLE_HOST=0.0.0.0" in text  # reachable from outside the container


def test_wheel_carries_the_assets(tmp_path: Path) -> None:
    subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", str(tmp_path), str(ROOT)],
        check=True,
        capture_output=True,
    )
    (wheel,) = tmp_path.glob("atconsole-*.whl")
    names = set(zipfile.ZipFile(wheel).namelist())
    for asset in (
        "assets/hand/dhand5st.urdf",
        "assets/appliances/microwave/microwave.yaml",
        "assets/appliances/microwave/component_C.stl",
        "assets/arm/sda5f.urdf",
        "assets/cell/default_cell.yaml",
        "assets/hand/dhand5st_modbus.yaml",
        "assets/lut/dhand5st_default.json",
        "operator_ui/pages/upload.html",
    ):
        assert asset in names, f"{asset} missing from the wheel"
