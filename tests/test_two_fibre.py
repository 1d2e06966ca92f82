"""The two-fibre model (paper sec. 3.1): the checks the issue lists, asserted."""

import numpy as np
import pytest

from micro.two_fibre import DEFAULT_RATES, TwoFibreModel, TwoFibreResult, TwoFibreSetup, no_polymer_path

MU_FN = 0.05 * 0.2


@pytest.fixture(scope="module")
def model():
    m = TwoFibreModel(TwoFibreSetup(), law="maxwell")
    yield m
    m.close()


@pytest.fixture(scope="module")
def coulomb(model):
    return model.run(DEFAULT_RATES, show_progress=False)


@pytest.fixture(scope="module")
def spring(model):
    return model.run(DEFAULT_RATES, friction="spring", show_progress=False)


def test_rates_cover_the_paper(coulomb):
    g = coulomb.gamma_dot
    assert g.size >= 13 and g.min() == pytest.approx(1e-3) and g.max() == pytest.approx(1e3)
    for r in (0.01, 0.5, 4.0, 100.0, 1000.0):
        assert np.any(np.isclose(g, r))


def test_force_balances(coulomb, spring):
    for r in (coulomb, spring):
        np.testing.assert_allclose(r.F_y_FM + r.F_y_FF, r.setup.F_N, rtol=1e-6)  # on fibre 2
        np.testing.assert_allclose(r.F_N_check, r.setup.F_N, rtol=1e-6)  # recovered from fibre 1's side
        np.testing.assert_allclose(r.F_x_FM + r.F_x_FF, r.F_x, rtol=1e-6)  # F_x is fibre 1's reaction


def test_without_polymer_friction_only():
    r = TwoFibreModel(TwoFibreSetup(polymer=False)).run(show_progress=False)
    np.testing.assert_allclose(r.F_x, MU_FN, rtol=1e-12)
    np.testing.assert_allclose(r.eta * r.gamma_dot, 1754.386, rtol=1e-5)  # η = 1754/γ̇ Pa·s
    assert r.mesh == {}  # no mesh was built


def test_paper_checks_with_polymer(coulomb):
    r = coulomb
    assert r.at(1e-3)["F_x"] == pytest.approx(MU_FN, rel=0.02)
    assert r.at(1e-2)["F_x"] == pytest.approx(MU_FN, rel=0.15)
    assert 1.6 <= r.at(0.1)["F_x"] / MU_FN <= 2.6  # "about double" (paper: ≈ 0.02 µN)
    assert r.at(1000.0)["F_x"] > 1000 * MU_FN
    sel = (r.gamma_dot >= 0.1) & (r.gamma_dot <= 100)
    slope = np.polyfit(np.log(r.gamma_dot[sel]), np.log(r.eta[sel]), 1)[0]
    assert -0.15 < slope < 0.05  # near-Newtonian (friction alone: slope −1)
    assert np.all(r.in_contact)


def test_spring_reproduces_friction(coulomb, spring):
    np.testing.assert_allclose(spring.F_x, coulomb.F_x, rtol=0.02)
    np.testing.assert_allclose(spring.eta, coulomb.eta, rtol=0.02)


def test_lift_is_small_at_alignment(coulomb):
    # a viscous (quasi-steady) melt gives no lift at the symmetric aligned instant; what
    # is left is the mesh's asymmetry, orders of magnitude below the drag
    assert np.all(np.abs(coulomb.F_y_FM) < 1e-4 * coulomb.F_x_FM)


def test_result_round_trips_through_hdf5(coulomb, tmp_path):
    p = tmp_path / "two_fibre.h5"
    coulomb.save(p)
    back = TwoFibreResult.load(p)
    for k in TwoFibreResult.ARRAYS:
        np.testing.assert_array_equal(getattr(back, k), getattr(coulomb, k))
    assert back.setup == coulomb.setup and back.mesh["triangles"] == coulomb.mesh["triangles"]
    assert "dolfinx" in back.provenance


def test_no_polymer_path_is_mu_FN_at_alignment():
    st = TwoFibreSetup()
    p = no_polymer_path(st, np.linspace(-2.5, 2.5, 101))
    i = 50
    assert p["F_x_coulomb"][i] == pytest.approx(MU_FN, rel=1e-9)
    assert p["F_x_spring"][i] == pytest.approx(MU_FN, rel=1e-9)
    # climbing (left of the top) costs more, descending less
    assert p["F_x_coulomb"][0] > MU_FN > p["F_x_coulomb"][-1]


@pytest.mark.parametrize(
    "kw, match",
    [({"d_cl": 0.0}, "d_cl"), ({"mu_f": -0.1}, "mu_f"), ({"F_N": -1.0}, "F_N"), ({"friction": "glue"}, "friction"),
     ({"d_f": float("nan")}, "d_f"), ({"spring_travel": 0.0}, "spring_travel")],
)
def test_bad_setup(kw, match):
    with pytest.raises(ValueError, match=match):
        TwoFibreSetup(**kw)


def test_bad_rates_and_analysis():
    m = TwoFibreModel(TwoFibreSetup(polymer=False))
    with pytest.raises(ValueError, match="rate"):
        m.run([0.1, 0.0])
    with pytest.raises(ValueError, match="analysis"):
        TwoFibreModel(analysis="explicit")


# ------------------------------------------------------------------------------------
# transient analysis


@pytest.fixture(scope="module")
def transient():
    m = TwoFibreModel(TwoFibreSetup(), law="maxwell", analysis="transient", n_steps=5)
    yield m
    m.close()


def test_transient_follows_the_correspondence_principle(transient, coulomb):
    """On a fixed configuration the velocity field of a linear viscoelastic melt is the
    Newtonian one, so the melt force after sliding for t_s is the quasi-steady force
    times η⁺(t_s)/η_0: the FE time stepping must reproduce that."""
    from micro.calibration import peek_380C

    r = transient.run(DEFAULT_RATES, show_progress=False)
    law = peek_380C("maxwell")
    t_s = r.setup.start_offset / r.v_s
    expect = coulomb.F_x_FM * law.shear_viscosity(1.0, t_s) / law.eta0  # η⁺ at t = strain/rate
    np.testing.assert_allclose(r.F_x_FM, expect, rtol=1e-4)
    np.testing.assert_allclose(r.F_x_FM + r.F_x_FF, r.F_x, rtol=1e-6)
    np.testing.assert_allclose(r.F_N_check, r.setup.F_N, rtol=1e-6)
    # memory matters only where t_s is not long against the relaxation times
    assert r.at(1e-3)["F_x"] == pytest.approx(coulomb.at(1e-3)["F_x"], rel=1e-9)
    assert r.at(1000.0)["F_x"] < 0.95 * coulomb.at(1000.0)["F_x"]
    assert r.analysis == "transient"


@pytest.mark.parametrize("rate, n_steps", [(1e-3, 1), (1e-3, 5), (2500.0, 1), (2500.0, 200)])
def test_transient_steps_far_above_and_below_the_relaxation_time(rate, n_steps):
    """dt from 4·10⁶ λ_min (10⁻³ 1/s, one step) to 0.05 λ_min (2500 1/s, 200 steps)."""
    from micro.calibration import peek_380C

    from micro.mesh import MeshSpec

    m = TwoFibreModel(TwoFibreSetup(), analysis="transient", n_steps=n_steps, mesh=MeshSpec(h_max=0.2, h_min=0.01))
    r = m.run([rate], show_progress=False)
    q = TwoFibreModel(TwoFibreSetup(), mesh=m.mesh_spec).run([rate], show_progress=False)
    m.close()
    law = peek_380C("maxwell")
    t_s = r.setup.start_offset / r.v_s[0]
    assert np.isfinite(r.F_x[0])
    assert r.F_x_FM[0] == pytest.approx(q.F_x_FM[0] * float(law.shear_viscosity(1.0, t_s)) / law.eta0, rel=1e-4)


def test_transient_of_a_memoryless_melt_is_the_quasi_steady_answer():
    from micro.mesh import MeshSpec

    mesh = MeshSpec(h_max=0.2, h_min=0.01)
    q = TwoFibreModel(TwoFibreSetup(), law="cross", mesh=mesh).run([0.1, 100.0], show_progress=False)
    t = TwoFibreModel(TwoFibreSetup(), law="cross", mesh=mesh, analysis="transient").run([0.1, 100.0], show_progress=False)
    np.testing.assert_allclose(t.F_x, q.F_x, rtol=1e-12)


def test_transient_spring_matches_friction(transient):
    a = transient.run([0.01, 4.0, 1000.0], show_progress=False)
    b = transient.run([0.01, 4.0, 1000.0], friction="spring", show_progress=False)
    np.testing.assert_allclose(b.F_x, a.F_x, rtol=0.02)


def test_step1_squeeze_is_slow_against_the_melt_memory():
    from micro.mesh import MeshSpec

    m = TwoFibreModel(TwoFibreSetup(), mesh=MeshSpec(h_max=0.2, h_min=0.01))
    s1 = m.step1_approach(n_points=4)
    assert np.all(np.diff(np.abs(s1["velocity_um_per_s"])) > 0)  # the narrower the gap, the slower
    assert s1["t1_over_lambda_max"] > 10
    with pytest.raises(ValueError, match="start_gap"):
        m.step1_approach(start_gap=0.005)


def test_no_polymer_run_needs_no_fe_stack():
    """Leave out what the run does not need: without polymer, no mesh and no DOLFINx."""
    import subprocess
    import sys

    code = ("import sys\nfrom micro.two_fibre import TwoFibreModel, TwoFibreSetup\n"
            "r = TwoFibreModel(TwoFibreSetup(polymer=False)).run([0.1, 1.0], show_progress=False)\n"
            "assert 'dolfinx' not in sys.modules and 'gmsh' not in sys.modules, sorted(sys.modules)\n"
            "print(r.F_x.tolist())\n")
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr
    assert "0.01" in p.stdout
