"""Friction laws and the exact stick/slip problem of threshold springs."""

import numpy as np
import pytest
from scipy.optimize import minimize

from micro.friction import Coulomb, ThresholdSpring, solve_threshold_springs


def _random_spd(n, rng, cond=1e3):
    Q, _ = np.linalg.qr(rng.normal(size=(n, n)))
    ev = np.geomspace(1.0, cond, n)
    return (Q * ev) @ Q.T


def _objective(R, b, Fs):
    return lambda U: 0.5 * U @ R @ U + b @ U + np.sum(Fs * np.abs(U))


@pytest.mark.parametrize("seed", range(6))
def test_threshold_springs_satisfy_the_kkt_conditions_exactly(seed):
    rng = np.random.default_rng(seed)
    n = 12
    R = _random_spd(n, rng)
    b = rng.normal(scale=5.0, size=n)
    Fs = rng.uniform(0.5, 5.0, size=n)
    sol = solve_threshold_springs(R, b, Fs)
    U, S = sol.U, sol.spring_force
    # equilibrium: melt force −(RU + b) + spring force = 0
    np.testing.assert_allclose(-(R @ U + b) + S, 0.0, atol=1e-9 * np.abs(b).max())
    assert np.all(np.abs(S) <= Fs * (1 + 1e-12))
    stuck = ~sol.sliding
    np.testing.assert_array_equal(U[stuck], 0.0)  # a stuck fibre does not move, exactly
    moving = np.abs(U) > 0
    np.testing.assert_allclose(np.abs(S[moving]), Fs[moving], rtol=1e-10)  # D = F_s on a moving fibre
    assert np.all(np.sign(S[moving]) == -np.sign(U[moving]))  # the spring opposes the motion
    # and it is the minimum of the convex objective
    f = _objective(R, b, Fs)
    for _ in range(20):
        assert f(U) <= f(U + 1e-3 * rng.normal(size=n)) + 1e-12


@pytest.mark.parametrize("elastic", [False, True])
def test_unknowns_without_a_spring_beside_springs_satisfy_the_kkt_conditions(elastic):
    """F_s = 0 on some unknowns (e.g. a free rotation beside x and y springs): the
    balance and the stick/slip conditions hold on every problem (the dual's boxes of zero
    width made BVLS stop at a wrong state on about one problem in five)."""
    rng = np.random.default_rng(7)
    worst = 0.0
    for _ in range(60):
        n = int(rng.integers(3, 12))
        R = _random_spd(n, rng, cond=1e2)
        b = rng.normal(size=n)
        Fs = np.abs(rng.normal(size=n)) * 0.5
        Fs[rng.random(n) < 0.3] = 0.0
        Fs[0], Fs[-1] = 0.0, 0.7  # mixed, always
        kappa = np.where(Fs > 0, rng.uniform(0.5, 5.0, size=n), np.inf) if elastic else None
        z0 = np.clip(rng.normal(scale=0.2, size=n), -Fs, Fs) if elastic else None
        sol = solve_threshold_springs(R, b, Fs, stiffness=kappa, previous=z0)
        U, S = sol.U, sol.spring_force
        scale = max(np.abs(b).max(), Fs.max())
        worst = max(worst, np.abs(-(R @ U + b) + S).max() / scale)  # balance
        np.testing.assert_array_equal(S[Fs == 0], 0.0)
        assert np.all(np.abs(S) <= Fs * (1 + 1e-12))
        moving = (np.abs(U) > 1e-12 * max(np.abs(U).max(), 1e-300)) & (Fs > 0)
        slid = moving & sol.sliding
        np.testing.assert_allclose(np.abs(S[slid]), Fs[slid], rtol=1e-10)
        assert np.all(np.sign(S[slid]) == -np.sign(U[slid]))  # the spring opposes the motion
        if not elastic:  # rigid-plastic: a moving unknown with a spring slides at F_s
            assert np.all(sol.sliding[moving])
        else:  # elastic below F_s: its force is z0 + κU
            el = (Fs > 0) & ~sol.sliding
            np.testing.assert_allclose(-S[el], z0[el] + kappa[el] * U[el], atol=1e-10 * scale)
    assert worst < 1e-9, f"largest balance residual {worst:.3g} of the forces"


def test_matches_an_independent_optimiser():
    rng = np.random.default_rng(42)
    n = 8
    R, b, Fs = _random_spd(n, rng, cond=50), rng.normal(scale=3.0, size=n), np.full(n, 1.5)
    sol = solve_threshold_springs(R, b, Fs)
    # split U = p − m, p, m ≥ 0: a smooth bound-constrained problem
    def fun(x):
        p, m = x[:n], x[n:]
        U = p - m
        g = R @ U + b
        return 0.5 * U @ R @ U + b @ U + Fs @ (p + m), np.concatenate([g + Fs, -g + Fs])
    r = minimize(fun, np.zeros(2 * n), jac=True, method="L-BFGS-B", bounds=[(0, None)] * (2 * n),
                 options={"ftol": 1e-15, "gtol": 1e-12, "maxiter": 10000})
    np.testing.assert_allclose(sol.U, r.x[:n] - r.x[n:], atol=1e-5)


def test_limits():
    rng = np.random.default_rng(1)
    R, b = _random_spd(5, rng), rng.normal(size=5)
    free = solve_threshold_springs(R, b, 0.0)  # no friction: the melt alone
    np.testing.assert_allclose(free.U, -np.linalg.solve(R, b), rtol=1e-10)
    stuck = solve_threshold_springs(R, b, 1e6)  # so large that nothing moves
    np.testing.assert_array_equal(stuck.U, 0.0)
    assert not stuck.sliding.any()
    np.testing.assert_allclose(stuck.spring_force, b, rtol=1e-12)


@pytest.mark.parametrize("R, b, Fs, match", [
    (np.array([[1.0, 2.0], [0.0, 1.0]]), [0.0, 0.0], 1.0, "symmetric"),
    (np.array([[1.0, 0.0], [0.0, -1.0]]), [0.0, 0.0], 1.0, "positive definite"),
    (np.eye(2), [0.0, 0.0], -1.0, "F_s"),
    (np.eye(3), [0.0, 0.0], 1.0, "shape"),
])
def test_bad_input(R, b, Fs, match):
    with pytest.raises(ValueError, match=match):
        solve_threshold_springs(R, b, Fs)


def test_laws():
    assert Coulomb(0.05).sliding_force(0.2) == pytest.approx(0.01)
    assert Coulomb(0.05).sliding_force(-1.0) == 0.0  # no tension in a contact
    sp = ThresholdSpring(0.01, 0.1)
    np.testing.assert_allclose(sp.force([0.0, 0.05, 0.1, 5.0, -5.0]), [0, 0.005, 0.01, 0.01, -0.01])
    with pytest.raises(ValueError, match="mu_f"):
        Coulomb(-0.1)
    with pytest.raises(ValueError, match="travel"):
        ThresholdSpring(0.01, 0.0)


@pytest.mark.parametrize("seed", range(3))
def test_elastic_plastic_springs_match_an_independent_optimiser(seed):
    """One implicit step of springs that stretch (z = z0 + κU) up to F_s, then slide:
    the minimiser of ½UᵀRU + bᵀU + Σ φ_i(U_i), φ_i' = clip(z0_i + κ_i U_i, ±F_s)."""
    rng = np.random.default_rng(seed)
    n = 8
    R, b = _random_spd(n, rng, cond=30), rng.normal(scale=3.0, size=n)
    Fs = rng.uniform(0.5, 2.0, size=n)
    kappa = rng.uniform(0.5, 5.0, size=n)
    z0 = rng.uniform(-1, 1, size=n) * Fs * 0.9
    sol = solve_threshold_springs(R, b, Fs, stiffness=kappa, previous=z0)

    def phi(u):  # primitive of clip(z0 + κu, ±F_s), zero at u = 0
        lo, hi = (-Fs - z0) / kappa, (Fs - z0) / kappa
        uc = np.clip(u, lo, hi)
        return z0 * uc + 0.5 * kappa * uc**2 + Fs * np.maximum(u - hi, 0) + Fs * np.maximum(lo - u, 0)

    def fun(U):
        g = R @ U + b + np.clip(z0 + kappa * U, -Fs, Fs)
        return 0.5 * U @ R @ U + b @ U + phi(U).sum(), g

    r = minimize(fun, np.zeros(n), jac=True, method="BFGS", options={"gtol": 1e-11, "maxiter": 10000})
    np.testing.assert_allclose(sol.U, r.x, atol=1e-6)
    z = -sol.spring_force
    np.testing.assert_allclose(R @ sol.U + b + z, 0.0, atol=1e-9 * np.abs(b).max())  # equilibrium
    el = ~sol.sliding
    np.testing.assert_allclose(z[el], z0[el] + kappa[el] * sol.U[el], atol=1e-10)  # elastic: stretched
    np.testing.assert_allclose(np.abs(z[sol.sliding]), Fs[sol.sliding], rtol=1e-10)  # sliding: at F_s
    # infinitely stiff springs are the rigid-plastic ones
    rp = solve_threshold_springs(R, b, Fs)
    np.testing.assert_allclose(solve_threshold_springs(R, b, Fs, stiffness=np.inf).U, rp.U, atol=1e-12)


@pytest.mark.parametrize("seed", range(3))
def test_floating_springs_minimise_the_objective_and_balance(seed):
    """Springs in a fully periodic cell: R has the uniform translations as null space."""
    from micro.friction import solve_threshold_springs_floating

    rng = np.random.default_rng(seed)
    nf = 6  # fibres, x and y each
    n = 2 * nf
    S = np.zeros((2, n))
    S[0, 0::2] = S[1, 1::2] = 1.0
    P = np.eye(n) - S.T @ S / nf
    R = P @ _random_spd(n, rng, cond=20) @ P
    b = P @ rng.normal(scale=3.0, size=n)
    Fs = rng.uniform(0.3, 1.5, size=n)
    sol = solve_threshold_springs_floating(R, b, Fs, S)
    U, z = sol.U, -sol.spring_force
    np.testing.assert_allclose(R @ U + b + z, 0.0, atol=1e-8 * np.abs(b).max())  # equilibrium
    assert np.all(np.abs(z) <= Fs * (1 + 1e-9))
    np.testing.assert_allclose(S @ z, 0.0, atol=1e-8 * np.abs(b).max())  # the spring forces balance
    np.testing.assert_array_equal(U[~sol.sliding], 0.0)
    f = _objective(R, b, Fs)
    for _ in range(30):
        assert f(U) <= f(U + 1e-3 * rng.normal(size=n)) + 1e-10
    with pytest.raises(ValueError, match="net load"):
        solve_threshold_springs_floating(R, b + 1.0, Fs, S)
