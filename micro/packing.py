"""Random fibre packings for the RVE (µm), in the manner of the nearest-neighbour
algorithm (NNA) of Vaughan & McCarthy (2010), and packings a user brings as CSV.

NNA, as implemented here. Fibres are grown outwards from a random first fibre. Each
fibre in turn, taken in the order it was placed, gets up to ``neighbours_per_fibre``
new neighbours. A new neighbour sits at a surface gap g = d_cl + g' from it, with g'
exponential of mean ``gap_mean``, and at a random angle. It is kept if it is at least
d_cl from every fibre and periodic image, and inside the cell across a side that is not
periodic. When the front stops growing, every fibre is offered more tries. This goes
on until the target volume fraction is reached or no fibre can be added. Placing
fibres at near-contact gaps is what lets the NNA reach the 60 % of real tape, where
random sequential addition jams lower.

What is ours, not the 2010 paper's, because its measured distributions are not in the
reference:
* the exponential gap law (mean ``gap_mean``) and the uniform angle; the 2010 paper draws
  first and second nearest-neighbour distances and angles from micrograph statistics;
* the diameter distribution: normal, mean 5.2 µm (IM7, Deignan et al.), standard
  deviation ``d_std`` (default 0.25 µm), truncated at ±3σ.

The result is reproducible from ``seed``. Fibres that cross a periodic side are one
fibre whose images appear on both sides: the paper's East/West pairs.
"""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np

from .checks import positive
from .geometry import Fibre, GeometryError, PeriodicCell

__all__ = ["nna_packing", "read_packing_csv", "write_packing_csv"]


def nna_packing(*, Lx: float = 40.0, Ly: float = 40.0, volume_fraction: float = 0.60, d_mean: float = 5.2,
                d_std: float = 0.25, clearance: float = 0.01, gap_mean: float = 0.15,
                neighbours_per_fibre: int = 6, tries: int = 60, periodic=(True, False), edge_rows: bool = False,
                edge_gap: float = 0.2, fill: str = "grow", seed: int = 0) -> PeriodicCell:
    """A random packing grown by nearest neighbours (see the module docstring).

    Args:
        Lx, Ly: cell size, µm (the paper's RVE: 40 × 40).
        volume_fraction: target fibre area fraction (the paper: ≈ 0.60); placing stops
            at the first fibre that reaches it.
        d_mean, d_std: diameter distribution, µm (normal, truncated at ±3σ; d_std = 0
            gives equal fibres).
        clearance: the minimum surface gap d_cl, µm.
        gap_mean: mean of the exponential part of the gap to the parent fibre, µm.
        neighbours_per_fibre: new neighbours tried round each fibre per pass.
        tries: random tries per neighbour.
        periodic: (x, y) periodicity (the paper: East/West only).
        edge_rows: first lay a row of fibres along the South and the North side (each
            fibre ``edge_gap`` from the side, neighbours at the NNA gaps), then grow the
            packing from them: the rows the RVE's platens grip (needs a side that is not
            periodic in y).
        edge_gap: melt gap between an edge-row fibre and its side, µm.
        fill: 'grow' (stop at the first fibre that reaches the target: the grown region
            is denser than the target and the rest of the cell stays empty) or 'full'
            (grow from every fibre in random order until nothing fits, with the gap
            law's scale chosen by bisection as the largest that still reaches the
            target, then remove random fibres, edge rows excepted, down to it: the
            fibres fill the whole cell, ``gap_mean`` is then an outcome).
        seed: random seed.

    Raises:
        GeometryError: the target could not be reached; the message gives the fraction
            that was.
        ValueError: a non-positive size, fraction outside (0, 1), and so on.
    """
    for name, v in (("Lx", Lx), ("Ly", Ly), ("d_mean", d_mean), ("clearance", clearance), ("gap_mean", gap_mean)):
        positive(name, v, "µm")
    if not (0 < volume_fraction < 1):
        raise ValueError(f"volume_fraction must be in (0, 1), got {volume_fraction!r}")
    positive("d_std", d_std, "µm", allow_zero=True)
    if fill not in ("grow", "full"):
        raise ValueError(f"fill must be 'grow' or 'full', got {fill!r}")
    periodic = tuple(bool(p) for p in periodic)

    def grow(gap_mean, to_target, random_front):
        rng = np.random.default_rng(seed)

        def diameter():
            if d_std == 0:
                return d_mean
            while True:
                d = rng.normal(d_mean, d_std)
                if abs(d - d_mean) <= 3 * d_std and d > 0:
                    return float(d)

        # spatial hash of placed fibres (centres in the cell), cell size ≥ the largest reach
        dmax = d_mean + 3 * d_std
        bucket = dmax + clearance + 4 * gap_mean
        nbx, nby = max(1, int(Lx // bucket)), max(1, int(Ly // bucket))
        bx, by = Lx / nbx, Ly / nby
        grid: dict = {}
        xs, ys, rs = [], [], []

        def cells_near(x, y):
            i, j = int(x // bx), int(y // by)
            for di in (-1, 0, 1):
                for dj in (-1, 0, 1):
                    ii, jj = i + di, j + dj
                    if periodic[0]:
                        ii %= nbx
                    if periodic[1]:
                        jj %= nby
                    if 0 <= ii < nbx and 0 <= jj < nby:
                        yield grid.get((ii, jj), ())

        def fits(x, y, r):
            if not periodic[0] and (x - r < 0 or x + r > Lx):
                return False
            if not periodic[1] and (y - r < 0 or y + r > Ly):
                return False
            for bucket_list in cells_near(x, y):
                for k in bucket_list:
                    dx = x - xs[k]
                    dy = y - ys[k]
                    if periodic[0]:
                        dx -= Lx * round(dx / Lx)
                    if periodic[1]:
                        dy -= Ly * round(dy / Ly)
                    if math.hypot(dx, dy) - r - rs[k] < clearance * (1 + 1e-9):
                        return False
            return True

        def add(x, y, r):
            k = len(xs)
            xs.append(x)
            ys.append(y)
            rs.append(r)
            grid.setdefault((int(x // bx) % nbx, int(y // by) % nby), []).append(k)

        target_area = volume_fraction * Lx * Ly
        area = 0.0
        r0 = 0.5 * diameter()
        x0 = rng.uniform(0, Lx) if periodic[0] else rng.uniform(r0, Lx - r0)
        y0 = rng.uniform(0, Ly) if periodic[1] else rng.uniform(r0, Ly - r0)
        if r0 * 2 >= min(Lx, Ly):
            raise GeometryError(f"a fibre of diameter {2 * r0:.3g} µm does not fit in the {Lx:g} × {Ly:g} µm cell")
        if edge_rows:
            if periodic[1]:
                raise ValueError("edge_rows needs a cell that is not periodic in y (South and North sides)")
            positive("edge_gap", edge_gap, "µm")
            for south in (True, False):
                x, r = x0, r0
                first = True
                while True:
                    y = edge_gap + r if south else Ly - edge_gap - r
                    if not fits(x % Lx if periodic[0] else x, y, r):
                        if first:
                            raise GeometryError(f"no room for the {'South' if south else 'North'} edge row")
                        break
                    add(x % Lx if periodic[0] else x, y, r)
                    area += math.pi * r * r
                    first = False
                    r_new = 0.5 * diameter()
                    x = x + r + r_new + clearance + rng.exponential(gap_mean)
                    r = r_new
                    if not periodic[0] and x + r > Lx:
                        break
                r0 = 0.5 * diameter()
        else:
            add(x0, y0, r0)
            area += math.pi * r0 * r0
        n_edge = len(xs) if edge_rows else 0
        for _pass in range(50 if to_target else 2):
            added = 0
            front = 0
            queue = list(range(len(xs)))
            while front < len(queue) and (area < target_area or not to_target):
                if random_front:  # the next parent drawn from the fibres not yet grown round
                    j = front + int(rng.integers(len(queue) - front))
                    queue[front], queue[j] = queue[j], queue[front]
                px, py, pr = xs[queue[front]], ys[queue[front]], rs[queue[front]]
                for _ in range(neighbours_per_fibre):
                    r = 0.5 * diameter()
                    for _t in range(tries if to_target else min(tries, 15)):
                        g = clearance + rng.exponential(gap_mean)
                        a = rng.uniform(0, 2 * math.pi)
                        x = px + (pr + r + g) * math.cos(a)
                        y = py + (pr + r + g) * math.sin(a)
                        if periodic[0]:
                            x %= Lx
                        if periodic[1]:
                            y %= Ly
                        if fits(x, y, r):
                            add(x, y, r)
                            queue.append(len(xs) - 1)
                            area += math.pi * r * r
                            added += 1
                            break
                    if to_target and area >= target_area:
                        break
                front += 1
            if (to_target and area >= target_area) or added == 0:
                break
        return xs, ys, rs, n_edge, area

    target_area = volume_fraction * Lx * Ly
    if fill == "grow":
        xs, ys, rs, n_edge, area = grow(gap_mean, True, False)
    else:
        # grow to saturation from every fibre in random order; the gap law's scale sets the
        # fraction a full cell reaches: take the largest scale that still reaches the
        # target (bisection in log), then remove random interior fibres down to it
        def full(gm):
            return grow(gm, False, True)

        lo, hi = 1e-3, 2.0
        out_lo = full(lo)
        if out_lo[4] < target_area:
            vf = out_lo[4] / (Lx * Ly)
            raise GeometryError(f"NNA packing reached a volume fraction of {vf:.3f}, not the {volume_fraction:.3f} "
                                f"asked for (seed {seed}); lower the target or the clearance")
        best = out_lo
        for _ in range(8):
            mid = math.sqrt(lo * hi)
            out = full(mid)
            if out[4] >= target_area:
                lo, best = mid, out
            else:
                hi = mid
        xs, ys, rs, n_edge, area = (list(v) if isinstance(v, list) else v for v in best)
        rng = np.random.default_rng(seed + 7919)
        order = [int(k) for k in rng.permutation(np.arange(n_edge, len(xs)))]
        keep = np.ones(len(xs), dtype=bool)
        for k in order:
            a_k = math.pi * rs[k] ** 2
            if area - a_k >= target_area:
                keep[k] = False
                area -= a_k
        xs, ys, rs = ([v for v, kk in zip(arr, keep) if kk] for arr in (xs, ys, rs))
    vf = area / (Lx * Ly)
    if area < target_area:
        raise GeometryError(f"NNA packing reached a volume fraction of {vf:.3f}, not the {volume_fraction:.3f} asked for "
                            f"(seed {seed}); lower the target, the clearance or gap_mean")
    fibres = tuple(Fibre(float(x), float(y), float(2 * r)) for x, y, r in zip(xs, ys, rs))
    return PeriodicCell(Lx, Ly, fibres, periodic, clearance)


PACKING_COLUMNS = ("x_um", "y_um", "d_um")

#: The header keys of a packing CSV (``# Lx_um=40 Ly_um=40 periodic=10 clearance_um=0.01``).
HEADER_KEYS = ("Lx_um", "Ly_um", "periodic", "clearance_um")
#: The values ``periodic`` takes: a digit for x, then one for y (1: periodic).
PERIODIC_VALUES = {"10": (True, False), "11": (True, True), "01": (False, True), "00": (False, False)}
_DEFAULT_CLEARANCE = 0.01  # µm, the paper's d_cl


def write_packing_csv(cell: PeriodicCell, path) -> Path:
    """Write a packing: a ``# Lx_um=… Ly_um=… periodic=… clearance_um=…`` line, then
    the columns x_um, y_um, d_um (µm; atomically)."""
    from .io import atomic_path

    path = Path(path)
    with atomic_path(path) as tmp:
        with tmp.open("w", newline="", encoding="utf-8") as fh:
            fh.write(f"# Lx_um={cell.Lx!r} Ly_um={cell.Ly!r} periodic={int(cell.periodic[0])}{int(cell.periodic[1])} "
                     f"clearance_um={cell.clearance!r}\n")
            w = csv.writer(fh)
            w.writerow(PACKING_COLUMNS)
            for f in cell.fibres:
                w.writerow([repr(f.x), repr(f.y), repr(f.d)])
    return path


def _header(path, comments) -> dict:
    """The header keys of a packing file: a comment line that holds one of
    :data:`HEADER_KEYS` as ``key=value`` is a header line, and every token in it must be
    one (other comment lines are free text). Values are checked here, the key named."""
    from .errors import DataError

    allowed = ", ".join(HEADER_KEYS)
    meta: dict = {}
    for line in comments:
        tokens = line.split()
        if not any(t.split("=", 1)[0] in HEADER_KEYS for t in tokens if "=" in t):
            continue
        for tok in tokens:
            key, eq, value = tok.partition("=")
            if not eq or key not in HEADER_KEYS:
                raise DataError(path, f"header: {tok!r} is not key=value with a key of {allowed}")
            if key in meta:
                raise DataError(path, f"header: {key} is given twice")
            if key == "periodic":
                if value not in PERIODIC_VALUES:
                    raise DataError(path, f"header: periodic={value!r} is not one of {', '.join(PERIODIC_VALUES)} "
                                          "(a digit for x, then one for y, 1 = periodic; the RVE's platens need 10)")
                meta[key] = PERIODIC_VALUES[value]
                continue
            try:
                v = float(value)
            except ValueError:
                v = math.nan
            if not (math.isfinite(v) and v > 0):
                raise DataError(path, f"header: {key}={value!r} must be a positive number (µm)")
            meta[key] = v
    return meta


def read_packing_csv(path, *, Lx: float | None = None, Ly: float | None = None, periodic=None,
                     clearance: float | None = None) -> PeriodicCell:
    """Read a packing a user brings (µm).

    The file (UTF-8 text)::

        # Lx_um=40 Ly_um=40 periodic=10 clearance_um=0.01
        x_um,y_um,d_um
        20.0,3.1,5.2
        ...

    The header line (optional when the arguments give the cell size) holds the cell size
    ``Lx_um``, ``Ly_um`` (positive, µm), ``periodic`` (``10``: East/West, what the RVE's
    platens need; ``11``, ``01``, ``00``; default ``10``) and the contact clearance
    ``clearance_um`` (positive, µm, default 0.01); no other keys. Other ``#`` lines are
    comments. Then one row per fibre: centre (x_um, y_um) and diameter d_um. A fibre
    crossing a periodic side may be given on either side. Arguments win over the header.
    The cell is validated (overlaps, clearance, fibres leaving a non-periodic side,
    periodic images) with errors that name the fibres.

    Raises:
        FileNotFoundError: no such file.
        DataError: a header key, the columns, a row or a number is wrong, or the file is
            not UTF-8 text (the message names the file and the key, row or column).
        GeometryError: the fibres do not fit the cell (the message names the file and
            the fibres).
    """
    from .errors import DataError
    from .io import read_commented_csv

    path = Path(path)
    comments, rows = read_commented_csv(path, "packing")
    meta = _header(path, comments)
    if not rows or [h.strip() for h in rows[0]] != list(PACKING_COLUMNS):
        raise DataError(path, f"the column header must be {','.join(PACKING_COLUMNS)}, got "
                              f"{','.join(rows[0]) if rows else 'nothing'}")
    vals = []
    for n, row in enumerate(rows[1:], start=2):
        if len(row) != 3:
            raise DataError(path, f"data row {n} has {len(row)} fields, expected 3 ({','.join(PACKING_COLUMNS)})")
        try:
            vals.append([float(v) for v in row])
        except ValueError:
            raise DataError(path, f"data row {n}: not a number in {','.join(row)}") from None

    def arg(name, value, key):
        if value is None:
            return meta.get(key)
        return positive(name, float(value), "µm")

    Lx, Ly = arg("Lx", Lx, "Lx_um"), arg("Ly", Ly, "Ly_um")
    if Lx is None or Ly is None:
        raise DataError(path, "give the cell size: a '# Lx_um=… Ly_um=…' header line, or the arguments Lx and Ly")
    clearance = arg("clearance", clearance, "clearance_um")
    clearance = _DEFAULT_CLEARANCE if clearance is None else clearance
    if periodic is None:
        periodic = meta.get("periodic", PERIODIC_VALUES["10"])
    periodic = tuple(bool(p) for p in periodic)
    if len(periodic) != 2:
        raise ValueError(f"periodic must be two booleans (x, y), got {periodic!r}")
    fibres = []
    for n, (x, y, d) in enumerate(vals, start=2):
        if periodic[0]:
            x %= Lx
        if periodic[1]:
            y %= Ly
        try:
            fibres.append(Fibre(x, y, d))
        except GeometryError as e:
            raise DataError(path, f"data row {n}: {e}") from None
    try:
        return PeriodicCell(Lx, Ly, tuple(fibres), periodic, clearance)
    except GeometryError as e:
        raise GeometryError(f"{path}: {e} (fibre k is on data row k + 2)") from None
