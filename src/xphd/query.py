"""Queries on stored sweeps: select, filter, sort, and print rows with units.

Reads lazily: a --sel narrows the hyperslab read from disk; a --where loads
only the variables it names; the rows finally printed are gathered point by
point.  Values in --sel and --where may carry units ("3 mm", "2 kN").
"""
import json
import math
import operator
import re

import numpy as np

from .sweep import SWEEP_VARIABLES, SweepFileError, open_sweep

__all__ = ["QueryError", "parse_where", "parse_sel", "query", "info", "format_rows"]

_OPS = {"<=": operator.le, ">=": operator.ge, "==": operator.eq, "!=": operator.ne,
        "<": operator.lt, ">": operator.gt}
_WHERE = re.compile(r"^\s*([A-Za-z_][A-Za-z0-9_]*)\s*(<=|>=|==|!=|<|>)\s*(.+?)\s*$")


class QueryError(Exception):
    """A query that cannot be answered; str() is the one-line reason."""


def _to_unit(text, unit, what):
    """A number (already in ``unit``) or a quantity string converted to ``unit``."""
    try:
        return float(text)
    except ValueError:
        pass
    from .study import _units

    try:
        q = _units().Quantity(text)
        target = "dimensionless" if unit in ("1", "") else unit.replace("ln(N)", "")
        if not target:
            raise ValueError
        return float(q.to(target).magnitude)
    except Exception:
        raise QueryError(f"{what}: cannot read {text!r} as a value in {unit}") from None


def _unit_of(ds, name):
    return ds[name].attrs.get("units", "1")


def parse_sel(ds, text):
    """'DIM=VALUE' -> (dim, value in the dimension's unit)."""
    if "=" not in text:
        raise QueryError(f"--sel {text!r}: expected DIM=VALUE")
    dim, value = (x.strip() for x in text.split("=", 1))
    if dim not in ds.dims:
        raise QueryError(f"--sel {text!r}: no dimension {dim!r}; the file has "
                         f"{', '.join(ds.dims)}")
    return dim, _to_unit(value.strip("\"'"), _unit_of(ds, dim), f"--sel {dim}")


def parse_where(ds, text):
    """'NAME OP VALUE' -> (name, op, value in the variable's unit)."""
    m = _WHERE.match(text)
    if not m:
        raise QueryError(f"--where {text!r}: expected NAME OP VALUE with OP one of "
                         "< <= > >= == !=")
    name, op, value = m.groups()
    if name not in ds.variables or name == "xphd_blocks_done":
        raise QueryError(f"--where {text!r}: no variable or coordinate {name!r}; the file has "
                         f"{', '.join(list(ds.dims) + list(ds.data_vars))}")
    return name, _OPS[op], _to_unit(value.strip("\"'"), _unit_of(ds, name), f"--where {name}")


def _values(ds, name):
    """``name`` broadcast over all dims, flattened (coordinates cost nothing)."""
    da = ds[name]
    if name in ds.dims:
        shape = [1] * len(ds.dims)
        axis = list(ds.dims).index(name)
        shape[axis] = ds.sizes[name]
        arr = np.broadcast_to(da.values.reshape(shape), tuple(ds.sizes.values()))
        return arr.ravel()
    return da.transpose(*ds.dims).values.ravel()


def query(ds, *, sel=(), where=(), sort=None, descending=False, limit=20):
    """Rows (list of dicts, SI values) and the column units, for a query on a sweep."""
    origin = {}  # index in the file of each --sel dimension's one label
    for text in sel:
        dim, value = parse_sel(ds, text)
        origin[dim] = int(ds.indexes[dim].get_indexer([value], method="nearest")[0])
        ds = ds.isel({dim: [origin[dim]]})
    conditions = [parse_where(ds, text) for text in where]
    if sort is not None and sort not in ds.variables:
        raise QueryError(f"--sort {sort!r}: no variable or coordinate {sort!r}")
    if limit is not None and limit < 0:
        raise QueryError(f"--limit {limit}: must be >= 0")
    n = int(np.prod(list(ds.sizes.values())))
    if conditions:
        mask = np.ones(n, dtype=bool)
        for name, op, value in conditions:
            mask &= op(_values(ds, name), value)
        idx = np.flatnonzero(mask)
    else:
        idx = np.arange(n) if sort is not None or limit is None else np.arange(min(n, limit))
    total = len(idx) if conditions else n
    if sort is not None:
        key = _values(ds, sort)[idx]
        key = -key if descending else key
        if limit is not None and limit < len(idx):
            part = np.argpartition(key, limit)[:limit]
            idx = idx[part[np.argsort(key[part], kind="stable")]]
        else:
            idx = idx[np.argsort(key, kind="stable")]
    if limit is not None:
        idx = idx[:limit]
    columns = list(ds.dims) + [v for v in ds.data_vars if v in SWEEP_VARIABLES]
    rows = _gather(ds, columns, idx, origin)
    units = {c: _unit_of(ds, c) for c in columns}
    return rows, units, total


def _gather(ds, columns, idx, origin):
    """The values of ``columns`` at flat indices ``idx``: point reads straight from the
    HDF5 datasets for a few rows (xarray's indexing costs ~1 ms a point), whole
    variables for many."""
    dims = list(ds.dims)
    shape = tuple(ds.sizes[d] for d in dims)
    multi = np.unravel_index(idx, shape) if len(idx) else [np.array([], int)] * len(shape)
    out = {}
    source = ds.encoding.get("source")
    direct = source is not None and len(idx) <= 256 and all(
        ds[c].dims == tuple(dims) for c in columns if c not in ds.dims)
    handle = None
    if direct:
        import h5py

        handle = h5py.File(source, "r")
    try:
        for name in columns:
            if name in ds.dims:
                out[name] = ds[name].values[multi[dims.index(name)]]
            elif handle is not None:
                dset = handle[name]
                offsets = [origin.get(d, 0) for d in dims]
                out[name] = np.array([dset[tuple(int(m[i]) + o for m, o in zip(multi, offsets))]
                                      for i in range(len(idx))])
            else:
                out[name] = ds[name].transpose(*dims).values.ravel()[idx]
    finally:
        if handle is not None:
            handle.close()
    return [{name: out[name][i].item() for name in columns} for i in range(len(idx))]


def format_rows(rows, units, fmt):
    """Text for rows: an aligned table (units in the header), CSV or JSON."""
    columns = list(units)
    if fmt == "json":
        return json.dumps({"units": units, "rows": rows}, indent=1, allow_nan=True)
    header = [f"{c} [{units[c]}]" for c in columns]
    if fmt == "csv":
        lines = [",".join(header)]
        lines += [",".join(str(r[c]) if isinstance(r[c], int) else repr(float(r[c]))
                           for c in columns) for r in rows]
        return "\n".join(lines)

    def cell(v):
        if isinstance(v, (int, np.integer)) and not isinstance(v, bool):
            return str(v)
        return f"{v:.6g}" if math.isfinite(v) else str(v)

    table = [header] + [[cell(r[c]) for c in columns] for r in rows]
    widths = [max(len(row[i]) for row in table) for i in range(len(columns))]
    return "\n".join("  ".join(x.rjust(w) for x, w in zip(row, widths)) for row in table)


def info(ds, path):
    """A text summary of a sweep file: dimensions, ranges, variables, provenance."""
    lines = [f"{path}: xphd sweep of study '{ds.attrs.get('study_name')}' "
             f"(xphd {ds.attrs.get('xphd_version')}, created {ds.attrs.get('created')})",
             f"  study hash {ds.attrs.get('study_hash')}, file {ds.attrs.get('study_file')}",
             f"  {int(np.prod(list(ds.sizes.values()))):,} points, compression "
             f"{ds.attrs.get('compression')}", "dimensions:"]
    for d in ds.dims:
        v = ds[d].values
        lines.append(f"  {d:<16} {len(v):>6} values  {v.min():.6g} .. {v.max():.6g} "
                     f"[{_unit_of(ds, d)}]")
    lines.append("variables:")
    for name in ds.data_vars:
        lines.append(f"  {name:<20} [{_unit_of(ds, name)}]  {ds[name].attrs.get('long_name', '')}")
    return "\n".join(lines)


def open_for_query(path):
    try:
        return open_sweep(path)
    except SweepFileError as exc:
        raise QueryError(str(exc)) from None
