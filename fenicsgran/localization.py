"""Shear-band detection and inclination measurement from a scalar field at points.

Method: projection-sharpness scan (a discrete Radon transform).  For each candidate band
direction ``theta`` (angle of the band *line* to the x axis, degrees in [0, 180)) the points are
projected on the band normal ``n = (-sin theta, cos theta)``; the concentration of the weighted
histogram of the projection, divided by that of unit weights, is the *contrast*: about 1
without a band, about (extent across the band)/(band width) along one.  The strongest peak over
``theta`` is the band family, a conjugate family a separate peak.  Without a band both reported
families are noise: check ``sharpness`` (or :func:`localization_index`) first.

Parallel use: every function taking ``comm`` is collective (points may be empty on some ranks);
every rank gets the serial answer up to summation order.  Weights should be extensive (e.g.
plastic strain rate times the quadrature weight) and already zero where to be ignored.

Method, accuracy and caveats: docs/localization.md.
"""

from __future__ import annotations

import dataclasses
from typing import Optional

import numpy as np
from mpi4py import MPI
from scipy.signal import find_peaks

__all__ = [
    "BandMeasurement",
    "measure_band",
    "band_mask",
    "localization_index",
    "global_frame",
    "local_projection_histograms",
    "concentration",
    "inclination_to",
]

_CHUNK = 64  # directions per vectorised histogram pass


@dataclasses.dataclass(frozen=True)
class BandMeasurement:
    """Result of :func:`measure_band` (angles in degrees, lengths in mesh units).

    inclination_deg: acute angle between the band and the least compressive
        principal direction, in [0, 90].
    direction_deg: angle of the band line to the x axis, in [0, 180).
    offset: signed distance of the band line from the origin along its normal
        ``(-sin theta, cos theta)``: the line is ``{x : x . n = offset}``.
    sharpness: contrast of the peak (1 ~ no band; larger = sharper band).
    bounded: the weight per point falls below half its value at the peak on both sides of the
        line within the points' extent (:func:`band_is_bounded`): a band, not a layer along
        an edge of the region, which a large sharpness alone does not tell apart.
    second_*: the same for a distinct second family (>= min separation away),
        or None if there is none.
    angles_deg, scores: the coarse contrast curve, for plotting.
    """

    inclination_deg: float
    direction_deg: float
    offset: float
    sharpness: float
    second_inclination_deg: Optional[float]
    second_direction_deg: Optional[float]
    second_offset: Optional[float]
    second_sharpness: Optional[float]
    angles_deg: np.ndarray = dataclasses.field(repr=False)
    scores: np.ndarray = dataclasses.field(repr=False)
    bounded: bool = True

    def is_band(self, min_sharpness: float) -> bool:
        """A band: sharp enough and bounded on both sides."""
        return bool(self.sharpness >= min_sharpness and self.bounded)

    @property
    def has_second_family(self) -> bool:
        """True if a second (conjugate) family was found."""
        return self.second_direction_deg is not None


# --------------------------------------------------------------------------- helpers
def _comm(comm):
    return MPI.COMM_WORLD if comm is None else comm


def _as_points(x, w=None):
    x = np.asarray(x, dtype=float).reshape(-1, 2)
    if w is None:
        return x
    w = np.asarray(w, dtype=float).reshape(-1)
    if w.shape[0] != x.shape[0]:
        raise ValueError(f"w has {w.shape[0]} values for {x.shape[0]} points")
    return x, w


def _direction_angle(direction) -> float:
    """Angle [deg, mod 180] of a direction given as an angle [deg] or a 2-vector."""
    d = np.asarray(direction, dtype=float)
    if d.ndim == 0:
        return float(d) % 180.0
    if d.shape != (2,) or not np.any(d):
        raise ValueError(f"least_compressive={direction!r}: need an angle in degrees or a "
                         "nonzero 2-vector")
    return float(np.degrees(np.arctan2(d[1], d[0]))) % 180.0


def inclination_to(direction_deg, reference_deg):
    """Acute angle [deg, in [0, 90]] between two lines given by their angles [deg]."""
    d = np.mod(np.asarray(direction_deg, dtype=float) - reference_deg, 180.0)
    return np.minimum(d, 180.0 - d)


def _normal(theta_deg):
    t = np.radians(np.asarray(theta_deg, dtype=float))
    return np.stack([-np.sin(t), np.cos(t)], axis=-1)


def global_frame(x, comm=None):
    """Collective: (centre of the global bounding box, global bounding radius about it)."""
    comm = _comm(comm)
    x = _as_points(x)
    lo = x.min(axis=0) if len(x) else np.full(2, np.inf)
    hi = x.max(axis=0) if len(x) else np.full(2, -np.inf)
    glo, ghi = np.empty(2), np.empty(2)
    comm.Allreduce(lo, glo, op=MPI.MIN)
    comm.Allreduce(hi, ghi, op=MPI.MAX)
    if not np.all(np.isfinite(glo)):
        raise ValueError("measure_band: no points on any rank")
    centre = 0.5 * (glo + ghi)
    r_local = float(np.max(np.linalg.norm(x - centre, axis=1))) if len(x) else 0.0
    return centre, comm.allreduce(r_local, op=MPI.MAX)


def _bins(radius, bin_width):
    """Histogram layout: (first bin centre, number of bins) covering [-R, R] plus a margin."""
    n = int(np.ceil(2.0 * radius / bin_width)) + 3
    return -radius - bin_width, n


def local_projection_histograms(x, w, directions_deg, centre, radius, bin_width):
    """Local (no communication) histograms of ``(x - centre) . n(theta)`` with weights ``w``.

    ``w`` has shape (n,) or (m, n) (m weight fields sharing the projections);
    the result has shape (n_directions, n_bins) or (m, n_directions, n_bins).
    Linear (cloud-in-cell) binning: each weight is shared between the two
    nearest bin centres, which keeps the score smooth in ``theta``.  The same
    ``centre``, ``radius``, ``bin_width`` on every rank give histograms that
    simply add up.
    """
    x = _as_points(x)
    w = np.asarray(w, dtype=float)
    single = w.ndim == 1
    w = np.atleast_2d(w)
    if w.shape[1] != x.shape[0]:
        raise ValueError(f"w has {w.shape[1]} values for {x.shape[0]} points")
    directions_deg = np.atleast_1d(np.asarray(directions_deg, dtype=float))
    first, nbins = _bins(radius, bin_width)
    hist = np.zeros((len(w), len(directions_deg), nbins))
    if len(x):
        xc = (x - centre) / bin_width
        for start in range(0, len(directions_deg), _CHUNK):
            dirs = directions_deg[start:start + _CHUNK]
            u = _normal(dirs) @ xc.T
            u -= first / bin_width  # position in bin units, within [1, nbins - 2]
            i0 = np.floor(u)
            u -= i0  # fractional part: share of the upper bin
            idx = i0.astype(np.int64)
            idx += (np.arange(len(dirs)) * nbins)[:, None]
            k = len(dirs) * nbins
            for m, wm in enumerate(w):
                upper = u * wm
                lower = wm - upper
                block = np.bincount(idx.ravel(), lower.ravel(), minlength=k)
                block[1:] += np.bincount(idx.ravel(), upper.ravel(), minlength=k)[:-1]
                hist[m, start:start + len(dirs)] = block.reshape(len(dirs), nbins)
    return hist[0] if single else hist


def concentration(hist):
    """Concentration ``sum(h**2)/sum(h)**2`` of each histogram row (0 for an empty row)."""
    hist = np.asarray(hist, dtype=float)
    total = hist.sum(axis=-1)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(total > 0.0, np.sum(hist**2, axis=-1) / total**2, 0.0)


def _scan(x, w, directions_deg, frame, bin_width, comm, measure):
    """Collective: (contrast per direction, global weighted histograms, histograms of the
    points' measure)."""
    centre, radius = frame
    local = local_projection_histograms(x, np.stack([w, measure]), directions_deg,
                                        centre, radius, bin_width)
    total = np.empty_like(local)
    comm.Allreduce(local, total, op=MPI.SUM)
    with np.errstate(invalid="ignore", divide="ignore"):
        contrast = concentration(total[0]) / concentration(total[1])
    return np.nan_to_num(contrast), total[0], total[1]


def band_is_bounded(hist, counts, drop=0.5, min_count_fraction=0.1) -> bool:
    """True when the weight per point of a projection, ``hist/counts`` (bins along the band's
    normal; ``counts`` the histogram of the points' measure), falls below ``drop`` times its
    value in the peak bin on both sides of the peak.

    Bins with fewer than ``min_count_fraction`` of the largest count are left out (the
    partial bins at the edges of the points' extent).  A band crossing the region has
    little weight on both sides; a zone that fills one end of the region (a layer under a
    platen, the region's edge being the excluded platen layer) keeps its weight up to the
    edge on one side: sharp, by the contrast of the histograms, but not a band."""
    hist, counts = np.asarray(hist, dtype=float), np.asarray(counts, dtype=float)
    valid = counts >= min_count_fraction * counts.max()
    mean = np.where(valid, hist / np.where(valid, counts, 1.0), 0.0)
    j = int(np.argmax(np.where(valid, hist, -np.inf)))
    left, right = valid[:j], valid[j + 1:]
    return bool(left.any() and right.any()
                and mean[:j][left].min() < drop * mean[j]
                and mean[j + 1:][right].min() < drop * mean[j])


def _circular_peaks(scores, step_deg, min_separation_deg, min_prominence):
    """Indices of the peaks of a 180-deg periodic curve, strongest first."""
    n = len(scores)
    ext = np.concatenate([scores, scores, scores])
    peaks, _ = find_peaks(ext, prominence=min_prominence,
                              distance=max(1, int(min_separation_deg / step_deg)))
    keep = (peaks >= n) & (peaks < 2 * n)
    idx = peaks[keep] - n
    return idx[np.argsort(-scores[idx], kind="stable")]


def _refine(x, w, theta0, frame, bin_width, comm, half_range, step, measure):
    """Collective fine scan around theta0 plus a parabolic fit:
    (direction [deg], contrast, offset along the normal from the origin, bounded)."""
    fine = theta0 + np.arange(-half_range, half_range + 0.5 * step, step)
    contrast, hist, counts = _scan(x, w, fine, frame, bin_width, comm, measure)
    i = int(np.argmax(contrast))
    theta = fine[i]
    if 0 < i < len(fine) - 1:
        c_m, c_0, c_p = contrast[i - 1], contrast[i], contrast[i + 1]
        denom = c_m - 2.0 * c_0 + c_p
        if denom < 0.0:
            theta += 0.5 * step * (c_m - c_p) / denom
    h = hist[i]
    j = int(np.argmax(h))
    sl = slice(max(j - 1, 0), min(j + 2, len(h)))
    first, _ = _bins(frame[1], bin_width)
    centres = first + bin_width * np.arange(len(h))
    offset = float(np.sum(h[sl] * centres[sl]) / np.sum(h[sl])) + float(_normal(fine[i]) @ frame[0])
    bounded = band_is_bounded(h, counts[i])
    if not 0.0 <= theta < 180.0:  # wrapped: the normal of theta % 180 is reversed
        theta, offset = theta % 180.0, -offset
    return float(theta), float(contrast[i]), offset, bounded


# --------------------------------------------------------------------------- public API
def measure_band(x, w, *, bin_width, comm=None, least_compressive=0.0,
                 coarse_step_deg=0.25, fine_step_deg=0.02,
                 min_separation_deg=10.0, second_fraction=0.1, measure=None) -> BandMeasurement:
    """Collective: measure the dominant shear band of the weight field ``w`` at points ``x``.

    x: (n, 2) coordinates owned by this rank; w: (n,) nonnegative weights
    (e.g. plastic strain rate, masked); bin_width: histogram bin width in the
    units of ``x`` (about the mesh size); least_compressive: least compressive
    principal direction, an angle [deg] to the x axis or a 2-vector.

    The coarse scan (``coarse_step_deg``) finds the peaks; each retained peak is
    refined by a fine scan (``fine_step_deg``) and a parabolic fit.  A second
    family is reported if a peak at least ``min_separation_deg`` away has a
    prominence of at least ``second_fraction`` times the first peak's height
    above the median contrast.  Raises ValueError (on all ranks) if there are
    no points or the total weight is zero.

    ``measure``: the points' own measure (n,), the weights a uniform field would have; the
    contrast of a direction is that of ``w`` over that of ``measure`` (by default 1 per point,
    right when the points are spread evenly over the domain of ``x``; the meridian (r, z) of a
    3D mesh has points spread by volume, ∝ r, whose meridian areas are the measure).
    """
    comm = _comm(comm)
    x, w = _as_points(x, w)
    measure = np.ones_like(w) if measure is None else np.asarray(measure, dtype=float)
    for name, a in (("weights", w), ("measure, one value per point,", measure)):
        bad = bool(a.shape != w.shape or np.any(a < 0.0) or not np.all(np.isfinite(a)))
        if comm.allreduce(bad, op=MPI.LOR):   # on every rank, or the others hang in the scan
            raise ValueError(f"measure_band: {name} must be finite and nonnegative")
    if not bin_width > 0.0:
        raise ValueError(f"bin_width={bin_width!r} must be positive")
    if comm.allreduce(float(w.sum()), op=MPI.SUM) <= 0.0:
        raise ValueError("measure_band: total weight is zero")
    theta_lc = _direction_angle(least_compressive)
    frame = global_frame(x, comm)

    angles = np.arange(0.0, 180.0, coarse_step_deg)
    scores, _, _ = _scan(x, w, angles, frame, bin_width, comm, measure)
    baseline = float(np.median(scores))
    top = int(np.argmax(scores))
    peaks = _circular_peaks(scores, coarse_step_deg, min_separation_deg,
                            second_fraction * max(scores[top] - baseline, 0.0))
    second = [i for i in peaks if inclination_to(angles[i], angles[top]) >= min_separation_deg]

    refine = dict(frame=frame, bin_width=bin_width, comm=comm,
                  half_range=2.0 * coarse_step_deg, step=fine_step_deg, measure=measure)
    theta1, sharp1, off1, bounded = _refine(x, w, angles[top], **refine)
    theta2 = sharp2 = off2 = incl2 = None
    if second:
        theta2, sharp2, off2, _ = _refine(x, w, angles[second[0]], **refine)
        incl2 = float(inclination_to(theta2, theta_lc))
    return BandMeasurement(
        inclination_deg=float(inclination_to(theta1, theta_lc)), direction_deg=theta1,
        offset=off1, sharpness=sharp1,
        second_inclination_deg=incl2, second_direction_deg=theta2,
        second_offset=off2, second_sharpness=sharp2,
        angles_deg=angles, scores=scores, bounded=bounded,
    )


def band_mask(x, measurement: BandMeasurement, half_width, family=1):
    """Local: boolean mask of the points within ``half_width`` of a detected band line.

    ``family`` 1 is the dominant band, 2 the second family (all False if none).
    """
    x = _as_points(x)
    if family == 1:
        theta, offset = measurement.direction_deg, measurement.offset
    elif family == 2:
        if not measurement.has_second_family:
            return np.zeros(len(x), dtype=bool)
        theta, offset = measurement.second_direction_deg, measurement.second_offset
    else:
        raise ValueError(f"family={family!r} must be 1 or 2")
    return np.abs(x @ _normal(theta) - offset) <= half_width


def localization_index(w, comm=None):
    """Collective: inverse participation ratio ``n sum(w**2) / sum(w)**2`` over all ranks.

    1 for a uniform field; ``1/f`` when the weight is spread evenly over a
    fraction ``f`` of the points (e.g. 10: concentrated on ~10 % of them), so
    it rises sharply when localization sets in.  Returns 0.0 for zero total
    weight (no plastic flow).  ``w`` are nonnegative weights at the local points.
    """
    comm = _comm(comm)
    w = np.asarray(w, dtype=float).reshape(-1)
    local = np.array([w.size, w.sum(), np.dot(w, w)], dtype=float)
    total = np.empty(3)
    comm.Allreduce(local, total, op=MPI.SUM)
    n, s1, s2 = total
    return float(n * s2 / s1**2) if s1 > 0.0 else 0.0
