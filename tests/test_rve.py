"""The RVE experiment: the paper's checks, the linear-basis shortcut against direct FE
solves, extreme cases and bad input. Coarse meshes (the 'coarse' preset)."""


import numpy as np
import pytest

from micro.fe import MPI
from micro.geometry import Fibre, GeometryError, PeriodicCell, two_fibre_cell
from micro.melt import Newtonian
from micro.rve import RVEModel, RVESetup, rve_cell

COMM = MPI.COMM_WORLD
RATES = np.logspace(-3, 3, 13)


@pytest.fixture(scope="module")
def model():
    m = RVEModel(RVESetup(), mesh="coarse", comm=COMM)
    m.basis()
    yield m
    m.close()


@pytest.fixture(scope="module")
def springs(model):
    return model.run(RATES, springs=True, analysis="quasi-steady", show_progress=False)


def test_drag_identities_on_every_fibre(model, springs):
    r, st = springs, model.setup
    free = st.free
    D = r.D_p[:, free] + r.D_s[:, free]  # x melt drag on every free fibre
    # D is a difference of drags that grow with the rate: its round-off is relative to them
    big = np.abs(r.D_p[:, free]) + np.abs(r.D_s[:, free])
    Fs = st.F_s
    mv = r.sliding[:, free, 0]
    assert mv.any() and (~mv).any()
    assert np.all(np.abs(np.abs(D[mv]) - Fs) <= 1e-6 * Fs + 1e-9 * big[mv])  # moving: D = D_p + D_s = F_s
    assert np.all(np.abs(D[~mv]) <= Fs * (1 + 1e-9) + 1e-9 * big[~mv])  # stuck: |D| ≤ F_s
    # once moving, D_p and D_s have opposite signs (the paper's observation), on most fibres
    opp = np.sign(r.D_p[:, free][mv]) != np.sign(r.D_s[:, free][mv])
    assert opp.mean() > 0.5
    # the springs balance the melt: spring force = −melt drag
    assert np.all(np.abs(r.spring_force[:, free, 0] + D) <= 1e-9 * Fs + 1e-9 * big)


def test_stress_partition_and_monotone_f_move(model, springs):
    r, st = springs, model.setup
    # the melt's forces on all fibres sum to zero (free North/South surfaces, periodic
    # East/West), so τ_RVE − τ_fric is exactly the melt's drag on the fixed South row
    south_drag = r.D_p[:, st.south].sum(axis=1) + r.D_s[:, st.south].sum(axis=1)
    np.testing.assert_allclose(r.tau_RVE - r.tau_fric, south_drag / st.area * 1e6, rtol=1e-6,
                               atol=1e-9 * r.tau_RVE.max())
    # τ_fric ≤ τ_RVE up to that drag, which is slightly negative at the lowest rates
    # (docs/rve.md): never more than 0.5 % of τ_RVE
    assert np.all(r.tau_fric <= r.tau_RVE * (1 + 5e-3))
    assert np.all(r.tau_fric[r.gamma_dot >= 1] <= r.tau_RVE[r.gamma_dot >= 1])
    assert np.all(np.diff(r.f_move) >= 0)
    assert r.R_f[0] > 0.99 and r.R_f[-1] < 0.05  # friction at low rates, melt at high rates
    assert r.f_move[0] < 0.5 and r.f_move[-1] == 1.0
    assert np.all(np.isfinite(r.pressure_stats))  # both signs present


def test_without_springs_the_rve_is_newtonian_over_the_melts_newtonian_range(model):
    r = model.run(RATES, springs=False, analysis="quasi-steady", show_progress=False)
    slope = np.polyfit(np.log10(r.gamma_dot), np.log10(r.tau_RVE), 1)[0]
    assert abs(slope - 1) < 0.02
    assert np.all(r.tau_fric == 0) and np.all(r.f_move == 0)
    # transient with the Maxwell memory: still Newtonian where the melt is (≤ 1 1/s)
    t = model.run(RATES, springs=False, analysis="transient", n_steps=10, show_progress=False)
    lo = t.gamma_dot <= 1.0
    slope = np.polyfit(np.log10(t.gamma_dot[lo]), np.log10(t.tau_RVE[lo]), 1)[0]
    assert abs(slope - 1) < 0.02
    assert t.eta_RVE[-1] < 0.95 * r.eta_RVE[-1]  # the memory thins it at 1000 1/s


def test_transient_converges_in_time_steps_and_has_the_paper_spring(model):
    a = model.run([0.01, 4, 1000], springs=True, analysis="transient", n_steps=10, show_progress=False)
    b = model.run([0.01, 4, 1000], springs=True, analysis="transient", n_steps=40, show_progress=False)
    np.testing.assert_allclose(a.eta_RVE, b.eta_RVE, rtol=0.02)
    st = model.setup
    free = st.free
    # the spring force never exceeds F_s, and a fibre that never slid moved less than its travel
    assert np.all(np.abs(b.spring_force) <= st.F_s * (1 + 1e-9))
    still = ~b.moved[:, free]
    assert np.all(np.abs(b.displacement[:, free, 0][still]) <= st.spring_travel * (1 + 1e-6))


def test_basis_matches_direct_fe_solves_with_springs_state(model, springs):
    """The basis combination at one rate equals a direct FE solve with the fibres at the
    velocities the spring solution found."""
    r, s = springs, model._solver
    i = 6
    U = r.U[i]
    s.forms.set_relaxed()
    s.solve(U, case="direct check")
    f = s.forces()
    np.testing.assert_allclose(f["pressure"][:, 0], r.D_p[i], atol=1e-9 * np.abs(r.D_p[i]).max())
    # the viscous part as assembled from the residual form differs from (total − pressure)
    # by the quadrature error of the curved elements (the Maxwell residual carries a DG1
    # history term that raises its quadrature degree): ~1e-5 here
    np.testing.assert_allclose(f["viscous"][:, 0], r.D_s[i], atol=1e-4 * np.abs(r.D_s[i]).max())
    np.testing.assert_allclose(f["total"][:, 0], r.D_p[i] + r.D_s[i], atol=1e-9 * np.abs(r.D_s[i]).max())
    s.reset()


def test_maxwell_memory_through_the_basis_equals_fe_time_stepping():
    """The transient's shortcut: a linear viscoelastic melt on a fixed configuration
    responds to any fibre-velocity history as the viscous basis weighted by the mode
    histories (exact for the discrete viscous operator). The FE time stepping, which
    stores the mode stresses in DG1, agrees up to its own projection error, which falls
    with the mesh size."""
    from micro.calibration import peek_380C
    from micro.fibre_flow import FibreFlowSolver
    from micro.mesh import MeshSpec, mesh_cell

    law = peek_380C("maxwell")
    cell = two_fibre_cell(d_cl=0.05)
    errs = []
    for h in (0.3, 0.1):
        s = FibreFlowSolver(mesh_cell(cell, MeshSpec(h, 0.02 * h / 0.3, 1.0), comm=COMM), law)
        b = s.linear_basis([(1, 0), (1, 1)])
        rng = np.random.default_rng(3)
        dt = 0.5 * min(law.lam)
        a, bb = law.step_coefficients(dt)
        C = np.zeros((law.n_modes, 2))
        s.reset()
        s.forms.set_time_step(dt)
        err = 0.0
        for n in range(6):
            c = rng.normal(size=2)
            C = a[:, None] * C + bb[:, None] * c[None, :]
            w = (law.eta_s * c + law.eta_modes @ C) / b.eta
            pred = np.tensordot(w, b.force, axes=1)[:, :2]
            s.solve([[0.0, 0.0], list(c)], case=f"step {n}")
            fe = s.forces()["total"][:, :2]
            err = max(err, np.abs(fe - pred).max() / np.abs(pred).max())
            s.forms.update_history()
        s.destroy()
        errs.append(err)
    assert errs[0] < 5e-3 and errs[1] < 0.75 * errs[0], errs


def test_periodic_mode_pure_melt_and_a_single_fibre():
    empty = PeriodicCell(4.0, 4.0, (), (True, True), 0.01)
    r = RVEModel(RVESetup(cell=empty, loading="periodic", springs=False), law=Newtonian(421.0), mesh="coarse",
                 comm=COMM).run([0.1, 10.0], show_progress=False)
    np.testing.assert_allclose(r.eta_RVE, 421.0, rtol=1e-9)
    one = PeriodicCell(6.0, 6.0, (Fibre(3.0, 3.0, 3.0),), (True, True), 0.01)
    out = {}
    for rot in ("prevented", "free"):
        m = RVEModel(RVESetup(cell=one, loading="periodic", springs=False, rotation=rot), law=Newtonian(421.0),
                     mesh="coarse", comm=COMM)
        out[rot] = m.run([1.0, 100.0], show_progress=False).eta_RVE
        m.close()
    # a free fibre spins with the flow and stiffens the cell less than a held one
    assert np.all(out["free"] < out["prevented"])
    assert np.all(out["free"] > 421.0)
    np.testing.assert_allclose(out["free"][0], out["free"][1], rtol=1e-9)  # Newtonian: rate-independent


def test_extreme_thresholds_and_rates(model):
    st = model.setup
    rates = [1e-3, 2500.0]
    none = model.run(rates, springs=True, F_s=0.0, analysis="quasi-steady", show_progress=False)
    assert np.all(none.f_move == 1.0) and np.all(none.tau_fric == 0)
    huge = model.run(rates, springs=True, F_s=1e9, show_progress=False)
    np.testing.assert_array_equal(huge.U[:, st.free], 0.0)  # nothing moves but the North row
    np.testing.assert_allclose(huge.f_move, len(st.north) / len(st.spring_fibres))
    for r in (none, huge):
        for k in r.ARRAYS:
            v = np.asarray(getattr(r, k), dtype=float)
            assert np.all(np.isfinite(v)), k
    model.run(RATES, springs=True, F_s=0.01, show_progress=False)  # restore


@pytest.mark.parametrize("vf", [0.30, 0.65])
def test_packings_from_dilute_to_the_generators_maximum(vf):
    cell = rve_cell(seed=1, volume_fraction=vf)
    r = RVEModel(RVESetup(cell=cell), mesh="coarse", comm=COMM).run([0.01, 1000.0], show_progress=False)
    assert np.all(np.isfinite(r.eta_RVE)) and np.all(r.eta_RVE > 0)
    assert r.f_move[1] >= r.f_move[0]


def test_bad_input_names_the_problem():
    cell = rve_cell(seed=0)
    with pytest.raises(ValueError, match="F_s"):
        RVESetup(cell=cell, F_s=-0.01)
    with pytest.raises(ValueError, match="strain"):
        RVESetup(cell=cell, strain=0.0)
    nonorth = PeriodicCell(20.0, 20.0, (Fibre(5.0, 2.7, 5.0), Fibre(12.0, 10.0, 5.0)), (True, False), 0.01)
    with pytest.raises(GeometryError, match="no North fibres"):
        RVESetup(cell=nonorth)
    nosouth = PeriodicCell(20.0, 20.0, (Fibre(5.0, 17.3, 5.0), Fibre(12.0, 10.0, 5.0)), (True, False), 0.01)
    with pytest.raises(GeometryError, match="no South fibres"):
        RVESetup(cell=nosouth)
    with pytest.raises(GeometryError, match="overlap|closer"):
        PeriodicCell(20.0, 20.0, (Fibre(5.0, 2.7, 5.0), Fibre(8.0, 2.7, 5.0)), (True, False), 0.01)
    with pytest.raises(ValueError, match="periodic"):
        RVESetup(cell=cell, loading="periodic")
    with pytest.raises(TypeError, match="linear melt law"):
        RVEModel(RVESetup(cell=cell), law="cross")
    m = RVEModel(RVESetup(cell=cell), mesh="coarse")
    with pytest.raises(ValueError, match="positive"):
        m.run([0.0, 1.0])
    with pytest.raises(ValueError, match="preset"):
        RVEModel(RVESetup(cell=cell), mesh="huge")


def test_result_round_trip(tmp_path, springs):
    from micro.rve import RVEResult

    p = COMM.bcast(tmp_path, root=0) / "rve.h5"
    if COMM.rank == 0:
        springs.save(p)
    COMM.barrier()
    back = RVEResult.load(p)
    for k in springs.ARRAYS:
        np.testing.assert_array_equal(getattr(back, k), getattr(springs, k))
    assert back.setup["spring_fibres"] == springs.setup["spring_fibres"]
    assert back.last_to_move() == springs.last_to_move()


def test_arrangements_are_written_as_they_finish_and_resumed(tmp_path):
    from micro.rve import run_arrangements

    rates = [0.01, 1.0, 1000.0]
    tmp_path = COMM.bcast(tmp_path, root=0)  # one folder for all ranks
    res, info = run_arrangements([0, 1], mesh="coarse", rates=rates, out_dir=tmp_path, show_progress=False)
    assert info == {"computed": [0, 1], "loaded": [], "rates_computed": {0: 3, 1: 3}}
    assert sorted(p.name for p in tmp_path.iterdir()) == ["rve_seed0.h5", "rve_seed1.h5"]  # no temporary left
    COMM.barrier()
    if COMM.rank == 0:
        (tmp_path / "rve_seed1.h5").unlink()  # as if interrupted before the second finished
    COMM.barrier()
    again, info = run_arrangements([0, 1], mesh="coarse", rates=rates, out_dir=tmp_path, show_progress=False)
    assert info == {"computed": [1], "loaded": [0], "rates_computed": {0: 0, 1: 3}}
    for a, b in zip(res, again):
        np.testing.assert_allclose(b.eta_RVE, a.eta_RVE, rtol=1e-12)
    # a subset of the rates is all cached; a new rate is the only one run, and merged into the file
    sub, info = run_arrangements([0], mesh="coarse", rates=[1000.0, 0.01], out_dir=tmp_path, show_progress=False)
    assert info["rates_computed"] == {0: 0} and np.allclose(sub[0].gamma_dot, [1000.0, 0.01])
    np.testing.assert_allclose(sub[0].eta_RVE, res[0].eta_RVE[[2, 0]], rtol=1e-12)
    more, info = run_arrangements([0], mesh="coarse", rates=[0.01, 4.0, 1000.0], out_dir=tmp_path,
                                  show_progress=False)
    assert info["rates_computed"] == {0: 1} and np.allclose(more[0].gamma_dot, [0.01, 4.0, 1000.0])
    np.testing.assert_allclose(more[0].eta_RVE[[0, 2]], res[0].eta_RVE[[0, 2]], rtol=1e-12)
    COMM.barrier()
    from micro.rve import RVEResult

    assert np.allclose(RVEResult.load(tmp_path / "rve_seed0.h5").gamma_dot, [0.01, 1.0, 4.0, 1000.0])
    # other inputs (another F_s) are not taken from the cache
    _, info = run_arrangements([0], mesh="coarse", rates=rates, out_dir=tmp_path, setup_kw={"F_s": 0.02},
                               show_progress=False)
    assert info == {"computed": [0], "loaded": [], "rates_computed": {0: 3}}


def test_periodic_mode_with_springs_spans_force_free_to_affine():
    """Fully periodic packing on springs: F_s → 0 is the force-free packing; F_s → ∞
    holds every fibre on the affine shear (the stiffest response); between, the spring
    forces balance and f_move rises with rate."""
    from micro.packing import nna_packing

    cell = nna_packing(Lx=20.0, Ly=20.0, volume_fraction=0.5, periodic=(True, True), seed=2)
    base = RVESetup(cell=cell, loading="periodic", springs=False)
    m = RVEModel(base, law=Newtonian(421.0), mesh="coarse", comm=COMM)
    rates = np.logspace(-3, 3, 7)
    free = m.run(rates, show_progress=False)
    zero = m.run(rates, springs=True, F_s=0.0, show_progress=False)
    np.testing.assert_allclose(zero.eta_RVE, free.eta_RVE, rtol=1e-9)
    held = m.run(rates, springs=True, F_s=1e9, show_progress=False)
    assert np.all(held.f_move == 0)
    # every fibre on the affine shear, rate 1: the basis at those velocities; the stress
    # that does the work is the melt's dissipation over γ̇² × area
    a = m._frame(1.0)
    w = np.concatenate([[1.0], a])
    Mr = m._M[1:, :]  # melt force on the free unknowns, per column
    z = Mr @ w  # the springs hold what the melt pulls
    diss = float(np.dot(w, m._basis.macro[:, 0, 1])) * cell.Lx * cell.Ly * 1e-6 - float(np.dot(z, a))
    np.testing.assert_allclose(held.eta_RVE, diss / (cell.Lx * cell.Ly) * 1e6, rtol=1e-9)
    assert np.all(held.R_f == 0)  # nothing slides: the springs dissipate nothing
    mid = m.run(rates, springs=True, F_s=0.01, show_progress=False)
    assert np.all(np.diff(mid.f_move) >= 0) and mid.f_move[0] < mid.f_move[-1]
    assert np.all(free.eta_RVE <= mid.eta_RVE * (1 + 1e-9)) and np.all(mid.eta_RVE <= held.eta_RVE * (1 + 1e-9))
    # the spring forces balance (a free translation of the cell), to round-off of the melt
    # forces in the balance, which grow with the rate (µN per µm)
    melt_force = (np.abs(mid.D_p) + np.abs(mid.D_s)).max(axis=1)
    assert np.all(np.abs(mid.spring_force[:, :, 0].sum(axis=1)) <= 1e-8 * melt_force + 1e-9 * 0.01)
    assert np.all((mid.R_f >= 0) & (mid.R_f <= 1))
    m.close()


def test_periodic_mode_does_not_depend_on_the_origin():
    """The periodic loading of the same packing with the cell's origin moved (other fibres
    now cross the sides, their images moving with U + Ḡ·s): the same η_RVE to the coarse
    mesh's discretisation error (≈ 5e-4), the same fibres sliding, on springs and without,
    rotation prevented and free."""
    from micro.geometry import Fibre, PeriodicCell
    from micro.packing import nna_packing

    cell = nna_packing(Lx=20.0, Ly=20.0, volume_fraction=0.5, periodic=(True, True), seed=2)
    moved = PeriodicCell(cell.Lx, cell.Ly, tuple(Fibre((f.x - 7.3) % cell.Lx, (f.y - 11.9) % cell.Ly, f.d)
                                                 for f in cell.fibres), clearance=cell.clearance)
    crossing = lambda c: {k for k in range(len(c.fibres)) if len(c.images(k)) > 1}  # noqa: E731
    assert crossing(moved) != crossing(cell)
    rates = [0.01, 1.0, 100.0]
    for rotation in ("prevented", "free"):
        out = []
        for c in (cell, moved):
            m = RVEModel(RVESetup(cell=c, loading="periodic", F_s=0.01, rotation=rotation), law=Newtonian(421.0),
                         mesh="coarse", comm=COMM)
            out.append((m.run(rates, show_progress=False), m.run(rates, springs=False, show_progress=False)))
            m.close()
        (a, a0), (b, b0) = out
        np.testing.assert_allclose(b.eta_RVE, a.eta_RVE, rtol=3e-3)
        np.testing.assert_allclose(b0.eta_RVE, a0.eta_RVE, rtol=3e-3)
        assert np.all(np.abs(b.f_move - a.f_move) <= 1.0 / len(cell.fibres) + 1e-12)


def test_platens_and_two_fibre_cell_do_not_depend_on_the_origin():
    """The same pattern in the cells without a macroscopic gradient: the platens RVE with
    its origin moved along x (other fibres now East/West pairs) and the two-fibre cell
    with its origin moved in x and y (fibre 1 then crosses a corner). Their periodic
    images carry no jump (Ḡ·s = 0), so the results agree to the discretisation error."""
    from micro.fibre_flow import FibreFlowSolver
    from micro.mesh import MeshSpec, mesh_cell

    def moved(c, dx, dy):
        wrap = lambda v, L, p: v % L if p else v  # noqa: E731
        return PeriodicCell(c.Lx, c.Ly, tuple(Fibre(wrap(f.x - dx, c.Lx, c.periodic[0]),
                                                    wrap(f.y - dy, c.Ly, c.periodic[1]), f.d) for f in c.fibres),
                            periodic=c.periodic, clearance=c.clearance)

    cell = rve_cell(0)
    res = []
    for c in (cell, moved(cell, 13.7, 0.0)):
        m = RVEModel(RVESetup(cell=c), law=Newtonian(421.0), mesh="coarse", comm=COMM)
        res.append(m.run([0.01, 1.0, 100.0], show_progress=False))
        m.close()
    np.testing.assert_allclose(res[1].eta_RVE, res[0].eta_RVE, rtol=1e-3)
    # two meshes: a fibre right at its threshold may slide on one and not the other
    assert np.all(np.abs(res[1].f_move - res[0].f_move) <= 1.0 / len(RVESetup(cell=cell).spring_fibres) + 1e-12)
    tf = two_fibre_cell(gap=0.05)
    F = []
    for c in (tf, moved(tf, 2.0, 1.5)):
        s = FibreFlowSolver(mesh_cell(c, MeshSpec(h_max=0.2, h_min=0.01, gap_elements=1.0), comm=COMM),
                            Newtonian(421.0))
        s.solve(np.array([[0.0, 0.0], [1.0, 0.0]]))
        F.append(s.forces()["total"])
        s.destroy()
    assert [len(moved(tf, 2.0, 1.5).images(k)) for k in range(2)] == [4, 2]
    np.testing.assert_allclose(F[1][:, [0, 2]], F[0][:, [0, 2]], rtol=1e-4)  # drag and torque
