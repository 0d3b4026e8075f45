"""Link bodies of the manipulator: tube segments, inertias and strip points (conventions §3).

Link ``k`` (0-based, frame ``k+1`` of Table 1) owns the segment ``a_{k+1}``
along its ``x`` axis starting at its origin, then the segment ``d_{k+2}`` along
``z_{k+2}`` ending at the next origin (PUMA convention). The last link owns the
tool tube. Every segment is a sealed hollow circular tube. Everything here is
expressed in the owning link's frame, so it is computed once per arm.
"""

from dataclasses import dataclass

import numpy as np

__all__ = ["Segment", "Strip", "LinkBodies", "link_segments", "link_bodies", "assemble_bodies",
           "strip_coefficients", "tube_coefficients", "skew"]  # fmt: skip


def skew(v):
    """Cross-product matrix ``[v]x`` with ``skew(v) @ w == cross(v, w)``."""
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


@dataclass(frozen=True)
class Segment:
    """A straight tube on link ``link``, from ``start`` along unit ``axis``."""

    link: int
    start: np.ndarray
    axis: np.ndarray
    length: float

    @property
    def centre(self):
        return self.start + 0.5 * self.length * self.axis


def link_segments(params):
    """The tube segments of every link, in link frames (conventions §3 ownership).

    Parameters
    ----------
    params : ArmParameters

    Returns
    -------
    list of Segment
        Segments of non-zero length, in link order.

    Examples
    --------
    >>> from fismc.manipulator import paper_arm
    >>> segs = link_segments(paper_arm())
    >>> len(segs), segs[0].link
    (6, 1)
    """
    m = params.m
    segments = []
    for k in range(m - 1):
        a_next, d_next, alpha_next = params.a[k + 1], params.d[k + 1], params.alpha[k + 1]
        if a_next != 0.0:
            axis = np.array([np.sign(a_next), 0.0, 0.0])
            segments.append(Segment(k, np.zeros(3), axis, abs(a_next)))
        if d_next != 0.0:
            z_next = np.array([0.0, -np.sin(alpha_next), np.cos(alpha_next)])
            start = np.array([a_next, 0.0, 0.0])
            segments.append(Segment(k, start, np.sign(d_next) * z_next, abs(d_next)))
    if params.tool_length > 0.0:
        segments.append(Segment(m - 1, np.zeros(3), params.tool_axis, params.tool_length))
    return segments


@dataclass(frozen=True)
class LinkBodies:
    """Per-link mass data and strip-theory points, all in link frames.

    Attributes
    ----------
    mass : ndarray, shape (m,)
        Link masses, kg.
    com : ndarray, shape (m, 3)
        Centres of mass relative to the link origin, m.
    inertia : ndarray, shape (m, 3, 3)
        Inertia tensors about the centre of mass, kg m².
    spatial_rb : ndarray, shape (m, 6, 6)
        Rigid-body spatial inertia about the link origin, ordering (linear,
        angular): ``[[m I, -m [c]x], [m [c]x, I_c - m [c]x [c]x]]``.
    spatial_am : ndarray, shape (m, 6, 6)
        Added-mass spatial inertia about the link origin: the sum over strip
        points of ``rho_w C_M A w P`` placed at the point (conventions §3).
    buoyancy : ndarray, shape (m,)
        Buoyant force magnitude ``rho_w g pi r_o² l`` of each link, N.
    cob : ndarray, shape (m, 3)
        Centres of buoyancy relative to the link origin, m.
    pt_link, pt_r, pt_axis, pt_w : ndarray
        Gauss-Legendre strip points: owning link, position (m), tube axis and
        integration weight (m), shapes (P,), (P, 3), (P, 3), (P,).
    seg_link, seg_start, seg_axis, seg_points : ndarray
        The tube segments the points lie on, in order: link, start (m) and axis
        in the link frame, number of points; shapes (S,), (S, 3), (S, 3), (S,).
    pt_s : ndarray, shape (P,)
        Distance of each point from its segment's start along the axis, m
        (``pt_r = seg_start + pt_s seg_axis``).
    seg_coef : ndarray, shape (S, 3)
        Each segment's fluid coefficients per unit length: drag ``½ rho_w C_D D``
        (kg/m²), the current's acceleration ``rho_w A (1 + C_M)`` and added mass
        ``rho_w C_M A`` (kg/m), `fismc.model.dynamics`.

    Examples
    --------
    >>> from fismc.manipulator import paper_arm
    >>> b = link_bodies(paper_arm())
    >>> isinstance(b, LinkBodies), b.mass.shape, b.pt_w.size
    (True, (6,), 48)
    """

    mass: np.ndarray
    com: np.ndarray
    inertia: np.ndarray
    spatial_rb: np.ndarray
    spatial_am: np.ndarray
    buoyancy: np.ndarray
    cob: np.ndarray
    pt_link: np.ndarray
    pt_r: np.ndarray
    pt_axis: np.ndarray
    pt_w: np.ndarray
    seg_link: np.ndarray
    seg_start: np.ndarray
    seg_axis: np.ndarray
    seg_points: np.ndarray
    pt_s: np.ndarray
    seg_coef: np.ndarray


def _tube_inertia(mass, r_out, r_in, length, axis):
    """Inertia of a hollow tube about its centre: axial m(ro²+ri²)/2, transverse
    m(3(ro²+ri²)+l²)/12."""
    r2 = r_out**2 + r_in**2
    axial = 0.5 * mass * r2
    transverse = mass * (3.0 * r2 + length**2) / 12.0
    outer = np.outer(axis, axis)
    return transverse * (np.eye(3) - outer) + axial * outer


def _point_spatial_inertia(K, r):
    """Spatial inertia about the origin of an anisotropic point mass ``K`` at ``r``."""
    rx = skew(r)
    return np.block([[K, -K @ rx], [rx @ K, -rx @ K @ rx]])


def link_bodies(params):
    """Mass, inertia, buoyancy and strip points of every link (conventions §3).

    Parameters
    ----------
    params : ArmParameters

    Returns
    -------
    LinkBodies

    Examples
    --------
    >>> from fismc.manipulator import paper_arm
    >>> b = link_bodies(paper_arm())
    >>> b.buoyancy.shape, b.spatial_am.shape
    ((6,), (6, 6, 6))
    """
    m = params.m
    r_out, r_in = params.radius, params.radius - params.wall
    wall_area = np.pi * (r_out**2 - r_in**2)
    area = np.pi * r_out**2

    mass = np.zeros(m)
    first_moment = np.zeros((m, 3))
    volume = np.zeros(m)
    volume_moment = np.zeros((m, 3))
    segments = link_segments(params)
    for seg in segments:
        seg_mass = params.density * wall_area * seg.length
        mass[seg.link] += seg_mass
        first_moment[seg.link] += seg_mass * seg.centre
        volume[seg.link] += area * seg.length
        volume_moment[seg.link] += area * seg.length * seg.centre

    com = np.divide(first_moment, mass[:, None], out=np.zeros((m, 3)), where=mass[:, None] > 0)
    cob = np.divide(volume_moment, volume[:, None], out=np.zeros((m, 3)), where=volume[:, None] > 0)
    inertia = np.zeros((m, 3, 3))
    for seg in segments:
        seg_mass = params.density * wall_area * seg.length
        offset = seg.centre - com[seg.link]
        parallel = seg_mass * (offset @ offset * np.eye(3) - np.outer(offset, offset))
        inertia[seg.link] += _tube_inertia(seg_mass, r_out, r_in, seg.length, seg.axis)
        inertia[seg.link] += parallel

    coef = tube_coefficients(params.rho_w, params.C_D, params.C_M, r_out)
    strips = [Strip(seg.link, seg.start, seg.axis, seg.length, coef) for seg in segments]
    return assemble_bodies(mass, com, inertia, params.rho_w * params.g * volume, cob, strips,
                           params.n_gauss)  # fmt: skip


@dataclass(frozen=True)
class Strip:
    """A straight body of strip theory on link ``link``, in the link's frame: from
    ``start`` along the unit ``axis`` for ``length``, with the fluid coefficients ``coef``
    per unit length (`LinkBodies.seg_coef`). ``length = 0`` with a zero axis is a body
    without a direction (a sphere): ``coef`` are then its totals."""

    link: int
    start: np.ndarray
    axis: np.ndarray
    length: float
    coef: np.ndarray


def assemble_bodies(mass, com, inertia, buoyancy, cob, strips, n_gauss):
    """`LinkBodies` of per-link rigid bodies and buoyancy, and strips for the fluid.

    Parameters
    ----------
    mass : ndarray, shape (m,)
    com : ndarray, shape (m, 3)
    inertia : ndarray, shape (m, 3, 3)
        About the centre of mass, in the link frame.
    buoyancy : ndarray, shape (m,)
        Buoyant force, N, acting at ``cob`` (m, 3).
    strips : list of Strip
    n_gauss : int
        Gauss-Legendre points per strip.

    Returns
    -------
    LinkBodies

    Examples
    --------
    >>> b = assemble_bodies(np.ones(1), np.zeros((1, 3)), np.eye(3)[None], np.zeros(1),
    ...                     np.zeros((1, 3)), [], 4)
    >>> b.spatial_rb[0, 0, 0], b.pt_w.size
    (np.float64(1.0), 0)
    """
    m = len(mass)
    spatial_rb = np.zeros((m, 6, 6))
    for k in range(m):
        cx = skew(com[k])
        spatial_rb[k] = np.block(
            [[mass[k] * np.eye(3), -mass[k] * cx], [mass[k] * cx, inertia[k] - mass[k] * cx @ cx]]
        )
    nodes, weights = np.polynomial.legendre.leggauss(n_gauss)
    pt_link, pt_r, pt_axis, pt_w, pt_s = [], [], [], [], []
    spatial_am = np.zeros((m, 6, 6))
    for strip in strips:
        projector = np.eye(3) - np.outer(strip.axis, strip.axis)
        span = strip.length if strip.length > 0 else 1.0  # a point body: weights add to 1
        for x, w in zip(nodes, weights, strict=True):
            s = 0.5 * (x + 1.0) * strip.length
            pt_s.append(s)
            r = strip.start + s * strip.axis
            weight = 0.5 * w * span
            pt_link.append(strip.link)
            pt_r.append(r)
            pt_axis.append(strip.axis)
            pt_w.append(weight)
            K = strip.coef[2] * weight * projector
            spatial_am[strip.link] += _point_spatial_inertia(K, r)
    return LinkBodies(
        mass=np.asarray(mass, dtype=float),
        com=np.asarray(com, dtype=float),
        inertia=np.asarray(inertia, dtype=float),
        spatial_rb=spatial_rb,
        spatial_am=spatial_am,
        buoyancy=np.asarray(buoyancy, dtype=float),
        cob=np.asarray(cob, dtype=float),
        pt_link=np.array(pt_link, dtype=np.int64).reshape(-1),
        pt_r=np.array(pt_r, dtype=float).reshape(-1, 3),
        pt_axis=np.array(pt_axis, dtype=float).reshape(-1, 3),
        pt_w=np.array(pt_w, dtype=float).reshape(-1),
        seg_link=np.array([strip.link for strip in strips], dtype=np.int64),
        seg_start=np.array([strip.start for strip in strips], dtype=float).reshape(-1, 3),
        seg_axis=np.array([strip.axis for strip in strips], dtype=float).reshape(-1, 3),
        seg_points=np.full(len(strips), n_gauss, dtype=np.int64),
        pt_s=np.array(pt_s, dtype=float).reshape(-1),
        seg_coef=np.array([strip.coef for strip in strips], dtype=float).reshape(-1, 3),
    )


def strip_coefficients(rho_w, C_D, C_M, width, area):
    """``(c_drag, c_fk, c_am)`` of a strip body (`LinkBodies.seg_coef`): per unit length,
    of a cross-section of drag width ``width`` and area ``area``; for a body without a
    direction (a sphere), its totals, of its drag area and volume."""
    return np.array([0.5 * rho_w * C_D * width, rho_w * area * (1 + C_M), rho_w * C_M * area])


def tube_coefficients(rho_w, C_D, C_M, r_out):
    """`strip_coefficients` of a circular cross-section of outer radius ``r_out``, each
    product in the order the model computed it before it took them as numbers."""
    return strip_coefficients(rho_w, C_D, C_M, 2 * r_out, np.pi * (r_out * r_out))
