"""The objective viscoelastic solver (micro.viscoelastic) and the confined-cylinder
benchmark (micro.confined_cylinder): Newtonian limit against micro.stokes, fully developed
channel flow against the closed form, the coarse cylinder's drag, the BDF2 step's order,
1 vs 2 ranks, errors."""

import math

import numpy as np
import pytest

from conftest import mpi_jsons

from micro.errors import InputError
from micro.nonlinear import ConvergenceError
from micro.fe import PETSc
from micro.confined_cylinder import ChannelFlow, channel_mesh, cylinder_mesh, drag_curve, oldroyd_b_fluid
from micro.viscoelastic import (ViscoelasticFluid, ViscoelasticSolver, fluid_from, shear_conformation,
                                sqrt_conformation)
from micro.melt import Newtonian
from micro.stokes import MeltForms

import ufl
from dolfinx import fem
from dolfinx.fem import petsc as fem_petsc

#: The coarse mesh of the tests (h on the cylinder 0.2 R; 734 cells).
H_COARSE = 0.2


@pytest.fixture(scope="module")
def coarse():
    return cylinder_mesh(H_COARSE)


def _stokes_drag(cm):
    """K of a Newtonian fluid from micro.stokes's Taylor–Hood forms, the benchmark's
    boundary conditions, one linear solve, the reaction on the cylinder's u_x dofs."""
    mf = MeltForms(cm.mesh, Newtonian(1.0))
    W = mf.W
    bcs = []

    def bc(name, sub, fn=None):
        Vc, _ = sub.collapse()
        g = fem.Function(Vc)
        if fn is not None:
            g.interpolate(fn)
        dofs = fem.locate_dofs_topological((sub, Vc), 1, cm.facets(name))
        bcs.append(fem.dirichletbc(g, dofs, sub))

    H = cm.H
    bc("inflow", W.sub(0), lambda x: np.vstack([1.5 * (1 - (x[1] / H) ** 2), 0 * x[0]]))
    bc("wall", W.sub(0))
    bc("cylinder", W.sub(0))
    bc("symmetry", W.sub(0).sub(1))
    bc("outflow", W.sub(0).sub(1))
    A = fem_petsc.assemble_matrix(mf.J, bcs=bcs)
    A.assemble()
    for b_ in bcs:
        b_.set(mf.w.x.array)
    b = fem_petsc.assemble_vector(mf.F)
    b.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)
    fem_petsc.set_bc(b, bcs, x0=mf.w.x.petsc_vec, alpha=-1.0)
    ksp = PETSc.KSP().create(cm.mesh.comm)
    ksp.setOperators(A)
    ksp.setType("preonly")
    ksp.getPC().setType("lu")
    ksp.getPC().setFactorSolverType("mumps")
    dx = b.duplicate()
    ksp.solve(b, dx)
    mf.w.x.petsc_vec.axpy(-1.0, dx)
    mf.w.x.scatter_forward()
    r = fem_petsc.assemble_vector(mf.F)  # the reaction: the residual without the conditions
    r.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)
    dofs = fem.locate_dofs_topological(W.sub(0).sub(0), 1, cm.facets("cylinder"))
    n_owned = W.dofmap.index_map.size_local * W.dofmap.index_map_bs
    dofs = dofs[dofs < n_owned]
    Fx = -float(np.sum(r.array[dofs]))
    return 2.0 * cm.mesh.comm.allreduce(Fx)


def test_newtonian_limit_is_micro_stokes(coarse):
    """No modes: the same Taylor–Hood discretisation as micro.stokes, the same drag but
    for the quadrature on the curved cells (degree 4 here, UFL's estimate there: 1e-8
    relative); with a mode at Wi = 0.001 (the conformation path) within 1e-5 of it
    (measured 3.4e-6: K falls by 2.15 from Wi = 0 to 0.1, 0.028 to 0.01)."""
    K_stokes = _stokes_drag(coarse)
    f0 = ChannelFlow(coarse, oldroyd_b_fluid(0.0))
    f0.solver.solve_steady()
    K0 = f0.drag_coefficient()
    assert K0 == pytest.approx(K_stokes, rel=1e-7)
    assert K0 == pytest.approx(132.36, rel=1e-3)  # the coarse mesh vs the literature's 132.36
    f = ChannelFlow(coarse, oldroyd_b_fluid(0.001))
    f.solver.solve_steady("Wi = 0.001")
    assert f.drag_coefficient() == pytest.approx(K0, rel=1e-5)
    assert f.drag_coefficient() < K0


def test_channel_conformation_is_the_closed_form():
    """Fully developed Poiseuille flow of Oldroyd-B (λ = 0.5 s, U = 1, H = 1: λ γ̇ up to
    1.5 at the wall): u is the parabola and c the closed form c_xx = 1 + 2(λu')²,
    c_xy = λu', c_yy = 1 in the upstream half x ≤ L/2 (the outflow's zero normal
    traction cannot carry the profile of τ_xx and bends the flow within ~H of it). The
    conformation's error falls faster than h (SUPG on P1: h^{3/2} in theory; measured
    0.034, 0.013, 0.0059 at h = 1/4, 1/8, 1/16, largest on the symmetry line)."""
    errs = []
    for h in (0.25, 0.125):
        cm = channel_mesh(h, H=1.0, L=6.0)
        f = ChannelFlow(cm, ViscoelasticFluid(G=[1.0], lam=[0.5], eta_s=0.5), U=1.0)
        f.solver.solve_steady()
        c = f.solver.conformation(0)
        x = c.function_space.tabulate_dof_coordinates()
        exact = np.column_stack(shear_conformation(0.5, 0.0, -3.0 * x[:, 1]))
        up = x[:, 0] <= 3.0
        errs.append(np.max(np.abs(c.x.array.reshape(-1, 3) - exact)[up]))
        V, m = f.solver.W.sub(0).collapse()
        u = f.solver.w.x.array[np.asarray(m)].reshape(-1, 2)
        xu = V.tabulate_dof_coordinates()
        up = xu[:, 0] <= 3.0
        assert np.max(np.abs(u[up, 0] - 1.5 * (1 - xu[up, 1] ** 2))) < 2e-3
        assert np.max(np.abs(u[up, 1])) < 2e-3
    assert errs[1] < 0.015, errs
    assert errs[0] / errs[1] > 2.2, errs


def test_giesekus_shear_conformation_solves_the_steady_equations():
    """Steady shear of a Giesekus mode: the closed form (Bird, Armstrong & Hassager, via
    micro.objective_melt) makes λ c^∇ + (c − I) + α (c − I)² vanish, component by
    component, and stays positive definite; α = 0 is Oldroyd-B's c_xy = W, c_xx = 1 + 2W²."""
    W = np.array([0.1, 1.0, 3.0, 10.0])
    for alpha in (0.1, 0.3, 0.5):
        cxx, cxy, cyy = shear_conformation(1.0, alpha, W)
        a, b, d = cxx - 1.0, cxy, cyy - 1.0  # c − I; the upper-convected derivative in steady shear
        res = [-2.0 * W * cxy + a + alpha * (a * a + b * b), -W * cyy + b + alpha * (a * b + b * d),
               d + alpha * (b * b + d * d)]
        for r in res:
            np.testing.assert_allclose(r / (1.0 + W ** 2), 0.0, atol=1e-12)
        assert np.all(cxx * cyy - cxy ** 2 > 0)
    cxx, cxy, cyy = shear_conformation(1.0, 0.0, W)
    np.testing.assert_array_equal(cxy, W)
    np.testing.assert_allclose(cxx, 1.0 + 2.0 * W ** 2, rtol=1e-15)


def test_giesekus_channel_conformation_is_the_closed_form():
    """The channel of the Oldroyd-B test with α = 0.3: shear-thinning, so the profile
    develops away from the inflow's parabola (over ~1.5 H here: the error on the axis
    is 0.035 at x = 0.75, 0.017 at 1.6), and where it has developed (1.5 ≤ x ≤ 3) the
    conformation is the steady-shear one of the local rate ∂u_x/∂y (the DEVSS-G
    gradient G_xy), about as close as Oldroyd-B's (0.013) on the same mesh."""
    cm = channel_mesh(0.125, H=1.0, L=6.0)
    f = ChannelFlow(cm, ViscoelasticFluid(G=[1.0], lam=[0.5], alpha=[0.3], eta_s=0.5), U=1.0)
    f.solver.solve_steady()
    c = f.solver.conformation(0)
    x = c.function_space.tabulate_dof_coordinates()
    P1 = fem.functionspace(cm.mesh, ("Lagrange", 1))  # the dof layout of c's components
    rate = fem.Function(P1)
    rate.interpolate(fem.Expression(ufl.split(f.solver.w)[2][0, 1], P1.element.interpolation_points))
    exact = np.column_stack(shear_conformation(0.5, 0.3, rate.x.array))
    up = (x[:, 0] >= 1.5) & (x[:, 0] <= 3.0)
    assert np.max(np.abs(c.x.array.reshape(-1, 3) - exact)[up]) < 0.02  # measured 0.0175, on y = 0
    # and it is not the Oldroyd-B state: the test can tell the two apart
    oldroyd = np.column_stack(shear_conformation(0.5, 0.0, rate.x.array))
    assert np.max(np.abs(c.x.array.reshape(-1, 3) - oldroyd)[up]) > 0.1


def test_coarse_cylinder_drag_at_wi_0_3(coarse):
    """K(Wi = 0.3) on the coarse mesh (h = 0.2 R): the bench's ladder puts it 0.05 %
    above the finest level (bench/results/oldroyd_cylinder.json); 0.2 % around the
    literature's 123.19 allows for that."""
    curve = drag_curve(coarse, [0.1, 0.2, 0.3])
    assert curve.highest_wi == 0.3 and curve.failure is None
    assert curve.K_at(0.3) == pytest.approx(123.19, rel=2e-3)


def test_a_wrong_root_is_caught_not_returned(coarse):
    """Wi = 0.3 straight from rest: Newton lands on a root of b² = c with a negative
    eigenvalue; the solver says so (continuation, as drag_curve does, avoids it)."""
    f = ChannelFlow(coarse, oldroyd_b_fluid(0.3))
    with pytest.raises(ConvergenceError, match="Wi = 0.3: the square-root conformation of mode 0 lost positive"):
        f.solver.solve_steady("Wi = 0.3")


def _split(fl):
    return ViscoelasticFluid(G=[0.3 * fl.G[0], 0.7 * fl.G[0]], lam=[fl.lam[0]] * 2, eta_s=fl.eta_s)


def test_two_modes_of_the_same_time_are_one(coarse):
    """Splitting the mode's G in two modes with the same λ gives the same drag (Wi 0.1,
    then 0.2 by continuation)."""
    one = ChannelFlow(coarse, oldroyd_b_fluid(0.1))
    two = ChannelFlow(coarse, _split(oldroyd_b_fluid(0.1)))
    for wi in (0.1, 0.2):
        one.solver.set_fluid(oldroyd_b_fluid(wi))
        one.solver.solve_steady()
        two.solver.set_fluid(_split(oldroyd_b_fluid(wi)))
        two.solver.solve_steady()
    assert two.drag_coefficient() == pytest.approx(one.drag_coefficient(), rel=1e-9)


def _couette_solver(lam=1.0, rate=1.0):
    cm = channel_mesh(0.5, H=1.0, L=1.0)
    s = ViscoelasticSolver(cm.mesh, ViscoelasticFluid(G=[1.0], lam=[lam], eta_s=0.5))
    shear = lambda x: np.vstack([rate * x[1], 0 * x[0]])  # noqa: E731
    for name in ("inflow", "wall", "symmetry"):
        s.velocity_bc(cm.facets(name), shear)
    s.velocity_bc(cm.facets("outflow"), component=1)
    return s


def _couette_startup(dt, t_end, lam=1.0, rate=1.0):
    """Start-up of simple shear u = (γ̇ y, 0) on the unit square (no inertia: the flow is
    instantly the linear profile, the conformation uniform, so the inflow at x = 0 needs
    no conformation condition: a uniform b satisfies the discrete equations); the mean
    and the spread of c over the vertices at t_end."""
    s = _couette_solver(lam, rate)
    for _ in range(int(round(t_end / dt))):
        s.step(dt)
    c = s.conformation(0).x.array.reshape(-1, 3)
    return c.mean(axis=0), np.ptp(c, axis=0)


def test_bdf2_startup_of_shear_is_second_order():
    """c_xy(t) = W(1 − e^{−t/λ}), c_xx = 1 + 2W²(1 − e^{−s} − s e^{−s}) (W = λγ̇, s = t/λ):
    the error at t = λ falls fourfold per halved step."""
    s = 1.0
    exact = np.array([1.0 + 2.0 * (1 - math.exp(-s) - s * math.exp(-s)), 1.0 - math.exp(-s), 1.0])
    errs = []
    for dt in (0.1, 0.05, 0.025):
        mean, spread = _couette_startup(dt, 1.0)
        assert np.max(spread) < 1e-10  # uniform: no spatial error
        errs.append(np.max(np.abs(mean - exact)))
    orders = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    assert np.all(orders > 1.9) and np.all(orders < 2.2), (errs, orders)  # measured 1.96, 2.00


def test_startup_of_the_cylinder_flow_reaches_the_steady_drag(coarse):
    """Start-up of the coarse cylinder flow at Wi = 0.3 (BDF2, dt = λ/3): K rises from
    the solvent's instant response to the steady solve's K, 3.9e-6 short of it at
    t = 12 λ (the slowest part decays about e-fold per 1.1 λ)."""
    K_steady = drag_curve(coarse, [0.1, 0.2, 0.3]).K_at(0.3)
    f = ChannelFlow(coarse, oldroyd_b_fluid(0.3))
    lam = f.solver.fluid.lam[0]
    Ks = []
    for _ in range(36):
        f.solver.step(lam / 3)
        Ks.append(f.drag_coefficient())
    assert Ks[0] < 0.75 * K_steady and np.all(np.diff(Ks) > 0)
    assert f.solver.time == pytest.approx(12 * lam)
    assert Ks[-1] == pytest.approx(K_steady, rel=1e-5) and Ks[-1] < K_steady


def test_a_failed_step_is_not_taken():
    """A step whose Newton fails leaves the state, the history and the time as they
    were: the same steps after it give the same answer as without the failure."""
    ref = _couette_solver()
    for _ in range(3):
        ref.step(0.1)
    s = _couette_solver()
    s.step(0.1)
    s.max_iter = 0
    before = s.w.x.array.copy()
    with pytest.raises(ConvergenceError, match="at t = 0.2 s"):
        s.step(0.1)
    assert np.array_equal(s.w.x.array, before) and s.time == pytest.approx(0.1)
    s.max_iter = 25
    s.step(0.1)
    s.step(0.1)
    np.testing.assert_allclose(s.w.x.array, ref.w.x.array, rtol=0, atol=1e-12)


_MPI_CODE = """
import json, sys
sys.path.insert(0, '.')
from micro.confined_cylinder import cylinder_mesh, drag_curve
from micro.fe import MPI
K = drag_curve(cylinder_mesh(0.2), [0.1, 0.2, 0.3]).K_at(0.3)
if MPI.COMM_WORLD.rank == 0:
    print(json.dumps({"K": K, "ranks": MPI.COMM_WORLD.size}))
"""


@pytest.mark.mpi
def test_one_and_two_ranks_same_drag(mpiexec):
    one, two = mpi_jsons(mpiexec, _MPI_CODE).values()
    assert two["ranks"] == 2
    assert two["K"] == pytest.approx(one["K"], rel=1e-9)


def test_any_law_with_the_attributes_is_a_fluid():
    """A law object with G, lam, alpha, eta_s (as micro.objective_melt's) is read as the
    plain numbers; alpha is optional (Oldroyd-B); one without them is refused by name."""
    from types import SimpleNamespace

    fl = fluid_from(SimpleNamespace(G=np.array([2.0, 3.0]), lam=np.array([0.1, 1.0]), alpha=[0.0, 0.2], eta_s=0.5))
    assert fl == ViscoelasticFluid(G=[2.0, 3.0], lam=[0.1, 1.0], alpha=[0.0, 0.2], eta_s=0.5)
    assert fl.eta0 == pytest.approx(0.5 + 0.2 + 3.0)
    assert fluid_from(SimpleNamespace(G=[1.0], lam=[2.0], eta_s=0.0)).alpha == (0.0,)
    assert ViscoelasticFluid(G=[1.0, 2.0], lam=[1.0, 2.0], alpha=0.1, eta_s=1.0).alpha == (0.1, 0.1)
    with pytest.raises(InputError, match="needs attributes G, lam, eta_s"):
        fluid_from(Newtonian(1.0))


def test_bad_parameters_are_named():
    with pytest.raises(InputError, match="relaxation time lam must be positive"):
        ViscoelasticFluid(G=[1.0], lam=[-1.0], eta_s=1.0)
    with pytest.raises(InputError, match=r"alpha must be in \[0, 1/2\]"):
        ViscoelasticFluid(G=[1.0], lam=[1.0], alpha=[0.6], eta_s=1.0)
    with pytest.raises(InputError, match="modulus G"):
        ViscoelasticFluid(G=[0.0], lam=[1.0], eta_s=1.0)
    with pytest.raises(InputError, match="one entry per mode"):
        ViscoelasticFluid(G=[1.0, 2.0], lam=[1.0], eta_s=1.0)
    with pytest.raises(InputError, match="positive definite"):
        sqrt_conformation([1.0], [2.0], [1.0])


def test_newton_failure_names_the_case_and_residual(coarse):
    f = ChannelFlow(coarse, oldroyd_b_fluid(0.5), max_iter=1)
    with pytest.raises(ConvergenceError, match=r"Wi = 0.5: Newton did not converge in 1 iterations, residual "
                                               r"[0-9.e+-]+ \(relative\)"):
        f.solver.solve_steady("Wi = 0.5")
