"""NetCDF storage: compressed, written atomically, read back lazily."""

from __future__ import annotations

from pathlib import Path

import xarray as xr

from .errors import InputError
from .files import replacing, signals_held


def write(dataset: xr.Dataset, path: str | Path) -> Path:
    """Write ``dataset`` to ``path`` as compressed NetCDF-4.

    The file is written beside its destination under a temporary name and renamed into
    place (``files.replacing``), so a failed, interrupted or terminated run never leaves
    a half-written result, and an existing file stays as it was.  A failure raises
    ``WriteError`` naming the path and the cause; SIGINT, SIGTERM and SIGHUP wait for the
    write to end, and then discard it.
    """
    encoding = {name: {"zlib": True, "complevel": 4} for name in dataset.variables
                if dataset[name].dtype.kind in "fiu"}
    with replacing(path) as tmp:
        dataset.to_netcdf(tmp, engine="netcdf4", encoding=encoding)
    return Path(path)


def read_attributes(path: str | Path) -> dict:
    """A result file's global attributes alone (its variables stay unread)."""
    import netCDF4

    try:
        with signals_held(), netCDF4.Dataset(path) as nc:
            return {name: nc.getncattr(name) for name in nc.ncattrs()}
    except (OSError, ValueError) as err:
        raise _unreadable(path, err) from None


def read(path: str | Path) -> xr.Dataset:
    """Open a result file (loaded into memory, file closed; a stop signal waits for it).
    A file that is missing or not NetCDF raises ``InputError`` naming it."""
    try:
        with signals_held(), xr.open_dataset(path, engine="netcdf4") as ds:
            return ds.load()
    except (OSError, ValueError) as err:
        raise _unreadable(path, err) from None


def _unreadable(path, err: Exception) -> InputError:
    reason = err.strerror if isinstance(err, OSError) and err.strerror else str(err).split(":")[0]
    return InputError(f"{path}: cannot read it as a NetCDF result ({reason})")
