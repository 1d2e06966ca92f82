"""Experiment: the moving two-fibre path with upper-convected (objective) Maxwell modes (issue 3).

    .venv/bin/python bench/two_fibre_objective_modes.py [--rates 1 10 100 1000] [--offsets 0.1 0.5]
                                                        [--steps 10 20 40] [--schemes implicit explicit]

The library's modes are linear: carried along the melt's paths but neither rotated nor
stretched, so they have no normal-stress difference, and the lift of the moving path is a
suction. Here each mode is an upper-convected Maxwell mode,

    τ_i + λ_i (Dτ_i/Dt − L τ_i − τ_i Lᵀ) = 2 η_i D,   L = ∇u,

which in steady shear has N1 = 2 η_i λ_i γ̇². The stretching term is added to the history
that the library's moving path carries along the paths, explicitly:
h^n = a τ^n + b0 2η D^n + λ b S(τ^n, u^n), S = L τ + τ Lᵀ, b = 1 − a (first order in the
stretching; the rest of the scheme as in the library), or with the step's own part of
the stretching implicit (UpperConvectedImplicit, the default here). Serial; not in the
library.
Writes bench/results/two_fibre_objective_modes.json.

What it found (2026-12-12, default mesh; the table is on docs/results/two_fibre.md):
* with the stretching explicit in the history (``--schemes explicit --rates 1000
  --offsets 0.1 --steps 5 10 20``) the lift is +0.39 and +0.42 × the drag at 5 and 10
  steps, and at 20 steps the stresses grow without bound and the run stops;
* with the step's part implicit (the default) it is stable, and the lift is positive at
  every rate tried, 1 to 1000 1/s: the paper's sign, where the linear modes give a
  suction. It converges at first order where the step resolves the gap's rate
  (dt·γ̇_gap ≲ 0.25, γ̇_gap ≈ v_s/d_cl, i.e. n_steps ≳ 400 × start_offset/µm): for the
  0.1 µm slide, 40 steps; for 0.5 µm, not at 40 steps, and those lifts are not
  converged (at 1000 1/s +0.75, +0.96, +0.90 × the drag at 10, 20, 40 steps).
"""

import argparse
import time

from _common import finish, machine, peak_rss_mb

from micro.fe import MPI, PETSc, versions
from micro.two_fibre import TwoFibreModel, TwoFibreSetup

import ufl  # noqa: E402
from dolfinx import fem  # noqa: E402


class UpperConvected(TwoFibreModel):
    """The two-fibre model whose moving-path modes are upper-convected, the stretching
    explicit in the carried history (weight b = b0 + b1)."""

    def _stretch_exprs(self, fm):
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
        return self._uc

    def _mode_history(self, fm, a, b0, b):
        fm.update_history()  # τ^{n+1}
        lam = fm.law.lam
        for i, (m, (ca, cb0, cs, expr)) in enumerate(zip(fm.modes, self._stretch_exprs(fm))):
            ca.value, cb0.value, cs.value = a[i], b0[i], lam[i] * b[i]
            m["tmp"].interpolate(expr)
            m["tau"].x.array[:] = m["tmp"].x.array


class UpperConvectedImplicit(UpperConvected):
    """The same, with the stretching over the step split as the rate is:
    τ^{n+1} = a τ^n + b1 (2η D^{n+1} + λ S^{n+1}) + b0 (2η D^n + λ S^n). The b0 part is in
    the carried history; the b1 part is in the step's momentum balance with the stress
    lagged by one step, S^{n+1} ≈ L^{n+1} τ^n + τ^n (L^{n+1})ᵀ (τ^n carried along the
    paths with the history): linear in the new velocity, so the step is one
    (non-symmetric, LU) solve, first order in the step."""

    def _carried(self, fm):
        if not hasattr(self, "_prev"):
            self._prev = [fem.Function(m["tau"].function_space, name=f"tau_prev_{i}") for i, m in enumerate(fm.modes)]
        return [m["tau"] for m in fm.modes] + self._prev

    def _path_tools(self):
        out = super()._path_tools()
        if not hasattr(self, "_implicit"):
            solver, fm = self._solver, self._solver.forms
            self._carried(fm)
            u, _ = ufl.split(fm.w)
            v, _ = ufl.TestFunctions(fm.W)
            L = ufl.grad(u)
            self._c = [fem.Constant(fm.domain, PETSc.ScalarType(0.0)) for _ in fm.modes]
            self._S_new = []
            for c, tp in zip(self._c, self._prev):  # λ b1 S(τ^n, L^{n+1})
                self._S_new.append(c * (ufl.dot(L, tp) + ufl.dot(tp, L.T)))
            extra = sum(ufl.inner(Sn, ufl.sym(ufl.grad(v))) * ufl.dx for Sn in self._S_new)
            F = fm.F_ufl + extra
            fm.F = fem.form(F)
            fm.J = fem.form(ufl.derivative(F, fm.w, ufl.TrialFunction(fm.W)))
            pc = solver._ksp.getPC()
            pc.setType("lu")
            pc.setFactorSolverType("mumps")
            self._S_expr = [fem.Expression(Sn, tp.function_space.element.interpolation_points)
                            for Sn, tp in zip(self._S_new, self._prev)]
            self._implicit = True
        for tp in self._prev:  # a new run starts from rest
            tp.x.array[:] = 0.0
        return out

    def _mode_history(self, fm, a, b0, b):
        lam = fm.law.lam
        b1 = b - b0
        stretch = []
        for m, e in zip(fm.modes, self._S_expr):  # the step's implicit part, with the new velocity
            m["tmp"].interpolate(e)
            stretch.append(m["tmp"].x.array.copy())
        fm.update_history()  # h + b1 2η D^{n+1} (after the first step: b 2η D¹)
        for m, s_, tp in zip(fm.modes, stretch, self._prev):
            m["tau"].x.array[:] += s_  # τ^{n+1}
            tp.x.array[:] = m["tau"].x.array  # kept, and carried, for the next step's stretching
        for i, (m, (ca, cb0, cs, expr)) in enumerate(zip(fm.modes, self._stretch_exprs(fm))):  # h^{n+1}
            ca.value, cb0.value, cs.value = a[i], b0[i], lam[i] * b0[i]
            m["tmp"].interpolate(expr)
            m["tau"].x.array[:] = m["tmp"].x.array
        for c, li, bi in zip(self._c, lam, b1):  # the next step's implicit coefficient
            c.value = li * bi


class Raw:
    """Keeps the melt force at alignment before the contact's lift-off balance."""

    def _final_forces(self, solver, U):
        self.raw = solver.forces()["total"].copy()
        return super()._final_forces(solver, U)


class RawUpperConvected(Raw, UpperConvected):
    pass


class RawUpperConvectedImplicit(Raw, UpperConvectedImplicit):
    pass


class RawLinear(Raw, TwoFibreModel):
    pass


def run(cls, rate, offset, n_steps):
    t0 = time.perf_counter()
    m = cls(TwoFibreSetup(start_offset=offset), law="maxwell", analysis="transient", path="moving", n_steps=n_steps,
            follow_lift_off=False, comm=MPI.COMM_SELF)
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
    p.add_argument("--rates", type=float, nargs="+", default=[1.0, 10.0, 100.0, 1000.0])
    p.add_argument("--offsets", type=float, nargs="+", default=[0.1, 0.5])
    p.add_argument("--steps", type=int, nargs="+", default=[10, 20, 40])
    p.add_argument("--schemes", nargs="+", default=["implicit"], choices=["implicit", "explicit"])
    args = p.parse_args()
    t_all = time.perf_counter()
    cases = []
    classes = {"implicit": RawUpperConvectedImplicit, "explicit": RawUpperConvected}
    for rate in args.rates:
        for off in args.offsets:
            for n in args.steps:
                lin = run(RawLinear, rate, off, n)
                for scheme in args.schemes:
                    c = run(classes[scheme], rate, off, n)
                    c["scheme"], c["linear_lift_over_drag"] = scheme, lin.get("lift_over_drag")
                    cases.append(c)
                    head = f"{rate:g} 1/s, offset {off:g} um, {n} steps, {scheme} stretching:"
                    if c["ok"]:
                        print(f"{head} lift {c['F_y_FM']:.5g} uN = {c['lift_over_drag']:.4f} x drag (linear modes "
                              f"{c['linear_lift_over_drag']:.4f}); F_x,FM {c['F_x_FM']:.5g}; {c['wall_s']:.1f} s",
                              flush=True)
                    else:
                        print(f"{head} {c['error']}", flush=True)
    finish("two_fibre_objective_modes", {"wall_s": time.perf_counter() - t_all, "peak_rss_mb": peak_rss_mb(),
                                         "mpi_ranks": 1, "cases": cases, "F_N_uN": 0.2, "versions": versions(),
                                         "machine": machine()})
