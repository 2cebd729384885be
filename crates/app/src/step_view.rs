//! What the step-response plot draws in each of its two views (raw, in rev; normalised, y /
//! y_final): the y range it shows and the worst member's response cut where it leaves it.
//!
//! The y range is that of the stable curves (the servo's responses, the linear nominal loop,
//! and the worst member's when its loop is stable), with headroom. A diverging worst member
//! widens it by at most the stable curves' own height on each side, so that its first swings
//! show and its growth cannot blow the range up; its polyline ends where it first leaves the
//! range (interpolated onto the edge), and that point is where the plot writes "diverges". The
//! family band is clamped to the range as well (a member that diverges fills up to the edge).

/// Headroom above and below the stable curves' range, as a fraction of its height.
pub const HEADROOM: f64 = 0.08;

/// One view of the step plot.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct StepView {
    /// The y range the plot shows (rev in the raw view).
    pub y_min: f64,
    pub y_max: f64,
    /// The worst member's response in this view (raw: scaled to the largest amplitude), up to
    /// where it leaves [y_min, y_max]; empty when there is no worst member.
    pub worst: Vec<[f64; 2]>,
    /// Where a diverging worst member's response leaves the plot (or its last point when it
    /// grows without leaving the window); None when its loop is stable.
    pub worst_diverges_at: Option<[f64; 2]>,
    /// Whether that point is where the diverging response leaves the plot (else it is the
    /// response's last point, inside the plot).
    pub worst_leaves_plot: bool,
    /// The family band, clamped to the y range: one per amplitude in the raw view (scaled),
    /// one in the normalised view; empty while the band is not shown.
    pub bands: Vec<ClampedBand>,
}

/// The band's lower and upper edge on the band's time grid.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ClampedBand {
    pub lo: Vec<f64>,
    pub hi: Vec<f64>,
}

/// The inputs of a view: the curves already scaled to it.
pub struct ViewInputs<'a> {
    /// The stable curves' y values (each servo response, the linear nominal loop's).
    pub stable: Vec<&'a [f64]>,
    /// The worst member's response in this view (t, y), and whether its loop is unstable.
    pub worst: Option<(Vec<[f64; 2]>, bool)>,
    /// The band's edges in this view (one per copy drawn).
    pub bands: Vec<(Vec<f64>, Vec<f64>)>,
}

impl StepView {
    /// The view of the given curves.
    pub fn new(inputs: ViewInputs<'_>) -> Self {
        let mut lo = 0.0f64;
        let mut hi = 0.0f64;
        let mut extend = |y: &[f64]| {
            for v in y.iter().filter(|v| v.is_finite()) {
                lo = lo.min(*v);
                hi = hi.max(*v);
            }
        };
        for y in &inputs.stable {
            extend(y);
        }
        let worst_y: Vec<f64> = match &inputs.worst {
            Some((pts, _)) => pts.iter().map(|p| p[1]).collect(),
            None => Vec::new(),
        };
        let unstable = matches!(inputs.worst, Some((_, true)));
        if !unstable {
            extend(&worst_y);
        }
        if hi - lo <= 0.0 {
            hi = lo + 1.0;
        }
        if unstable {
            // Up to one stable height beyond the stable curves, each side.
            let (cap_lo, cap_hi) = (lo - (hi - lo), hi + (hi - lo));
            for v in worst_y.iter().filter(|v| v.is_finite()) {
                lo = lo.min(v.max(cap_lo));
                hi = hi.max(v.min(cap_hi));
            }
        }
        let pad = HEADROOM * (hi - lo);
        let (y_min, y_max) = (lo - pad, hi + pad);
        let (worst, worst_diverges_at, worst_leaves_plot) = match inputs.worst {
            None => (Vec::new(), None, false),
            Some((pts, false)) => (pts, None, false),
            Some((pts, true)) => {
                let (cut, exit) = cut_at_exit(&pts, y_min, y_max);
                let at = exit.or_else(|| cut.last().copied());
                (cut, at, exit.is_some())
            }
        };
        let clamp = |v: &[f64]| -> Vec<f64> {
            v.iter()
                .map(|y| {
                    if y.is_nan() {
                        y_max
                    } else {
                        y.clamp(y_min, y_max)
                    }
                })
                .collect()
        };
        let bands = inputs
            .bands
            .iter()
            .map(|(l, h)| ClampedBand {
                lo: clamp(l),
                hi: clamp(h),
            })
            .collect();
        Self {
            y_min,
            y_max,
            worst,
            worst_diverges_at,
            worst_leaves_plot,
            bands,
        }
    }
}

/// The polyline up to where it first leaves [lo, hi] (a non-finite point leaves it), the last
/// point interpolated onto the edge it crosses; with that point, or None when it stays inside.
pub fn cut_at_exit(pts: &[[f64; 2]], lo: f64, hi: f64) -> (Vec<[f64; 2]>, Option<[f64; 2]>) {
    let inside = |y: f64| y >= lo && y <= hi;
    let mut out = Vec::with_capacity(pts.len());
    for (i, p) in pts.iter().enumerate() {
        if inside(p[1]) {
            out.push(*p);
            continue;
        }
        let edge = if p[1] < lo { lo } else { hi };
        let exit = match i.checked_sub(1).map(|j| pts[j]) {
            Some(q) if p[1].is_finite() => {
                let frac = ((edge - q[1]) / (p[1] - q[1])).clamp(0.0, 1.0);
                [q[0] + frac * (p[0] - q[0]), edge]
            }
            Some(q) => return (out, Some(q)),
            None => [p[0], edge],
        };
        out.push(exit);
        return (out, Some(exit));
    }
    (out, None)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_polyline_is_cut_on_the_edge_it_crosses() {
        let pts = [[0.0, 0.0], [1.0, 1.0], [2.0, 3.0], [3.0, 9.0]];
        let (cut, exit) = cut_at_exit(&pts, -1.0, 2.0);
        // From (1, 1) to (2, 3) y = 2 at t = 1.5.
        assert_eq!(exit, Some([1.5, 2.0]));
        assert_eq!(cut, vec![[0.0, 0.0], [1.0, 1.0], [1.5, 2.0]]);
        let (cut, exit) = cut_at_exit(&[[0.0, 0.0], [1.0, -4.0]], -1.0, 2.0);
        assert_eq!(exit, Some([0.25, -1.0]));
        assert_eq!(cut.len(), 2);
        let (cut, exit) = cut_at_exit(&pts[..2], -1.0, 2.0);
        assert_eq!((cut.len(), exit), (2, None));
        // A non-finite point: the polyline ends on the last finite one.
        let (cut, exit) = cut_at_exit(&[[0.0, 0.5], [1.0, f64::INFINITY]], -1.0, 2.0);
        assert_eq!((cut, exit), (vec![[0.0, 0.5]], Some([0.0, 0.5])));
    }

    #[test]
    fn a_diverging_worst_member_widens_the_range_by_at_most_the_stable_height() {
        let t: Vec<f64> = (0..100).map(|i| i as f64 * 0.05).collect();
        let servo: Vec<f64> = t.iter().map(|t| 1.0 - (-t).exp()).collect();
        let growing: Vec<[f64; 2]> = t.iter().map(|t| [*t, (2.0 * t).exp() - 1.0]).collect();
        let band_hi: Vec<f64> = t.iter().map(|t| 1e21 * t).collect();
        let v = StepView::new(ViewInputs {
            stable: vec![&servo],
            worst: Some((growing.clone(), true)),
            bands: vec![(servo.clone(), band_hi)],
        });
        // It widens the range to twice the stable curves' height, no more.
        let top = servo.iter().cloned().fold(0.0, f64::max);
        assert!((v.y_max - 2.0 * top * (1.0 + HEADROOM)).abs() < 1e-12);
        assert!((v.y_min + HEADROOM * 2.0 * top).abs() < 1e-12);
        let at = v.worst_diverges_at.expect("diverges");
        assert_eq!(at[1], v.y_max);
        assert!(v.worst_leaves_plot);
        assert!(v.worst.iter().all(|p| p[1] <= v.y_max));
        assert!(v.bands[0].hi.iter().all(|y| *y <= v.y_max));
        // A slowly growing one that stays within the widened range: drawn whole, marked at
        // its end.
        let slow: Vec<[f64; 2]> = t.iter().map(|t| [*t, 1.2 * (1.0 - (-t).exp())]).collect();
        let v = StepView::new(ViewInputs {
            stable: vec![&servo],
            worst: Some((slow.clone(), true)),
            bands: Vec::new(),
        });
        assert_eq!(v.worst, slow);
        assert_eq!(v.worst_diverges_at, slow.last().copied());
        assert!(!v.worst_leaves_plot);
        assert!(v.y_max >= 1.2 * (1.0 - (-t[99]).exp()));
        // The same response, stable: drawn whole, and the range follows it.
        let v = StepView::new(ViewInputs {
            stable: vec![&servo],
            worst: Some((growing.clone(), false)),
            bands: Vec::new(),
        });
        assert_eq!(v.worst.len(), growing.len());
        assert!(v.worst_diverges_at.is_none() && v.y_max > growing.last().unwrap()[1]);
    }
}
