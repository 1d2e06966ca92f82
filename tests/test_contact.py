"""Fibre contact at the clearance (micro.contact, micro.rve_contact, the path's contact
option): the KKT conditions to round-off on random problems, two analytic cases, an
inactive constraint changing nothing, infeasible and bad input refused, the path at
0.001 1/s (seed 0, coarse) to 5 % with every gap ≥ d_cl and the force balance including
the contact forces, the same contact path on 1 and 2 ranks."""


import numpy as np
import pytest

from micro.contact import InfeasibleContactError, bounded_qp, kkt_residuals, solve_springs_in_contact
from micro.errors import InputError
from micro.fe import MPI
from micro.friction import solve_threshold_springs
from micro.geometry import PeriodicCell
from micro.rve_contact import ContactStep, contact_forces, gaps, normals, tangents
from micro.rve_path import RVEPath, RVEPathResult
from micro.rve_setup import RVESetup, rve_cell

from conftest import mpi_jsons

COMM = MPI.COMM_WORLD


def _random_spd(n, rng, cond=1e3):
    Q, _ = np.linalg.qr(rng.normal(size=(n, n)))
    return (Q * np.geomspace(1.0, cond, n)) @ Q.T


def _problem(seed):
    """A random feasible problem: SPD R, springs rigid-plastic, elastic-plastic or none
    per unknown, unit-normal pair rows with h from a feasible point."""
    rng = np.random.default_rng(seed)
    n, m = int(rng.integers(2, 14)), int(rng.integers(1, 6))
    R = _random_spd(n, rng, 10 ** rng.uniform(0, 5))
    b = rng.normal(scale=5.0, size=n)
    Fs = rng.uniform(0.0, 3.0, size=n) * (rng.random(n) > 0.2)
    kappa = np.where(rng.random(n) > 0.5, rng.uniform(0.1, 10.0, size=n), np.inf)
    z0 = rng.uniform(-1, 1, size=n) * Fs * np.isfinite(kappa)
    N, T = np.zeros((m, n)), np.zeros((m, n))
    for j in range(m):  # a pair: +ν on one fibre's two unknowns, −ν on another's; τ ⊥ ν
        p, q = rng.choice(max(n // 2, 1), size=2, replace=n // 2 < 2)
        nu = rng.normal(size=2)
        nu /= np.linalg.norm(nu)
        for k, sgn in ((q, 1.0), (p, -1.0)):
            cols = [c for c in (2 * k, 2 * k + 1) if c < n]
            N[j, cols] += sgn * nu[:len(cols)]
            T[j, cols] += sgn * np.array([-nu[1], nu[0]])[:len(cols)]
        if not N[j].any():
            N[j, rng.integers(n)] = 1.0
    h = N @ rng.normal(size=n) - rng.uniform(0.0, 1.0, size=m) * (rng.random(m) > 0.3)
    return R, b, Fs, N, h, kappa, z0, T, rng.normal(size=m)


def _spring_energy(U, Fs, kappa, z0):
    """Σ ψ_i(U_i): F_s|U| (rigid-plastic), max_{|z| ≤ F_s} zU − (z − z⁰)²/(2κ) (elastic)."""
    el = np.isfinite(kappa)
    k = np.where(el, kappa, 1.0)
    z = np.clip(z0 + k * U, -Fs, Fs)
    return float(np.where(el, z * U - (z - z0) ** 2 / (2 * k), Fs * np.abs(U)).sum())


@pytest.mark.parametrize("seed", range(40))
def test_kkt_conditions_hold_to_round_off_on_random_problems(seed):
    R, b, Fs, N, h, kappa, z0, _, _ = _problem(seed)
    sol = solve_springs_in_contact(R, b, Fs, N, h, stiffness=kappa, previous=z0)
    res = kkt_residuals(R, b, Fs, N, h, sol, stiffness=kappa, previous=z0)
    assert max(res.values()) < 1e-9, res
    assert np.all(sol.contact_force >= 0)
    assert not np.any(sol.contact_force[~sol.touching])  # a pair apart carries no force
    # and it is the constrained minimum: no feasible neighbour does better
    f = lambda U: 0.5 * U @ R @ U + b @ U + _spring_energy(U, Fs, kappa, z0)  # noqa: E731
    rng = np.random.default_rng(100 + seed)
    for _ in range(30):
        V = sol.U + 1e-3 * rng.normal(size=b.size)
        if np.all(N @ V >= h):
            assert f(sol.U) <= f(V) + 1e-9 * max(1.0, abs(f(sol.U)))


@pytest.mark.parametrize("seed", range(25))
def test_coulomb_friction_at_the_contacts_holds_its_conditions_to_round_off(seed):
    """μ = 0.05 (the paper's μ_f) at every pair, a prescribed slip: stationarity with the
    friction forces, the cone, no slip below the limit, μλ against the slip above it;
    the springs as before."""
    R, b, Fs, N, h, kappa, z0, T, slip = _problem(seed)
    kw = dict(stiffness=kappa, previous=z0, friction=0.05, T=T, slip=slip)
    sol = solve_springs_in_contact(R, b, Fs, N, h, **kw, max_fixed_point=2000)
    res = kkt_residuals(R, b, Fs, N, h, sol, **kw)
    assert max(res.values()) < 1e-9, res
    assert np.all(np.abs(sol.friction_force) <= 0.05 * sol.contact_force * (1 + 1e-9) + 1e-300)
    # μ = 0 is the frictionless solution
    f0 = solve_springs_in_contact(R, b, Fs, N, h, stiffness=kappa, previous=z0, friction=0.0, T=T, slip=slip)
    ref = solve_springs_in_contact(R, b, Fs, N, h, stiffness=kappa, previous=z0)
    np.testing.assert_array_equal(f0.U, ref.U)
    assert not f0.friction_force.any()


def test_a_fibre_pressed_on_a_fixed_one_and_pulled_along_it_sticks_or_slides_at_mu_lambda():
    """Normal push P, tangential pull Q, μ: |Q| < μP sticks (no motion, friction = −Q);
    |Q| > μP slides at (|Q| − μP)/r."""
    r, P, mu = 2.0, 1.0, 0.3
    N, T = np.array([[1.0, 0.0]]), np.array([[0.0, 1.0]])  # the fixed fibre at −x of it: ν = +x, τ = +y
    for Qp in (0.2, 0.5):
        b = np.array([P, -Qp])  # melt force −b: −P in x (into the contact), +Q in y
        sol = solve_springs_in_contact(np.eye(2) * r, b, 0.0, N, [0.0], friction=mu, T=T)
        assert sol.contact_force[0] == pytest.approx(P, rel=1e-13)
        if Qp < mu * P:
            np.testing.assert_allclose(sol.U, 0.0, atol=1e-15)
            assert sol.friction_force[0] == pytest.approx(-Qp, rel=1e-13)  # along −y, against the pull
        else:
            assert sol.U[1] == pytest.approx((Qp - mu * P) / r, rel=1e-13)
            assert sol.friction_force[0] == pytest.approx(-mu * P, rel=1e-13)


def test_two_fibres_pushed_together_carry_the_push_and_do_not_approach():
    """Fibre 1 pushed in +x by F, fibre 2 in −x by F, at the clearance (h = 0): no
    approach, the contact force is the push; with a gap s Δt left to close at drag r the
    fibre closes it and the contact carries F − r s."""
    F, r = 0.37, 2.5
    R = np.diag([r, 3.0, r, 3.0])
    b = np.array([-F, 0.0, F, 0.0])  # melt force −(RU + b): +F on fibre 1, −F on fibre 2
    N = np.array([[-1.0, 0.0, 1.0, 0.0]])  # ν = +x from fibre 1 to fibre 2
    sol = solve_springs_in_contact(R, b, 0.0, N, [0.0])
    assert float(N[0] @ sol.U) == pytest.approx(0.0, abs=1e-15)
    np.testing.assert_allclose(sol.U, 0.0, atol=1e-15)
    assert sol.contact_force[0] == pytest.approx(F, rel=1e-13)
    assert sol.touching[0]
    # one fibre against a fixed one (its row −1), free to approach by s (µm/s) first
    s = 0.05
    one = solve_springs_in_contact([[r]], [-F], 0.0, [[-1.0]], [-s])
    assert one.U[0] == pytest.approx(s, rel=1e-13)
    assert one.contact_force[0] == pytest.approx(F - r * s, rel=1e-12)
    # the contact forces on the fibres: equal and opposite along ν
    fc = contact_forces([[0, 1]], normals(np.array([[0.0, 0.0], [7.0, 0.0]]), [[0, 1]], 100.0), [F], 2)
    np.testing.assert_allclose(fc, [[-F, 0.0], [F, 0.0]])


@pytest.mark.parametrize("seed", range(8))
def test_an_inactive_constraint_changes_nothing(seed):
    """Constraints far from binding: the springs' solution of micro.friction, λ = 0."""
    rng = np.random.default_rng(seed)
    n = 10
    R = _random_spd(n, rng)
    b = rng.normal(scale=5.0, size=n)
    Fs = rng.uniform(0.5, 5.0, size=n)
    ref = solve_threshold_springs(R, b, Fs)
    N = rng.normal(size=(3, n))
    h = N @ ref.U - 10.0
    sol = solve_springs_in_contact(R, b, Fs, N, h)
    np.testing.assert_allclose(sol.U, ref.U, rtol=0, atol=1e-10 * np.abs(ref.U).max())
    np.testing.assert_allclose(sol.spring_force, ref.spring_force, rtol=0, atol=1e-10 * Fs.max())
    np.testing.assert_array_equal(sol.sliding, ref.sliding)
    assert not sol.contact_force.any() and not sol.touching.any()
    # elastic springs too
    kap, z0 = rng.uniform(0.5, 5.0, size=n), rng.uniform(-0.5, 0.5, size=n) * Fs
    ref = solve_threshold_springs(R, b, Fs, stiffness=kap, previous=z0)
    sol = solve_springs_in_contact(R, b, Fs, N, N @ ref.U - 10.0, stiffness=kap, previous=z0)
    np.testing.assert_allclose(sol.U, ref.U, rtol=0, atol=1e-9 * np.abs(ref.U).max())


def test_infeasible_and_bad_input_are_refused():
    with pytest.raises(InfeasibleContactError, match="cannot all hold"):  # U ≥ 1 and −U ≥ 1
        solve_springs_in_contact([[1.0]], [0.0], 0.0, [[1.0], [-1.0]], [1.0, 1.0])
    with pytest.raises(InputError, match="contact rows"):
        solve_springs_in_contact(np.eye(2), [0.0, 0.0], 0.0, np.ones((2, 3)), [0.0, 0.0])
    with pytest.raises(InputError, match="contact rows"):
        solve_springs_in_contact(np.eye(2), [0.0, 0.0], 0.0, np.ones((2, 2)), [0.0])
    with pytest.raises(InputError, match="R has shape"):
        solve_springs_in_contact(np.eye(3), [0.0, 0.0], 0.0, np.zeros((0, 2)), [])
    with pytest.raises(InputError, match="F_s"):
        solve_springs_in_contact(np.eye(2), [0.0, 0.0], -1.0, np.zeros((0, 2)), [])
    with pytest.raises(InputError, match="positive definite"):
        solve_springs_in_contact(-np.eye(2), [0.0, 0.0], 0.0, np.zeros((0, 2)), [])
    with pytest.raises(InputError, match="stiffness"):
        solve_springs_in_contact(np.eye(2), [0.0, 0.0], 1.0, np.zeros((0, 2)), [], stiffness=-1.0)
    with pytest.raises(InputError, match="finite"):
        solve_springs_in_contact(np.eye(2), [0.0, np.nan], 1.0, np.zeros((0, 2)), [])
    with pytest.raises(InputError, match="clearance"):
        ContactStep([[(6, 0)], (13, 0), (13, 1)], np.ones(14), 10.0, 10.0, [13], -0.01, 0.5)
    with pytest.raises(InputError, match="margin"):
        ContactStep([[(6, 0)], (13, 0), (13, 1)], np.ones(14), 10.0, 10.0, [13], 0.01, -0.5)
    with pytest.raises(InputError, match="friction"):
        ContactStep([[(6, 0)], (13, 0), (13, 1)], np.ones(14), 10.0, 10.0, [13], 0.01, 0.5, -0.1)
    with pytest.raises(InputError, match="tangential rows"):
        solve_springs_in_contact(np.eye(2), [0.0, 0.0], 0.0, np.ones((1, 2)), [0.0], friction=0.1)
    with pytest.raises(InputError, match="contact must be"):
        RVEPath(RVESetup(seed=0), contact="yes")
    with pytest.raises(InputError, match="contact_margin"):
        RVEPath(RVESetup(seed=0), contact=True, contact_margin=0.0)
    with pytest.raises(ValueError, match="clearance"):
        PeriodicCell(10.0, 10.0, (), clearance=-0.01)


def test_bounded_qp_takes_the_flat_direction_to_its_bound():
    """A semi-definite Hessian with a slope along its null direction: the minimum is on
    the bound that stops the descent."""
    Q = np.array([[1.0, 1.0], [1.0, 1.0]])
    y, _ = bounded_qp(Q, [0.0, -1.0], [-1.0, 0.0], [1.0, 2.0])
    # ½(y0 + y1)² − y1: the slope pulls y1 to its bound 2 and y0 to −1 (s = y0 + y1 = 1
    # balances the quadratic against the slope): f = −1.5
    np.testing.assert_allclose(y, [-1.0, 2.0], atol=1e-14)
    with pytest.raises(InfeasibleContactError):
        bounded_qp(Q, [0.0, -1.0], [-np.inf, 0.0], [np.inf, np.inf])


def test_pair_geometry_uses_the_nearest_image():
    X = np.array([[0.5, 5.0], [9.5, 5.0], [5.0, 3.0]])
    r = np.array([0.4, 0.4, 1.0])
    g, lab = gaps(X, r, 10.0, 10.0, [2])
    k = [tuple(x) for x in lab].index((0, 1))
    assert g[k] == pytest.approx(1.0 - 0.8)  # across the periodic side
    nu = normals(X, lab, 10.0)
    np.testing.assert_allclose(nu[k], [-1.0, 0.0])
    np.testing.assert_allclose(nu[[tuple(x) for x in lab].index((2, -1))], [0.0, 1.0])
    np.testing.assert_allclose(nu[[tuple(x) for x in lab].index((2, -2))], [0.0, -1.0])


def test_a_constraint_row_is_the_linearised_gap_after_the_step():
    """α (N U − h) = g + ν·(Δ_q − Δ_p) − d_cl for any U, Δ = α V + β (V: the free
    unknowns U and the prescribed velocities); a pair of prescribed fibres has no row."""
    rng = np.random.default_rng(3)
    X = np.array([[1.0, 1.2], [4.0, 1.2], [2.6, 3.3], [9.6, 3.0], [5.0, 6.8]])  # 0, 1 South; 4 North
    r = np.full(5, 1.0)
    cols = [[(4, 0)], (2, 0), (2, 1), (3, 0), (3, 1)]
    cs = ContactStep(cols, r, 10.0, 8.0, [2, 3], 0.01, 0.5)
    g, lab = gaps(X, r, 10.0, 8.0, [2, 3])
    alpha, c0 = 0.3, 0.7
    beta = 0.01 * rng.normal(size=X.shape)

    def velocities(c):
        V = np.zeros_like(X)
        V[4, 0] = c[0]
        for j, (k, d) in enumerate(cols[1:]):
            V[k, d] = c[1 + j]
        return V

    N, h, nu, presc, T, slip = cs.rows(X, g, lab, alpha, beta, velocities(np.r_[c0, np.zeros(4)]))
    assert presc[[tuple(x) for x in lab].index((0, 1))]  # two South fibres
    assert presc[[tuple(x) for x in lab].index((0, 4))]  # a South and the North one
    for _ in range(5):
        U = rng.normal(size=4)
        D = alpha * velocities(np.r_[c0, U]) + beta
        lin = np.array([g[k] + nu[k] @ (D[q] - (D[p] if q >= 0 else 0.0)) if q >= 0 else g[k] + nu[k] @ D[p]
                        for k, (p, q) in enumerate(lab)]) - 0.01
        np.testing.assert_allclose(alpha * (N @ U - h), lin, rtol=0, atol=1e-13)
        # the tangential rows: the pair's slip rate τ·(V_q − V_p), none for a side
        V = velocities(np.r_[c0, U])
        tau = tangents(nu)
        rate = np.array([tau[k] @ (V[q] - V[p]) if q >= 0 else 0.0 for k, (p, q) in enumerate(lab)])
        np.testing.assert_allclose(T @ U + slip, rate, rtol=0, atol=1e-13)


@pytest.mark.long
def test_the_path_at_the_slowest_rate_reaches_5_percent_in_contact(tmp_path):
    """Seed 0, coarse, 0.001 1/s: without contact fibres 11 and 17 would close below d_cl
    before 5 %; with it the path reaches 5 % with every gap ≥ d_cl, the pair in contact
    recorded, and every free fibre's melt + spring + contact forces in balance."""
    st = RVESetup(seed=0)
    m = RVEPath(st, law="maxwell", mesh="coarse", contact=True, comm=COMM)
    try:
        res = m.run([0.001], show_progress=False)
    finally:
        m.close()
    s = res.steps
    assert s["gamma"][-1] == pytest.approx(st.strain)
    assert np.all(s["min_gap"] >= st.cell.clearance * (1 - 1e-6))
    assert np.all(s["balance"] <= 1e-8), f"force balance {s['balance'].max():.3g}"
    assert s["n_contacts"].max() >= 1
    pairs = {tuple(d["pair"]): d for d in res.info[0]["contacts"]}
    assert (11, 17) in pairs and 0 < pairs[(11, 17)]["from_gamma"] < st.strain
    assert np.all(res.contacts[:, 3] >= 0) and res.contacts.shape[0] == int(s["n_contacts"].sum())
    f = tmp_path / "contact_path.h5"
    res.save(f)
    back = RVEPathResult.load(f, require_digest=True)
    np.testing.assert_array_equal(back.contacts, res.contacts)
    assert back.info[0]["contacts"] == res.info[0]["contacts"]


def test_friction_at_a_contact_on_the_path_keeps_the_balance():
    """The tight pair (24, 40) held at d_cl with μ = 0.05: every free fibre's melt + spring
    + contact (normal and friction) forces balance, and every gap stays ≥ d_cl."""
    base = rve_cell(0)
    tight = PeriodicCell(base.Lx, base.Ly, base.fibres, base.periodic, clearance=0.999 * base.min_gap()[0])
    m = RVEPath(RVESetup(cell=tight, strain=2e-3), law="maxwell", mesh="coarse", min_steps=3, max_steps=3,
                gap_fraction=0.99, contact=True, contact_friction=0.05, comm=COMM)
    try:
        p = m.path(1.0, show_progress=False)
    finally:
        m.close()
    s = p["steps"]
    assert np.all(s["n_contacts"] >= 1) and np.all(s["balance"] <= 1e-8), s["balance"]
    assert np.all(s["min_gap"] >= tight.clearance * (1 - 1e-6))


_MPI_CODE = """
import json
import numpy as np
from micro.fe import MPI
from micro.geometry import PeriodicCell
from micro.rve_path import RVEPath
from micro.rve_setup import RVESetup, rve_cell
base = rve_cell(0)
tight = PeriodicCell(base.Lx, base.Ly, base.fibres, base.periodic, clearance=0.999 * base.min_gap()[0])
m = RVEPath(RVESetup(cell=tight, strain=3e-3), law="maxwell", mesh="coarse", min_steps=3, max_steps=3,
            gap_fraction=0.99, contact=True)
p = m.path(1.0, show_progress=False)
m.close()
if MPI.COMM_WORLD.rank == 0:
    print(json.dumps({"X": p["state"]["X"].tolist(), "tau": p["steps"]["tau_RVE"].tolist(),
                      "contacts": p["contacts"].tolist()}))
"""


def test_one_and_two_ranks_give_the_same_contact_path(mpiexec):
    if COMM.size > 1:
        pytest.skip("runs its own two ranks")
    out = mpi_jsons(mpiexec, _MPI_CODE)
    assert len(out[1]["contacts"]) >= 3  # the tight pair touches at every step
    np.testing.assert_allclose(out[1]["X"], out[2]["X"], rtol=0, atol=1e-9)
    np.testing.assert_allclose(out[1]["tau"], out[2]["tau"], rtol=1e-8)
    np.testing.assert_allclose(out[1]["contacts"], out[2]["contacts"], rtol=1e-7, atol=1e-12)



def _periodic_problem(seed, n_f=5):
    """A periodic cell's problem: R positive semi-definite with every fibre translating
    together in its null space (x and y), b with no net load along it, pair rows between
    fibres (relative motions only), elastic-plastic springs on every unknown."""
    rng = np.random.default_rng(seed)
    n = 2 * n_f
    S = np.zeros((2, n))
    S[0, 0::2] = S[1, 1::2] = 1.0
    P = np.eye(n) - S.T @ S / n_f  # the projector off the common translations
    R = P @ _random_spd(n, rng, 1e3) @ P
    b = P @ rng.normal(scale=5.0, size=n)
    Fs = rng.uniform(0.5, 3.0, size=n)
    kappa = rng.uniform(0.1, 10.0, size=n)
    N = np.zeros((2, n))
    for j, (p, q) in enumerate(((0, 1), (2, 3))):
        nu = rng.normal(size=2)
        nu /= np.linalg.norm(nu)
        N[j, 2 * q:2 * q + 2], N[j, 2 * p:2 * p + 2] = nu, -nu
    h = N @ rng.normal(size=n) + 0.5
    return R, b, Fs, N, h, kappa, S


@pytest.mark.parametrize("seed", range(10))
def test_a_semi_definite_resistance_with_its_null_space_is_solved_exactly(seed):
    """The periodic loading's springs: R singular along the common translation, which only
    the springs resist. Given the null space, the KKT conditions hold with R itself to
    round-off; the anchors' common translation moves the answer by the same translation."""
    R, b, Fs, N, h, kappa, S = _periodic_problem(seed)
    sol = solve_springs_in_contact(R, b, Fs, N, h, stiffness=kappa, null=S)
    res = kkt_residuals(R, b, Fs, N, h, sol, stiffness=kappa)
    assert max(res.values()) < 1e-9, res
    a = S.T @ np.array([0.3, -0.2])  # every anchor moving together
    sol2 = solve_springs_in_contact(R, b, Fs, N, h, stiffness=kappa, null=S, anchor=a)  # (N a = 0: relative rows)
    np.testing.assert_allclose(sol2.U, sol.U + a, rtol=0, atol=1e-9 * max(1.0, np.abs(sol.U).max()))
    with pytest.raises(InputError, match="null space"):
        solve_springs_in_contact(R + np.eye(R.shape[0]), b, Fs, N, h, stiffness=kappa, null=S)
