"""The taichigran H5MD 1.1 layout: element names, units, and the dataset settings shared by the
writer and the reader (numpy only; h5py is imported when a file is touched).

The layout is the one of ``docs/output-format.md`` (H5MD 1.1 with the ``units`` module, SI):

- ``/h5md``: ``version = [1, 1]``, ``author/name``, ``creator/name = "taichigran"``, ``creator/version``,
  ``modules/units`` (``version = [1, 0]``, ``system = "SI"``).
- ``/particles/all``: ``box`` (``dimension = 3``, ``boundary = none x 3``, time-dependent ``edges``
  and ``offset``), ``position``, ``velocity``, ``angular_velocity``, ``orientation`` (time-dependent,
  all hard-linked to one ``step``/``time`` pair), ``radius``, ``mass``, ``id`` (time-independent).
- ``/observables``: one time-dependent element per scalar observable (one shared ``step``/``time``),
  and the group ``msd`` with the on-the-fly (r)MSD results.
- ``/parameters``: ``config_toml`` (the resolved config) and one subgroup per config section.

``step`` counts time steps on the shaking clock (0 at the start of shaking) and ``time`` is the
shaking time [s]. Every value dataset with a physical dimension has a ``unit`` attribute written as
the H5MD units module prescribes (space-separated factors, signed powers: ``"m s-1"``, ``"m+2"``).
Datasets are chunked, gzip-compressed and extendable; the file is flushed after every write.
"""

from __future__ import annotations

import hashlib

import numpy as np

from ...model.msd import QUANTITIES

H5MD_VERSION = (1, 1)
UNITS_MODULE_VERSION = (1, 0)

#: unit strings (H5MD units module, "SI" system) of the frame elements
FRAME_UNITS = {
    "position": "m",
    "velocity": "m s-1",
    "angular_velocity": "s-1",
    "orientation": None,  # unit quaternion (w, x, y, z), dimensionless
}
#: the scalar observables of ``/observables`` and their units (None: dimensionless)
OBSERVABLE_UNITS = {
    "packing_fraction_centers": None,
    "packing_fraction_surfaces": None,
    "packing_fraction_bulk": None,
    "container_offset": "m",
    "container_velocity": "m s-1",
    "kinetic_energy_translational": "J",
    "kinetic_energy_rotational": "J",
    "coordination_number": None,
    "packing_fraction_core": None,
}
#: the (r)MSD quantities of ``/observables/msd`` (all [m+2])
MSD_QUANTITIES = QUANTITIES

#: every chunk compressed and checksummed (HDF5's Fletcher-32), so that a damaged chunk fails to read
#: instead of reading wrong; compressed also where it saves little: a zeroed chunk (with its zeroed
#: checksum) passes Fletcher-32, but is no valid deflate stream
COMPRESSION = dict(compression="gzip", compression_opts=4, shuffle=True, fletcher32=True)
#: file format bounds: HDF5 1.10 is the oldest format with SWMR
LIBVER = ("v110", "latest")


def h5py_module():
    """h5py, imported on first use (importing this package needs numpy only)."""
    import h5py

    return h5py


def vlen_ascii(h5py):
    return h5py.string_dtype("ascii")


def set_unit(obj, unit):
    if unit:
        h5py = h5py_module()
        obj.attrs.create("unit", unit, dtype=vlen_ascii(h5py))


def fixed_string(text: str) -> np.bytes_:
    """A scalar fixed-length string (H5MD mandates fixed-length for author/creator names)."""
    return np.bytes_(str(text).encode("utf-8") or b" ")


def particle_chunk(n: int) -> int:
    return max(1, min(n, 32768))


def checked_dataset(group, name, data):
    """A time-independent dataset, chunked so that it can carry the checksum filter (values as given)."""
    data = np.asarray(data)
    if data.size == 0 or data.ndim == 0:
        return group.create_dataset(name, data=data)
    return group.create_dataset(name, data=data, chunks=True, **COMPRESSION)


def sha256_hex(text: str) -> str:
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def attr_value(value):
    """A config value as an HDF5 attribute value."""
    if isinstance(value, bool):
        return np.bool_(value)
    if isinstance(value, (list, tuple)):
        return np.asarray(value, dtype=np.float64)
    return value


def as_text(value) -> str:
    """A stored string (bytes, a 0-d array or str) as str."""
    if isinstance(value, bytes):
        return value.decode("utf-8")
    if isinstance(value, np.ndarray) and value.shape == ():
        return as_text(value[()])
    return str(value)
