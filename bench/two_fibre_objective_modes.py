"""Experiment: the moving two-fibre path with upper-convected (objective) Maxwell modes (issue 3).

    .venv/bin/python bench/two_fibre_objective_modes.py [--rates 1000] [--offsets 0.1] [--steps 5 10 20]

The library's modes are linear: carried along the melt's paths but neither rotated nor
stretched, so they have no normal-stress difference, and the lift of the moving path is a
suction. Here each mode is an upper-convected Maxwell mode,

    τ_i + λ_i (Dτ_i/Dt − L τ_i − τ_i Lᵀ) = 2 η_i D,   L = ∇u,

which in steady shear has N1 = 2 η_i λ_i γ̇². The stretching term is added to the history
that the library's moving path carries along the paths, explicitly:
h^n = a τ^n + b0 2η D^n + λ b S(τ^n, u^n), S = L τ + τ Lᵀ, b = 1 − a (first order in the
stretching; the rest of the scheme as in the library). Serial; not in the library.
Writes bench/results/two_fibre_objective_modes.json.

What it found (2026-12-12, default mesh, 1000 1/s, 0.1 µm slide): at 5 and 10 steps the
lift is positive, the paper's sign, and large enough to lift fibre 2 off; at 20 steps
the mode stresses grow without bound over the last steps and the run stops (the
advection's sub-step guard). This explicit form is not a usable model: the stretching
needs an implicit or log-conformation treatment before the sign can be called measured.
"""

import argparse
import time

from _common import finish, machine, peak_rss_mb

from micro._dolfinx import MPI, PETSc, versions
from micro.two_fibre import TwoFibreModel, TwoFibreSetup

import ufl  # noqa: E402
from dolfinx import fem  # noqa: E402


class UpperConvected(TwoFibreModel):
    """The two-fibre model whose moving-path modes are upper-convected."""

    def _mode_history(self, fm, a, b0, b):
        if not hasattr(self, "_uc"):
            u, _ = ufl.split(fm.w)
            L = ufl.grad(u)
            D = ufl.sym(L)
            self._uc = []
            for i, m in enumerate(fm.modes):
                S = m["tau"].function_space
                ca, cb0, cs = (fem.Constant(fm.domain, PETSc.ScalarType(0.0)) for _ in range(3))
                e_i = fm.law.eta_modes[i] / fm.eta_ref
                tau = m["tau"]
                expr = fem.Expression(ca * tau + cb0 * 2.0 * e_i * D + cs * (ufl.dot(L, tau) + ufl.dot(tau, L.T)),
                                      S.element.interpolation_points)
                self._uc.append((ca, cb0, cs, expr))
        fm.update_history()  # τ^{n+1}
        lam = fm.law.lam
        for i, (m, (ca, cb0, cs, expr)) in enumerate(zip(fm.modes, self._uc)):
            ca.value, cb0.value, cs.value = a[i], b0[i], lam[i] * b[i]
            m["tmp"].interpolate(expr)
            m["tau"].x.array[:] = m["tmp"].x.array


class Raw:
    """Keeps the melt force at alignment before the contact's lift-off balance."""

    def _final_forces(self, solver, U):
        self.raw = solver.forces()["total"].copy()
        return super()._final_forces(solver, U)


class RawUpperConvected(Raw, UpperConvected):
    pass


class RawLinear(Raw, TwoFibreModel):
    pass


def run(cls, rate, offset, n_steps):
    t0 = time.perf_counter()
    m = cls(TwoFibreSetup(start_offset=offset), law="maxwell", analysis="transient", path="moving", n_steps=n_steps,
            comm=MPI.COMM_SELF)
    try:
        r = m.run([rate], show_progress=False)
        raw = m.raw  # the melt on fibre 2 held in contact, before any lift-off
        out = {"F_x_FM": float(-raw[1, 0]), "F_y_FM": float(raw[1, 1]), "lift_over_drag": float(raw[1, 1] / -raw[1, 0]),
               "separation_rate_um_s": float(r.separation_rate[0]), "in_contact": bool(r.in_contact[0]), "ok": True}
    except Exception as e:  # noqa: BLE001  (a blow-up is a result here: say which)
        out = {"ok": False, "error": f"{type(e).__name__}: {e}"}
    m.close()
    out.update(rate=rate, start_offset_um=offset, n_steps=n_steps, wall_s=time.perf_counter() - t0)
    return out


if __name__ == "__main__":
    p = argparse.ArgumentParser()
    p.add_argument("--rates", type=float, nargs="+", default=[1000.0])
    p.add_argument("--offsets", type=float, nargs="+", default=[0.1])
    p.add_argument("--steps", type=int, nargs="+", default=[5, 10, 20])
    args = p.parse_args()
    t_all = time.perf_counter()
    cases = []
    for rate in args.rates:
        for off in args.offsets:
            for n in args.steps:
                uc = run(RawUpperConvected, rate, off, n)
                lin = run(RawLinear, rate, off, n)
                uc["linear_lift_over_drag"] = lin.get("lift_over_drag")
                cases.append(uc)
                if uc["ok"]:
                    print(f"{rate:g} 1/s, offset {off:g} um, {n} steps: upper-convected lift {uc['F_y_FM']:.5g} uN = "
                          f"{uc['lift_over_drag']:.4f} x drag (linear modes {uc['linear_lift_over_drag']:.4f}); "
                          f"F_x,FM {uc['F_x_FM']:.5g}; " + ("in contact" if uc["in_contact"] else
                          f"lifts off at {uc['separation_rate_um_s']:.4g} um/s") + f"; {uc['wall_s']:.1f} s", flush=True)
                else:
                    print(f"{rate:g} 1/s, offset {off:g} um, {n} steps: {uc['error']}", flush=True)
    finish("two_fibre_objective_modes", {"wall_s": time.perf_counter() - t_all, "peak_rss_mb": peak_rss_mb(),
                                         "mpi_ranks": 1, "cases": cases, "F_N_uN": 0.2, "versions": versions(),
                                         "machine": machine()})
