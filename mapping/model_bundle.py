"""The offline MediaPipe HandLandmarker model bundle: built at install time, found at run time.

`mediapipe` 1.x ships no model files. The `mediapipe==0.10.21` wheel does (Apache-2.0): its palm
detector and hand landmark models, repacked uncompressed into a Tasks bundle, are what
`HandLandmarker` loads. `scripts/install` downloads that wheel with pip and runs::

    python -m mapping.model_bundle --wheel mediapipe-0.10.21-<tags>.whl \
        --out assets/models/hand_landmarker.task

Nothing is downloaded at run time. This module uses the standard library only, so the install
step can run it before the package's dependencies are installed.
"""

from __future__ import annotations

import argparse
import logging
import sys
import zipfile
from pathlib import Path

from mapping.tracking_errors import ModelBundleError

logger = logging.getLogger(__name__)

MODEL_WHEEL_VERSION = "0.10.21"
"""The mediapipe release whose wheel carries the models."""

BUNDLE_MEMBERS: dict[str, str] = {
    "hand_detector.tflite": "mediapipe/modules/palm_detection/palm_detection_full.tflite",
    "hand_landmarks_detector.tflite": "mediapipe/modules/hand_landmark/hand_landmark_full.tflite",
}
"""Bundle member name -> path of the model inside the mediapipe wheel."""

BUNDLE_ASSET: tuple[str, ...] = ("models", "hand_landmarker.task")
"""Location of the built bundle under `assets/`."""


def build_bundle(wheel: str | Path, out: str | Path) -> Path:
    """Write the HandLandmarker bundle `out` (a ZIP_STORED zip) from a mediapipe wheel.

    Raises ModelBundleError when the wheel is unreadable or lacks one of BUNDLE_MEMBERS.
    The bundle is written to a temporary file and renamed, so `out` is never left half-written.
    """
    wheel, out = Path(wheel), Path(out)
    try:
        with zipfile.ZipFile(wheel) as source:
            names = set(source.namelist())
            missing = [path for path in BUNDLE_MEMBERS.values() if path not in names]
            if missing:
                raise ModelBundleError(
                    f"{wheel} lacks {', '.join(missing)}: need a mediapipe wheel that ships the "
                    f"hand models (mediapipe=={MODEL_WHEEL_VERSION})"
                )
            blobs = {member: source.read(path) for member, path in BUNDLE_MEMBERS.items()}
    except (OSError, zipfile.BadZipFile) as e:
        raise ModelBundleError(f"cannot read mediapipe wheel {wheel}: {e}") from e
    out.parent.mkdir(parents=True, exist_ok=True)
    partial = out.with_name(out.name + ".partial")
    with zipfile.ZipFile(partial, "w", compression=zipfile.ZIP_STORED) as bundle:
        for member, blob in blobs.items():
            bundle.writestr(member, blob)
    partial.replace(out)
    logger.info("wrote %s (%d bytes)", out, out.stat().st_size)
    return out


def hand_landmarker_path() -> Path:
    """Path of the installed HandLandmarker bundle.

    Raises ModelBundleError (a FileNotFoundError) telling to run scripts/install when it is missing.
    """
    from importlib.resources import files

    path = Path(str(files("assets").joinpath(*BUNDLE_ASSET)))
    if not path.is_file():
        raise ModelBundleError(
            f"hand landmark model bundle not found at {path}: run scripts/install "
            f"(it builds the bundle from the mediapipe=={MODEL_WHEEL_VERSION} wheel)"
        )
    return path


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m mapping.model_bundle", description="build the HandLandmarker bundle"
    )
    parser.add_argument("--wheel", required=True, help=f"mediapipe=={MODEL_WHEEL_VERSION} wheel")
    parser.add_argument("--out", required=True, help="bundle to write (.task)")
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="model_bundle: %(message)s")
    try:
        build_bundle(args.wheel, args.out)
    except ModelBundleError as e:
        logger.error("%s", e)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
