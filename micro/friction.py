"""Fibre-fibre friction laws (forces in µN per µm of fibre, displacements in µm).

* :class:`Coulomb`: rate-independent Coulomb friction with coefficient μ_f on a contact
  that keeps the surfaces at the clearance d_cl (the paper's two-fibre contact).
* :class:`ThresholdSpring`: the paper's non-linear "SPRING1" stand-in for friction: the
  force rises linearly over a travel δ_s (0.1 µm in the paper) and then stays at F_s.
  Its rigid-plastic limit (δ_s → 0) is a stick/slip threshold.
* :func:`solve_threshold_springs`: the exact stick/slip state of many fibres held by
  rigid-plastic threshold springs in a linear melt (the RVE's friction problem).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .checks import positive

__all__ = ["Coulomb", "ThresholdSpring", "SpringSolution", "solve_threshold_springs", "solve_threshold_springs_floating"]


@dataclass(frozen=True)
class Coulomb:
    """Coulomb friction: sliding force μ_f N opposing the slip, for normal force N ≥ 0.

    Args:
        mu_f: friction coefficient (≥ 0; the paper: 0.05).
    """

    mu_f: float = 0.05

    def __post_init__(self):
        positive("mu_f", self.mu_f, allow_zero=True)

    def sliding_force(self, normal_force: float) -> float:
        """Magnitude of the friction force while sliding, µN per µm."""
        return self.mu_f * max(0.0, float(normal_force))


@dataclass(frozen=True)
class ThresholdSpring:
    """Force F(u) = F_s · clip(u/δ_s, −1, 1) against the fibre's travel u (µm).

    Args:
        F_s: the plateau (sliding) force, µN per µm (≥ 0; the paper: μ_f F_N = 0.01).
        travel: δ_s, the travel over which the force rises, µm (> 0; the paper: 0.1).
    """

    F_s: float = 0.01
    travel: float = 0.1

    def __post_init__(self):
        positive("F_s", self.F_s, "µN per µm", allow_zero=True)
        positive("the spring travel", self.travel, "µm")

    def force(self, u) -> np.ndarray:
        """Spring force for travel ``u`` (µm), µN per µm, opposing the travel."""
        return self.F_s * np.clip(np.asarray(u, dtype=float) / self.travel, -1.0, 1.0)

    def is_sliding(self, u) -> np.ndarray:
        """True where the travel has reached the plateau (|u| ≥ δ_s)."""
        return np.abs(np.asarray(u, dtype=float)) >= self.travel


@dataclass(frozen=True)
class SpringSolution:
    """Stick/slip state of fibres held by rigid-plastic threshold springs.

    Attributes:
        U: velocities of the free fibre unknowns (µm/s).
        spring_force: the force each spring exerts on its fibre (µN per µm), in
            [−F_s, F_s]; opposite to the motion where the fibre slides.
        sliding: True where the spring force has reached ±F_s (the paper's "fibres that
            move" for the x-springs).
        status: the solver's status message.
    """

    U: np.ndarray
    spring_force: np.ndarray
    sliding: np.ndarray
    status: str


def solve_threshold_springs(R, b, F_s, *, stiffness=None, previous=None, rtol: float = 1e-10) -> SpringSolution:
    """Velocities of fibres held by rigid-plastic threshold springs in a linear melt.

    The melt force on the free fibre unknowns is −(R U + b) (R symmetric positive
    definite: the resistance matrix, µN per µm per µm/s; b the force offset of the
    prescribed motions, µN per µm). Each unknown has a spring that resists with any
    force up to F_s while stuck and exactly F_s against the motion once sliding.
    Equilibrium, 0 ∈ R U + b + F_s ∂|U|, is the optimality condition of

        min_U ½ UᵀRU + bᵀU + Σ F_s,i |U_i|,

    whose dual is a box-constrained least-squares problem in the spring forces z:
    min ½ (b + z)ᵀR⁻¹(b + z), |z_i| ≤ F_s,i. That is solved exactly (finite active
    set, SciPy's BVLS), and U = −R⁻¹(b + z). No spring stiffness to tune, no chatter:
    every unknown is either stuck (|z| < F_s, U = 0) or sliding (|z| = F_s).

    Elastic-plastic springs (one implicit step of the paper's spring, whose force rises
    over a travel δ_s): with ``stiffness`` κ_i = (F_s/δ_s)·Δt (µN per µm per µm/s) and
    the springs' previous balance forces ``previous`` z⁰ (= minus their force on the
    fibres), a spring below F_s stretches, z = z⁰ + κ U, and slides at F_s. The dual
    gains the term Σ (z_i − z⁰_i)²/(2κ_i): still a box-constrained least-squares problem,
    solved the same way; κ = ∞ (default) is the rigid-plastic spring.

    Args:
        R: (n, n) resistance, symmetric positive definite.
        b: (n,) force offset.
        F_s: threshold per unknown (scalar or (n,)), ≥ 0; 0 means no spring.
        stiffness: κ per unknown (scalar or (n,), > 0, inf for rigid-plastic), or None.
        previous: z⁰ per unknown (default 0), |z⁰| ≤ F_s.

    Raises:
        ValueError: R not symmetric positive definite, a negative threshold, or
            shapes that do not match.
    """
    from scipy.linalg import cho_factor, cho_solve, solve_triangular
    from scipy.optimize import lsq_linear

    R = np.asarray(R, dtype=float)
    b = np.asarray(b, dtype=float).ravel()
    n = b.size
    if R.shape != (n, n):
        raise ValueError(f"R has shape {R.shape}, b has {n} entries")
    Fs = np.broadcast_to(np.asarray(F_s, dtype=float), (n,)).copy()
    if np.any(~np.isfinite(Fs)) or np.any(Fs < 0):
        raise ValueError(f"spring thresholds F_s must be finite and ≥ 0, got {Fs[(~np.isfinite(Fs)) | (Fs < 0)][0]!r}")
    if not np.all(np.isfinite(R)) or not np.all(np.isfinite(b)):
        raise ValueError("R and b must be finite")
    if n == 0:
        return SpringSolution(np.zeros(0), np.zeros(0), np.zeros(0, dtype=bool), "no unknowns")
    if not np.allclose(R, R.T, rtol=1e-8, atol=1e-12 * np.abs(R).max()):
        raise ValueError("the resistance matrix R is not symmetric")
    Rs = 0.5 * (R + R.T)
    try:
        c, low = cho_factor(Rs, lower=True)
    except np.linalg.LinAlgError:
        raise ValueError("the resistance matrix R is not positive definite") from None
    L = np.tril(c) if low else np.triu(c).T
    Linv = solve_triangular(L, np.eye(n), lower=True)  # ‖L⁻¹(z + b)‖² = (z + b)ᵀR⁻¹(z + b)
    if stiffness is None:
        kappa = np.full(n, np.inf)
    else:
        kappa = np.broadcast_to(np.asarray(stiffness, dtype=float), (n,)).copy()
        if np.any(np.isnan(kappa)) or np.any(kappa <= 0):
            raise ValueError("spring stiffnesses must be positive (inf for a rigid-plastic spring)")
    z0 = np.zeros(n) if previous is None else np.broadcast_to(np.asarray(previous, dtype=float), (n,)).copy()
    if np.any(~np.isfinite(z0)) or np.any(np.abs(z0) > Fs * (1 + 1e-9) + 1e-300):
        raise ValueError("previous spring forces must be finite and within ±F_s")
    free = Fs == 0
    if free.any() and not free.all():
        # The unknowns without a spring are unconstrained: they are eliminated exactly
        # (the Schur complement of their block), so that the dual's box holds real
        # springs only. BVLS given boxes of zero width beside real ones can stop at a
        # wrong state (41 of 200 random mixed problems before this; tests/test_friction.py).
        f, s = np.nonzero(free)[0], np.nonzero(~free)[0]
        cf = cho_factor(Rs[np.ix_(f, f)], lower=True)
        X = cho_solve(cf, np.column_stack([Rs[np.ix_(f, s)], b[f]]))  # R_ff⁻¹ [R_fs, b_f]
        R_red = Rs[np.ix_(s, s)] - Rs[np.ix_(s, f)] @ X[:, :-1]
        b_red = b[s] - Rs[np.ix_(s, f)] @ X[:, -1]
        sub = solve_threshold_springs(0.5 * (R_red + R_red.T), b_red, Fs[s], stiffness=kappa[s], previous=z0[s],
                                      rtol=rtol)
        U = np.zeros(n)
        U[s] = sub.U
        U[f] = -(X[:, -1] + X[:, :-1] @ sub.U)  # R_ff U_f + R_fs U_s + b_f = 0
        spring = np.zeros(n)
        spring[s] = sub.spring_force
        sliding = np.zeros(n, dtype=bool)
        sliding[s] = sub.sliding
        return SpringSolution(U, spring, sliding, sub.status)
    elastic = np.isfinite(kappa) & (Fs > 0)
    A_ls, y_ls = Linv, -Linv @ b
    if elastic.any():
        e = np.nonzero(elastic)[0]
        rows = np.zeros((e.size, n))
        rows[np.arange(e.size), e] = 1.0 / np.sqrt(kappa[e])
        A_ls = np.vstack([A_ls, rows])
        y_ls = np.concatenate([y_ls, z0[e] / np.sqrt(kappa[e])])
    res = lsq_linear(A_ls, y_ls, bounds=(-Fs, Fs + 1e-300), method="bvls", tol=1e-14, lsmr_tol=None)
    z = np.clip(res.x, -Fs, Fs)
    U = -cho_solve((c, low), b + z)
    scale = max(np.abs(b).max(), Fs.max(), 1e-300)
    sliding = (np.abs(np.abs(z) - Fs) <= rtol * scale) & (Fs > 0) | (Fs == 0)
    stuck = ~sliding & ~elastic
    U[stuck] = 0.0  # exactly: a rigid-plastic spring below F_s does not move
    # re-solve the moving unknowns with the stuck ones at rest: the sliding ones at their
    # fixed spring force, the elastic ones with their stiffness in the matrix
    move = np.nonzero(~stuck)[0]
    if move.size:
        Rm = Rs[np.ix_(move, move)].copy()
        rhs = -b[move].copy()
        for j, i in enumerate(move):
            if sliding[i] or not elastic[i]:
                rhs[j] -= z[i]
            else:  # z_i = z0_i + κ_i U_i
                Rm[j, j] += kappa[i]
                rhs[j] -= z0[i]
        U[move] = np.linalg.solve(Rm, rhs)
        el = elastic & ~sliding
        z[el] = z0[el] + kappa[el] * U[el]
    spring = -z  # force of the spring on the fibre: opposite to the balance force z
    return SpringSolution(U, spring, sliding & (Fs > 0), str(res.message))


def solve_threshold_springs_floating(R, b, F_s, null, *, rtol: float = 1e-10) -> SpringSolution:
    """Rigid-plastic threshold springs on unknowns whose resistance R is only positive
    semi-definite: a fully periodic cell, where translating every fibre and the melt
    together costs nothing (the rows of ``null`` span R's null space).

    The velocities minimise ½UᵀRU + bᵀU + Σ F_s,i |U_i| as in
    :func:`solve_threshold_springs`; along a free motion only the springs resist, so
    the minimiser exists when they act on it, and at the minimum the spring forces
    balance along it (S z = 0). Solved as the positive definite problem with
    R + ε SᵀS (ε = 1e-8 of R's scale) for the stick/slip state, then exactly with R:
    the stuck unknowns at rest, the sliding ones at their threshold.

    Args:
        R: (n, n) symmetric positive semi-definite resistance.
        b: (n,) force offset; S b must vanish (no net load along a free motion).
        F_s: thresholds (scalar or (n,)), ≥ 0.
        null: (m, n) rows spanning the null space of R.

    Raises:
        ValueError: a net load along a free motion (no equilibrium), a null space that
            is not R's.
    """
    R = 0.5 * (np.asarray(R, dtype=float) + np.asarray(R, dtype=float).T)
    b = np.asarray(b, dtype=float).ravel()
    n = b.size
    Fs = np.broadcast_to(np.asarray(F_s, dtype=float), (n,)).copy()
    S = np.linalg.qr(np.atleast_2d(np.asarray(null, dtype=float)).T)[0].T  # orthonormal rows
    scale_R = np.abs(R).max()
    if np.abs(R @ S.T).max() > 1e-8 * scale_R * np.sqrt(n):
        raise ValueError("the given null space is not the null space of R")
    scale_b = max(np.abs(b).max(), Fs.max(), 1e-300)
    if np.abs(S @ b).max() > 1e-8 * scale_b * np.sqrt(n):
        raise ValueError(f"a net load of {np.abs(S @ b).max():.3e} along a free rigid motion: no equilibrium")
    if not np.any(Fs > 0):
        U = np.linalg.lstsq(R, -b, rcond=1e-12)[0]
        return SpringSolution(U - S.T @ (S @ U), np.zeros(n), np.zeros(n, dtype=bool), "no springs")
    eps = 1e-8 * np.linalg.eigvalsh(R).max()
    first = solve_threshold_springs(R + eps * S.T @ S, b, Fs, rtol=rtol)
    sliding = first.sliding | (Fs == 0)
    stuck = ~sliding
    U = np.zeros(n)
    z = np.where(stuck, 0.0, -first.spring_force)
    move = np.nonzero(sliding)[0]
    if stuck.any():
        U[move] = np.linalg.solve(R[np.ix_(move, move)], -(b[move] + z[move]))
    else:  # everything slides: the translation is fixed by the balance of the springs alone
        U = np.linalg.lstsq(R, -(b + z), rcond=1e-12)[0]
        U -= S.T @ (S @ U)
        U += S.T @ (S @ first.U)
    z[stuck] = -(R @ U + b)[stuck]  # the stuck springs carry exactly what the melt leaves
    return SpringSolution(U, -z, sliding & (Fs > 0), "regularised stick/slip state, exact re-solve")
