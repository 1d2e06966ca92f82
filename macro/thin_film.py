"""Thin-film (lubrication) squeeze flow of the tape cross-section between no-slip walls.

Plane flow in a gap h (m) between the roller and the substrate, both no-slip (paper
sec. 1). At a section, the pressure gradient G = −dp/dx (Pa/m) sets a shear stress that
is linear across the gap, τ = G s (s the distance from the mid-plane), with wall
stress τ_w = G h/2. For any law with an inverse γ̇(τ), integrating the velocity twice
gives the flow rate per unit depth:

    q(G) = (2/G²) ∫₀^{τ_w} τ γ̇(τ) dτ      (m²/s),

exact for yield-stress laws too: γ̇ = 0 below τ_y, so the core |s| < τ_y/G is a plug.
q is increasing in G, so the inverse G(q) is a bracketed root.

Squeeze of a strip of half-width W closing at V = −dh/dt: continuity gives q(x) = V x,
so G(x) = G(q = V x), p(x) = ∫ₓ^W G dx′ (p(W) = 0), and the load per unit depth is
F = 2 ∫₀^W G(x) x dx (N/m). For a Newtonian melt F = 8 η V W³/h³. As V → 0, a
yield-stress law needs G ≥ 2 τ_y/h everywhere, hence the load to make the tape flow at
all, F_y = 2 τ_y W²/h: a mean compressive yield stress σ_y = F_y/(2W) = τ_y W/h
that grows with the width and falls with the thickness (paper sec. 3.3).

Units: SI (m, m/s, Pa, N/m).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .laws import LawError, ShearLaw

__all__ = ["flow_rate", "pressure_gradient", "squeeze", "SqueezeState", "yield_load"]

_XG, _WG = np.polynomial.legendre.leggauss(48)


def _check_positive(name, v):
    v = np.asarray(v, dtype=float)
    if not np.all(np.isfinite(v)) or np.any(v <= 0):
        raise LawError(f"{name} must be positive and finite, got {v.ravel()[np.argmax(~np.isfinite(v) | (v <= 0))]!r}")
    return v


def flow_rate(law: ShearLaw, G, h) -> np.ndarray:
    """q(G) per unit depth (m²/s) for pressure gradients ``G`` ≥ 0 (Pa/m) in a gap ``h``
    (m): (2/G²)∫₀^{τ_w} τ γ̇(τ) dτ by 48-point Gauss-Legendre on [τ_y, τ_w] (the
    integrand vanishes below τ_y). Closed forms for the Newtonian law."""
    G = np.asarray(G, dtype=float)
    if not np.all(np.isfinite(G)) or np.any(G < 0):
        raise LawError("pressure gradients must be finite and ≥ 0")
    h = float(_check_positive("the gap h", h))
    tw = G * h / 2
    out = np.zeros_like(G)
    ty = law.tau_y
    flow = tw > ty
    if not np.any(flow):
        return out
    a, b = ty, tw[flow]
    # substitution τ = τ_y + (τ_w − τ_y)(1+ξ)²/4 clusters nodes near the yield point,
    # where γ̇(τ) starts with a power-law singularity for Herschel-Bulkley laws
    xi = (_XG + 1) / 2
    t = a + (b[:, None] - a) * xi[None, :] ** 2
    jac = (b[:, None] - a) * 2 * xi[None, :] / 2
    integrand = t * law.gamma_dot(t) * jac
    out[flow] = 2.0 / G[flow] ** 2 * (integrand @ _WG)
    return out


def pressure_gradient(law: ShearLaw, q, h, *, rtol: float = 1e-12) -> np.ndarray:
    """G(q) (Pa/m), the inverse of :func:`flow_rate` for flow rates q ≥ 0 (m²/s);
    q = 0 gives the yield gradient 2 τ_y/h (the least that makes the gap flow)."""
    q = np.asarray(q, dtype=float)
    if not np.all(np.isfinite(q)) or np.any(q < 0):
        raise LawError("flow rates must be finite and ≥ 0")
    h = float(_check_positive("the gap h", h))
    Gy = 2 * law.tau_y / h
    out = np.full_like(q, Gy)
    pos = q > 0
    if not np.any(pos):
        return out
    qq = q[pos]
    # bracket: from the yield gradient up, doubling
    lo = np.full_like(qq, Gy)
    hi = np.maximum(Gy, 1e-300) * 2 + 1.0
    hi = np.full_like(qq, hi)
    for _ in range(400):
        short = flow_rate(law, hi, h) < qq
        if not short.any():
            break
        lo[short] = hi[short]
        hi[short] *= 4.0
    else:
        raise LawError("could not bracket the pressure gradient (flow rate too large for the law)")
    for _ in range(200):  # bisection, geometric where the bracket spans decades
        mid = np.where(lo > 0, np.sqrt(lo * hi), 0.5 * hi)
        mid = np.where(hi / np.maximum(lo, 1e-300) < 4, 0.5 * (lo + hi), mid)
        f = flow_rate(law, mid, h) < qq
        lo = np.where(f, mid, lo)
        hi = np.where(f, hi, mid)
        if np.all(hi - lo <= rtol * hi):
            break
    out[pos] = 0.5 * (lo + hi)
    return out


@dataclass
class SqueezeState:
    """The thin-film squeeze at one instant (per unit depth).

    Attributes:
        F: load, N/m.
        x: positions from the centre line, m (n,).
        p: pressure, Pa (n,); G: −dp/dx, Pa/m; tau_w: wall shear stress, Pa.
        gamma_dot_w: wall shear rate, 1/s; plug: half-thickness of the unyielded core
            (τ < τ_y), m, h/2 where the whole gap is unyielded.
        mean_pressure: F/(2W), Pa.
    """

    F: float
    x: np.ndarray
    p: np.ndarray
    G: np.ndarray
    tau_w: np.ndarray
    gamma_dot_w: np.ndarray
    plug: np.ndarray
    mean_pressure: float


def squeeze(law: ShearLaw, h: float, W: float, V: float, *, n: int = 200) -> SqueezeState:
    """Load and fields of plane squeeze flow: gap ``h`` (m), half-width ``W`` (m), closing
    speed ``V`` = −dh/dt ≥ 0 (m/s). The integrals over x use ``n`` Gauss-Legendre points
    (the pressure by cumulative quadrature of G on them)."""
    h = float(_check_positive("the gap h", h))
    W = float(_check_positive("the half-width W", W))
    if not (math.isfinite(V) and V >= 0):
        raise LawError(f"the closing speed V must be ≥ 0 and finite, got {V!r}")
    xg, wg = np.polynomial.legendre.leggauss(int(n))
    x = 0.5 * W * (xg + 1)
    wx = 0.5 * W * wg
    G = pressure_gradient(law, V * x, h)
    F = 2.0 * float(np.dot(wx, G * x))
    # p(x) = ∫ₓ^W G: on a fine monotone grid from the Gauss points (trapezoid to W)
    order = np.argsort(x)
    xs, Gs = x[order], G[order]
    xe = np.concatenate([xs, [W]])
    Ge = np.concatenate([Gs, [float(pressure_gradient(law, np.array([V * W]), h)[0])]])
    seg = 0.5 * (Ge[1:] + Ge[:-1]) * np.diff(xe)
    p = np.cumsum(seg[::-1])[::-1]
    tau_w = G * h / 2
    gw = law.gamma_dot(tau_w)
    with np.errstate(divide="ignore", invalid="ignore"):
        plug = np.where(G > 0, np.minimum(law.tau_y / G, h / 2), h / 2)
    return SqueezeState(F=F, x=xs, p=p, G=Gs, tau_w=tau_w[order], gamma_dot_w=gw[order], plug=plug[order],
                        mean_pressure=F / (2 * W))


def yield_load(law: ShearLaw, h, W) -> np.ndarray:
    """F_y = 2 τ_y W²/h (N/m): the least load per unit depth that makes a strip of
    half-width W (m) and thickness h (m) flow at all; σ_y = F_y/(2W) = τ_y W/h."""
    h = _check_positive("the gap h", h)
    W = _check_positive("the half-width W", W)
    return 2.0 * law.tau_y * W**2 / h
