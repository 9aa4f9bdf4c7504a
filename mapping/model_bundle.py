"""The offline MediaPipe HandLandmarker model bundle: built at install time, found at run time.

`mediapipe` 1.x ships no model files. The `mediapipe==0.10.21` wheel does (Apache-2.0): its palm
detector and hand landmark models, repacked uncompressed into a Tasks bundle, are what
`HandLandmarker` loads. Two bundles share the (full) palm detector: "full" with the full hand
landmark model and "lite" with the lite one (about half the cost per frame; landmarks within
about 3 px of the full model's on the test photo at 640 x 480). `scripts/install` downloads
that wheel with pip and runs, per variant::

    python -m mapping.model_bundle --wheel mediapipe-0.10.21-<tags>.whl --variant lite \
        --out assets/models/hand_landmarker_lite.task

Nothing is downloaded at run time. This module uses the standard library only, so the install
step can run it before the package's dependencies are installed.
"""

from __future__ import annotations

import argparse
import logging
import sys
import zipfile
from pathlib import Path

from mapping.errors import ModelBundleError

logger = logging.getLogger(__name__)

MODEL_WHEEL_VERSION = "0.10.21"
"""The mediapipe release whose wheel carries the models."""

_PALM = "mediapipe/modules/palm_detection/palm_detection_full.tflite"
_LANDMARKS = "mediapipe/modules/hand_landmark/hand_landmark_{}.tflite"
BUNDLES: dict[str, dict[str, str]] = {
    variant: {
        "hand_detector.tflite": _PALM,
        "hand_landmarks_detector.tflite": _LANDMARKS.format(variant),
    }
    for variant in ("full", "lite")
}
"""Variant -> bundle member name -> path of the model inside the mediapipe wheel. (The lite
palm detector lacks the metadata the Tasks API needs, so both variants use the full one.)"""

BUNDLE_MEMBERS = BUNDLES["full"]

BUNDLE_ASSETS: dict[str, tuple[str, ...]] = {
    "full": ("models", "hand_landmarker.task"),
    "lite": ("models", "hand_landmarker_lite.task"),
}
"""Location of each built bundle under `assets/`."""


def _members(variant: str) -> dict[str, str]:
    if variant not in BUNDLES:
        raise ModelBundleError(f"unknown model variant {variant!r} (accepted: {sorted(BUNDLES)})")
    return BUNDLES[variant]


def build_bundle(wheel: str | Path, out: str | Path, variant: str = "full") -> Path:
    """Write the HandLandmarker bundle `out` (a ZIP_STORED zip) of `variant` from a wheel.

    Raises ModelBundleError when the wheel is unreadable or lacks one of the variant's models.
    The bundle is written to a temporary file and renamed, so `out` is never left half-written.
    """
    wheel, out = Path(wheel), Path(out)
    members = _members(variant)
    try:
        with zipfile.ZipFile(wheel) as source:
            names = set(source.namelist())
            missing = [path for path in members.values() if path not in names]
            if missing:
                raise ModelBundleError(
                    f"{wheel} lacks {', '.join(missing)}: need a mediapipe wheel that ships the "
                    f"hand models (mediapipe=={MODEL_WHEEL_VERSION})"
                )
            blobs = {member: source.read(path) for member, path in members.items()}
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


def hand_landmarker_path(variant: str = "full") -> Path:
    """Path of the installed HandLandmarker bundle of `variant` ("full" or "lite").

    Raises ModelBundleError (a FileNotFoundError) telling to run scripts/install when it is missing.
    """
    from importlib.resources import files

    _members(variant)
    path = Path(str(files("assets").joinpath(*BUNDLE_ASSETS[variant])))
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
    parser.add_argument("--variant", choices=sorted(BUNDLES), default="full", help="models")
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="model_bundle: %(message)s")
    try:
        build_bundle(args.wheel, args.out, args.variant)
    except ModelBundleError as e:
        logger.error("%s", e)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
