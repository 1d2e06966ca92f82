"""The fibre-flow solver: prescribed fibre forces (force-driven fibres) and the tangent
resistance, on the two-fibre cell."""

import numpy as np
import pytest

from micro.fibre_flow import FibreFlowSolver
from micro.geometry import two_fibre_cell
from micro.melt import Cross, Newtonian
from micro.mesh import MeshSpec, mesh_cell


@pytest.fixture(scope="module")
def cell_mesh():
    return mesh_cell(two_fibre_cell(), MeshSpec(h_max=0.2, h_min=0.01))


def test_linear_force_driven_fibre_matches_the_resistance(cell_mesh):
    s = FibreFlowSolver(cell_mesh, Newtonian(421.0))
    R, g0 = s.resistance([(1, 0), (1, 1)])
    F = np.array([[0.0, 0.0], [0.05, 0.0]])  # push fibre 2 in x; its y held (velocity 0)
    U, info = s.solve_loads(np.zeros((2, 2)), free=[(1, 0)], F_ext=F)
    assert U[1, 0] == pytest.approx(0.05 / R[1, 0, 0], rel=1e-9)
    np.testing.assert_allclose(s.tangent_resistance([(1, 0), (1, 1)]), -R, rtol=1e-8,
                               atol=1e-9 * np.abs(R).max())  # dM/dU = −R
    M = s.forces()["total"]
    assert M[1, 0] == pytest.approx(-0.05, rel=1e-9)
    s.destroy()


def test_nonlinear_force_driven_fibre_balances(cell_mesh):
    law = Cross(eta_0=421.0, lam=3.87e-4, m=0.7)
    s = FibreFlowSolver(cell_mesh, law)
    F = np.array([[0.0, 0.0], [5.0, 0.0]])  # strong enough to thin the melt in the gap
    U, info = s.solve_loads(np.zeros((2, 2)), free=[(1, 0)], F_ext=F, rtol=1e-10)
    M = s.forces()["total"]
    assert M[1, 0] == pytest.approx(-5.0, rel=1e-9)
    # shear-thinning: the fibre moves faster than a Newtonian η_0 melt would let it
    n = FibreFlowSolver(cell_mesh, Newtonian(421.0))
    R, _ = n.resistance([(1, 0)])
    assert U[1, 0] > 1.2 * 5.0 / R[1, 0, 0]
    s.destroy()
    n.destroy()


def test_rigid_group_column_is_the_sum_of_its_members(cell_mesh):
    """A platen moving a set of fibres together: by linearity its resistance column is
    the sum of the members' columns."""
    s = FibreFlowSolver(cell_mesh, Newtonian(421.0))
    R1, _ = s.resistance([(0, 0), (1, 0)])
    Rg, _ = s.resistance([[(0, 0), (1, 0)]])
    np.testing.assert_allclose(Rg[:, :, 0], R1[:, :, 0] + R1[:, :, 1], rtol=1e-9, atol=1e-9 * np.abs(R1).max())
    # both fibres moving together in a periodic cell: a rigid translation of everything, no force
    np.testing.assert_allclose(Rg[:, :2, 0], 0.0, atol=1e-9 * np.abs(R1).max())
    s.destroy()


def test_unknown_fibre_unknowns_are_named(cell_mesh):
    s = FibreFlowSolver(cell_mesh, Newtonian(421.0))
    with pytest.raises(ValueError, match=r"\(5, 0\) is not a fibre unknown"):
        s.resistance([(5, 0)])
    with pytest.raises(ValueError, match="not a fibre unknown"):
        s.solve_loads(np.zeros((2, 2)), free=[(1, 3)], F_ext=np.zeros((2, 2)))
    with pytest.raises(ValueError, match="shape"):
        s.solve(np.zeros((4, 2)))
    s.destroy()


def test_linear_solver_orders_with_amf_unless_the_user_says_otherwise():
    """The symmetric (LDLᵀ) factorisation uses MUMPS' AMF ordering (cheaper analysis at
    the RVE's size, bench/rve_factorisation.py); a user's -<prefix>mat_mumps_icntl_7
    still wins, and so do the solver's other prefixed MUMPS options."""
    from micro.fe import PETSc
    from micro.fibre_flow import FibreFlowSolver
    from micro.geometry import two_fibre_cell
    from micro.melt import Newtonian
    from micro.mesh import MeshSpec, mesh_cell

    cm = mesh_cell(two_fibre_cell(d_cl=0.05), MeshSpec(0.3, 0.05, 1.0))
    used = []
    for user in (None, 5):
        s = FibreFlowSolver(cm, Newtonian(421.0))
        prefix = s._ksp.getOptionsPrefix()
        opts = PETSc.Options()
        if user is not None:
            opts.setValue(f"{prefix}mat_mumps_icntl_7", user)
        try:
            s.resistance([(1, 0)])
            F = s._ksp.getPC().getFactorMatrix()
            used.append((F.getMumpsInfog(7), F.getMumpsIcntl(12)))
        finally:
            if user is not None:
                opts.delValue(f"{prefix}mat_mumps_icntl_7")
            s.destroy()
    assert used[0] == (2, 1)  # AMF, no compressed-graph pre-processing
    assert used[1][0] == 5  # METIS, as the user asked
