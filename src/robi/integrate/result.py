"""The one result type of every simulate: :class:`Run`.

A run is a set of named arrays over ``time`` (s), each with its dimensions, ``units`` and
``long_name``, and metadata (``attrs``: the bicycle, the solver, status and message as in
:func:`scipy.integrate.solve_ivp`, the start, the inputs, the package version). It is plain
numpy, cheap to build; :meth:`Run.to_dataset` gives the ``xarray.Dataset``, and
:meth:`Run.to_netcdf` and :meth:`Run.to_csv` write files atomically without importing xarray
(whose import and search for a Dask scheduler cost about half a second). Outputs that cost a pass
over every sample (joint terms, energies) may be computed on first use.
"""

from __future__ import annotations

import errno
import threading
from collections.abc import Callable, Iterator
from pathlib import Path

import numpy as np

from robi._files import write_atomic

__all__ = ["DamagedFile", "Run", "read_netcdf", "save_dataset", "to_csv", "to_netcdf"]

Entry = tuple[tuple[str, ...], np.ndarray, dict]


class Run:
    """A simulation's outputs (the way SciPy's ``OdeResult`` is one type whatever the method).

    Parameters
    ----------
    variables : dict
        name → (dims, values, attrs); attrs hold ``units`` and ``long_name``.
    coords : dict
        Dimension name → (dims, values, attrs): ``time`` (s) and any label axes.
    attrs : dict
        The run's metadata (numbers and text).
    later : callable, optional
        Returns further variables (same form) when one is first asked for: outputs that cost a
        pass over every sample, computed only if read.

    ``run["lean"]`` and ``run.lean`` give the array (rad); ``run.attrs["status"]`` the status.

    >>> import robi
    >>> run = robi.simulate(robi.RobiModel(robi.load("thesis-2006")), t_end=1.0, omega0=40.0)
    >>> float(run.speed[0]), run["lean"].shape, run.units("speed")
    (14.2, (101,), 'm/s')
    """

    def __init__(self, variables: dict[str, Entry], coords: dict[str, Entry], attrs: dict,
                 later: Callable[[], dict[str, Entry]] | None = None) -> None:
        self._variables, self.coords, self.attrs = dict(variables), dict(coords), dict(attrs)
        self._later = later

    def __getstate__(self) -> dict:
        """Give the state to pickle: the outputs computed on first read are computed now."""
        _ = self.variables
        return {**self.__dict__, "_later": None}

    def __setstate__(self, state: dict) -> None:
        """Restore a pickled run."""
        self.__dict__.update(state)

    @property
    def variables(self) -> dict[str, Entry]:
        """Every output: name → (dims, values, attrs)."""
        if self._later is not None:
            extra = self._later()  # if it raises, the next read tries again
            self._later = None
            self._variables.update(extra)
        return self._variables

    def __getitem__(self, name: str) -> np.ndarray:
        """Give an output's values (or a coordinate's), in its units."""
        if name in self.coords:
            return self.coords[name][1]
        if name not in self._variables and name not in self.variables:
            raise KeyError(f"{name!r}: no such output; outputs: {', '.join(self.variables)}")
        return self._variables[name][1]

    def __getattr__(self, name: str) -> np.ndarray:
        """Give an output's values: ``run.lean`` is ``run["lean"]``."""
        if name.startswith("_"):
            raise AttributeError(name)
        try:
            return self[name]
        except KeyError:
            raise AttributeError(f"Run has no output {name!r}") from None

    def __contains__(self, name: str) -> bool:
        """Tell whether the run has this output or coordinate."""
        return name in self.coords or name in self._variables or name in self.variables

    def __iter__(self) -> Iterator[str]:
        """Iterate over the outputs' names."""
        return iter(self.variables)

    def __repr__(self) -> str:
        """Name the run, its samples and status."""
        a = self.attrs
        return (f"<Run {a.get('title', '')!r}: {self.sizes.get('time', 0)} samples, status "
                f"{a.get('status')} ({a.get('message', '')})>")

    def dims(self, name: str) -> tuple[str, ...]:
        """Give the dimensions of an output."""
        return self.coords[name][0] if name in self.coords else self.variables[name][0]

    def units(self, name: str) -> str:
        """Give the units of an output ("" if it has none)."""
        entry = self.coords.get(name) or self.variables[name]
        return entry[2].get("units", "")

    @property
    def sizes(self) -> dict[str, int]:
        """Dimension lengths."""
        return {name: len(values) for name, (_, values, _) in self.coords.items()}

    def add(self, name: str, dims: tuple[str, ...], values: np.ndarray, long_name: str,
            units: str) -> None:
        """Add (or replace) an output."""
        self.variables[name] = (tuple(dims), np.ascontiguousarray(values),
                                {"long_name": long_name, "units": units})

    def to_dataset(self):
        """Build the ``xarray.Dataset`` of every output and the metadata."""
        import xarray as xr

        ds = xr.Dataset(
            {k: xr.Variable(dims, v, attrs) for k, (dims, v, attrs) in self.variables.items()},
            coords={k: (dims, v, attrs) for k, (dims, v, attrs) in self.coords.items()},
        )
        ds.attrs.update(self.attrs)
        return ds

    @classmethod
    def from_dataset(cls, ds) -> Run:
        """Make the run of an in-memory ``xarray.Dataset``."""
        def triple(var):
            return (tuple(var.dims), var.values, dict(var.attrs))

        return cls({k: triple(v) for k, v in ds.data_vars.items()},
                   {k: triple(v) for k, v in ds.coords.items()}, dict(ds.attrs))

    def to_netcdf(self, path: str | Path) -> None:
        """Write NetCDF-4, atomically; ``xarray.open_dataset`` reads it.

        Every array carries HDF5's Fletcher-32 checksum and the file's metadata its own, so a
        damaged file is refused when read (:class:`DamagedFile`), never served with wrong
        values. The file is built in memory and saved by :func:`robi._files.write_atomic`: a
        full disk raises :class:`robi._files.SaveError` and leaves any previous file as it was.
        """
        write_atomic(path, self.to_netcdf_bytes())

    def to_netcdf_bytes(self) -> bytes:
        """Give the NetCDF-4 file's bytes (what :meth:`to_netcdf` saves).

        Written by Unidata's netCDF-C library (the ``netCDF4`` package) in memory: about ten
        times quicker than h5netcdf for a run's twenty-odd variables (h5netcdf spends its time
        in Python looking up dimension scales), which is most of the time from a finished run
        to its row saying done.
        """
        return _netcdf_bytes(self.sizes, {**self.coords, **self.variables}, self.attrs)

    def to_csv(self, path: str | Path) -> None:
        """Write CSV, atomically.

        One row per time, one column per output (units in the header).
        """
        cols: dict[str, np.ndarray] = {"time [s]": self["time"]}
        for name, (dims, values, attrs) in self.variables.items():
            unit = attrs.get("units", "")
            if tuple(dims) == ("time",):
                cols[f"{name} [{unit}]"] = values
            else:
                for j, label in enumerate(self[dims[1]]):
                    cols[f"{name}_{label} [{unit}]"] = values[:, j]
        header = ",".join(cols)
        table = np.column_stack(list(cols.values()))
        write_atomic(path, lambda f: np.savetxt(f, table, delimiter=",", header=header,
                                                comments="", fmt="%.12g", encoding="utf-8"))

    @property
    def nbytes(self) -> int:
        """Bytes held by the arrays computed so far."""
        return sum(np.asarray(v).nbytes for _, v, _ in (*self.coords.values(),
                                                        *self._variables.values()))


# netCDF-C is not thread-safe (two runs of the web server's pool writing at once crash it):
# one file is built at a time, in 10-20 ms
_NETCDF_C = threading.Lock()


def _netcdf_bytes(sizes: dict[str, int], values_of: dict[str, Entry], attrs: dict) -> bytes:
    """Give a NetCDF-4 file's bytes, written by netCDF-C in memory.

    ``sizes``: the dimensions' lengths; ``values_of``: name → (dims, values, attrs) of every
    variable, coordinates included; ``attrs``: the file's. Numeric arrays carry Fletcher-32
    checksums (one chunk each), text is NC_STRING.
    """
    import netCDF4

    with _NETCDF_C:
        # memory: the buffer grows in steps of 64 KiB (the file keeps at most one step unused)
        f = netCDF4.Dataset("run.nc", "w", format="NETCDF4", memory=1 << 16)
        try:
            for dim, n in sizes.items():
                f.createDimension(dim, n)
            for name, (dims, values, var_attrs) in values_of.items():
                values = np.asarray(values)
                if values.dtype.kind in "UO":
                    out = f.createVariable(str(name), str, tuple(dims))
                    if values.size:
                        out[:] = values.astype(str).astype(object)
                elif values.ndim and values.size:
                    out = f.createVariable(str(name), values.dtype, tuple(dims),
                                           chunksizes=values.shape, fletcher32=True)
                    out[:] = values
                else:
                    out = f.createVariable(str(name), values.dtype, tuple(dims))
                    if values.size:
                        out[...] = values
                _set_attrs(out, var_attrs)
            _set_attrs(f, attrs)
        finally:
            memory = f.close()
    return bytes(memory)


def _set_attrs(target, attrs: dict) -> None:
    """Set attributes as netCDF-C stores them.

    Text as NC_STRING (read back as ``str``, not as the bytes of a fixed-length NC_CHAR),
    booleans as 0/1 (NetCDF has no boolean type).
    """
    for key, value in attrs.items():
        if isinstance(value, str):
            target.setncattr_string(str(key), value)
        else:
            target.setncattr(str(key), np.int8(value) if isinstance(value, (bool, np.bool_))
                             else value)


def _as_run(data) -> Run:
    return data if isinstance(data, Run) else Run.from_dataset(data)


def to_netcdf(data, path: str | Path) -> None:
    """Write a run (a :class:`Run` or an ``xarray.Dataset``) to NetCDF-4, atomically."""
    _as_run(data).to_netcdf(path)


def import_xarray() -> None:
    """Import xarray and make its first Dataset, for a caller that will make one later.

    xarray's first Dataset imports dask.array when dask is installed, to recognise dask arrays
    among the data (0.4-0.9 s here); a study calls this while its helpers compute
    (:func:`robi._parallel.fork_map`'s ``meanwhile``), so that is not added to its end.
    """
    import xarray as xr

    xr.Dataset({"x": ("x", np.zeros(1))})


def save_dataset(ds, path: str | Path) -> None:
    """Save an ``xarray.Dataset`` as NetCDF-4, atomically, with checksums on its arrays.

    For the studies' and sweeps' datasets; a full disk raises :class:`robi._files.SaveError`.
    Written by netCDF-C as a run is (:meth:`Run.to_netcdf`), not by ``Dataset.to_netcdf``,
    which asks dask for its scheduler and so imports dask.distributed when it is installed
    (0.55 s here, for a file it has no part in). Coordinates that index no dimension are
    named in the variables' ``coordinates`` attribute, as CF has it and xarray reads it.
    """
    index = set(ds.dims)
    extra = {name: set(c.dims) for name, c in ds.coords.items() if name not in index}
    values_of = {}
    for name, var in ds.variables.items():
        attrs = dict(var.attrs)
        if name in ds.data_vars:
            near = [c for c, dims in extra.items() if dims <= set(var.dims)]
            if near:
                attrs["coordinates"] = " ".join(near)
        values_of[name] = (tuple(var.dims), var.values, attrs)
    attrs = dict(ds.attrs)
    loose = [c for c, dims in extra.items()
             if not any(dims <= set(v.dims) for v in ds.data_vars.values())]
    if loose:
        attrs["coordinates"] = " ".join(loose)
    write_atomic(path, _netcdf_bytes(dict(ds.sizes), values_of, attrs))


def to_csv(data, path: str | Path) -> None:
    """Write a run (a :class:`Run` or an ``xarray.Dataset``) to CSV, atomically."""
    _as_run(data).to_csv(path)


class DamagedFile(ValueError):
    """A results file that cannot be read back as written (truncated, garbled, not ours)."""


def read_netcdf(path: str | Path) -> Run:
    """Read back a run written by :meth:`Run.to_netcdf` (or xarray).

    Through h5netcdf, without importing xarray. Arrays with checksums are verified as they are
    read.

    Raises
    ------
    DamagedFile
        The file is truncated, garbled or not a NetCDF-4 file (the reason in words).
    FileNotFoundError
        There is no such file.
    """
    import h5netcdf

    def value(v):
        return v.item() if hasattr(v, "item") else v

    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(errno.ENOENT, "no such results file", path.name)
    try:
        with h5netcdf.File(path, "r") as f:
            dims = set(f.dimensions)
            coords, variables = {}, {}
            for name, var in f.variables.items():
                values = var[...]
                if values.dtype.kind in "OS":
                    values = np.array([v.decode() if isinstance(v, bytes) else str(v)
                                       for v in values])
                attrs = {k: value(v) for k, v in var.attrs.items() if not k.startswith("_")}
                entry = (tuple(var.dimensions), np.asarray(values), attrs)
                (coords if name in dims else variables)[name] = entry
            attrs = {k: value(v) for k, v in f.attrs.items() if not k.startswith("_")}
    except (OSError, KeyError, ValueError, RuntimeError, TypeError, IndexError,
            UnicodeDecodeError) as exc:
        raise DamagedFile(f"{path.name} is damaged or not a NetCDF-4 results file "
                          f"({_hdf5_reason(exc)})") from None
    if "time" not in coords:
        raise DamagedFile(f"{path.name} is not a ROBI results file (it has no time axis)")
    return Run(variables, coords, attrs)


def _hdf5_reason(exc: Exception) -> str:
    """HDF5's message in short: what failed, without paths."""
    text = str(exc).split("(", 1)[0].strip() or type(exc).__name__
    if "checksum" in str(exc).lower() or "filter returned failure" in str(exc):
        return "a checksum does not match: its contents were changed after it was written"
    if "truncated" in str(exc).lower() or "eof" in str(exc).lower():
        return "it is truncated"
    return text[:200]
