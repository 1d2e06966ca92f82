"""Melt laws: validation, closed forms, the time integrator's limits."""

import numpy as np
import pytest

from micro.melt import CarreauYasuda, Cross, MultiModeMaxwell, Newtonian


@pytest.mark.parametrize(
    "make, field",
    [
        (lambda: Cross(eta_0=-1.0, lam=1e-3, m=0.7), "eta_0"),
        (lambda: Cross(eta_0=421.0, lam=0.0, m=0.7), "lam"),
        (lambda: Cross(eta_0=421.0, lam=1e-3, m=float("nan")), "m"),
        (lambda: Cross(eta_0=421.0, lam=1e-3, m=1.5), "m"),
        (lambda: Cross(eta_0=421.0, lam=1e-3, m=0.7, eta_inf=500.0), "eta_inf"),
        (lambda: CarreauYasuda(eta_0=421.0, lam=1e-3, a=-2.0, n=0.3), "a"),
        (lambda: CarreauYasuda(eta_0=421.0, lam=1e-3, a=2.0, n=0.0), "n"),
        (lambda: Newtonian(eta=0.0), "eta"),
        (lambda: MultiModeMaxwell(G=(1e5, -1.0), lam=(1e-3, 1e-2)), "G"),
        (lambda: MultiModeMaxwell(G=(1e5, 1e4), lam=(1e-3, float("inf"))), "lam"),
        (lambda: MultiModeMaxwell(G=(1e5, 1e4), lam=(1e-3,)), "modes"),
        (lambda: MultiModeMaxwell(G=(1e5,), lam=(1e-3,), eta_s=-1.0), "eta_s"),
    ],
)
def test_bad_parameters_name_the_field(make, field):
    with pytest.raises(ValueError, match=field):
        make()


@pytest.mark.parametrize("rate", [0.0, -1.0, float("nan")])
def test_bad_rates_are_rejected(rate):
    with pytest.raises(ValueError, match="rate"):
        Cross(eta_0=421.0, lam=1e-3, m=0.7).shear_viscosity(rate)
    with pytest.raises(ValueError, match="rate"):
        MultiModeMaxwell(G=(1e5,), lam=(1e-3,)).shear_viscosity(rate, 0.01)


def test_generalized_newtonian_closed_forms():
    law = Cross(eta_0=421.0, lam=1e-3, m=0.7)
    assert law.shear_viscosity(1e-6) == pytest.approx(421.0, rel=1e-4)
    assert law.viscosity(1e3) == pytest.approx(421.0 / 2.0)  # half-way at γ̇ = 1/λ
    # planar extension: γ̇ = 2 ε̇ and η_E = 4 η(2 ε̇); Trouton 4 in the Newtonian limit
    assert law.planar_extensional_viscosity(50.0) == pytest.approx(4 * law.viscosity(100.0))
    assert law.trouton_ratio(1e-6) == pytest.approx(4.0, rel=1e-4)
    cy = CarreauYasuda(eta_0=421.0, lam=1e-3, a=0.7, n=0.3)  # a = m, n = 1 − m is the Cross law
    g = np.logspace(-3, 4, 15)
    np.testing.assert_allclose(cy.viscosity(g), law.viscosity(g), rtol=1e-12)


def test_maxwell_startup_and_prf_parameters():
    law = MultiModeMaxwell.from_viscosities([300.0, 100.0], [1e-4, 1e-2])
    assert law.eta0 == pytest.approx(400.0)
    assert law.stiffness_ratios.sum() == pytest.approx(1.0)
    np.testing.assert_allclose(law.abaqus_A, 1.0 / (3.0 * np.array([300.0, 100.0])))
    # start-up: η⁺(t) = Σ η_i (1 − exp(−t/λ_i)), t = strain / rate
    t = 0.01 / 10.0
    expect = 300 * (1 - np.exp(-t / 1e-4)) + 100 * (1 - np.exp(-t / 1e-2))
    assert law.shear_viscosity(10.0, 0.01) == pytest.approx(expect)
    assert law.shear_viscosity(10.0) == pytest.approx(400.0)  # steady: Newtonian
    assert law.trouton_ratio(1e3, 0.01) == pytest.approx(4.0)  # linear law: 4 at every rate


@pytest.mark.parametrize("ratio", [1e-6, 1e-3, 1.0, 1e3, 1e6, 1e12])
def test_maxwell_step_coefficients_stable_for_any_step(ratio):
    law = MultiModeMaxwell(G=(1e6,), lam=(1e-5,))
    a, b = law.step_coefficients(ratio * 1e-5)
    assert np.all((a >= 0) & (a <= 1)) and np.all((b >= 0) & (b <= 1))
    assert a + b == pytest.approx(1.0)
    if ratio >= 1e3:  # far longer than λ: the viscous limit, no oscillation
        assert a[0] < 1e-300 or a[0] == 0.0
    with pytest.raises(ValueError, match="dt"):
        law.step_coefficients(0.0)


@pytest.mark.parametrize("ratio", [1e-7, 1e-5, 1e-4 * 0.999, 1e-4 * 1.001, 0.3, 1.0, 30.0, 1e6])
def test_maxwell_linear_rate_step_is_the_exact_update(ratio):
    """τ' = (2ηD − τ)/λ with D linear over the step: the coefficients give the exact
    solution, for steps far below to far above λ (across the series branch at 1e-4)."""
    from scipy.integrate import quad

    lam, eta = 1e-5, 10.0
    law = MultiModeMaxwell(G=(eta / lam,), lam=(lam,))
    dt = ratio * lam
    a, b1, b0 = law.step_coefficients_linear(dt)
    tau0, D0, D1 = 0.7, 0.2, -1.3
    D = lambda s: D0 + (D1 - D0) * s / dt  # noqa: E731
    # the memory integral, in the time r = dt − s before the step's end (e^−50 beyond 50 λ)
    exact = tau0 * np.exp(-dt / lam) + quad(lambda r: np.exp(-r / lam) / lam * 2 * eta * D(dt - r), 0.0,
                                            min(dt, 50 * lam), epsabs=0.0, epsrel=1e-13, limit=200)[0]
    got = a[0] * tau0 + 2 * eta * (b1[0] * D1 + b0[0] * D0)
    assert got == pytest.approx(exact, rel=1e-9, abs=1e-12 * eta)
    assert b0[0] + b1[0] == pytest.approx(law.step_coefficients(dt)[1][0], rel=1e-12)
    assert 0.0 <= b0[0] and 0.0 <= b1[0] <= 1.0


def test_parameters_are_plain_data():
    p = MultiModeMaxwell.from_viscosities([1.0, 2.0], [1e-3, 1e-2]).parameters()
    assert p["kind"] == "maxwell" and isinstance(p["G"], list)
    assert Cross(eta_0=1.0, lam=1.0, m=0.5).parameters()["kind"] == "cross"
