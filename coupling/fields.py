"""Field files for ParaView: XDMF 3 time series with the arrays in an HDF5 companion file.

What a file written here guarantees:

* ``NAME.xdmf`` (light XML) + ``NAME.h5`` (the arrays) side by side; the XDMF names the HDF5 file
  by its bare file name, so the pair can be moved together (ParaView: open the ``.xdmf`` with the
  "XDMF Reader"; the format FEniCSx users get from ``dolfinx.io.XDMFFile``);
* both appear atomically, the HDF5 file first: an ``.xdmf`` under its name always points at a
  complete ``.h5`` (each is written to a temp file in the same folder and renamed);
* every quantity says its unit: geometry and time are SI (m, s), each array is named with its
  unit (``pressure_Pa``, ``v_m_s``; dimensionless ones bare: ``damage``), and the units are
  stated in the file: an ``Information Name="units"`` element of the domain lists geometry, time
  and every array's unit, and each HDF5 dataset has a ``unit`` attribute. (No element inside an
  ``Attribute`` besides its data: meshio's XDMF reader, which many FEniCSx scripts use, allows none.)

``write_xdmf_series`` writes; ``read_xdmf_series`` reads such a file back (tests, scripts).
"""
from __future__ import annotations

import os
import tempfile
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from coupling.io import atomic_write_text, file_mode

# cell kind -> (XDMF topology type, nodes per cell)
TOPOLOGY = {"line": ("Polyline", 2), "quad": ("Quadrilateral", 4)}
_COMPRESS_ABOVE = 4096      # elements: small arrays stay uncompressed (readable by any HDF5 tool)


def _dataset(h5, name: str, data: np.ndarray):
    data = np.ascontiguousarray(data)
    if data.size > _COMPRESS_ABOVE:
        return h5.create_dataset(name, data=data, compression="gzip", compression_opts=4, shuffle=True)
    return h5.create_dataset(name, data=data)


def _item(parent, h5name: str, path: str, arr: np.ndarray):
    kind = "Int" if np.issubdtype(arr.dtype, np.integer) else "Float"
    el = ET.SubElement(parent, "DataItem", Dimensions=" ".join(map(str, arr.shape)), NumberType=kind,
                       Precision=str(arr.dtype.itemsize), Format="HDF")
    el.text = f"{h5name}:{path}"
    return el


def write_xdmf_series(path, points, cells, cell_kind: str, steps, units: dict[str, str],
                      time_unit: str = "s", geometry_unit: str = "m", note: str = "") -> Path:
    """Write a time series on one mesh topology.

    ``points`` (n, 1..3) coordinates in ``geometry_unit``; ``cells`` (m, k) node indices of kind
    ``cell_kind`` ("line", "quad"); ``steps`` a list of ``(time, point_data, cell_data)`` with dicts
    name -> 1-D array (one value per node / cell), or ``(time, point_data, cell_data, step_points)``
    where the nodes of that step are elsewhere (an ALE rezone moves the reference mesh: the step's
    own (n, 1..3) geometry is written for it); ``units`` name -> unit string ("1" for a pure
    number) for every array name; ``note`` one line stored in the file (what the fields are)."""
    import h5py
    path = Path(path)
    if path.suffix != ".xdmf":
        raise ValueError(f"{path}: an XDMF file name ends in .xdmf")
    topo_type, per_cell = TOPOLOGY[cell_kind]
    pts = np.zeros((len(points), 3))
    p = np.asarray(points, dtype=float).reshape(len(points), -1)
    pts[:, : p.shape[1]] = p
    cells = np.asarray(cells, dtype=np.int64).reshape(-1, per_cell)
    h5name = path.with_suffix(".h5").name
    h5path = path.with_suffix(".h5")
    path.parent.mkdir(parents=True, exist_ok=True)

    fd, tmp = tempfile.mkstemp(prefix=f".{h5name}.", suffix=".part", dir=path.parent)
    os.close(fd)
    root = ET.Element("Xdmf", Version="3.0")
    domain = ET.SubElement(root, "Domain")
    listed = ", ".join(f"{k} [{u}]" for k, u in units.items())
    ET.SubElement(domain, "Information", Name="units",
                  Value=f"geometry: {geometry_unit}; time: {time_unit}; arrays ('1' = dimensionless): {listed}")
    if note:
        ET.SubElement(domain, "Information", Name="note", Value=note)
    series = ET.SubElement(domain, "Grid", Name="series", GridType="Collection", CollectionType="Temporal")
    try:
        with h5py.File(tmp, "w") as h5:
            h5.attrs["geometry_unit"] = geometry_unit
            h5.attrs["time_unit"] = time_unit
            _dataset(h5, "/mesh/geometry", pts)
            _dataset(h5, "/mesh/topology", cells)
            for i, (t, pdata, cdata, *own) in enumerate(steps):
                geo_ds, geo_pts = "/mesh/geometry", pts
                if own and own[0] is not None:
                    q = np.asarray(own[0], dtype=float).reshape(len(points), -1)
                    geo_pts = np.zeros((len(points), 3))
                    geo_pts[:, : q.shape[1]] = q
                    geo_ds = f"/step_{i}/geometry"
                    _dataset(h5, geo_ds, geo_pts)
                grid = ET.SubElement(series, "Grid", Name=f"step_{i}", GridType="Uniform")
                ET.SubElement(grid, "Time", Value=repr(float(t)))
                topo = ET.SubElement(grid, "Topology", TopologyType=topo_type, NumberOfElements=str(len(cells)),
                                     NodesPerElement=str(per_cell))
                _item(topo, h5name, "/mesh/topology", cells)
                geo = ET.SubElement(grid, "Geometry", GeometryType="XYZ")
                _item(geo, h5name, geo_ds, geo_pts)
                for center, data, count in (("Node", pdata or {}, len(pts)), ("Cell", cdata or {}, len(cells))):
                    for name, arr in data.items():
                        if name not in units:
                            raise ValueError(f"field {name!r} has no unit")
                        arr = np.asarray(arr, dtype=float).ravel()
                        if len(arr) != count:
                            raise ValueError(f"field {name!r}: {len(arr)} values for {count} {center.lower()}s")
                        ds = f"/step_{i}/{center.lower()}/{name}"
                        _dataset(h5, ds, arr).attrs["unit"] = units[name]
                        att = ET.SubElement(grid, "Attribute", Name=name, AttributeType="Scalar", Center=center)
                        _item(att, h5name, ds, arr)
        os.chmod(tmp, file_mode())
        os.replace(tmp, h5path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    ET.indent(root)
    atomic_write_text(path, '<?xml version="1.0"?>\n' + ET.tostring(root, encoding="unicode") + "\n")
    return path


def read_xdmf_series(path) -> dict:
    """``{"points", "cells", "units", "steps": [{"t", "point": {...}, "cell": {...}}]}`` of a file
    written by :func:`write_xdmf_series` (arrays read from the HDF5 file the XDMF names)."""
    import h5py
    path = Path(path)
    root = ET.parse(path).getroot()
    out = {"steps": [], "units": {}, "info": {}}
    for info in root.iter("Information"):
        if info.get("Name") in ("units", "note"):
            out["info"][info.get("Name")] = info.get("Value")
    files: dict[str, h5py.File] = {}

    def dataset(item):
        fname, ds = item.text.strip().split(":", 1)
        if fname not in files:
            files[fname] = h5py.File(path.parent / fname, "r")
        return files[fname][ds]

    def load(item):
        return dataset(item)[()]

    try:
        for grid in root.iter("Grid"):
            if grid.get("GridType") != "Uniform":
                continue
            step = {"t": float(grid.find("Time").get("Value")), "point": {}, "cell": {}}
            if "points" not in out:
                out["points"] = load(grid.find("Geometry/DataItem"))
                out["cells"] = load(grid.find("Topology/DataItem"))
            step["points"] = load(grid.find("Geometry/DataItem"))     # the step's own nodes (same as
            #                                                         out["points"] on a fixed mesh)
            for att in grid.findall("Attribute"):
                center = "point" if att.get("Center") == "Node" else "cell"
                ds = dataset(att.find("DataItem"))
                step[center][att.get("Name")] = ds[()]
                out["units"][att.get("Name")] = ds.attrs.get("unit")
            out["steps"].append(step)
    finally:
        for f in files.values():
            f.close()
    return out
