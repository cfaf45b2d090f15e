"""A run's result: tip and under-mass deflections against time, the run's specification, and
optionally the deflected arm at output times."""

from __future__ import annotations

import io
import json
import os
import warnings
from dataclasses import dataclass, field
from typing import Any, TypeVar

import numpy as np
from numpy.typing import NDArray

from .errors import ParameterError
from .files import atomic_path
from .spec import RunSpec

COLUMNS = ("t", "v_tip", "w_tip", "v_mass", "w_mass")
TITLE = "flexarm response: SI units s and m"
#: A path given to :meth:`Response.to_csv`, returned as given.
PathT = TypeVar("PathT", bound="str | os.PathLike[str]")


@dataclass(frozen=True)
class Snapshots:
    """The deflected arm at output times.

    Attributes
    ----------
    t : ndarray, shape (k,)
        Output times (s).
    x : ndarray, shape (n_points,)
        Points along the undeformed arm (m), from the root to the tip.
    v, w : ndarray, shape (k, n_points)
        Deflections there (m), in the frame turning with the root.
    alpha, theta : ndarray, shape (k,)
        The arm's pose (rad).
    u : ndarray, shape (k, n_points), or None
        The axial stretch there (m) of an extensible arm (docs/theory.md 9.1); None for an
        inextensible one.
    hub_radius : float
        The clamp's distance (m) from the point where the rotation axes cross: the points sit at
        ``hub_radius + x`` from it.
    """

    t: NDArray[np.float64]
    x: NDArray[np.float64]
    v: NDArray[np.float64]
    w: NDArray[np.float64]
    alpha: NDArray[np.float64]
    theta: NDArray[np.float64]
    u: NDArray[np.float64] | None = None
    hub_radius: float = 0.0


@dataclass(frozen=True)
class Response:
    """A run's deflections (m) at times t (s).

    Attributes
    ----------
    t, tip_v, tip_w, mass_v, mass_w : ndarray, shape (nt,)
        Times, and the deflections at the tip (x = L) and under the mass (x = s(t)), v along y
        (horizontal plane) and w along z (vertical plane), in the frame turning with the root.
    params : RunSpec
        The run's specification (:class:`flexarm.arm.spec.RunSpec`): how to recompute it.
    snapshots : Snapshots or None
        The deflected arm at output times, if the run kept it; not written to CSV.
    wall_time : float or None
        The run's wall time (s), setting up included, when it ran by :func:`flexarm.run` (or a
        sweep); not written to CSV.
    """

    t: NDArray[np.float64]
    tip_v: NDArray[np.float64]
    tip_w: NDArray[np.float64]
    mass_v: NDArray[np.float64]
    mass_w: NDArray[np.float64]
    params: RunSpec | None = None
    snapshots: Snapshots | None = field(default=None, repr=False, compare=False)
    wall_time: float | None = field(default=None, repr=False, compare=False)

    def to_csv(self, path: PathT) -> PathT:
        """Write ``t,v_tip,w_tip,v_mass,w_mass`` (SI units) with the run's specification as
        ``# key = json`` comment lines above; returns the path. Numbers are written in the
        shortest form that reads back exactly; ``pandas.read_csv(path, comment="#")`` reads the
        file as a table with its column names, ``numpy.loadtxt(path, delimiter=",", comments=("#",
        "t,"))`` as an array (the names row, which numpy cannot take, counts as a comment). The
        file is written whole or not at all."""
        data = np.column_stack([self.t, self.tip_v, self.tip_w, self.mass_v, self.mass_w])
        spec = self.params.to_dict() if self.params is not None else {}
        lines = [TITLE] + [f"{k} = {json.dumps(v)}" for k, v in spec.items()]
        with atomic_path(path) as tmp:
            with open(tmp, "w") as f:
                f.write("".join(f"# {line}\n" for line in lines))
                f.write(",".join(COLUMNS) + "\n")
                f.writelines(",".join(map(repr, row)) + "\n" for row in data.tolist())   # shortest exact repr
        return path

    @classmethod
    def from_csv(cls, path: str | os.PathLike[str]) -> Response:
        """Read a file written by :meth:`to_csv`; ``params`` is its RunSpec again.

        A header whose specification cannot be rebuilt (a case of functions, a file of an older
        version) gives ``params = None`` and a warning; the data are read all the same.

        Raises
        ------
        ParameterError
            If the file is not such a file (its header, a row or the recorded spec is wrong);
            the message names the file and the line.
        """
        spec: dict[str, Any] = {}
        columns = None
        with open(path) as f:
            for number, line in enumerate(f, 1):
                if line.startswith("#"):
                    key, sep, value = line[1:].strip().partition(" = ")
                    if sep:
                        if key in spec:
                            raise ParameterError(f"CSV file {path}: line {number}", line.strip(),
                                                 f"one line per key ({key} is given twice)")
                        try:
                            spec[key] = json.loads(value)
                        except json.JSONDecodeError:
                            raise ParameterError(f"CSV file {path}: line {number}", line.strip(),
                                                 "a '# key = JSON value' line") from None
                    continue
                columns = tuple(line.strip().split(","))
                break
            if columns != COLUMNS:
                raise ParameterError(f"CSV file {path}: header", columns, ",".join(COLUMNS))
            rows = f.read()
        valid = f"one or more rows of {len(COLUMNS)} numbers"
        if not rows.strip():
            raise ParameterError(f"CSV file {path}: data", "no rows", valid)
        try:
            data = np.loadtxt(io.StringIO(rows), delimiter=",", ndmin=2)
        except ValueError:
            raise ParameterError(f"CSV file {path}: data", "a row that is not 5 numbers", valid) from None
        if data.shape[1] != len(COLUMNS):
            raise ParameterError(f"CSV file {path}: data", f"rows of {data.shape[1]} numbers", valid)
        if not np.all(np.isfinite(data)) or np.any(np.diff(data[:, 0]) <= 0):
            raise ParameterError(f"CSV file {path}: data", "non-finite numbers or times not increasing",
                                 "finite numbers at increasing times")
        params = None
        if spec:
            try:
                params = RunSpec.from_dict(spec)
            except ParameterError as e:            # the data stand; how to recompute them does not
                warnings.warn(f"{path}: the run specification in its header cannot be rebuilt ({e}); "
                              "params is None", stacklevel=2)
        t, tip_v, tip_w, mass_v, mass_w = data.T
        return cls(t, tip_v, tip_w, mass_v, mass_w, params=params)
