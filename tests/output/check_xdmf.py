#!/usr/bin/python3
"""Checks an XDMF file against the HDF5 file it points into: well-formed XML, XDMF 3 structure,
every DataItem names an existing dataset whose shape and number type match. Exit 1 on failure.

usage: check_xdmf.py FILE.xdmf [EXPECTED_GRID_NAMES ...]
"""
import os
import sys
import xml.etree.ElementTree as ET

import h5py
import numpy as np


def fail(msg):
    print("check_xdmf: FAIL: " + msg)
    sys.exit(1)


def main():
    xdmf = sys.argv[1]
    expected = set(sys.argv[2:])
    root = ET.parse(xdmf).getroot()
    if root.tag != "Xdmf" or root.get("Version") != "3.0":
        fail("root is not <Xdmf Version=3.0>")
    domain = root.find("Domain")
    if domain is None:
        fail("no Domain")
    grids = domain.findall("./Grid/Grid")
    names = {g.get("Name") for g in grids}
    if not expected <= names:
        fail(f"grids {sorted(names)} lack {sorted(expected - names)}")
    base = os.path.dirname(os.path.abspath(xdmf))
    n_items = 0
    for g in grids:
        topo = g.find("Topology")
        geom = g.find("Geometry")
        if topo is None or geom is None:
            fail(f"grid {g.get('Name')} lacks Topology or Geometry")
        n_elem = int(topo.get("NumberOfElements"))
        n_nodes = None
        for item in g.iter("DataItem"):
            n_items += 1
            file_part, path = item.text.strip().split(":", 1)
            with h5py.File(os.path.join(base, file_part), "r") as f:
                if path not in f:
                    fail(f"{path} missing in {file_part}")
                ds = f[path]
                dims = tuple(int(x) for x in item.get("Dimensions").split())
                if ds.shape != dims:
                    fail(f"{path}: XDMF says {dims}, file has {ds.shape}")
                kind = item.get("NumberType")
                if (kind == "Int") != np.issubdtype(ds.dtype, np.integer):
                    fail(f"{path}: NumberType {kind} but dtype {ds.dtype}")
                if int(item.get("Precision")) != ds.dtype.itemsize:
                    fail(f"{path}: Precision {item.get('Precision')} vs {ds.dtype.itemsize}")
                parent = None
                for p in g.iter():
                    if item in list(p):
                        parent = p
                if parent.tag == "Geometry":
                    n_nodes = dims[0]
                if parent.tag == "Topology":
                    if dims[0] != n_elem or ds[...].max() >= f[g.find("Geometry/DataItem").text.split(":", 1)[1]].shape[0]:
                        fail(f"{path}: connectivity does not match the geometry")
                if parent.tag == "Attribute":
                    centre = parent.get("Center")
                    want = n_elem if centre == "Cell" else None
                    if centre == "Cell" and dims[0] != want:
                        fail(f"{path}: cell attribute of {dims[0]} for {want} cells")
        if topo.get("TopologyType") == "Polyvertex" and n_nodes != n_elem:
            fail("Polyvertex element count differs from the node count")
    if n_items == 0:
        fail("no DataItem")
    print(f"check_xdmf: OK ({len(grids)} grids, {n_items} data items)")


if __name__ == "__main__":
    main()
