"""Batched 2-D lidar ray casting against wall segments and discs, SPEC §1.4."""

from __future__ import annotations

import math

import torch

from trl_nav.sim.blocks import in_row_blocks
from trl_nav.sim.geometry import cross2, gather_rows, unit_vector


def beam_angles(num_beams: int = 64, fov_deg: float = 220.0) -> torch.Tensor:
    """Beam angles relative to the heading [rad], end points included (SPEC §1.4)."""
    half = math.radians(fov_deg) / 2
    if num_beams == 1:
        return torch.zeros(1)
    return torch.linspace(-half, half, num_beams)


def cast_rays(origins: torch.Tensor, headings: torch.Tensor, angles: torch.Tensor, range_max: float,
              segments: torch.Tensor, circles: torch.Tensor | None = None) -> torch.Tensor:
    """Range to the first hit along each beam, or ``range_max``.

    Args:
        origins: ``(B, 2)`` sensor positions, world frame [m].
        headings: ``(B,)`` sensor headings [rad].
        angles: ``(N,)`` beam angles relative to the heading [rad].
        range_max: maximum range [m].
        segments: ``(B, K, 4)`` candidate wall segments per row (e.g. from a segment index) [m].
        circles: optional ``(B, M, 3)`` discs ``(x, y, radius)`` [m]; radius ≤ 0 means absent.
            A sensor inside a disc reads 0 on every beam.

    Returns:
        ``(B, N)`` ranges in ``[0, range_max]`` [m].
    """
    theta = headings[:, None] + angles[None, :]
    d = unit_vector(theta)  # (B, N, 2)
    a = segments[..., 0:2] - origins[:, None, :]  # (B, K, 2), relative to the sensor
    e = segments[..., 2:4] - segments[..., 0:2]
    best = _hit_t(d[:, :, None, :], a[:, None, :, :], e[:, None, :, :], range_max).amin(-1)  # over (B, N, K)
    if circles is not None and circles.shape[1] > 0:
        best = torch.minimum(best, disc_hits(origins, d, range_max, circles).amin(-1))
    return best.clamp(0.0, range_max)


def _hit_t(d: torch.Tensor, a: torch.Tensor, e: torch.Tensor, range_max: float) -> torch.Tensor:
    """Ray parameter of each (unit ray ``d``, segment ``a`` + u ``e`` relative to the sensor) pair, ``range_max``
    where it misses; broadcast operands ``(..., 2)``. The arithmetic of every segment cast (:func:`cast_rays`,
    :func:`cast_rays_windowed`): the same values whatever pairs are evaluated."""
    denom = cross2(d, e)
    ok = denom.abs() > 1e-9
    inv = 1.0 / torch.where(ok, denom, 1.0)
    t = cross2(a, e) * inv
    u = cross2(a, d) * inv
    return torch.where(ok & (t >= 0) & (u >= 0) & (u <= 1), t, range_max)


def _narrow_windows(rel: torch.Tensor, halfw: torch.Tensor, near: torch.Tensor, angles: torch.Tensor,
                    half: int) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """For objects seen from the sensor at relative bearing ``rel`` ``(B, K)`` with angular half-width ``halfw``:
    which are narrow (all the beams that can touch them lie within ``half`` beams of the beam nearest ``rel``,
    with one beam spacing of margin), and those beams' indices ``(B, K, 2 half + 1)`` with their validity."""
    n = angles.shape[0]
    step = float(angles[1] - angles[0]) if n > 1 else 1.0
    narrow = (halfw + step <= (half - 0.5) * step) & ~near & torch.isfinite(rel) & torch.isfinite(halfw)
    centre = torch.round((rel - angles[0]) / step).clamp(-half - 1, n + half).long()
    idx = centre[..., None] + torch.arange(-half, half + 1, device=rel.device)
    valid = (idx >= 0) & (idx < n) & narrow[..., None]
    return narrow, idx.clamp(0, n - 1), valid


#: Discs narrow enough for 2 x TINY_HALF + 1 beams go through that window first (:func:`cast_rays_windowed`).
TINY_HALF = 2


def cast_rays_windowed(origins: torch.Tensor, headings: torch.Tensor, angles: torch.Tensor, range_max: float,
                       segments: torch.Tensor, circles: torch.Tensor | None = None, half: int = 6) -> torch.Tensor:
    """:func:`cast_rays`, the same ranges bit for bit, with each narrow object tested only against the beams
    that can touch it.

    A ray from the sensor hits a segment only within the angle the segment subtends (the shorter arc between
    its end points) and a disc only within ``asin(r / ρ)`` of its centre's bearing; for the short segments and
    small discs of a scan's local map (ARP's roll-out: segments between neighbouring returns, isolated
    returns, people) that is a few of the 64 beams. Objects whose angle spans more than ``half`` beams either
    side (minus a beam of margin for rounding; or within 1 cm of the sensor) are cast against every beam as
    in :func:`cast_rays`; the others against the ``2 half + 1`` beams around their bearing (discs narrow enough
    for ``2 TINY_HALF + 1`` beams against those first), and each beam keeps the nearest hit (a minimum: exact,
    whatever the order). A per-row host read of the wide objects' count (a CPU path)."""
    b, n = origins.shape[0], angles.shape[0]
    theta = headings[:, None] + angles[None, :]
    d = unit_vector(theta)  # (B, N, 2)
    out = torch.full((b, n), float(range_max), dtype=origins.dtype, device=origins.device)

    def beams(idx: torch.Tensor) -> torch.Tensor:  # d[row, idx] (B, K, W, 2)
        return gather_rows(d, idx)

    def scatter(t: torch.Tensor, idx: torch.Tensor, valid: torch.Tensor) -> None:
        t = torch.where(valid, t, range_max)
        out.scatter_reduce_(1, idx.reshape(b, -1), t.reshape(b, -1), "amin")

    def front(mask: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor] | None:
        """Each row's entries in ``mask`` gathered to the front: their indices and validity ``(B, m)``, m the largest
        count of any row (a host read), or None where no row has one."""
        m = int(mask.sum(-1).max()) if mask.numel() else 0
        if not m:
            return None
        order = (~mask).to(torch.uint8).argsort(dim=-1, stable=True)[:, :m]
        return order, mask.gather(1, order)

    def dense(mask: torch.Tensor, hits) -> None:  # the wide objects of each row, gathered to the front, every beam
        if (sel := front(mask)) is not None:
            order, keep = sel
            t = hits(order)  # (B, N, m)
            out.copy_(torch.minimum(out, torch.where(keep[:, None, :], t, range_max).amin(-1)))

    if segments.shape[1]:
        a = segments[..., 0:2] - origins[:, None, :]  # (B, K, 2)
        e = segments[..., 2:4] - segments[..., 0:2]
        end = a + e
        pa = torch.atan2(a[..., 1], a[..., 0])
        span = torch.remainder(torch.atan2(end[..., 1], end[..., 0]) - pa + math.pi, 2 * math.pi) - math.pi
        rel = torch.remainder(pa + 0.5 * span - headings[:, None] + math.pi, 2 * math.pi) - math.pi
        near = torch.minimum(torch.linalg.vector_norm(a, dim=-1), torch.linalg.vector_norm(end, dim=-1)) < 0.01
        narrow, idx, valid = _narrow_windows(rel, 0.5 * span.abs(), near, angles, half)
        dn = beams(idx)  # (B, K, W, 2)
        scatter(_hit_t(dn, a[:, :, None, :], e[:, :, None, :], range_max), idx, valid)

        def seg_hits(order):
            return _hit_t(d[:, :, None, :], gather_rows(a, order)[:, None], gather_rows(e, order)[:, None], range_max)
        dense(~narrow, seg_hits)
    if circles is not None and circles.shape[1] > 0:
        oc = circles[..., 0:2] - origins[:, None, :]
        r = circles[..., 2]
        rho = torch.linalg.vector_norm(oc, dim=-1)
        rel = torch.remainder(torch.atan2(oc[..., 1], oc[..., 0]) - headings[:, None] + math.pi, 2 * math.pi) - math.pi
        halfw = torch.asin((r / rho.clamp_min(1e-12)).clamp(max=1.0))
        present = r > 0
        near = rho <= r + 0.01
        # Two windows: the tiny discs (a scan's isolated returns beyond ~1.6 m, most of a local map) against the
        # 2 tiny + 1 beams around them, the other narrow ones (people) gathered to the front against 2 half + 1.
        tiny = min(TINY_HALF, half)
        narrow, idx, valid = _narrow_windows(rel, halfw, near, angles, tiny)
        narrow = narrow & present
        scatter(_disc_t(beams(idx), oc[:, :, None, :], r[:, :, None], range_max), idx, valid & present[..., None])
        rest = present & ~narrow
        if tiny < half and (sel := front(rest)) is not None:
            order, keep = sel
            oc_m, r_m = gather_rows(oc, order), r.gather(1, order)
            mid, idx, valid = _narrow_windows(rel.gather(1, order), halfw.gather(1, order), near.gather(1, order),
                                              angles, half)
            mid = mid & keep
            scatter(_disc_t(beams(idx), oc_m[:, :, None, :], r_m[:, :, None], range_max), idx, valid & mid[..., None])
            rest = rest & ~torch.zeros_like(rest).scatter(1, order, mid)  # left: the ones wider than 2 half + 1 beams

        def disc_all(order):
            sel = gather_rows(circles, order)
            return disc_hits(origins, d, range_max, sel)
        dense(rest, disc_all)
    return out.clamp(0.0, range_max)


def _disc_t(d: torch.Tensor, oc: torch.Tensor, r: torch.Tensor, range_max: float) -> torch.Tensor:
    """Hit distance of unit rays ``d`` ``(..., 2)`` on discs of centres ``oc`` ``(..., 2)`` relative to the sensor and
    radii ``r`` (broadcast; see :func:`disc_hits`). Coordinates as separate tensors, not sums over a last dimension
    of 2 (the same products and sums, an eager kernel less per term)."""
    ox, oy = oc[..., 0], oc[..., 1]
    q = (ox * ox + oy * oy) - r * r  # < 0 when inside
    m = d[..., 0] * ox + d[..., 1] * oy
    h2 = m * m - q
    # sqrt(max(h2, 0)) without square roots of 0: on this CPU's vector unit a zero operand costs ~5x a
    # normal one, and most rays miss most discs (h2 < 0). The same values (a miss's root is never used).
    pos = h2 > 0
    tc = m - torch.where(pos, torch.where(pos, h2, 1.0).sqrt(), 0.0)
    present = r > 0
    inside = present & (q <= 0)
    hitc = present & (h2 >= 0) & (tc >= 0)
    return torch.where(inside, 0.0, torch.where(hitc, tc, range_max))


def disc_hits(origins: torch.Tensor, directions: torch.Tensor, range_max: float, circles: torch.Tensor) -> torch.Tensor:
    """Per-disc hit distance ``(B, N, M)`` of unit rays ``directions`` ``(B, N, 2)`` from ``origins`` ``(B, 2)``.

    ``circles`` ``(B, M, 3)`` = (x, y, radius), radius ≤ 0 = absent; no hit → ``range_max``; a ray
    starting inside a disc hits it at 0.
    """
    oc = circles[..., 0:2] - origins[:, None, :]  # (B, M, 2)
    return _disc_t(directions[:, :, None, :], oc[:, None], circles[:, None, :, 2], range_max)


def reachable_discs(origins: torch.Tensor, circles: torch.Tensor, range_max: float) -> torch.Tensor | None:
    """The discs of ``circles`` ``(B, M, 3)`` a ray from ``origins`` ``(B, 2)`` can hit within ``range_max``,
    gathered to the front: ``(B, M', 3)`` with M' the largest such count of any row (absent discs, radius 0,
    pad the rest), ``circles`` itself when M' is at least 3/4 of M, or ``None`` when no row has one.

    :func:`cast_rays` gives the same ranges, bit for bit, with these as with all ``circles``: a disc whose
    centre is farther than ``range_max`` + its radius (+ 1 cm for rounding) is hit only beyond the range,
    and a minimum does not depend on the order or on entries above it. Reads M' on the host (a CPU path).
    """
    oc = circles[..., 0:2] - origins[:, None, :]
    r = circles[..., 2]
    reach = (r > 0) & ((oc * oc).sum(-1) <= (range_max + r + 0.01) ** 2)
    m = int(reach.sum(-1).max()) if reach.numel() else 0
    if m == 0:
        return None
    if 4 * m >= 3 * circles.shape[1]:  # little to drop (a dense crowd): the gather would cost more than it saves
        return circles
    order = (~reach).to(torch.uint8).argsort(dim=-1, stable=True)[:, :m]
    sel = circles.gather(1, order[..., None].expand(-1, -1, 3))
    keep = reach.gather(1, order)
    return torch.cat((sel[..., :2], torch.where(keep, sel[..., 2], torch.zeros_like(sel[..., 2]))[..., None]), -1)


def beam_directions(headings: torch.Tensor, angles: torch.Tensor) -> torch.Tensor:
    """Unit beam directions ``(B, N, 2)`` in the world frame."""
    theta = headings[:, None] + angles[None, :]
    return unit_vector(theta)


def cast_rays_chunked(cast, origins: torch.Tensor, headings: torch.Tensor, angles: torch.Tensor, range_max: float,
                      segments: torch.Tensor, circles: torch.Tensor | None = None, chunk: int = 64,
                      cull: bool = False) -> torch.Tensor:
    """``cast(...)`` (e.g. :func:`cast_rays`) over blocks of ``chunk`` rows (:func:`in_row_blocks`); with
    ``cull`` each block casts only the discs its rows can reach (:func:`reachable_discs`; same ranges,
    shapes that vary: not for a compiled ``cast``)."""
    def block(r):
        disc = None if circles is None else circles[r]
        if cull and disc is not None:
            disc = reachable_discs(origins[r], disc, range_max)
        return cast(origins[r], headings[r], angles, range_max, segments[r], disc)
    return in_row_blocks(block, origins.shape[0], chunk)


def cast_rays_sorted(origins: torch.Tensor, headings: torch.Tensor, angles: torch.Tensor, range_max: float,
                     index, circles: torch.Tensor | None = None, chunk: int = 64, block: int = 4,
                     cull: bool = False) -> torch.Tensor:
    """:func:`cast_rays` against a segment index's candidates, each block of rows only over the longest
    candidate list among its rows.

    A map with dense walls in places (SLAM speckle, a pool of maps) pads every list to the densest
    cell's length; here the rows are ordered by their cell's list length and cast in blocks of
    ``block`` rows (``chunk`` when ``block`` is larger), each cut to its own longest list
    (:meth:`~trl_nav.sim.world_map.SegmentIndex.trimmed_candidates`), so the cost follows the rows'
    typical list, not the map's longest. Bit-identical to one call over the full lists (the padding
    segment is never hit). A Python loop over blocks of rows, not over robots. ``cull``: only the discs the
    rows can reach (:func:`reachable_discs`: per block for blocks of 32 rows or more, else over the whole
    batch; the same ranges).
    """
    b = origins.shape[0]
    size = max(1, min(block, chunk) if chunk > 0 else block)
    per_block = cull and size >= 32
    if cull and not per_block and circles is not None:
        circles = reachable_discs(origins, circles, range_max)

    def cast(rows, segs):
        disc = None if circles is None else circles[rows]
        if per_block and disc is not None:
            disc = reachable_discs(origins[rows], disc, range_max)
        return cast_rays(origins[rows], headings[rows], angles, range_max, segs, disc)
    if b <= size:
        return cast(slice(None), index.trimmed_candidates(origins))
    cells = index.cell_of(origins)
    order = index.counts[cells].argsort(stable=True)
    out = torch.empty(b, angles.shape[0], dtype=origins.dtype, device=origins.device)
    for i in range(0, b, size):
        r = order[i:i + size]
        out[r] = cast(r, index.trimmed_candidates(None, cells=cells[r]))
    return out


def make_ray_caster(compile: bool = False):
    """:func:`cast_rays`, optionally fused by ``torch.compile`` (CPU: inductor C++; figures in docs/performance.md).

    The compiled kernel specialises on shapes (one compilation per batch size, ~30 s each on CPU),
    so callers use it for full-batch steps and the eager kernel for odd-sized partial resets.
    """
    if not compile:
        return cast_rays
    return torch.compile(cast_rays, dynamic=False)
