"""The deflected arm as an XDMF time series (meshio), for ParaView's Warp By Vector."""

import numpy as np
import meshio

from ..arm.errors import ParameterError
from ..arm.files import atomic_path


def rotation(alpha, theta):
    """A = A1(alpha) A2(theta) (paper Eq. 2): arm-frame components to global ones, (k, 3, 3)."""
    ca, sa, ct, st = np.cos(alpha), np.sin(alpha), np.cos(theta), np.sin(theta)
    z, o = np.zeros_like(ca), np.ones_like(ca)
    A1 = np.stack([np.stack([ca, sa, z], -1), np.stack([-sa, ca, z], -1), np.stack([z, z, o], -1)], -2)
    A2 = np.stack([np.stack([ct, z, -st], -1), np.stack([z, o, z], -1), np.stack([st, z, ct], -1)], -2)
    return A1 @ A2


def write_xdmf(snapshots, path):
    """Write the deflected arm as an XDMF time series (data inline, one file).

    The mesh is the undeformed arm along X (points padded to 3-D); point data per time: v, w
    (m) and ``displacement``, the deformed centreline A(t) (x, v, w) minus the mesh point, so
    that Warp By Vector plays the whole motion, rotation included.

    Parameters
    ----------
    snapshots : Snapshots
        ``Response.snapshots`` of a run with snapshots (``fem.solve(..., snapshots=0.05)``).
    path : str or path
        The .xdmf file, written whole or not at all.

    Returns
    -------
    path
    """
    if snapshots is None:
        raise ParameterError("snapshots", None, "a run with snapshots (fem.solve(..., snapshots=0.05))")
    x = snapshots.x
    points = np.column_stack([x, np.zeros_like(x), np.zeros_like(x)])
    cells = [("line", np.column_stack([np.arange(len(x) - 1), np.arange(1, len(x))]))]
    A = rotation(snapshots.alpha, snapshots.theta)
    with atomic_path(path) as tmp:
        with meshio.xdmf.TimeSeriesWriter(str(tmp), data_format="XML") as writer:
            writer.write_points_cells(points, cells)
            for k, t in enumerate(snapshots.t):
                local = np.column_stack([x, snapshots.v[k], snapshots.w[k]])
                displacement = local @ A[k].T - points
                writer.write_data(float(t), point_data={"v": snapshots.v[k], "w": snapshots.w[k],
                                                        "displacement": displacement})
    return path
