"""The NumPy twin of the WebGL2 pipeline (``web/lib/linemaps.js``, ``web/shaders/``).

Every stage computes what its fragment passes compute, vectorised over pixels, with the same
integer rules where a comparison decides (so starts, bins and lengths match the GPU exactly) and
float32 where it does not (the least-squares geometry, within a documented tolerance).
``docs/ALGORITHM.md`` has the rules and their reasons, one section per stage.

One module per stage of the talk, named as the shader folders (web/shaders/<n>-<name>/) and the
detector's steps (web/lib/stages/<name>.js; the merge is stages/merge.js):

=====  ==============  ==========================================  =============================
stage  module          twin functions                              GPU passes
=====  ==============  ==========================================  =============================
1      ``luminance``   ``luminance``                               luminance
2      ``atoms``       ``frame_noise``, ``frame_kernel``,          noise.tiles, noise,
                       ``gradient``, ``atoms``                     gradient.x, gradient.y, atoms
3      ``segment_map`` ``link``, ``cut_corners``,                  pyramid, gather, blocks, rank,
                       ``predecessor``                             link, corner
                                                                   (+ predecessor.glsl)
4      ``scan``        ``scan_init``, ``scan_step``                scan.init, scan.step,
                                                                   scan.leap, scan.last
5      ``line_list``   ``start_flags``, ``line_list``,             starts, pyramid, linelist,
                       ``merge_segments``, ``keep_scored``,        merge.* (blocks, reach, absorb,
                       ``keep_valid``                              link, mark, winner, init,
                                                                   step, out), nfa
=====  ==============  ==========================================  =============================

``common`` holds what the stages share (web/shaders/common/): the angle tables, layers and
slots, pointer jumping's schedules, the HistoPyramid's order and the line fit. The primitives
(stage 6) are ``harness.primitives``.

Names across the two sides: ``predecessor`` is the one-predecessor rule of the line segment map
(predecessor.glsl, evaluated inside scan.init and scan.last); the GPU's ``merge.winner`` is the
merge's own rule (each segment keeps the nearest of the segments that chose it as successor),
inside ``merge_segments`` here. ``start_flags`` are the flags scan.last writes; the GPU pass
``starts`` counts them into level 1 of the line list's HistoPyramid, and the twin orders them
as that pyramid's traversal does (``morton_order``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..options import (
    DEFAULT_OPTIONS,
    OPTION_LIMITS,
    uniform_value,
    validate_against,
    validate_options,
)
from .atoms import (
    GRADIENT_KERNELS,
    ORIENTATION_RADIUS,
    ORIENTATION_ROW_SHIFT,
    ORIENTATION_SHIFT,
    Atoms,
    angle_bins,
    atoms,
    edge_width_counts,
    frame_kernel,
    frame_noise,
    frame_sharp,
    gradient,
    nms_direction,
    noise_counts,
    orientation_gradient,
    orientation_rows,
)
from .common import (
    FAR,
    FIXED_ONE,
    LEAP_JUMPS,
    MERGE_JUMPS,
    NONE,
    SCAN_DOUBLINGS,
    TAN_22_5,
    TAN_67_5,
    bin_axes,
    fitted_direction,
    in_layer,
    jump_schedule,
    layer_directions,
    layer_offsets,
    merge_schedule,
    morton_order,
    scan_schedule,
    sector_boundaries,
    slot_in,
    slot_layer,
)
from .line_list import (
    CONTRAST_REACH,
    CONTRAST_SAMPLES,
    END_EXTENSION,
    END_SEARCH_STEP,
    END_SEARCH_STEPS,
    FIELDS,
    INT_FIELDS,
    MERGE_ACROSS,
    MERGE_COS,
    MERGE_GAP_RATIO,
    MERGE_SLACK,
    NFA_MIN_GRADIENT2,
    NFA_MIN_GRADIENT2_CLEAN,
    NFA_OFFSETS,
    NFA_WIDTHS,
    STRAIGHT_RMS,
    extend_ends,
    keep_scored,
    keep_valid,
    line_list,
    log10_nfa,
    merge_segments,
    nfa_counts,
    nfa_log_tests,
    nfa_tolerance,
    rank_segments,
    refine_end,
    sample_bilinear,
    segment_log10_nfa,
    start_flags,
    start_pixels,
)
from .luminance import luminance
from .scan import ScanState, scan_init, scan_step
from .segment_map import (
    CORNER_AGREE,
    CORNER_FAR,
    CORNER_NEAR,
    CORNER_TAN,
    cut_corners,
    first_offset,
    link,
    predecessor,
)

__all__ = [
    "CONTRAST_REACH",
    "CONTRAST_SAMPLES",
    "CORNER_AGREE",
    "CORNER_FAR",
    "CORNER_NEAR",
    "CORNER_TAN",
    "DEFAULT_OPTIONS",
    "END_EXTENSION",
    "END_SEARCH_STEP",
    "END_SEARCH_STEPS",
    "FAR",
    "FIELDS",
    "FIXED_ONE",
    "GRADIENT_KERNELS",
    "INT_FIELDS",
    "LEAP_JUMPS",
    "MERGE_ACROSS",
    "MERGE_COS",
    "MERGE_GAP_RATIO",
    "MERGE_JUMPS",
    "MERGE_SLACK",
    "NFA_MIN_GRADIENT2",
    "NFA_MIN_GRADIENT2_CLEAN",
    "NFA_OFFSETS",
    "NFA_WIDTHS",
    "NONE",
    "OPTION_LIMITS",
    "ORIENTATION_RADIUS",
    "ORIENTATION_ROW_SHIFT",
    "ORIENTATION_SHIFT",
    "SCAN_DOUBLINGS",
    "STRAIGHT_RMS",
    "TAN_22_5",
    "TAN_67_5",
    "Atoms",
    "ScanState",
    "Stages",
    "angle_bins",
    "atoms",
    "bin_axes",
    "cut_corners",
    "detect",
    "edge_width_counts",
    "extend_ends",
    "first_offset",
    "fitted_direction",
    "frame_kernel",
    "frame_noise",
    "frame_sharp",
    "from_atoms",
    "gradient",
    "in_layer",
    "jump_schedule",
    "keep_scored",
    "keep_valid",
    "layer_directions",
    "layer_offsets",
    "line_list",
    "log10_nfa",
    "luminance",
    "merge_schedule",
    "merge_segments",
    "morton_order",
    "nfa_counts",
    "nfa_log_tests",
    "nfa_tolerance",
    "nms_direction",
    "noise_counts",
    "orientation_gradient",
    "orientation_rows",
    "predecessor",
    "rank_segments",
    "refine_end",
    "run",
    "sample_bilinear",
    "scan_init",
    "scan_schedule",
    "scan_step",
    "sector_boundaries",
    "segment_log10_nfa",
    "slot_in",
    "slot_layer",
    "start_flags",
    "start_pixels",
    "validate_against",
    "validate_options",
]


# --- the pipeline, stage by stage -----------------------------------------------------------------


@dataclass
class Stages:
    """Every intermediate of one frame, for stage-by-stage comparison with the GPU."""

    luma: np.ndarray  # luminance
    gx: np.ndarray  # atoms: gradient.x / gradient.y
    gy: np.ndarray
    atoms: Atoms  # atoms
    succ: np.ndarray  # segment-map: link's successor codes per slot (0 none, i+1 offset i)
    pred: np.ndarray  # segment-map: the one predecessor per slot (predecessor.glsl)
    scan: ScanState  # scan: after scan.last
    start: np.ndarray  # line-list: the start flags (scan.last writes them, starts counts them)
    segments: np.ndarray  # line-list: after the merge, the score filter and the NFA test
    options: dict[str, Any] = field(default_factory=dict)
    kernel: int = 0  # what the frame took: the gradient kernel's width (3, 5, 7), as JS reports
    threshold: float = 0.0  # …and the atom threshold (frame_threshold's option's value)


def frame_threshold(opts: dict[str, Any], quiet: bool, clean: bool) -> tuple[str, bool]:
    """The option whose value a frame's atoms take, and whether its square is below
    ``threshold``'s: noise.frag's threshold² (on a clean frame the lower of
    ``cleanThreshold``'s and ``faintThreshold``'s, a clean frame being quiet too; on a quiet one
    ``faintThreshold``'s; else ``threshold``'s), read back as JS's frameTaken reads it: the
    first of threshold, faintThreshold, cleanThreshold with that square."""
    square = {k: uniform_value("detector", k, opts[k]) for k in THRESHOLD_OPTIONS}
    if clean:
        taken = min(square["cleanThreshold"], square["faintThreshold"])
    else:
        taken = square["faintThreshold" if quiet else "threshold"]
    name = next(k for k in THRESHOLD_OPTIONS if square[k] == taken)
    return name, taken < square["threshold"]


THRESHOLD_OPTIONS = ("threshold", "faintThreshold", "cleanThreshold")


def run(image: np.ndarray, options: dict[str, Any] | None = None) -> Stages:
    """The whole pipeline on one image (gray HxW or RGB(A) uint8)."""
    opts = validate_options(options)
    luma = luminance(image)
    # The frame's noise (passes noise.tiles, noise, atoms.frame_noise), once: the threshold
    # (frame_threshold: cleanThreshold or faintThreshold on a clean frame, faintThreshold on a
    # quiet one); a clean frame's NFA test the lower gradient bound where its threshold is
    # below `threshold` (compared as noise.frag compares its uniforms), its corner cut the
    # lower strong bound (atoms.STRONG_CLEAN). The kernel (atoms.frame_kernel): `blur` 3
    # takes the 5×5 on a sharp or clean frame, the 9×9 on a noisy one.
    quiet, clean = frame_noise(luma)
    kernel = frame_kernel(luma, opts["blur"], (quiet, clean))
    gx, gy = gradient(luma, kernel)
    option, below = frame_threshold(opts, quiet, clean)
    threshold = opts[option]
    at = atoms(gx, gy, threshold, opts["angleBins"], clean=clean)
    stages = from_atoms(luma, gx, gy, at, opts, clean=clean and below)
    stages.kernel, stages.threshold = 2 * kernel + 3, float(threshold)
    return stages


def from_atoms(
    luma: np.ndarray,
    gx: np.ndarray,
    gy: np.ndarray,
    at: Atoms,
    opts: dict[str, Any],
    clean: bool = False,
) -> Stages:
    """Stages segment-map, scan and line-list (with the merge) from given line atoms; ``clean``:
    the frame is clean (``frame_noise``) and its threshold below ``threshold``, so the NFA test
    takes its lower gradient bound and the strength cut ``cleanMinScore``."""
    bins, gap = opts["angleBins"], opts["gap"]
    h, w = at.bin.shape
    succ = cut_corners(at, link(at, bins, gap), bins, gap)
    pred = predecessor(at, succ, bins, gap)
    state = scan_init(at, succ, pred, bins, gap)
    for jumps in scan_schedule(w, h):
        state = scan_step(state, w, jumps)
    start = start_flags(at, pred, state, bins, opts["minLength"])
    listed, near, steps = line_list(
        luma, at, state, start, bins, opts["maxSegments"], extend=False, details=True
    )
    merged, steps = merge_segments(listed, opts["mergeGap"], near=near, steps=steps)
    # The score filter and the NFA test (keep_scored, keep_valid), the rank (rank_segments:
    # score becomes the rank, nfa is set), then the extension of the ends to a tip
    # (extend_ends): pass nfa validates and ranks the refined segment, then moves its ends.
    # A clean frame's strength cut is cleanMinScore's (pass nfa takes it from the noise texel's
    # y, as it takes the gradient bound): no noise lays down faint runs there.
    f32 = np.float32
    min_score = opts["cleanMinScore"] if clean else opts["minScore"]
    keep = merged[:, FIELDS.index("score")] >= f32(min_score)
    merged, steps = merged[keep], steps[keep]
    bound = NFA_MIN_GRADIENT2_CLEAN if clean else NFA_MIN_GRADIENT2
    log_nfa = segment_log10_nfa(merged, luma, bins, bound)
    valid = log_nfa <= f32(opts["logEpsilon"])
    segments = extend_ends(rank_segments(merged[valid], log_nfa[valid]), steps[valid])
    return Stages(luma, gx, gy, at, succ, pred, state, start, segments, opts)


def detect(image: np.ndarray, options: dict[str, Any] | None = None) -> np.ndarray:
    """The line list: (N, len(FIELDS)) float32 records (see ``FIELDS``)."""
    return run(image, options).segments
