#!/usr/bin/python3
"""Checks XDMF files against the HDF5 files they point into: well-formed XML, XDMF 3 structure
(Domain, collections of Uniform grids each with Topology and Geometry), every HDF DataItem names an
existing dataset of the stated shape, number type and precision, every HyperSlab lies inside its
dataset, connectivity indexes existing nodes, and node/cell attributes have one value per node/cell.
Exit 1 on the first failure.

usage: check_xdmf.py FILE.xdmf[=GRID,GRID...] ...   (the named grids must be present)
"""
import os
import sys
import xml.etree.ElementTree as ET

import h5py
import numpy as np


def fail(msg):
    print("check_xdmf: FAIL: " + msg)
    sys.exit(1)


def dims_of(item):
    return tuple(int(x) for x in item.get("Dimensions").split())


def resolve(item, base):
    """(dims, values) of a DataItem: HDF or HyperSlab of an HDF item."""
    kind = item.get("ItemType", "Uniform")
    if kind == "HyperSlab":
        spec, src = list(item)
        if spec.get("Format") != "XML":
            fail("HyperSlab spec is not XML")
        sdims, values = resolve(src, base)
        nums = [int(x) for x in spec.text.split()]
        rank = len(sdims)
        if dims_of(spec) != (3, rank) or len(nums) != 3 * rank:
            fail(f"HyperSlab spec {nums} does not fit a rank-{rank} source")
        start, stride, count = nums[:rank], nums[rank:2 * rank], nums[2 * rank:]
        for a in range(rank):
            if start[a] < 0 or stride[a] < 1 or start[a] + (count[a] - 1) * stride[a] >= sdims[a]:
                fail(f"HyperSlab {nums} outside the source {sdims}")
        sl = tuple(slice(start[a], start[a] + count[a] * stride[a], stride[a]) for a in range(rank))
        out = np.asarray(values[sl])
        want = dims_of(item)
        if int(np.prod(count)) != int(np.prod(want)):
            fail(f"HyperSlab count {count} does not give {want}")
        return want, out.reshape(want)
    if item.get("Format") != "HDF":
        fail(f"unexpected DataItem format {item.get('Format')}")
    file_part, path = item.text.strip().split(":", 1)
    with h5py.File(os.path.join(base, file_part), "r") as f:
        if path not in f:
            fail(f"{path} missing in {file_part}")
        ds = f[path]
        want = dims_of(item)
        if ds.shape != want:
            fail(f"{path}: XDMF says {want}, file has {ds.shape}")
        number = item.get("NumberType", "Float")
        if (number in ("Int", "UInt")) != np.issubdtype(ds.dtype, np.integer):
            fail(f"{path}: NumberType {number} but dtype {ds.dtype}")
        if int(item.get("Precision", "4")) != ds.dtype.itemsize:
            fail(f"{path}: Precision {item.get('Precision')} vs {ds.dtype.itemsize}")
        return want, ds[...]


def check_grid(g, base):
    topo, geom = g.find("Topology"), g.find("Geometry")
    if topo is None or geom is None:
        fail(f"grid {g.get('Name')} lacks Topology or Geometry")
    if geom.get("GeometryType") != "XYZ":
        fail("geometry is not XYZ")
    gdims, _ = resolve(geom.find("DataItem"), base)
    if len(gdims) != 2 or gdims[1] != 3:
        fail(f"geometry of shape {gdims}")
    n_nodes = gdims[0]
    n_elem = int(topo.get("NumberOfElements"))
    ttype = topo.get("TopologyType")
    if ttype == "Polyvertex":
        if n_elem != n_nodes or topo.get("NodesPerElement") != "1":
            fail("Polyvertex: one element per node expected")
        if topo.find("DataItem") is not None:
            cdims, conn = resolve(topo.find("DataItem"), base)
            if cdims != (n_elem,) or not np.array_equal(conn, np.arange(n_elem)):
                fail("Polyvertex connectivity is not 0..N-1")
    elif ttype == "Triangle":
        tdims, conn = resolve(topo.find("DataItem"), base)
        if tdims != (n_elem, 3) or conn.min() < 0 or conn.max() >= n_nodes:
            fail(f"Triangle connectivity {tdims} does not index {n_nodes} nodes")
    else:
        fail(f"unexpected topology {ttype}")
    for a in g.findall("Attribute"):
        adims, _ = resolve(a.find("DataItem"), base)
        want = n_nodes if a.get("Center") == "Node" else n_elem
        if adims[0] != want:
            fail(f"attribute {a.get('Name')}: {adims[0]} values for {want}")
        if (a.get("AttributeType") == "Vector") != (len(adims) == 2 and adims[1] == 3):
            fail(f"attribute {a.get('Name')}: type {a.get('AttributeType')} for shape {adims}")
    return 1


def check(xdmf, expected):
    root = ET.parse(xdmf).getroot()
    if root.tag != "Xdmf" or root.get("Version") != "3.0":
        fail(f"{xdmf}: root is not <Xdmf Version=3.0>")
    domain = root.find("Domain")
    if domain is None:
        fail(f"{xdmf}: no Domain")
    base = os.path.dirname(os.path.abspath(xdmf))
    leaves = [g for g in domain.iter("Grid") if g.get("GridType", "Uniform") == "Uniform"]
    names = {g.get("Name") for g in leaves}
    if not set(expected) <= names:
        fail(f"{xdmf}: grids {sorted(names)} lack {sorted(set(expected) - names)}")
    for c in domain.iter("Grid"):
        if c.get("GridType") == "Collection" and c.get("CollectionType") == "Temporal":
            times = [float(g.find("Time").get("Value")) for g in c.findall("Grid")]
            if times != sorted(times):
                fail(f"{xdmf}: frame times not increasing: {times}")
    n = sum(check_grid(g, base) for g in leaves)
    if n == 0:
        fail(f"{xdmf}: no grid")
    print(f"check_xdmf: {xdmf} OK ({n} grids)")


def main():
    for arg in sys.argv[1:]:
        path, _, grids = arg.partition("=")
        check(path, [x for x in grids.split(",") if x])


if __name__ == "__main__":
    main()
