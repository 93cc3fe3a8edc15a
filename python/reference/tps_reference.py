"""Independent NumPy reference for lfd's TPS and TPS-RPM, following the formulation of the rll/lfd and rapprentice reference systems. Regenerate the fixtures with: python python/reference/tps_reference.py fixtures registration/tests/fixtures

Contents
--------
* ``tps_kernel`` / ``tps_eval`` / ``bending_cost``: the 3-D thin-plate-spline
  with kernel ``phi(r) = -r``.
* ``tps_fit3``: weighted, regularised TPS fit as an equality-constrained QP
  solved in the null space of the affine constraints (rank-tolerant, so
  coplanar control points are handled).
* ``balance``: Sinkhorn normalisation with an outlier row and column.
* ``unit_boxify``: per-cloud normalisation to the unit box.
* ``tps_rpm_bij``: bidirectional TPS-RPM, returning the warps in both the
  normalised and the metric frame.
* Subcommands: ``fixtures OUTDIR`` (writes ``tps_fit.json`` and
  ``tps_rpm.json``), ``bench`` (timing) and ``selftest`` (sanity checks).

Conventions
-----------
Points are rows: a cloud is an ``(N, 3)`` array. A TPS is the triple
``(L, t, a)`` with ``L`` of shape ``(3, 3)`` acting as ``L @ x``, ``t`` of
shape ``(3,)`` and coefficients ``a`` of shape ``(N, 3)`` attached to the
control points ``c`` of shape ``(N, 3)``:

    f(x) = L @ x + t + sum_i a_i * (-|x - c_i|)

Everything is float64.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import sys
import time
from dataclasses import dataclass

import numpy as np

# Default TPS-RPM parameters (those of rapprentice's tps_rpm_bij).
DEFAULT_ROT = (1e-4, 1e-4, 1e-1)

# Relative singular-value threshold used to decide the rank of the
# constraint matrix when computing its null space.
RANK_RTOL = 1e-10


# ---------------------------------------------------------------------------
# Thin-plate spline
# ---------------------------------------------------------------------------


@dataclass
class Tps:
    """A 3-D thin-plate spline.

    Attributes:
        linear: ``(3, 3)`` matrix ``L``, applied as ``L @ x``.
        translation: ``(3,)`` vector ``t``.
        coefficients: ``(N, 3)`` kernel weights ``a``.
        control_points: ``(N, 3)`` kernel centres ``c``.
    """

    linear: np.ndarray
    translation: np.ndarray
    coefficients: np.ndarray
    control_points: np.ndarray

    def __call__(self, x: np.ndarray) -> np.ndarray:
        """Evaluate at ``x`` of shape ``(M, 3)``; returns ``(M, 3)``."""
        return tps_eval(x, self.linear, self.translation, self.coefficients, self.control_points)

    def to_json(self) -> dict:
        """Nested-list representation used by the fixtures."""
        return {
            "control_points": self.control_points.tolist(),
            "coefficients": self.coefficients.tolist(),
            "linear": self.linear.tolist(),
            "translation": self.translation.tolist(),
        }


def pairwise_distances(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Euclidean distances between rows.

    Args:
        a: ``(N, D)``.
        b: ``(M, D)``.

    Returns:
        ``(N, M)`` array with ``d[i, j] = |a_i - b_j|``.
    """
    diff = a[:, None, :] - b[None, :, :]
    return np.sqrt(np.sum(diff * diff, axis=-1))


def tps_kernel(x: np.ndarray, c: np.ndarray) -> np.ndarray:
    """TPS kernel matrix ``K[i, j] = -|x_i - c_j|``.

    Args:
        x: ``(M, 3)`` evaluation points.
        c: ``(N, 3)`` control points.

    Returns:
        ``(M, N)`` kernel matrix.
    """
    return -pairwise_distances(x, c)


def tps_eval(
    x: np.ndarray, linear: np.ndarray, translation: np.ndarray, coefficients: np.ndarray, control_points: np.ndarray
) -> np.ndarray:
    """Evaluate ``f(x) = L x + t + sum_i a_i (-|x - c_i|)``.

    Args:
        x: ``(M, 3)`` evaluation points.
        linear: ``(3, 3)`` matrix ``L``.
        translation: ``(3,)`` vector ``t``.
        coefficients: ``(N, 3)`` coefficients ``a``.
        control_points: ``(N, 3)`` control points ``c``.

    Returns:
        ``(M, 3)`` warped points.
    """
    return x @ linear.T + translation[None, :] + tps_kernel(x, control_points) @ coefficients


def bending_cost(a: np.ndarray, x: np.ndarray) -> float:
    """Bending energy ``sum_g a[:, g]^T K a[:, g]`` with ``K = tps_kernel(x, x)``.

    Args:
        a: ``(N, 3)`` coefficients.
        x: ``(N, 3)`` control points.

    Returns:
        Scalar bending cost (non-negative when ``sum_i a_i = 0``).
    """
    k = tps_kernel(x, x)
    return float(np.sum(a * (k @ a)))


def null_space(a: np.ndarray, rtol: float = RANK_RTOL) -> np.ndarray:
    """Orthonormal basis of the null space of ``a`` via SVD.

    Singular values greater than ``rtol * s_max`` count towards the rank.

    Args:
        a: ``(R, C)`` matrix.
        rtol: relative rank tolerance.

    Returns:
        ``(C, C - rank)`` matrix whose columns span ``{z : a z = 0}``.
    """
    _, s, vt = np.linalg.svd(a, full_matrices=True)
    rank = int(np.sum(s > rtol * s[0])) if s.size and s[0] > 0 else 0
    return vt[rank:].T


def tps_system(
    x: np.ndarray, y: np.ndarray, bend: float, rot: np.ndarray, w: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Quadratic program of the TPS fit (rll/lfd ``tps_fit3`` formulation).

    Unknowns ``theta = [t; B; a]`` of shape ``(N+4, 3)`` with ``B = L^T``.
    The objective is ``0.5 theta^T H theta + f^T theta`` (per output
    column, ``H`` shared) subject to ``A theta = 0``.

    Args:
        x: ``(N, 3)`` source points (also the control points).
        y: ``(N, 3)`` targets.
        bend: bending regulariser.
        rot: ``(3,)`` per-input-axis penalties on ``B - I``.
        w: ``(N,)`` non-negative point weights.

    Returns:
        ``(H, f, A)`` of shapes ``(N+4, N+4)``, ``(N+4, 3)``, ``(4, N+4)``.
    """
    n = x.shape[0]
    k = tps_kernel(x, x)
    q = np.hstack([np.ones((n, 1)), x, k])  # (N, N+4)
    wq = w[:, None] * q
    h = q.T @ wq
    h[4:, 4:] += bend * k
    h[1:4, 1:4] += np.diag(rot)
    f = -wq.T @ y
    f[1:4, 0:3] -= np.diag(rot)
    p = np.hstack([np.ones((n, 1)), x])  # (N, 4)
    a = np.hstack([np.zeros((4, 4)), p.T])  # (4, N+4)
    return h, f, a


def tps_fit3(
    x: np.ndarray, y: np.ndarray, bend: float, rot, w: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Weighted, regularised TPS fit.

    Minimises
        sum_i w_i |f(x_i) - y_i|^2 + bend * sum_g a[:, g]^T K a[:, g]
        + sum_k rot_k * sum_g (B[k, g] - delta_kg)^2
    subject to ``sum_i a_i = 0`` and ``sum_i a_i x_i^T = 0``, where
    ``B = L^T``. The constraint matrix may be rank deficient (coplanar
    ``x``); the null space is computed with a rank tolerance.

    Args:
        x: ``(N, 3)`` source points, used as control points.
        y: ``(N, 3)`` targets.
        bend: bending regulariser (float).
        rot: ``(3,)`` rotation/scale regulariser per input axis.
        w: ``(N,)`` weights; ones if omitted.

    Returns:
        ``(L, t, a)`` with shapes ``(3, 3)``, ``(3,)``, ``(N, 3)``.
    """
    x = np.asarray(x, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64)
    rot = np.asarray(rot, dtype=np.float64)
    w = np.ones(x.shape[0]) if w is None else np.asarray(w, dtype=np.float64)
    h, f, a_con = tps_system(x, y, bend, rot, w)
    n_a = null_space(a_con)  # (N+4, N+4-rank)
    z = np.linalg.solve(n_a.T @ h @ n_a, -n_a.T @ f)
    theta = n_a @ z  # (N+4, 3)
    t = theta[0].copy()
    b = theta[1:4]
    a = theta[4:].copy()
    return b.T.copy(), t, a


# ---------------------------------------------------------------------------
# Sinkhorn balancing and normalisation
# ---------------------------------------------------------------------------


def balance_full(prob: np.ndarray, n_iter: int, p: float, outlier_frac: float) -> np.ndarray:
    """Sinkhorn balancing with an outlier row/column (rapprentice ``balance_matrix3``).

    Args:
        prob: ``(N, M)`` non-negative affinities.
        n_iter: number of (column, row) scaling rounds.
        p: outlier affinity.
        outlier_frac: mass of the outlier row/column relative to the
            other side's size.

    Returns:
        The scaled ``(N+1, M+1)`` matrix, outlier row/column included.
        The row update comes last, so rows sum exactly to ``a_N``.
    """
    n, m = prob.shape
    prob_nm = np.empty((n + 1, m + 1))
    prob_nm[:n, :m] = prob
    prob_nm[:n, m] = p
    prob_nm[n, :m] = p
    prob_nm[n, m] = p * math.sqrt(n * m)
    a_n = np.ones(n + 1)
    a_n[n] = m * outlier_frac
    b_m = np.ones(m + 1)
    b_m[m] = n * outlier_frac
    r = np.ones(n + 1)
    c = np.ones(m + 1)
    for _ in range(n_iter):
        c = b_m / (r @ prob_nm)
        r = a_n / (prob_nm @ c)
    return r[:, None] * prob_nm * c[None, :]


def balance(prob: np.ndarray, n_iter: int, p: float, outlier_frac: float) -> np.ndarray:
    """Sinkhorn balancing; the ``(N, M)`` inlier block of ``balance_full``.

    Args:
        prob: ``(N, M)`` non-negative affinities.
        n_iter: number of scaling rounds.
        p: outlier affinity.
        outlier_frac: outlier mass fraction.

    Returns:
        ``(N, M)`` soft correspondence matrix.
    """
    n, m = prob.shape
    return balance_full(prob, n_iter, p, outlier_frac)[:n, :m]


def unit_boxify(x: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    """Normalise a cloud to the unit box (rapprentice ``unit_boxify``).

    Args:
        x: ``(N, 3)`` cloud.

    Returns:
        ``(x', c, s)``: ``x' = (x - c) / s`` of shape ``(N, 3)``, centre
        ``c = (min + max) / 2`` of shape ``(3,)``, scale
        ``s = max_k (max_k - min_k)`` (float).
    """
    lo = x.min(axis=0)
    hi = x.max(axis=0)
    c = (lo + hi) / 2.0
    s = float(np.max(hi - lo))
    return (x - c[None, :]) / s, c, s


def to_metric(tps: Tps, src_points: np.ndarray, src_c, src_s, dst_c, dst_s) -> Tps:
    """Express a TPS fitted between two normalised frames in metric units.

    With ``u = (x - src_c) / src_s`` and ``f_metric(x) = dst_s * f(u) + dst_c``,
    the result is again a TPS whose control points are the metric points.

    Args:
        tps: TPS in the normalised frame.
        src_points: ``(N, 3)`` metric control points.
        src_c, src_s: source normalisation centre ``(3,)`` and scale.
        dst_c, dst_s: target normalisation centre ``(3,)`` and scale.

    Returns:
        The metric TPS.
    """
    ratio = dst_s / src_s
    linear = ratio * tps.linear
    translation = dst_s * tps.translation + dst_c - linear @ src_c
    return Tps(linear, translation, ratio * tps.coefficients, np.array(src_points, dtype=np.float64))


# ---------------------------------------------------------------------------
# TPS-RPM
# ---------------------------------------------------------------------------


@dataclass
class RpmResult:
    """Output of ``tps_rpm_bij``.

    Attributes:
        f, g: forward (x -> y) and inverse (y -> x) warps in the normalised
            frame (control points x' resp. y').
        f_metric, g_metric: the same warps in metric units (control points
            x resp. y).
        bending_f, bending_g: bending costs in the normalised frame.
        corr: ``(N, M)`` final soft correspondence (after ``+ 1e-9``).
    """

    f: Tps
    g: Tps
    f_metric: Tps
    g_metric: Tps
    bending_f: float
    bending_g: float
    corr: np.ndarray


def tps_rpm_bij(
    x: np.ndarray,
    y: np.ndarray,
    n_iter: int = 20,
    reg_init: float = 0.1,
    reg_final: float = 0.001,
    rad_init: float = 0.1,
    rad_final: float = 0.005,
    rot=DEFAULT_ROT,
    outlier_prior: float = 0.1,
    outlier_frac: float = 0.2,
    sinkhorn_iters: int = 10,
    prior: np.ndarray | None = None,
) -> RpmResult:
    """Bidirectional TPS-RPM (rapprentice ``tps_rpm_bij``).

    Args:
        x: ``(N, 3)`` source cloud (metric).
        y: ``(M, 3)`` target cloud (metric).
        n_iter: annealing steps.
        reg_init, reg_final: bending regulariser, log-spaced.
        rad_init, rad_final: correspondence temperature, log-spaced.
        rot: ``(3,)`` rotation regulariser.
        outlier_prior: Sinkhorn outlier affinity.
        outlier_frac: Sinkhorn outlier mass fraction.
        sinkhorn_iters: Sinkhorn rounds per annealing step.
        prior: optional ``(N, M)`` multiplicative prior on the affinities.

    Returns:
        An ``RpmResult``.
    """
    x = np.asarray(x, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64)
    rot = np.asarray(rot, dtype=np.float64)
    xn, cx, sx = unit_boxify(x)
    yn, cy, sy = unit_boxify(y)

    regs = np.geomspace(reg_init, reg_final, n_iter)
    rads = np.geomspace(rad_init, rad_final, n_iter)

    # Initial warps: pure translations aligning the per-axis medians.
    t0 = np.median(yn, axis=0) - np.median(xn, axis=0)
    f = Tps(np.eye(3), t0.copy(), np.zeros_like(xn), xn)
    g = Tps(np.eye(3), -t0, np.zeros_like(yn), yn)

    corr = np.zeros((x.shape[0], y.shape[0]))
    for i in range(n_iter):
        xw = f(xn)
        yw = g(yn)
        fwd = pairwise_distances(xw, yn)
        inv = pairwise_distances(xn, yw)
        prob = np.exp(-(fwd + inv) / (2.0 * rads[i]))
        if prior is not None:
            prob = prob * prior
        corr = balance(prob, sinkhorn_iters, outlier_prior, outlier_frac)
        corr = corr + 1e-9
        w_n = corr.sum(axis=1)
        w_m = corr.sum(axis=0)
        xtarg = (corr @ yn) / w_n[:, None]
        ytarg = (corr.T @ xn) / w_m[:, None]
        f = Tps(*tps_fit3(xn, xtarg, float(regs[i]), rot, w_n), xn)
        g = Tps(*tps_fit3(yn, ytarg, float(regs[i]), rot, w_m), yn)

    return RpmResult(
        f=f,
        g=g,
        f_metric=to_metric(f, x, cx, sx, cy, sy),
        g_metric=to_metric(g, y, cy, sy, cx, sx),
        bending_f=bending_cost(f.coefficients, xn),
        bending_g=bending_cost(g.coefficients, yn),
        corr=corr,
    )


# ---------------------------------------------------------------------------
# Synthetic data
# ---------------------------------------------------------------------------


def _resample_polyline(dense: np.ndarray, n: int, start: float, stop: float) -> np.ndarray:
    """Points equally spaced in arc length along a dense polyline.

    Args:
        dense: ``(K, 3)`` polyline.
        n: number of samples.
        start, stop: arc-length fractions in ``[0, 1]`` of the first and last sample.

    Returns:
        ``(n, 3)`` samples.
    """
    seg = np.linalg.norm(np.diff(dense, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    targets = np.linspace(start, stop, n) * s[-1]
    return np.stack([np.interp(targets, s, dense[:, k]) for k in range(3)], axis=1)


def make_rope_pair(
    rng: np.random.Generator, n_src: int = 60, n_tgt: int = 55, spacing: float = 0.015
) -> tuple[np.ndarray, np.ndarray]:
    """A rope-like S-curve on a table and a deformed, translated copy.

    The source has ``n_src`` points about ``spacing`` apart at z = 0.75.
    The target is the same rope, smoothly bent and rotated by a few
    degrees, shifted by about (0.3, -0.2, 0), and resampled with
    ``n_tgt`` points over a slightly shifted arc-length window, so points
    do not correspond one to one. Both get 2 mm Gaussian noise.

    Args:
        rng: random generator.
        n_src: source point count.
        n_tgt: target point count.
        spacing: nominal source spacing in metres.

    Returns:
        ``(x, y)`` of shapes ``(n_src, 3)`` and ``(n_tgt, 3)``.
    """
    u = np.linspace(0.0, 1.0, 2001)
    dense = np.stack([0.7 * u, 0.15 * np.sin(2.0 * np.pi * u), np.zeros_like(u)], axis=1)
    length = float(np.sum(np.linalg.norm(np.diff(dense, axis=0), axis=1)))
    dense *= (n_src - 1) * spacing / length  # rope length = (n_src - 1) * spacing
    dense += np.array([0.3, 0.0, 0.75])  # lying on the table

    # Smooth deformation of the centreline: rotation about the rope's
    # middle, a gentle lateral bow along the rope, then a translation.
    mid = dense[len(dense) // 2]
    ang = np.deg2rad(8.0)
    rz = np.array([[np.cos(ang), -np.sin(ang), 0.0], [np.sin(ang), np.cos(ang), 0.0], [0.0, 0.0, 1.0]])
    moved = (dense - mid) @ rz.T + mid
    bow = 0.04 * np.sin(np.pi * u)
    moved[:, 0] += -0.5 * bow
    moved[:, 1] += bow
    moved += np.array([0.3, -0.2, 0.0])

    x = _resample_polyline(dense, n_src, 0.0, 1.0)
    y = _resample_polyline(moved, n_tgt, 0.01, 0.995)
    x += rng.normal(scale=0.002, size=x.shape)
    y += rng.normal(scale=0.002, size=y.shape)
    return x, y


def make_sheet_pair(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """A 0.4 m towel-like sheet and a bent, rotated copy.

    The source is a 7x7 grid at z = 0.8 exactly (coplanar; 1 mm in-plane
    jitter). The target samples the same sheet on a 6x8 grid, bent into a
    gentle hump along one side (up to 6 cm), rotated 15 degrees about z
    around the sheet centre, and shifted.

    Args:
        rng: random generator.

    Returns:
        ``(x, y)`` of shapes ``(49, 3)`` and ``(48, 3)``.
    """
    side = 0.4
    origin = np.array([0.3, -0.2, 0.8])
    gu, gv = np.meshgrid(np.linspace(0.0, side, 7), np.linspace(0.0, side, 7), indexing="ij")
    x = np.stack([gu.ravel(), gv.ravel(), np.zeros(gu.size)], axis=1) + origin
    x[:, :2] += rng.normal(scale=0.001, size=(x.shape[0], 2))

    tu, tv = np.meshgrid(np.linspace(0.0, side, 6), np.linspace(0.0, side, 8), indexing="ij")
    tu = tu.ravel()
    tv = tv.ravel()
    # Bend: arc the sheet along u (height up to 6 cm), foreshortening u a little.
    height = 0.06 * np.sin(np.pi * tu / side)
    u_eff = side / 2 + (tu - side / 2) * 0.95
    local = np.stack([u_eff - side / 2, tv - side / 2, height], axis=1)
    ang = np.deg2rad(15.0)
    rz = np.array([[np.cos(ang), -np.sin(ang), 0.0], [np.sin(ang), np.cos(ang), 0.0], [0.0, 0.0, 1.0]])
    centre = origin + np.array([side / 2, side / 2, 0.0])
    y = local @ rz.T + centre + np.array([0.05, 0.1, 0.0])
    y += rng.normal(scale=0.001, size=y.shape)
    return x, y


def rope_class_probs(rng: np.random.Generator, n: int, end_frac: float = 0.1) -> np.ndarray:
    """Soft 4-class labels along a rope: class 0 near the ends, class 2 elsewhere.

    Args:
        rng: random generator.
        n: number of points (ordered along the rope).
        end_frac: fraction of the rope, at each end, labelled class 0.

    Returns:
        ``(n, 4)`` probability vectors (one-hot + 0.1 uniform noise, normalised).
    """
    pos = np.linspace(0.0, 1.0, n)
    labels = np.where((pos < end_frac) | (pos > 1.0 - end_frac), 0, 2)
    p = np.eye(4)[labels] + 0.1 * rng.random((n, 4))
    return p / p.sum(axis=1, keepdims=True)


def histogram_prior(px: np.ndarray, py: np.ndarray, beta: float = 10.0) -> np.ndarray:
    """Prior ``exp(beta * (s_ij - 1))`` with ``s_ij = sum_c min(px_ic, py_jc)``.

    Paper eq. 7 defines the prior up to a constant factor; lfd takes the factor that
    makes identical label distributions leave an affinity unchanged (``pi = 1``).

    Args:
        px: ``(N, C)`` class probabilities of the source.
        py: ``(M, C)`` class probabilities of the target.
        beta: sharpness.

    Returns:
        ``(N, M)`` prior.
    """
    s = np.minimum(px[:, None, :], py[None, :, :]).sum(axis=-1)
    return np.exp(beta * (s - 1.0))


# ---------------------------------------------------------------------------
# Fixtures
# ---------------------------------------------------------------------------


def _fit_case(name: str, x: np.ndarray, y: np.ndarray, w: np.ndarray, bend: float, rot) -> dict:
    """Fit a TPS and package it as a fixture case."""
    lin, t, a = tps_fit3(x, y, bend, rot, w)
    return {
        "name": name,
        "x": x.tolist(),
        "y": y.tolist(),
        "w": w.tolist(),
        "bend": float(bend),
        "rot": [float(r) for r in rot],
        "linear": lin.tolist(),
        "translation": t.tolist(),
        "coefficients": a.tolist(),
        "bending_cost": bending_cost(a, x),
    }


def _smooth_map(x: np.ndarray) -> np.ndarray:
    """A smooth nonlinear map of ``(N, 3)`` points in roughly the unit cube."""
    return np.stack(
        [
            x[:, 0] + 0.1 * np.sin(2.0 * x[:, 1]) + 0.05,
            x[:, 1] + 0.1 * x[:, 0] * x[:, 2] - 0.03,
            x[:, 2] + 0.08 * np.cos(1.5 * x[:, 0]) + 0.02 * x[:, 1],
        ],
        axis=1,
    )


def tps_fit_cases() -> list[dict]:
    """The four ``tps_fit.json`` cases (deterministic)."""
    cases = []

    rng = np.random.default_rng(1)
    x = rng.random((40, 3))
    y = _smooth_map(x) + rng.normal(scale=0.01, size=x.shape)
    cases.append(_fit_case("random3d", x, y, np.ones(40), 0.01, (1e-4, 1e-4, 1e-1)))

    rng = np.random.default_rng(2)
    x = rng.random((50, 3))
    y = _smooth_map(x) + rng.normal(scale=0.01, size=x.shape)
    w = rng.uniform(0.05, 1.0, size=50)
    cases.append(_fit_case("weighted", x, y, w, 0.05, (1e-3, 1e-3, 1e-3)))

    rng = np.random.default_rng(3)
    xy = rng.random((40, 2))
    x = np.column_stack([xy, np.full(40, 0.7)])
    bent_z = 0.7 + 0.15 * np.sin(np.pi * xy[:, 0]) * np.cos(0.5 * np.pi * xy[:, 1])
    y = np.column_stack([xy[:, 0] * 0.95 + 0.02, xy[:, 1] + 0.05 * xy[:, 0], bent_z])
    y += rng.normal(scale=0.005, size=y.shape)
    cases.append(_fit_case("flat", x, y, np.ones(40), 0.01, (1e-4, 1e-4, 1e-1)))

    rng = np.random.default_rng(4)
    x = rng.random((30, 3))
    y = _smooth_map(x) + rng.normal(scale=0.02, size=x.shape)
    cases.append(_fit_case("stiff", x, y, np.ones(30), 10.0, (0.1, 0.1, 0.1)))
    return cases


def _rpm_params() -> dict:
    """Default TPS-RPM parameters as stored in the fixtures."""
    return {
        "n_iter": 20,
        "reg_init": 0.1,
        "reg_final": 0.001,
        "rad_init": 0.1,
        "rad_final": 0.005,
        "rot": list(DEFAULT_ROT),
        "outlier_prior": 0.1,
        "outlier_frac": 0.2,
        "sinkhorn_iters": 10,
    }


def _rpm_case(name: str, x: np.ndarray, y: np.ndarray, labels: tuple[np.ndarray, np.ndarray] | None) -> dict:
    """Run TPS-RPM (with the histogram-intersection prior, beta 10, when labels are
    given) and package it as a fixture case."""
    params = _rpm_params()
    prior = None if labels is None else histogram_prior(labels[0], labels[1], beta=10.0)
    res = tps_rpm_bij(x, y, prior=prior, **params)
    return {
        "name": name,
        "x": x.tolist(),
        "y": y.tolist(),
        "params": params,
        "beta": None if labels is None else 10.0,
        "x_labels": None if labels is None else labels[0].tolist(),
        "y_labels": None if labels is None else labels[1].tolist(),
        "bending_f": res.bending_f,
        "bending_g": res.bending_g,
        "f": res.f_metric.to_json(),
        "g": res.g_metric.to_json(),
    }


def tps_rpm_cases() -> list[dict]:
    """The three ``tps_rpm.json`` cases (deterministic)."""
    rng = np.random.default_rng(10)
    rope_x, rope_y = make_rope_pair(rng, 60, 55)
    rng = np.random.default_rng(11)
    sheet_x, sheet_y = make_sheet_pair(rng)
    rng = np.random.default_rng(12)
    labels = (rope_class_probs(rng, 60), rope_class_probs(rng, 55))
    return [
        _rpm_case("rope", rope_x, rope_y, None),
        _rpm_case("sheet", sheet_x, sheet_y, None),
        _rpm_case("rope_prior", rope_x, rope_y, labels),
    ]


def write_fixtures(outdir: str) -> None:
    """Write ``tps_fit.json`` and ``tps_rpm.json`` into ``outdir``."""
    os.makedirs(outdir, exist_ok=True)
    for fname, cases in (("tps_fit.json", tps_fit_cases()), ("tps_rpm.json", tps_rpm_cases())):
        path = os.path.join(outdir, fname)
        with open(path, "w") as fh:
            json.dump({"cases": cases}, fh, separators=(",", ":"))
            fh.write("\n")
        print(f"wrote {path} ({os.path.getsize(path)} bytes)")


# ---------------------------------------------------------------------------
# Timing
# ---------------------------------------------------------------------------


def bench(points: list[int], pairs: int | None) -> None:
    """Print the median wall time of ``tps_rpm_bij`` (20 iterations) per size.

    Args:
        points: point counts; source and target both get this many points.
        pairs: number of random pairs per size (default 5 up to 100 points, else 2).
    """
    for n in points:
        p = pairs if pairs is not None else (5 if n <= 100 else 2)
        times = []
        for k in range(p):
            x, y = make_rope_pair(np.random.default_rng(1000 + k), n, n)
            t0 = time.perf_counter()
            tps_rpm_bij(x, y, n_iter=20)
            times.append(time.perf_counter() - t0)
        print(f"points={n} ms_per_pair={1e3 * statistics.median(times):.1f}")


# ---------------------------------------------------------------------------
# Self test
# ---------------------------------------------------------------------------


def selftest() -> int:
    """Sanity checks of this implementation; returns a process exit code."""
    failures = []

    def check(name: str, ok: bool, detail: str) -> None:
        print(f"{'ok  ' if ok else 'FAIL'} {name}: {detail}")
        if not ok:
            failures.append(name)

    rng = np.random.default_rng(123)

    # 1. Affine maps are reproduced exactly (zero bending energy).
    x = rng.random((30, 3))
    amat = np.eye(3) + 0.1 * rng.normal(size=(3, 3))
    bvec = rng.normal(size=3)
    y = x @ amat.T + bvec
    lin, t, a = tps_fit3(x, y, 1e-6, (0.0, 0.0, 0.0), np.ones(30))
    err = max(np.abs(lin - amat).max(), np.abs(t - bvec).max())
    bc = bending_cost(a, x)
    check("affine recovery", err < 1e-6 and abs(bc) < 1e-8, f"max err {err:.2e}, bending {bc:.2e}")

    # 2. Affine constraints P^T a = 0, generic and coplanar control points.
    for case in tps_fit_cases():
        xc = np.array(case["x"])
        ac = np.array(case["coefficients"])
        pmat = np.hstack([np.ones((xc.shape[0], 1)), xc])
        viol = np.abs(pmat.T @ ac).max()
        check(f"constraint P^T a = 0 ({case['name']})", viol < 1e-10, f"max |P^T a| {viol:.2e}")
        bc = case["bending_cost"]
        check(f"bending cost >= 0 ({case['name']})", bc >= -1e-12, f"{bc:.6e}")

    # 3. Null-space solution equals the full KKT solution where that is non-singular.
    xk = rng.random((25, 3))
    yk = _smooth_map(xk)
    wk = rng.uniform(0.1, 1.0, 25)
    rotk = np.array([1e-3, 2e-3, 3e-3])
    h, f, acon = tps_system(xk, yk, 0.02, rotk, wk)
    kkt = np.block([[h, acon.T], [acon, np.zeros((4, 4))]])
    sol = np.linalg.solve(kkt, np.vstack([-f, np.zeros((4, 3))]))[: h.shape[0]]
    lin, t, a = tps_fit3(xk, yk, 0.02, rotk, wk)
    err = max(np.abs(sol[0] - t).max(), np.abs(sol[1:4].T - lin).max(), np.abs(sol[4:] - a).max())
    check("null space vs KKT", err < 1e-9, f"max diff {err:.2e}")

    # 4. Coplanar control points: the constraint matrix has rank 3.
    xf = np.column_stack([rng.random((20, 2)), np.full(20, 0.7)])
    _, _, acon = tps_system(xf, xf, 0.01, np.array(DEFAULT_ROT), np.ones(20))
    nsp = null_space(acon)
    check("coplanar rank", nsp.shape[1] == 20 + 4 - 3, f"null space dim {nsp.shape[1]} (expect 21)")

    # 5. Sinkhorn marginals (square problem, so both marginals can be met).
    n = m = 30
    prob = np.exp(-3.0 * rng.random((n, m)))
    full = balance_full(prob, 200, 0.1, 0.2)
    row_err = np.abs(full[:n].sum(axis=1) - 1.0).max()
    col_err = np.abs(full[:, :m].sum(axis=0) - 1.0).max()
    check("sinkhorn rows (inliers + outlier col)", row_err < 1e-8, f"max err {row_err:.2e}")
    check("sinkhorn cols (inliers + outlier row)", col_err < 1e-8, f"max err {col_err:.2e}")

    # 6. TPS-RPM on the rope: the metric warp brings x onto y, and the
    #    metric TPS agrees with the normalised one mapped through the frames.
    x, y = make_rope_pair(np.random.default_rng(10), 60, 55)
    res = tps_rpm_bij(x, y)
    fx = res.f_metric(x)
    nn = pairwise_distances(fx, y).min(axis=1)
    check("rpm rope forward fit", np.median(nn) < 0.01, f"median NN distance {np.median(nn) * 1e3:.2f} mm")
    gy = res.g_metric(y)
    nn = pairwise_distances(gy, x).min(axis=1)
    check("rpm rope inverse fit", np.median(nn) < 0.01, f"median NN distance {np.median(nn) * 1e3:.2f} mm")
    xn, cx, sx = unit_boxify(x)
    yn, cy, sy = unit_boxify(y)
    direct = sy * res.f(xn) + cy
    err = np.abs(direct - fx).max()
    check("metric frame consistency", err < 1e-12, f"max diff {err:.2e}")

    print("selftest " + ("passed" if not failures else f"FAILED: {', '.join(failures)}"))
    return 0 if not failures else 1


# ---------------------------------------------------------------------------
# Command line
# ---------------------------------------------------------------------------


def main(argv: list[str] | None = None) -> int:
    """Command-line entry point."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="cmd", required=True)
    p_fix = sub.add_parser("fixtures", help="write tps_fit.json and tps_rpm.json")
    p_fix.add_argument("outdir")
    p_bench = sub.add_parser("bench", help="time tps_rpm_bij")
    p_bench.add_argument("--points", type=int, nargs="+", default=[60, 150])
    p_bench.add_argument("--pairs", type=int, default=None)
    sub.add_parser("selftest", help="run sanity checks")
    args = parser.parse_args(argv)

    if args.cmd == "fixtures":
        write_fixtures(args.outdir)
        return 0
    if args.cmd == "bench":
        bench(args.points, args.pairs)
        return 0
    return selftest()


if __name__ == "__main__":
    sys.exit(main())
