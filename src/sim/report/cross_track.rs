//! The cross-track recorder (`CrossTrack`): each step's distance of the truth from
//! the reference path, whatever the timing, and the distance functions it uses.

use super::metrics::Rms;
use super::record::StepRecord;
use crate::sim::setup::Setup;

/// Each path-loop step's distance of the truth from the reference path within ±10 s
/// of reference around its instant, accumulated as an RMS (not tracked in the velocity
/// loop: NaN).
pub(crate) struct CrossTrack {
    acc: Rms,
    window: usize,
    /// The reference path's `X, Y` and its arc lengths (empty when not tracked).
    path: Vec<[f64; 2]>,
    arc: Vec<f64>,
}

impl CrossTrack {
    /// The recorder of a loop on `setup` at control period `dt`.
    pub(crate) fn new(setup: &Setup, dt: f64) -> Self {
        let path: Vec<[f64; 2]> = if setup.tracks_position() {
            setup.reference.x.iter().map(|x| [x[0], x[1]]).collect()
        } else {
            Vec::new()
        };
        Self {
            acc: Rms::default(),
            // Path following whatever the timing: ±10 s of reference around each instant.
            #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
            window: (10.0 / dt).round() as usize,
            arc: arc_lengths(path.len(), |i| path[i]),
            path,
        }
    }

    /// Records the step's distance.
    pub(crate) fn record(&mut self, step: &StepRecord<'_>) {
        if self.path.is_empty() {
            return;
        }
        let truth = &step.sensed.truth;
        let path = &self.path;
        self.acc.add(cross_track_distance(
            [truth[0], truth[1]],
            step.k,
            |i| path[i],
            &self.arc,
            self.window,
        ));
    }

    /// The RMS so far (NaN when not tracked or without a sample).
    pub(crate) fn rms(&self) -> f64 {
        self.acc.rms()
    }
}

/// Cross-track RMS of `truth` (one point per control step) from the polyline `path`
/// (the reference positions, one per step): each point's distance to the nearest
/// segment within `window` steps of its own instant, so timing errors do not count.
#[must_use]
pub fn cross_track_rms(truth: &[[f64; 2]], path: &[[f64; 2]], window: usize) -> f64 {
    if truth.is_empty() || path.is_empty() {
        return f64::NAN;
    }
    let arc = arc_lengths(path.len(), |i| path[i]);
    let mut acc = Rms::default();
    for (k, p) in truth.iter().enumerate() {
        acc.add(cross_track_distance(*p, k, |i| path[i], &arc, window));
    }
    acc.rms()
}

/// Cumulative arc lengths of the polyline `point(i)`, `i < len`: `arc[i]` is its length
/// from point 0 to point `i` (for [`cross_track_distance`]).
#[must_use]
pub fn arc_lengths(len: usize, point: impl Fn(usize) -> [f64; 2]) -> Vec<f64> {
    let mut arc = Vec::with_capacity(len);
    let mut s = 0.0;
    for i in 0..len {
        if i > 0 {
            let (a, b) = (point(i - 1), point(i));
            s += (b[0] - a[0]).hypot(b[1] - a[1]);
        }
        arc.push(s);
    }
    arc
}

/// One term of [`cross_track_rms`]: the distance of `p`, the truth at step `k`, from
/// the path's segments within `window` steps of `k` (`point(i)` gives the path, `arc`
/// its [`arc_lengths`], one per point; not empty).
///
/// The result is the plain minimum over the window, found without visiting every
/// segment: every point of the segments after vertex `j` lies within their arc length
/// of `a_j`, so by the triangle inequality none of them is nearer to `p` than
/// `|p − a_j| − (arc[m + 1] − arc[j])` up to segment `m`. The scan skips the segments
/// that bound puts at least the distance of a segment already known (plus a rounding
/// margin) away; they could not have won, so the winner and its bits are the full
/// scan's.
pub fn cross_track_distance(
    p: [f64; 2],
    k: usize,
    point: impl Fn(usize) -> [f64; 2],
    arc: &[f64],
    window: usize,
) -> f64 {
    let len = arc.len();
    // The residual from the nearest point of segment (a, b).
    let residual = |a: [f64; 2], b: [f64; 2]| {
        let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
        let len2 = dx * dx + dy * dy;
        let t = if len2 > 0.0 {
            (((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / len2).clamp(0.0, 1.0)
        } else {
            0.0
        };
        (p[0] - a[0] - t * dx, p[1] - a[1] - t * dy)
    };
    let lo = k.saturating_sub(window).min(len - 1);
    let hi = (k + window).min(len - 1);
    if lo == hi {
        let q = point(lo);
        (p[0] - q[0]).hypot(p[1] - q[1])
    } else {
        // The nearest segment by the squared distance, its distance by `hypot`; a
        // square root per visited segment only for the skip bound. The margin covers
        // the rounding of the arc lengths' differences (sums of up to `len` terms) and
        // of the distances, far below it.
        let margin = 1e-9 * (1.0 + arc[len - 1].abs());
        // The bound starts from the segment at the point's own instant (near it when
        // the vehicle tracks): it is in the window, so no segment it rules out could
        // have won, and the scan still takes the first nearest as the full scan does.
        let seed = k.clamp(lo, hi - 1);
        let (sx, sy) = residual(point(seed), point(seed + 1));
        let mut bound = sx * sx + sy * sy;
        let (mut best, mut at) = (f64::INFINITY, (f64::INFINITY, 0.0));
        let mut i = lo;
        while i < hi {
            let b = point(i + 1);
            let (ex, ey) = residual(point(i), b);
            let d2 = ex * ex + ey * ey;
            if d2 < best {
                best = d2;
                at = (ex, ey);
            }
            bound = bound.min(best);
            i += 1;
            // Skip the segments m ≥ i with arc[m + 1] − arc[i] ≤ |p − a_i| − bound − margin.
            let reach = (p[0] - b[0]).hypot(p[1] - b[1]) - bound.sqrt() - margin;
            if i < hi && reach > 0.0 {
                let limit = arc[i] + reach;
                i += arc[i + 1..=hi].partition_point(|&s| s <= limit);
            }
        }
        at.0.hypot(at.1)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The residual to the nearest segment in the window by visiting every one of
    /// them (the scan [`cross_track_distance`] prunes).
    fn full_scan(p: [f64; 2], k: usize, path: &[[f64; 2]], window: usize) -> (f64, f64) {
        let (lo, hi) = (k.saturating_sub(window), (k + window).min(path.len() - 1));
        let (mut best, mut at) = (f64::INFINITY, (f64::INFINITY, 0.0));
        for i in lo..hi {
            let (a, b) = (path[i], path[i + 1]);
            let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
            let t =
                (((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / (dx * dx + dy * dy)).clamp(0.0, 1.0);
            let (ex, ey) = (p[0] - a[0] - t * dx, p[1] - a[1] - t * dy);
            if ex * ex + ey * ey < best {
                best = ex * ex + ey * ey;
                at = (ex, ey);
            }
        }
        at
    }

    #[test]
    fn the_pruned_scan_finds_the_plain_minimum_bit_for_bit() {
        // A figure eight sampled coarsely, a spiral of many turns sampled finely (the
        // window spans several turns, so far segments come back near the point) and a
        // straight line with a repeated vertex; points all around them; windows from a
        // few segments to the whole path.
        let eight: Vec<[f64; 2]> = (0..400)
            .map(|i| {
                let t = f64::from(i) * 0.05;
                [30.0 * t.sin(), 15.0 * (2.0 * t).sin()]
            })
            .collect();
        let spiral: Vec<[f64; 2]> = (0..4000)
            .map(|i| {
                let t = f64::from(i) * 0.01;
                let r = 20.0 + 0.2 * t;
                [r * t.cos(), r * t.sin()]
            })
            .collect();
        let mut line: Vec<[f64; 2]> = (0..300).map(|i| [0.1 * f64::from(i), 0.0]).collect();
        line.insert(150, line[150]);
        for path in [&eight, &spiral, &line] {
            let arc = arc_lengths(path.len(), |i| path[i]);
            for window in [3, 60, 400, path.len()] {
                for j in 0..500_u32 {
                    let a = f64::from(j) * 0.37;
                    let p = [35.0 * a.cos() * (a * 0.1).sin(), 20.0 * a.sin()];
                    let k = (j as usize * 7) % path.len();
                    let got = cross_track_distance(p, k, |i| path[i], &arc, window);
                    let (ex, ey) = full_scan(p, k, path, window);
                    assert_eq!(
                        got.to_bits(),
                        ex.hypot(ey).to_bits(),
                        "{j}, window {window}"
                    );
                    // The plain minimum of the distances, not only of their squares.
                    let (lo, hi) = (k.saturating_sub(window), (k + window).min(path.len() - 1));
                    let want = (lo..hi)
                        .map(|i| {
                            let (a, b) = (path[i], path[i + 1]);
                            let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
                            let t = (((p[0] - a[0]) * dx + (p[1] - a[1]) * dy)
                                / (dx * dx + dy * dy))
                                .clamp(0.0, 1.0);
                            (p[0] - a[0] - t * dx).hypot(p[1] - a[1] - t * dy)
                        })
                        .fold(f64::INFINITY, f64::min);
                    assert!(
                        (got - want).abs() <= 1e-12 * want.max(1.0),
                        "{got} vs {want}"
                    );
                }
            }
        }
    }

    #[test]
    fn cross_track_ignores_timing_and_measures_the_offset() {
        // A straight path along X sampled every 0.1 m; the vehicle runs 0.3 m to the
        // left and 2 m behind its reference instant: cross-track 0.3 m.
        let path: Vec<[f64; 2]> = (0..1000).map(|k| [0.1 * f64::from(k), 0.0]).collect();
        let truth: Vec<[f64; 2]> = (0..1000)
            .map(|k| [(0.1 * f64::from(k) - 2.0).max(0.0), 0.3])
            .collect();
        let e = cross_track_rms(&truth, &path, 100);
        assert!((e - 0.3).abs() < 1e-12, "{e}");
        // A quarter circle of radius 10 followed at radius 10.5: 0.5 m (to the chord
        // error of 0.01 rad segments, 1.25e-4 m).
        let arc = |r: f64| -> Vec<[f64; 2]> {
            (0..158)
                .map(|k| {
                    let a = 0.01 * f64::from(k);
                    [r * a.sin(), r * (1.0 - a.cos()) - (r - 10.0)]
                })
                .collect()
        };
        let e = cross_track_rms(&arc(10.5), &arc(10.0), 50);
        assert!((e - 0.5).abs() < 2e-4, "{e}");
    }
}
