"""The melt stage of the default job: calibrate the PEEK melt laws and run the paper's
single-element checks through the FE solver (sec. 2.1, Fig. 3).

    python -m micro.melt_report --out results/default      # what `make run` runs
    python -m micro.melt_report --out DIR --data my.csv     # the laws fitted to your own data
    mpiexec -n 2 python -m micro.melt_report --out DIR      # same numbers on 2 ranks

Writes ``melt_summary.json`` (every number below, with provenance) and
``peek_melt.png`` (the Fig. 3 equivalents) into the output folder, atomically.

The figures reported per law:

* ``plateau_Pa_s``: FE shear viscosity at 10⁻³ 1/s, 1 % strain;
* ``newtonian_limit_1_per_s``: the rate up to which the FE viscosity at 1 % strain stays
  within 2 % of the plateau (log-interpolated between sweep points);
* ``trouton_newtonian``: η_E/η at the same rate, 10⁻³ … 1 1/s (min and max);
* ``strain_constancy``: max |η(γ)/η(γ = 1 %) − 1| for γ from 1 % to 300 % at 10 1/s;
* ``max_rel_error_fe``: largest |η_FE − η_exact|/η_exact over every FE point;
* the calibration residual (RMS of log10 η) against the data (the shipped ones by default).

The summary's ``data`` says where the points come from (``source``, ``file``,
``shipped``) and the label the plot gives them: the shipped reconstruction is
"PEEK 380 °C data (reconstructed)", a user's file is named by its file name.
"""

from __future__ import annotations

import argparse
import logging
import sys
import time
from pathlib import Path

import numpy as np

from . import __version__
from .calibration import PROTOCOL_STRAIN, fit, peek_380C, peek_380C_data

__all__ = ["DEFAULT_RATES", "DEFAULT_STRAINS", "run_melt_checks", "data_label", "is_shipped_data", "main"]

log = logging.getLogger(__name__)

#: 10⁻³ … 10³ 1/s at four points a decade, plus 2500 1/s (the ATP peak rate).
DEFAULT_RATES = np.concatenate([np.logspace(-3, 3, 25), [2500.0]])
#: 1 % … 300 % engineering shear strain (and true strain in extension).
DEFAULT_STRAINS = np.logspace(np.log10(0.01), np.log10(3.0), 16)
LAWS = ("cross", "carreau-yasuda", "maxwell")
NEWTONIAN_TOL = 0.02


def _limit_rate(rates, eta, plateau, tol=NEWTONIAN_TOL) -> float:
    """First rate where η falls ``tol`` below ``plateau``, log-interpolated (1/s)."""
    dev = 1.0 - eta / plateau
    above = np.nonzero(dev > tol)[0]
    if above.size == 0:
        return float("inf")
    k = above[0]
    if k == 0:
        return float(rates[0])
    x0, x1 = np.log(rates[k - 1]), np.log(rates[k])
    f = (tol - dev[k - 1]) / (dev[k] - dev[k - 1])
    return float(np.exp(x0 + f * (x1 - x0)))


def is_shipped_data(data) -> bool:
    """Whether ``data`` (a :class:`~micro.calibration.ViscosityData`) are the shipped
    PEEK 380 °C points (same source note and the same numbers)."""
    ref = peek_380C_data()
    return (data.source == ref.source and data.gamma_dot.shape == ref.gamma_dot.shape
            and bool(np.array_equal(data.gamma_dot, ref.gamma_dot)) and bool(np.array_equal(data.eta, ref.eta)))


def data_label(data, file=None) -> str:
    """The legend label of viscosity data, from where they come from: the shipped
    reconstruction is "PEEK 380 °C data (reconstructed)"; a user's file is named by
    its file name, other data by the first words of their source note."""
    if is_shipped_data(data):
        return "PEEK 380 °C data (reconstructed)"
    if file is not None:
        return f"data: {Path(file).name}"
    note = " ".join(str(getattr(data, "source", "") or "").split())
    if note:
        return "data: " + (note if len(note) <= 50 else note[:49].rstrip() + "…")
    return "viscosity data"


def check_law(kind: str, *, data=None, rates=DEFAULT_RATES, strains=DEFAULT_STRAINS, comm=None,
              show_progress=True) -> dict:
    """Calibrate the law ``kind`` and run the three single-element protocols through
    the FE solver; return the figures (see the module docstring) and the curves.

    Args:
        kind: 'cross', 'carreau-yasuda' or 'maxwell'.
        data: :class:`~micro.calibration.ViscosityData` or a CSV path to fit; default
            the shipped PEEK 380 °C data, and then the shipped law is checked (and
            ``shipped_vs_refit_max_abs_log10`` says how far it is from a fresh fit).
    """
    from .fe import MPI
    from .calibration import ViscosityData, read_viscosity_csv
    from .single_element import extension_rate_sweep, shear_rate_sweep, strain_sweep

    comm = comm or MPI.COMM_WORLD
    shipped = data is None
    if shipped:
        data = peek_380C_data()
    elif not isinstance(data, ViscosityData):
        data = read_viscosity_csv(data)
    fr = fit(kind, data)
    law = peek_380C(kind) if shipped else fr.law
    shear = shear_rate_sweep(law, rates, strain=PROTOCOL_STRAIN, comm=comm, show_progress=show_progress)
    ext = extension_rate_sweep(law, rates, strain=PROTOCOL_STRAIN, comm=comm, show_progress=show_progress)
    s_shear = strain_sweep(law, strains, rate=10.0, mode="shear", comm=comm)
    s_ext = strain_sweep(law, strains, rate=10.0, mode="planar-extension", comm=comm)
    plateau = float(shear.eta_fe[0])
    newt = shear.rate <= 1.0
    tr = ext.eta_fe[newt] / shear.eta_fe[newt]
    refit_dev = float(np.max(np.abs(np.log10(fr.law.shear_viscosity(data.gamma_dot, fr.strain))
                                    - np.log10(law.shear_viscosity(data.gamma_dot, fr.strain)))))
    return {
        "law": law.parameters(),
        "figures": {
            "plateau_Pa_s": plateau,
            "newtonian_limit_1_per_s": _limit_rate(shear.rate, shear.eta_fe, plateau),
            "trouton_newtonian": [float(tr.min()), float(tr.max())],
            "extensional_plateau_Pa_s": float(ext.eta_fe[0]),
            "strain_constancy": float(np.max(np.abs(s_shear.eta_fe / s_shear.eta_fe[0] - 1.0))),
            "eta_at_10_per_s_strain_1pct_Pa_s": float(s_shear.eta_fe[0]),
            "eta_at_10_per_s_strain_300pct_Pa_s": float(s_shear.eta_fe[-1]),
            "max_rel_error_fe": float(max(r.rel_error.max() for r in (shear, ext, s_shear, s_ext))),
            "fit_rms_log10": fr.rms_log10,
            "fit_max_abs_log10": fr.max_abs_log10,
            "shipped_vs_refit_max_abs_log10": refit_dev,
        },
        "curves": {
            "shear_rate": shear.as_dict(),
            "extension_rate": ext.as_dict(),
            "shear_strain": s_shear.as_dict(),
            "extension_strain": s_ext.as_dict(),
        },
        "wall_s": shear.wall_s + ext.wall_s + s_shear.wall_s + s_ext.wall_s,
    }


def run_melt_checks(out_dir, *, laws=LAWS, data=None, rates=DEFAULT_RATES, strains=DEFAULT_STRAINS, comm=None,
                    show_progress=True, plot=True) -> dict:
    """Calibrate and check every law in ``laws`` (on ``data``, default the shipped
    PEEK 380 °C data: see :func:`check_law`); write ``melt_summary.json`` and
    ``peek_melt.png`` to ``out_dir`` on rank 0. Returns the summary dictionary."""
    from .fe import MPI, versions
    from .calibration import ViscosityData, read_viscosity_csv
    from .io import write_json

    comm = comm or MPI.COMM_WORLD
    t0 = time.perf_counter()
    results = {}
    for kind in laws:
        log.info("melt law %s: calibration and single-element checks", kind)
        results[kind] = check_law(kind, data=data, rates=rates, strains=strains, comm=comm,
                                  show_progress=show_progress)
    file = None if data is None or isinstance(data, ViscosityData) else str(data)
    if data is None:
        data = peek_380C_data()
    elif not isinstance(data, ViscosityData):
        data = read_viscosity_csv(data)
    shipped = is_shipped_data(data)
    summary = {
        "stage": "melt",
        "laws": results,
        "data": {"gamma_dot_1_per_s": data.gamma_dot, "eta_Pa_s": data.eta, "source": data.source,
                 "file": file, "shipped": shipped, "label": data_label(data, file)},
        "provenance": {
            "cfpeek": __version__,
            **versions(),
            "mpi_ranks": comm.size,
            "protocol_strain": PROTOCOL_STRAIN,
            "newtonian_tolerance": NEWTONIAN_TOL,
            "wall_s": time.perf_counter() - t0,
            "command": " ".join(sys.argv),
        },
    }
    out = Path(out_dir)
    if comm.rank == 0:
        write_json(out / "melt_summary.json", summary)
        if plot:
            from .plots import plot_melt_checks

            plot_melt_checks(summary, out / "peek_melt.png")
    comm.barrier()
    return summary


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m micro.melt_report", description=__doc__.split("\n\n")[0])
    p.add_argument("--out", default="results/default", help="output folder (default: results/default)")
    p.add_argument("--laws", default=",".join(LAWS), help=f"comma-separated subset of {','.join(LAWS)}")
    p.add_argument("--data", default=None, metavar="CSV",
                   help="fit and check the laws on this (shear_rate_1_per_s, viscosity_Pa_s) CSV instead of the "
                        "shipped PEEK 380 °C data")
    p.add_argument("--quiet", action="store_true", help="only warnings and errors")
    args = p.parse_args(argv)
    logging.basicConfig(level=logging.WARNING if args.quiet else logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    laws = tuple(s.strip() for s in args.laws.split(",") if s.strip())
    bad = [k for k in laws if k not in LAWS]
    if bad:
        p.error(f"unknown law(s) {', '.join(bad)}; allowed: {', '.join(LAWS)}")
    from .fe import MPI

    try:
        summary = run_melt_checks(args.out, laws=laws, data=args.data, show_progress=not args.quiet)
    except Exception as exc:  # a clear one-line failure for the command line
        log.error("%s: %s", type(exc).__name__, exc)
        return 1
    if MPI.COMM_WORLD.rank == 0:
        for kind, r in summary["laws"].items():
            f = r["figures"]
            print(
                f"{kind:15s} plateau {f['plateau_Pa_s']:.1f} Pa.s, Newtonian to {f['newtonian_limit_1_per_s']:.3g} 1/s, "
                f"Trouton {f['trouton_newtonian'][0]:.4f}-{f['trouton_newtonian'][1]:.4f}, "
                f"constancy to 300 % {100 * f['strain_constancy']:.2f} %, FE error {f['max_rel_error_fe']:.1e}, "
                f"fit rms(log10) {f['fit_rms_log10']:.1e}"
            )
        print(f"wrote {Path(args.out) / 'melt_summary.json'} and {Path(args.out) / 'peek_melt.png'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
