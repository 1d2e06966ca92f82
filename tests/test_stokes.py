"""The FE melt solver on a flow that is not homogeneous: plane Poiseuille flow of a
strongly shear-thinning Cross melt, against its closed form. This is where Newton's
method does real work (the Newtonian predictor's parabola is wrong)."""

import numpy as np
import pytest

from micro.fe import MPI, dolfinx
from micro.melt import Cross, Newtonian
from micro.nonlinear import ConvergenceError
from micro.stokes import MeltFlowSolver
from micro.verification import poiseuille_fe

LAW = Cross(eta_0=421.0, lam=3.87e-4, m=0.7)


@pytest.mark.parametrize("wall_rate", [1e2, 1e4, 2.5e6])
def test_cross_poiseuille_against_closed_form(wall_rate):
    G = float(LAW.viscosity(wall_rate) * wall_rate)  # Pa/µm with H = 1 µm
    r = poiseuille_fe(LAW, G, ny=16)
    assert r["newton_iterations"] >= 1 and r["residual"] < 1e-10
    assert r["u_max_rel_error"] < 5e-3
    assert r["dpdx_rel_error"] < 5e-3


def test_poiseuille_converges_with_the_mesh():
    G = float(LAW.viscosity(1e4) * 1e4)
    e = [poiseuille_fe(LAW, G, ny=n)["u_max_rel_error"] for n in (8, 16, 32)]
    assert e[0] > e[1] > e[2]
    assert np.log2(e[1] / e[2]) > 1.5  # at least second order in the max norm at the dofs


def test_newtonian_is_one_linear_solve():
    mesh = dolfinx.mesh.create_unit_square(MPI.COMM_WORLD, 4, 4)
    s = MeltFlowSolver(mesh, Newtonian(eta=421.0))
    s.set_boundary_velocity(lambda x: np.vstack([x[1] * (1 - x[1]), 0.0 * x[0]]))
    info = s.solve_steady()
    assert info.iterations == 1 and info.refactorised
    info2 = s.solve_steady()
    assert not info2.refactorised  # the factorisation is reused
    s.destroy()


def test_failure_names_the_case():
    law = Cross(eta_0=421.0, lam=1.0, m=1.0)  # m = 1: the shear stress saturates at η0/λ
    mesh = dolfinx.mesh.create_rectangle(MPI.COMM_WORLD, [np.array([0.0, -1.0]), np.array([2.0, 1.0])], [4, 8])
    s = MeltFlowSolver(mesh, law, max_iter=8)
    s.set_boundary_velocity(lambda x: np.vstack([1e6 * (1 - x[1] ** 2) * (x[0] > 0.5), 0.0 * x[0]]))
    with pytest.raises(ConvergenceError, match="extreme case"):
        s.solve_steady(case="extreme case")
    with pytest.raises(ValueError, match="no steady Poiseuille"):
        poiseuille_fe(law, 1e3)


def test_bad_solver_inputs():
    mesh = dolfinx.mesh.create_unit_square(MPI.COMM_WORLD, 2, 2)
    with pytest.raises(TypeError, match="MeltLaw"):
        MeltFlowSolver(mesh, 421.0)
    with pytest.raises(ValueError, match="rate_floor"):
        MeltFlowSolver(mesh, LAW, rate_floor=0.0)
    with pytest.raises(ValueError, match="pressure_point"):
        MeltFlowSolver(mesh, LAW, pressure_point=(0.5, 0.3))
    s = MeltFlowSolver(mesh, LAW)
    with pytest.raises(ValueError, match="dt"):
        s.step(-1.0)
