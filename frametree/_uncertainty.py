"""Uncertain rigid transforms: 6×6 covariances carried through products and inverses.

numpy only; knows nothing of frames. The convention is pytransform3d's ``uncertainty``
module's (global, or *left*, perturbation, after Barfoot & Furgale 2014): a transform
``T`` with mean ``T̄`` and covariance ``Σ`` is

    T = exp(ξ) T̄,    ξ = (ω, v) ~ N(0, Σ),

``ξ`` in exponential coordinates, rotation first then translation (the order of
``Transform.exp``/``log``), in the axes of the parent frame (the frame ``T`` maps into).
Barfoot's book writes ``ξ = (ρ, φ)``, translation first: the same ``Σ`` with its 3×3
blocks swapped.

With the adjoint ``Ad_T = [[R, 0], [[t]× R, R]]`` (``T exp(ξ) T⁻¹ = exp(Ad_T ξ)``):

* product, independent factors: ``T₁T₂ = exp(ξ₁) exp(Ad_{T̄₁} ξ₂) T̄₁T̄₂``, so to first order
  ``Σ = Σ₁ + Ad_{T̄₁} Σ₂ Ad_{T̄₁}ᵀ``; ``fourth`` adds Barfoot & Furgale's fourth-order terms
  (their eq. 55-57, as ``concat_globally_uncertain_transforms`` does);
* inverse: ``T⁻¹ = exp(−Ad_{T̄⁻¹} ξ) T̄⁻¹`` exactly, so ``Σ' = Ad_{T̄⁻¹} Σ Ad_{T̄⁻¹}ᵀ``;
* fusion of K estimates of one pose: Gauss-Newton on ``Σₖ ½ eₖᵀ Σₖ⁻¹ eₖ`` with
  ``eₖ = log(T T̄ₖ⁻¹)``, through SE(3)'s inverse left Jacobian (Barfoot & Furgale, sec. IV).

Every function takes stacks: dual quaternions ``(..., 8)``, covariances ``(..., 6, 6)``.
"""

from __future__ import annotations

import numpy as np

from . import _quaternion as q

__all__ = ["adjoint", "compound", "fuse", "invert", "ORDERS"]

#: How far a product's covariance is expanded: ``"first"`` (Σ₁ + Ad Σ₂ Adᵀ) or ``"fourth"``.
ORDERS = ("first", "fourth")


def _skew(v: np.ndarray) -> np.ndarray:
    """``[v]×`` (..., 3, 3) of vectors (..., 3)."""
    out = np.zeros(v.shape[:-1] + (3, 3))
    out[..., 0, 1], out[..., 0, 2] = -v[..., 2], v[..., 1]
    out[..., 1, 0], out[..., 1, 2] = v[..., 2], -v[..., 0]
    out[..., 2, 0], out[..., 2, 1] = -v[..., 1], v[..., 0]
    return out


def adjoint(dq: np.ndarray) -> np.ndarray:
    """``Ad_T = [[R, 0], [[t]× R, R]]`` (..., 6, 6) of unit dual quaternions (..., 8), for ``(ω, v)``."""
    rot = q.quat_to_matrix(dq[..., :4])
    out = np.zeros(dq.shape[:-1] + (6, 6))
    out[..., :3, :3] = rot
    out[..., 3:, 3:] = rot
    out[..., 3:, :3] = _skew(q.dq_translation(dq)) @ rot
    return out


def _sandwich(ad: np.ndarray, cov: np.ndarray) -> np.ndarray:
    """``Ad Σ Adᵀ``."""
    return ad @ cov @ np.swapaxes(ad, -1, -2)


def invert(dq: np.ndarray, cov: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(T̄⁻¹, Ad_{T̄⁻¹} Σ Ad_{T̄⁻¹}ᵀ)``: the inverse of an uncertain transform (exact)."""
    inverse = q.dqconj(dq)
    return inverse, _sandwich(adjoint(inverse), cov)


def compound(dq1: np.ndarray, cov1: np.ndarray, dq2: np.ndarray, cov2: np.ndarray,
             order: str = "first") -> tuple[np.ndarray, np.ndarray]:
    """``(T̄₁T̄₂, Σ)``: the product ``T₁ T₂`` of independent uncertain transforms."""
    moved = _sandwich(adjoint(dq1), cov2)
    cov = cov1 + moved
    if order == "fourth":
        cov = cov + _fourth_order(cov1, moved)
    return q.dqmul(dq1, dq2), cov


def _swap(cov: np.ndarray) -> np.ndarray:
    """A covariance between ``(ω, v)`` and Barfoot's ``(ρ, φ)`` order (its own inverse)."""
    return np.concatenate([np.concatenate([cov[..., 3:, 3:], cov[..., 3:, :3]], axis=-1),
                           np.concatenate([cov[..., :3, 3:], cov[..., :3, :3]], axis=-1)], axis=-2)


def _op1(a: np.ndarray) -> np.ndarray:
    """Barfoot's ``⟨⟨A⟩⟩ = −tr(A) 1 + A``."""
    return a - np.trace(a, axis1=-2, axis2=-1)[..., None, None] * np.eye(3)


def _op2(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Barfoot's ``⟨⟨A, B⟩⟩ = ⟨⟨A⟩⟩⟨⟨B⟩⟩ + ⟨⟨BA⟩⟩``."""
    return _op1(a) @ _op1(b) + _op1(b @ a)


def _fourth_order(cov1: np.ndarray, cov2: np.ndarray) -> np.ndarray:
    """The fourth-order terms of ``Σ₁ ⊕ Σ₂'`` (``Σ₂'`` already moved by ``Ad_{T̄₁}``), Barfoot & Furgale
    (2014) eq. 55-57, worked in their ``(ρ, φ)`` order."""
    c1, c2 = _swap(cov1), _swap(cov2)
    zero = np.zeros(c1.shape[:-2] + (3, 3))

    def blocks(c: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return c[..., :3, :3], c[..., :3, 3:], c[..., 3:, 3:]  # ρρ, ρφ, φφ

    def a_of(c: np.ndarray) -> np.ndarray:
        _, rp, pp = blocks(c)
        top = np.concatenate([_op1(pp), _op1(rp + np.swapaxes(rp, -1, -2))], axis=-1)
        return np.concatenate([top, np.concatenate([zero, _op1(pp)], axis=-1)], axis=-2)

    rr1, rp1, pp1 = blocks(c1)
    rr2, rp2, pp2 = blocks(c2)
    t = np.swapaxes
    b11 = _op2(pp1, rr2) + _op2(t(rp1, -1, -2), rp2) + _op2(rp1, t(rp2, -1, -2)) + _op2(rr1, pp2)
    b12 = _op2(pp1, t(rp2, -1, -2)) + _op2(t(rp1, -1, -2), pp2)
    b22 = _op2(pp1, pp2)
    big_b = np.concatenate([np.concatenate([b11, b12], axis=-1),
                            np.concatenate([t(b12, -1, -2), b22], axis=-1)], axis=-2)
    a1, a2 = a_of(c1), a_of(c2)
    terms = (a1 @ c2 + c2 @ t(a1, -1, -2) + a2 @ c1 + c1 @ t(a2, -1, -2)) / 12.0 + big_b / 4.0
    return _swap(terms)


def _series(phi2: np.ndarray, small: np.ndarray, direct, terms: tuple[float, ...]) -> np.ndarray:
    """``direct(φ)`` where φ² ≥ 0.01, else its series ``Σ terms[k] φ²ᵏ`` (no cancellation)."""
    phi = np.sqrt(np.where(small, 1.0, phi2))
    series = sum(c * phi2**k for k, c in enumerate(terms))
    return np.where(small, series, direct(phi))


def left_jacobian_inv(xi: np.ndarray) -> np.ndarray:
    """SE(3)'s inverse left Jacobian (..., 6, 6) at ``ξ = (ω, v)`` (..., 6), in the ``(ω, v)`` order.

    ``[[J⁻¹, 0], [−J⁻¹ Q J⁻¹, J⁻¹]]`` with SO(3)'s ``J⁻¹ = 1 − ½ ω^ + k ω^ω^``,
    ``k = (1 − (θ/2) cot(θ/2))/θ²``, and Barfoot & Furgale's ``Q(v, ω)`` (their eq. 102).
    """
    w, v = xi[..., :3], xi[..., 3:]
    phi2 = np.sum(w * w, axis=-1)
    small = phi2 < 0.01
    k = _series(phi2, small, lambda t: (1.0 - 0.5 * t / np.tan(0.5 * t)) / t**2, (1 / 12, 1 / 720, 1 / 30240))
    c1 = _series(phi2, small, lambda t: (t - np.sin(t)) / t**3, (1 / 6, -1 / 120, 1 / 5040, -1 / 362880))
    c2 = _series(phi2, small, lambda t: (t**2 / 2 + np.cos(t) - 1) / t**4,
                 (1 / 24, -1 / 720, 1 / 40320, -1 / 3628800))
    c3 = _series(phi2, small, lambda t: (t - np.sin(t) - t**3 / 6) / t**5,
                 (-1 / 120, 1 / 5040, -1 / 362880, 1 / 39916800))
    W, V = _skew(w), _skew(v)
    WV, VW, WW = W @ V, V @ W, W @ W
    WVW = WV @ W
    m = (lambda c: c[..., None, None])
    q_mat = (0.5 * V + m(c1) * (WV + VW + WVW) + m(c2) * (WW @ V + VW @ W - 3 * WVW)
             + m(0.5 * (c2 + 3 * c3)) * (WVW @ W + W @ WVW))
    j_inv = np.eye(3) - 0.5 * W + m(k) * WW
    out = np.zeros(xi.shape[:-1] + (6, 6))
    out[..., :3, :3] = j_inv
    out[..., 3:, 3:] = j_inv
    out[..., 3:, :3] = -j_inv @ q_mat @ j_inv
    return out


def fuse(dqs: np.ndarray, covs: np.ndarray, iterations: int = 50) -> tuple[np.ndarray, np.ndarray]:
    """``(T̄, Σ)``: the fusion of K independent estimates ``dqs`` (K, 8) with covariances (K, 6, 6)."""
    info = np.linalg.inv(covs)
    mean = dqs[0]
    lhs = np.zeros((6, 6))
    for _ in range(iterations):
        err = q.se3_log(q.dqmul(mean[None], q.dqconj(dqs)))
        j_inv = left_jacobian_inv(err)
        jt_info = np.swapaxes(j_inv, -1, -2) @ info
        lhs = np.sum(jt_info @ j_inv, axis=0)
        step = np.linalg.solve(-lhs, np.sum(jt_info @ err[..., None], axis=0)[:, 0])
        mean = q.dq_normalize(q.dqmul(q.se3_exp(step), mean))
        if np.max(np.abs(step)) < 1e-13:
            break
    return mean, np.linalg.inv(lhs)
