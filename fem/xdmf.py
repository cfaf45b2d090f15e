"""The deflected arm as an XDMF time series (meshio), for ParaView's Warp By Vector: its data
inline in the XML for a small series, in a sibling HDF5 file for a large one."""

import os
from pathlib import Path

import numpy as np
import meshio

from ..arm.errors import ParameterError, checked
from ..arm.properties import LIMITS
from ..arm.files import atomic_path

#: Snapshots x points above which ``data_format="auto"`` writes HDF, not inline XML. Inline XML is
#: one self-contained file, but it takes 24 bytes of text a number and meshio parses all of it to
#: read any one step. Measured (benchmarks/bench_xdmf.py, a 2-core machine shared with other
#: work; write, file sizes, then meshio reading one step in a fresh interpreter: time and growth
#: of its peak memory):
#:
#:     snapshots x points     XML: write  file    read    memory   HDF: write  .xdmf + .h5      read    memory
#:     201 x 33 = 6.6e3           0.13 s  0.9 MB  0.01 s  4 MB         0.17 s  0.14 + 0.5 MB    0.01 s  3 MB
#:     501 x 65 = 3.3e4           0.5 s   4.2 MB  0.05 s  18 MB        0.4 s   0.3 + 1.9 MB     0.01 s  4 MB
#:     1001 x 129 = 1.3e5         2.1 s   16 MB   0.33 s  65 MB        1.0 s   0.7 + 6.3 MB     0.05 s  6 MB
#:     1001 x 257 = 2.6e5         4.9 s   31 MB   0.67 s  123 MB       1.1 s   0.7 + 11 MB      0.04 s  6 MB
#:     10001 x 257 = 2.6e6        41 s    310 MB  6.8 s   1229 MB      11 s    7 + 115 MB       0.29 s  45 MB
#:
#: Up to 1e5 values a field (a default FEM run, 33 points every 0.05 s, has about 8e3) the one
#: XML file reads in under 0.3 s and 50 MB; past that, HDF reads 6-23 times faster in a tenth or less
#: of the memory, and writes faster.
HDF_ABOVE = 100_000


def rotation(alpha, theta):
    """A = A1(alpha) A2(theta) (paper Eq. 2): arm-frame components to global ones, (k, 3, 3)."""
    ca, sa, ct, st = np.cos(alpha), np.sin(alpha), np.cos(theta), np.sin(theta)
    z, o = np.zeros_like(ca), np.ones_like(ca)
    A1 = np.stack([np.stack([ca, sa, z], -1), np.stack([-sa, ca, z], -1), np.stack([z, z, o], -1)], -2)
    A2 = np.stack([np.stack([ct, z, -st], -1), np.stack([z, o, z], -1), np.stack([st, z, ct], -1)], -2)
    return A1 @ A2


def h5_path(path):
    """The HDF5 file of the .xdmf ``path``: beside it (a link's target), the same name with
    suffix .h5 (meshio's naming). A name with ':' or ending in .h5 is refused: the XML refers to
    the data as ``<name>.h5:/dataset``."""
    xdmf = Path(os.path.realpath(path))
    if ":" in xdmf.name or xdmf.suffix == ".h5":
        raise ParameterError("path", str(path), "a file name without ':' and not ending in .h5, for HDF data "
                             "(the .xdmf refers to them as <name>.h5:/dataset)")
    return xdmf.with_suffix(".h5")


def chosen_format(snapshots, data_format="auto"):
    """What :func:`write_xdmf` writes for ``snapshots``: "XML" or "HDF" ("auto": HDF past
    :data:`HDF_ABOVE` snapshots x points)."""
    fmt = data_format.upper() if isinstance(data_format, str) else None
    if fmt not in ("AUTO", "XML", "HDF"):
        raise ParameterError("data_format", data_format, "'auto', 'XML' (inline) or 'HDF' (a sibling .h5 file)")
    if fmt != "AUTO":
        return fmt
    return "HDF" if snapshots.v.size > HDF_ABOVE else "XML"


class _Writer(meshio.xdmf.TimeSeriesWriter):
    """meshio's writer, with its HDF5 data written to ``h5`` and referred to as ``name``.

    meshio's own opens ``<the xdmf's stem>.h5`` in the working directory, not beside the xdmf,
    and refers to it by that basename: under a temporary name, the reference would be to the
    temporary one.
    """

    def __init__(self, xdmf, data_format, h5=None, name=None):
        super().__init__(xdmf, data_format)
        self.h5, self.name = h5, name

    def __enter__(self):
        if self.data_format == "HDF":
            import h5py
            self.h5_filename, self.h5_file = self.name, h5py.File(self.h5, "w")
        return self

    def __exit__(self, *exc):
        try:
            if exc[0] is None:                  # the XML only of a whole series
                super().__exit__(*exc)
        finally:
            if self.data_format == "HDF":
                self.h5_file.close()            # a no-op after meshio's own


def write_xdmf(snapshots, path, data_format="auto"):
    """Write the deflected arm as an XDMF time series.

    The mesh is the undeformed arm along X, its points at r_h + x from the point where the
    rotation axes cross (docs/theory.md 9.1, ``snapshots.hub_radius``; padded to 3-D); point data
    per time: v, w (m), shape (n_points,), for an extensible arm its stretch u (m), and
    ``displacement`` (m), shape (n_points, 3), the deformed centreline A(t) (r_h + x + u, v, w)
    minus the mesh point (to first order: the foreshortening is of second), so that Warp By
    Vector plays the whole motion, rotation included.

    Parameters
    ----------
    snapshots : Snapshots
        ``Response.snapshots`` of a run with snapshots (``fem.solve(..., snapshots=0.05)``).
    path : str or path
        The .xdmf file. With HDF data, the data go to :func:`h5_path` (``arm.xdmf``: ``arm.h5``
        beside it), which the XML names by its basename: move the two together. Both are
        written whole or not at all (each to a temporary name, then the .h5 renamed, then the
        .xdmf); a failed write leaves existing files as they were.
    data_format : {"auto", "XML", "HDF"}, any case
        "XML": the data inline, one file; "HDF": in the .h5 file; "auto" (default): HDF past
        :data:`HDF_ABOVE` snapshots x points, where the inline XML gets slow and large to read.

    Returns
    -------
    path
    """
    if snapshots is None:
        raise ParameterError("snapshots", None, "a run with snapshots (fem.solve(..., snapshots=0.05))")
    r_h = checked("snapshots.hub_radius", snapshots.hub_radius, lambda v: 0.0 <= v <= LIMITS["hub_radius"][0],
                  f"a finite number >= 0 and <= {LIMITS['hub_radius'][0]:g} (m), the arm's hub_radius")
    fmt = chosen_format(snapshots, data_format)
    h5 = h5_path(path) if fmt == "HDF" else None
    x = r_h + snapshots.x                       # the material points' distance from the axes
    points = np.column_stack([x, np.zeros_like(x), np.zeros_like(x)])
    cells = [("line", np.column_stack([np.arange(len(x) - 1), np.arange(1, len(x))]))]
    A = rotation(snapshots.alpha, snapshots.theta)

    def write(tmp, tmp_h5=None, name=None):
        with _Writer(str(tmp), fmt, tmp_h5, name) as writer:
            writer.write_points_cells(points, cells)
            for k, t in enumerate(snapshots.t):
                u = 0.0 if snapshots.u is None else snapshots.u[k]
                local = np.column_stack([x + u, snapshots.v[k], snapshots.w[k]])
                data = {"v": snapshots.v[k], "w": snapshots.w[k]} | ({} if snapshots.u is None else {"u": u})
                writer.write_data(float(t), point_data=data | {"displacement": local @ A[k].T - points})

    with atomic_path(path) as tmp:
        if fmt == "XML":
            write(tmp)
        else:
            with atomic_path(h5) as tmp_h5:        # renamed first: the .xdmf appears with its data
                write(tmp, tmp_h5, h5.name)
    return path
