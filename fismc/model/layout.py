"""The arm's numbers as one flat parameter vector of the compiled model, and its structure.

A compiled model depends on the arm's *structure* only: the number of joints
and which link each strip point belongs to. Everything else (D-H table, link
bodies, strip points, fluid constants) is a parameter vector packed by
`ArmLayout.pack` in the order of `ArmLayout.fields`, so one library serves
every arm of the same structure.
"""

import hashlib
from dataclasses import dataclass

import casadi as cs
import numpy as np

__all__ = ["ArmLayout", "arm_layout"]


@dataclass(frozen=True)
class ArmLayout:
    """Structure of an arm: ``m`` joints and the link of every strip point.

    Attributes
    ----------
    m : int
    pt_link : tuple of int
        Link (0-based) of each strip (Gauss) point.
    """

    m: int
    pt_link: tuple

    @property
    def fields(self):
        """``(name, shape)`` of each parameter, in the vector's order."""
        m, n = self.m, len(self.pt_link)
        return (
            ("alpha", (m,)),
            ("a", (m,)),
            ("d", (m,)),
            ("mass", (m,)),
            ("com", (m, 3)),
            ("inertia", (m, 3, 3)),
            ("spatial_rb", (m, 6, 6)),
            ("spatial_am", (m, 6, 6)),
            ("buoyancy", (m,)),
            ("cob", (m, 3)),
            ("pt_r", (n, 3)),
            ("pt_axis", (n, 3)),
            ("pt_w", (n,)),
            ("fluid", (5,)),  # rho_w, C_D, C_M, outer radius, g
        )

    @property
    def size(self):
        return sum(int(np.prod(shape)) for _, shape in self.fields)

    @property
    def key(self):
        """A short text that names the structure (for the compiled library's cache)."""
        links = hashlib.sha1(",".join(map(str, self.pt_link)).encode()).hexdigest()[:8]
        return f"m{self.m}_p{len(self.pt_link)}_{links}"

    def pack(self, values):
        """The flat float vector of ``values`` (a dict name -> array of its shape)."""
        parts = []
        for name, shape in self.fields:
            arr = np.asarray(values[name], dtype=float)
            if arr.shape != shape:
                raise ValueError(f"arm parameter {name} must have shape {shape}, got {arr.shape}")
            parts.append(arr.reshape(-1))
        return np.concatenate(parts)

    def unpack(self, vector):
        """``name -> entries`` of a symbolic (or numeric) vector, as lists of matrices.

        Vectors of shape ``(m,)`` give their entries; ``(m, 3)`` a 3x1 column per
        link; ``(m, 3, 3)`` and ``(m, 6, 6)`` a matrix per link (row-major).
        """
        out, k = {}, 0
        for name, shape in self.fields:
            size = int(np.prod(shape))
            block = vector[k : k + size]
            k += size
            if len(shape) == 1:
                out[name] = [block[i] for i in range(size)]
            else:
                rows, inner = shape[0], int(np.prod(shape[1:]))
                parts = [block[r * inner : (r + 1) * inner] for r in range(rows)]
                if len(shape) == 2:
                    out[name] = parts
                else:  # row-major matrix per row
                    out[name] = [_matrix(part, shape[1]) for part in parts]
        return out


def arm_layout(manipulator):
    """``(layout, vector)`` of a `fismc.manipulator.Manipulator`."""
    p, b = manipulator.params, manipulator.bodies
    layout = ArmLayout(p.m, tuple(int(k) for k in b.pt_link))
    fluid = [p.rho_w, p.C_D, p.C_M, p.radius, p.g]
    values = dict(alpha=p.alpha, a=p.a, d=p.d, mass=b.mass, com=b.com, inertia=b.inertia,
                  spatial_rb=b.spatial_rb, spatial_am=b.spatial_am, buoyancy=b.buoyancy,
                  cob=b.cob, pt_r=b.pt_r, pt_axis=b.pt_axis, pt_w=b.pt_w, fluid=fluid)  # fmt: skip
    return layout, layout.pack(values)


def _matrix(entries, n):
    """The n x n matrix of ``entries`` in row-major order (CasADi reshapes by columns)."""
    return cs.reshape(entries, n, n).T
