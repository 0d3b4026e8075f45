"""The arm's numbers as one flat parameter vector of the compiled model, and its structure.

A compiled model depends on the arm's *structure* only: the number of joints,
the link of each tube segment and the number of strip points on each.
Everything else (the chain's fixed transforms, link bodies, strip points and their
fluid coefficients, gravity) is a
parameter vector packed by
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
    """Structure of an arm: ``m`` joints, its tube segments and their strip points.

    Attributes
    ----------
    m : int
    seg_link : tuple of int
        Link (0-based) of each tube segment.
    seg_points : tuple of int
        Number of strip (Gauss) points on each segment, in order.
    """

    m: int
    seg_link: tuple
    seg_points: tuple

    @property
    def fields(self):
        """``(name, shape)`` of each parameter, in the vector's order."""
        m, n, g = self.m, sum(self.seg_points), len(self.seg_link)
        return (
            ("origin", (m, 12)),  # each joint's fixed transform (fismc.model.kinematics.CHAIN)
            ("mass", (m,)),
            ("com", (m, 3)),
            ("inertia", (m, 3, 3)),
            ("spatial_rb", (m, 6, 6)),
            ("spatial_am", (m, 6, 6)),
            ("buoyancy", (m,)),
            ("cob", (m, 3)),
            ("seg_start", (g, 3)),
            ("seg_axis", (g, 3)),
            ("pt_s", (n,)),
            ("pt_w", (n,)),
            ("seg_coef", (g, 3)),  # c_drag, c_fk, c_am (fismc.model.dynamics._segment_wrench)
            ("g", (1,)),
        )

    @property
    def size(self):
        return sum(int(np.prod(shape)) for _, shape in self.fields)

    @property
    def key(self):
        """A short text that names the structure (for the compiled library's cache)."""
        text = ",".join(map(str, self.seg_link)) + ";" + ",".join(map(str, self.seg_points))
        digest = hashlib.sha1(text.encode()).hexdigest()[:8]
        return f"m{self.m}_s{len(self.seg_link)}_p{sum(self.seg_points)}_{digest}"

    @property
    def points_per_segment(self):
        """The strip points on every segment (all segments carry the same number)."""
        counts = set(self.seg_points)
        if len(counts) > 1:
            raise ValueError(f"every segment must carry the same number of strip points, "
                             f"got {sorted(counts)}")  # fmt: skip
        return counts.pop() if counts else 0

    def _offsets(self):
        k = 0
        for name, shape in self.fields:
            yield name, shape, k
            k += int(np.prod(shape))

    def index(self, name):
        """The positions of field ``name`` in the vector."""
        for field, shape, k in self._offsets():
            if field == name:
                return list(range(k, k + int(np.prod(shape))))
        raise KeyError(f"no arm parameter {name!r}")

    def columns(self, names):
        """Positions of the fields ``names`` in the vector, stacked, one column per link
        (fields of ``m`` rows) or per segment (``seg_*``, and ``pt_*`` segment by segment).
        """
        blocks = {}
        for field, shape, k in self._offsets():
            if field.startswith("pt_"):
                shape = (len(self.seg_points), self.points_per_segment)
            rows, inner = shape[0], int(np.prod(shape[1:]))
            blocks[field] = k + inner * np.arange(rows)[None, :] + np.arange(inner)[:, None]
        missing = [n for n in names if n not in blocks]
        if missing:
            raise KeyError(f"no arm parameters {missing}")
        return np.vstack([blocks[n] for n in names])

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
    layout = ArmLayout(p.m, tuple(int(k) for k in b.seg_link), tuple(int(k) for k in b.seg_points))
    values = dict(origin=p.chain.rows[:-1], mass=b.mass, com=b.com, inertia=b.inertia,
                  spatial_rb=b.spatial_rb, spatial_am=b.spatial_am, buoyancy=b.buoyancy,
                  cob=b.cob, seg_start=b.seg_start, seg_axis=b.seg_axis, pt_s=b.pt_s,
                  pt_w=b.pt_w, seg_coef=b.seg_coef, g=[p.g])  # fmt: skip
    return layout, layout.pack(values)


def _matrix(entries, n):
    """The n x n matrix of ``entries`` in row-major order (CasADi reshapes by columns)."""
    return cs.reshape(entries, n, n).T
