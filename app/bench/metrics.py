"""Error measures against the ground truth, in 8-bit levels over the pixels both images cover."""
from __future__ import annotations

import math

import numpy as np

PSNR_CAP = 99.0                   # dB reported for identical images (MSE = 0)


def error_stats(img: np.ndarray, covered: np.ndarray, truth: np.ndarray, truth_covered: np.ndarray) -> dict:
    """Mean / max |difference| per RGB channel in 8-bit levels and PSNR, over pixels covered in both."""
    both = covered & truth_covered
    a = img[both][:, :3].astype(np.float64)
    b = truth[both][:, :3].astype(np.float64)
    out = {"pixels": int(both.sum()), "coverage_mismatch": int((covered ^ truth_covered).sum())}
    if not len(a):
        return {**out, "mean_err": None, "max_err": None, "p99_err": None, "psnr": None}
    diff = np.abs(a - b)
    mse = float(np.mean(diff ** 2))
    psnr = PSNR_CAP if mse == 0 else min(PSNR_CAP, 10.0 * math.log10(255.0 ** 2 / mse))
    return {**out, "mean_err": float(diff.mean()), "max_err": float(diff.max()),
            "p99_err": float(np.percentile(diff.max(axis=1), 99)), "psnr": psnr}


def agreement(a: np.ndarray, b: np.ndarray, mask: np.ndarray) -> dict:
    """Max channel difference (RGBA) anywhere, and the share of `mask` pixels within 1 LSB."""
    per = np.abs(a.astype(np.int16) - b.astype(np.int16)).max(axis=2)
    within = float(np.mean(per[mask] <= 1)) if mask.any() else 1.0
    return {"max_diff": int(per.max(initial=0)), "within_1lsb": within}
