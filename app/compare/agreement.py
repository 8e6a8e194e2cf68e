"""GL against the NumPy reference: how far two frames agree in coverage and colour, and the verdict.

Tolerance: coverage may differ on at most 0.01% of the target's pixels, and at least 99.9% of the pixels
both cover must agree within one LSB in every channel (float32 on the GPU side, float64 in the
reference; vertices that snap to another 1/256 pixel move an edge by one pixel now and then).
"""
from __future__ import annotations

import numpy as np

COVERAGE_TOLERANCE = 1e-4     # coverage mismatches, as a fraction of the target's pixels
LSB_TOLERANCE = 1e-3          # pixels over 1 LSB, as a fraction of the pixels both cover


def agreement(gl: np.ndarray, gl_cov: np.ndarray, ref: np.ndarray, ref_cov: np.ndarray) -> dict:
    """Coverage and colour agreement of two frames, with the pass/fail verdict of the tolerance."""
    total = int(gl_cov.size)
    both = gl_cov & ref_cov
    mismatch = int(np.count_nonzero(gl_cov != ref_cov))
    diff = np.abs(gl.astype(np.int16) - ref.astype(np.int16)).max(axis=2)[both]
    compared = int(both.sum())
    over = int(np.count_nonzero(diff > 1))
    coverage_limit = int(np.floor(COVERAGE_TOLERANCE * total))
    lsb_limit = int(np.floor(LSB_TOLERANCE * compared))
    return {"pixels": compared, "total_pixels": total, "covered_gl": int(gl_cov.sum()),
            "covered_reference": int(ref_cov.sum()), "coverage_mismatch": mismatch,
            "coverage_mismatch_limit": coverage_limit, "max_diff": int(diff.max(initial=0)),
            "over_1lsb": over, "over_1lsb_limit": lsb_limit,
            "ok": mismatch <= coverage_limit and over <= lsb_limit}
