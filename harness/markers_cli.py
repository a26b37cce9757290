"""The CLI's marker flags: ``detect --markers 4X4_50 [--marker-size 0.05] [--camera fx,fy,cx,cy]``.

Kept beside cli.py so the marker request is parsed and validated in one place; the result
records come from :meth:`harness.markers_decode.Markers.records`.
"""

from __future__ import annotations

import argparse
from typing import Any

from .markers_decode import validate_marker_options
from .markers_dictionaries import DICTIONARY_NAMES


def add_marker_arguments(parser: argparse.ArgumentParser) -> None:
    group = parser.add_argument_group("markers (decoded from the quadrilaterals)")
    group.add_argument(
        "--markers",
        metavar="DICTIONARY",
        default=None,
        help=f"decode square markers of this dictionary ({', '.join(DICTIONARY_NAMES)}); "
        "JSON 'markers'",
    )
    group.add_argument(
        "--marker-size",
        type=float,
        default=None,
        metavar="S",
        help="the markers' side, in the unit the translation is wanted in (1)",
    )
    group.add_argument(
        "--camera",
        default=None,
        metavar="FX,FY,CX,CY",
        help="pinhole intrinsics in px (pixel centres at integers): adds each marker's pose",
    )


def parse_camera(text: str) -> dict[str, float]:
    parts = text.split(",")
    if len(parts) != 4:
        raise ValueError(f"--camera wants fx,fy,cx,cy (four numbers), got {text!r}")
    try:
        values = [float(p) for p in parts]
    except ValueError:
        raise ValueError(f"--camera wants fx,fy,cx,cy (four numbers), got {text!r}") from None
    return dict(zip(("fx", "fy", "cx", "cy"), values, strict=True))


def marker_request(args: argparse.Namespace) -> dict[str, Any] | None:
    """The validated marker options the flags ask for, or None; a bad value raises ValueError
    naming the flag's option."""
    if args.markers is None:
        if args.marker_size is not None or args.camera is not None:
            raise ValueError("--marker-size and --camera need --markers DICTIONARY")
        return None
    options: dict[str, Any] = {"dictionary": args.markers}
    if args.marker_size is not None:
        options["size"] = args.marker_size
    if args.camera is not None:
        options["camera"] = parse_camera(args.camera)
    return validate_marker_options(options)
