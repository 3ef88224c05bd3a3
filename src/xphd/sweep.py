"""Full sweeps of a study: labelled xarray datasets in HDF5 (netCDF4 via h5netcdf).

The grid is the study's [design] box sampled as its [sweep] table says (fibre
diameter on a log scale), times one dimension per scenario value given as a
list.  It is computed and written block by block (bounded memory), into
``<target>.partial`` that records which blocks are done, and renamed to the
target at the end: an interrupted sweep never leaves a corrupt target and
resumes where it stopped.  The file is plain netCDF4: xarray.open_dataset(path,
engine="h5netcdf") reads it with nothing from xphd.
"""
import datetime as _dt
import math
import os
import time
from pathlib import Path

import h5netcdf
import numpy as np

from . import __version__
from .study import DESIGN_VARIABLES, SCENARIO_KEYS

__all__ = ["SWEEP_VARIABLES", "sweep_axes", "run_sweep", "open_sweep", "SweepFileError",
           "COORD_UNITS", "dask_compute"]

#: Data variables of a sweep and their units (as in design.OUTPUT_UNITS).
SWEEP_VARIABLES = {
    "peak_force": "N",
    "log_peak_force": "ln(N)",
    "final_thickness": "m",
    "final_porosity": "1",
    "h_final": "1",
    "h_peak": "1",
    "mass_bar": "1",
    "efficiency": "1",
    "peak_mean_pressure": "Pa",
    "bottomed_out": "1",
}
_DESCRIPTIONS = {
    "peak_force": "peak impact force F_S (eq. 18)",
    "log_peak_force": "ln(peak_force / 1 N), finite past the double range",
    "final_thickness": "layer thickness where the ball stops, h_mf",
    "final_porosity": "porosity when the ball stops",
    "h_final": "dimensionless final thickness H_mf = h_mf/h_0",
    "h_peak": "dimensionless thickness at the force peak",
    "mass_bar": "dimensionless mass M D w_0 / (eta rho_i^2 h_0^2)",
    "efficiency": "ideal constant-force absorber force / peak force",
    "peak_mean_pressure": "peak force over the footprint area at the peak",
    "bottomed_out": "1 where the final porosity is below 1 %",
    "sigma0": "initial compactness (1 - initial porosity)",
    "thickness": "initial layer thickness h_0",
    "fibre_diameter": "fibre diameter d_f",
    "mass": "impacting mass", "velocity": "impact velocity", "alpha_bar":
    "complex parameter of the backing (eq. 2)", "kozeny_k": "Kozeny-Carman factor k (eq. 6)",
    "viscosity": "liquid viscosity",
}
COORD_UNITS = {"sigma0": "1", "thickness": "m", "fibre_diameter": "m", "mass": "kg",
               "velocity": "m/s", "alpha_bar": "1", "kozeny_k": "1", "viscosity": "Pa*s"}
_COMPRESSION = {"none": {}, "lzf": {"compression": "lzf"}}
_MARKER = "xphd_sweep"
_PROGRESS = "xphd_blocks_done"


class SweepFileError(Exception):
    """A file that is not a readable xphd sweep; str() is the one-line reason."""


def sweep_axes(study):
    """Ordered {dim: values} of a study's sweep: scenario lists, then the design."""
    axes = {}
    for key in SCENARIO_KEYS:
        value = study.scenario[key]
        if isinstance(value, tuple) and len(value) > 1:
            axes[key] = np.array(sorted(value), dtype=float)
    for key in DESIGN_VARIABLES:
        spec = study.sweep[key]
        low, high = study.box[key]
        if isinstance(spec, tuple):
            axes[key] = np.array(spec, dtype=float)
        elif spec == 1:
            axes[key] = np.array([low if low == high else 0.5 * (low + high)
                                  if key != "fibre_diameter" else math.sqrt(low * high)])
        elif key == "fibre_diameter":
            axes[key] = np.geomspace(low, high, spec)
        else:
            axes[key] = np.linspace(low, high, spec)
    return axes


def _blocks(shape, chunk_points):
    """Hyperslabs covering ``shape``: a range on one axis, single indices before it,
    whole axes after it; each about ``chunk_points`` points."""
    inner = 1
    split = len(shape)
    while split > 0 and inner * shape[split - 1] <= chunk_points:
        split -= 1
        inner *= shape[split]
    if split == 0:
        return [tuple(slice(0, n) for n in shape)], tuple(shape)
    axis = split - 1
    step = max(1, chunk_points // inner)
    outer = shape[:axis]
    blocks = []
    for prefix in np.ndindex(*outer) if outer else [()]:
        for start in range(0, shape[axis], step):
            stop = min(shape[axis], start + step)
            blocks.append(tuple(slice(i, i + 1) for i in prefix) + (slice(start, stop),)
                          + tuple(slice(0, n) for n in shape[axis + 1:]))
    chunks = (1,) * axis + (min(step, shape[axis]),) + tuple(shape[axis + 1:])
    return blocks, chunks


def _compute_block(study, axes, block):
    from .design import evaluate_design

    dims = list(axes)
    grids = np.meshgrid(*(axes[d][sl] for d, sl in zip(dims, block)), indexing="ij")
    values = dict(zip(dims, grids))
    kwargs = {}
    for key in ("mass", "radius", "velocity", "viscosity", "kozeny_k", "alpha_bar"):
        kwargs[key] = values.get(key, study.scenario[key])
        if isinstance(kwargs[key], tuple):
            kwargs[key] = kwargs[key][0]
    kwargs["fibre_density"] = study.scenario["fibre_density"]
    kwargs["liquid_density"] = study.scenario["liquid_density"]
    result = evaluate_design(**{k: values[k] for k in DESIGN_VARIABLES}, **kwargs)
    return {name: getattr(result, name) for name in SWEEP_VARIABLES}


def _compute_indexed(study, axes, index, block):
    return index, _compute_block(study, axes, block)


def dask_compute(client, in_flight=None):
    """A ``compute`` for :func:`run_sweep` that runs blocks on a dask.distributed client.

    At most ``in_flight`` blocks (default: twice the worker threads) are pending at
    once, so memory stays bounded; results stream back to the single writer.
    """
    from distributed import as_completed

    def compute(study, axes, blocks):
        limit = in_flight or 2 * max(1, sum(client.nthreads().values()))
        todo = iter(blocks)
        pending = as_completed()
        study_f, axes_f = client.scatter([study, axes], broadcast=True)
        for _, item in zip(range(limit), todo):
            pending.add(client.submit(_compute_indexed, study_f, axes_f, *item, pure=False))
        for future in pending:
            yield future.result()
            future.release()
            nxt = next(todo, None)
            if nxt is not None:
                pending.add(client.submit(_compute_indexed, study_f, axes_f, *nxt, pure=False))

    return compute


def _create(path, study, axes, chunks, n_blocks, compression):
    f = h5netcdf.File(path, "w")
    f.dimensions = {d: len(v) for d, v in axes.items()}
    for d, v in axes.items():
        var = f.create_variable(d, (d,), "f8")
        var[:] = v
        var.attrs["units"] = COORD_UNITS[d]
        var.attrs["long_name"] = _DESCRIPTIONS[d]
    opts = _COMPRESSION.get(compression)
    if opts is None:  # zlib[-N]
        level = int(compression.split("-")[1]) if "-" in compression else 4
        opts = {"compression": "gzip", "compression_opts": level}
    dims = tuple(axes)
    for name, unit in SWEEP_VARIABLES.items():
        dtype = "i1" if name == "bottomed_out" else "f8"
        var = f.create_variable(name, dims, dtype, chunks=chunks, **opts)
        var.attrs["units"] = unit
        var.attrs["long_name"] = _DESCRIPTIONS[name]
    # progress of an unfinished sweep (removed when it completes)
    f.attrs[_PROGRESS] = np.zeros(n_blocks, dtype="i1")
    f.attrs[_MARKER] = 1
    f.attrs["study_name"] = study.name
    f.attrs["study_hash"] = study.content_hash
    f.attrs["study_text"] = study.text
    f.attrs["study_file"] = study.path
    f.attrs["xphd_version"] = __version__
    f.attrs["compression"] = compression
    f.attrs["title"] = f"xphd sweep of study {study.name}"
    return f


def _resumable(partial, study, axes, n_blocks):
    """An open partial file matching this sweep, or None."""
    try:
        f = h5netcdf.File(partial, "a")
    except Exception:
        return None
    try:
        ok = (f.attrs.get("study_hash") == study.content_hash
              and all(d in f.variables and np.array_equal(f.variables[d][:], v)
                      for d, v in axes.items())
              and np.size(f.attrs[_PROGRESS]) == n_blocks)
    except Exception:
        ok = False
    if not ok:
        f.close()
        return None
    return f


def _check_target(out_path, study, axes, replace):
    """True when ``out_path`` already holds this very sweep; refuse to overwrite a
    file that is not an xphd sweep, or another sweep unless ``replace``."""
    if not out_path.exists():
        return False
    try:
        ds = open_sweep(out_path)
    except SweepFileError:
        raise SweepFileError(f"{out_path}: exists and is not an xphd sweep; refusing to "
                             "overwrite it (pick another --out)") from None
    with ds:
        same = (ds.attrs.get("study_hash") == study.content_hash
                and list(ds.dims) == list(axes)
                and all(np.array_equal(ds[d].values, v) for d, v in axes.items()))
    if same:
        return True
    if not replace:
        raise SweepFileError(f"{out_path}: holds a sweep of other study content or another "
                             "grid; pass --new to replace it")
    return False


def run_sweep(study, out_path, *, progress=True, compute=None, replace=False):
    """Compute the study's sweep into ``out_path`` (HDF5); returns timing info.

    ``compute(study, axes, [(index, block), ...])`` may replace the serial loop: it
    yields (index, variables) in any order (the file has one writer: this one).
    An existing target holding this very sweep is kept (nothing is computed);
    one of other content is replaced only when ``replace``.
    """
    out_path = Path(out_path)
    out_path.parent.mkdir(parents=True, exist_ok=True)
    axes = sweep_axes(study)
    shape = tuple(len(v) for v in axes.values())
    if _check_target(out_path, study, axes, replace):
        return {"path": str(out_path), "points": int(np.prod(shape)),
                "shape": dict(zip(axes, shape)), "seconds": 0.0, "resumed": False,
                "bytes": out_path.stat().st_size, "up_to_date": True}
    chunk_points = study.sweep["chunk"]
    blocks, chunks = _blocks(shape, chunk_points)
    partial = out_path.with_name(out_path.name + ".partial")
    started = time.perf_counter()
    f = _resumable(partial, study, axes, len(blocks)) if partial.exists() else None
    resumed = f is not None
    if f is None:
        f = _create(partial, study, axes, chunks, len(blocks), study.sweep["compression"])
    bar = None
    complete = False
    try:
        done = np.atleast_1d(np.array(f.attrs[_PROGRESS], dtype=bool))
        todo = [i for i in range(len(blocks)) if not done[i]]
        if progress:
            from tqdm.auto import tqdm

            bar = tqdm(total=int(np.prod(shape)), initial=int(sum(
                np.prod([s.stop - s.start for s in blocks[i]]) for i in range(len(blocks))
                if done[i])), unit="pt", unit_scale=True, desc=f"{study.name}: sweep",
                leave=False, disable=None)
        if compute is None:
            results = ((i, _compute_block(study, axes, blocks[i])) for i in todo)
        else:
            results = compute(study, axes, [(i, blocks[i]) for i in todo])
        marks = np.atleast_1d(np.array(f.attrs[_PROGRESS], dtype="i1"))
        for i, values in results:
            sl = blocks[i]
            for name, data in values.items():
                f.variables[name][sl] = data
            f.flush()  # data first, then the mark that says it is there
            marks[i] = 1
            f.attrs[_PROGRESS] = marks
            f.flush()
            if bar is not None:
                bar.update(int(np.prod([s.stop - s.start for s in sl])))
        f.attrs["created"] = _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds")
        del f.attrs[_PROGRESS]
        complete = True
    finally:
        if bar is not None:
            bar.close()
        f.close()
    if not complete:
        return None
    os.replace(partial, out_path)
    seconds = time.perf_counter() - started
    return {"path": str(out_path), "points": int(np.prod(shape)), "shape": dict(
        zip(axes, shape)), "seconds": seconds, "resumed": resumed,
        "bytes": out_path.stat().st_size, "up_to_date": False}


def check_sweep_file(path, error=SweepFileError):
    """Raise ``error`` (one line) unless ``path`` exists and is an HDF5 file."""
    path = Path(path)
    if not path.exists():
        raise error(f"{path}: no such file")
    with open(path, "rb") as fh:
        if fh.read(8) != b"\x89HDF\r\n\x1a\n":
            raise error(f"{path}: not an HDF5 file (an xphd sweep is HDF5/netCDF4)")


def open_sweep(path):
    """Open an xphd sweep as an xarray Dataset (lazily); SweepFileError if it is not one."""
    import xarray as xr

    path = Path(path)
    check_sweep_file(path)
    try:
        ds = xr.open_dataset(path, engine="h5netcdf", phony_dims="sort")
    except Exception as exc:
        raise SweepFileError(f"{path}: cannot read the HDF5 file, it is truncated or damaged "
                             f"({type(exc).__name__})") from None
    if ds.attrs.get(_MARKER) != 1 or not set(SWEEP_VARIABLES) <= set(ds.data_vars):
        ds.close()
        raise SweepFileError(f"{path}: not an xphd sweep (no '{_MARKER}' attribute or "
                             "missing variables)")
    return ds

