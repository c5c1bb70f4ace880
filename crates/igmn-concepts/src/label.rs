//! Automatic labels for concepts of the Pioneer flow (8 front sonars, 2 wheel speeds).
//!
//! The rule, on a concept's mean profile — sonars left to right at +90°, +50°, +30°, +10°,
//! −10°, −30°, −50°, −90°, ranges relative to the sonar's maximum R; wheel speeds (left, right)
//! relative to their largest magnitude V:
//! - *side*: the distance to each side is min(s₉₀, s₅₀·sin 50°); a side is **near** below 0.3 R
//!   and **open** above 0.6 R. Both near: "corridor"; only the right: "wall at right"; only the
//!   left: "wall at left"; one near and the other open: "bifurcation"; neither near: "open
//!   space".
//! - *turn*: (v_right − v_left) above 0.25 V: "curve at left"; below −0.25 V: "curve at right".
//!   A turn replaces the side part.
//! - *front*: min(s₁₀, s₋₁₀) below 0.3 R adds "/obstacle front".

use igmn_core::Region;

/// Where the sonar ranges and the wheel speeds sit in a full vector.
#[derive(Debug, Clone, PartialEq)]
pub struct PioneerLayout {
    /// Index of the first of the 8 sonar values.
    pub sonar: usize,
    /// Index of the left wheel speed (the right one follows).
    pub wheels: usize,
    /// The sonars' maximum range (the region's largest maximum).
    pub max_range: f64,
    /// The largest wheel-speed magnitude of the region's domain.
    pub max_speed: f64,
}

impl PioneerLayout {
    /// The layout of regions with one 8-dimensional region (the sonars) and one 2-dimensional
    /// one (the wheels), in any order; `None` otherwise.
    pub fn detect(regions: &[Region]) -> Option<Self> {
        let mut off = 0;
        let (mut sonar, mut wheels) = (None, None);
        for r in regions {
            match r.dim() {
                8 if sonar.is_none() => sonar = Some((off, r)),
                2 if wheels.is_none() => wheels = Some((off, r)),
                _ => {}
            }
            off += r.dim();
        }
        let ((s, sr), (w, wr)) = (sonar?, wheels?);
        Some(PioneerLayout {
            sonar: s,
            wheels: w,
            max_range: sr.max.iter().copied().fold(f64::MIN, f64::max),
            max_speed: wr
                .min
                .iter()
                .chain(&wr.max)
                .map(|v| v.abs())
                .fold(0.0, f64::max)
                .max(f64::MIN_POSITIVE),
        })
    }
}

/// The label of a mean profile `z` (a full vector) under the rule of this module.
pub fn label_pioneer(l: &PioneerLayout, z: &[f64]) -> String {
    let s = &z[l.sonar..l.sonar + 8];
    let (vl, vr) = (z[l.wheels], z[l.wheels + 1]);
    let r = l.max_range;
    let sin50 = 50f64.to_radians().sin();
    let left = s[0].min(s[1] * sin50);
    let right = s[7].min(s[6] * sin50);
    let near = |d: f64| d < 0.3 * r;
    let open = |d: f64| d > 0.6 * r;
    let turn = (vr - vl) / l.max_speed;
    let mut label = if turn > 0.25 {
        "curve at left".to_string()
    } else if turn < -0.25 {
        "curve at right".to_string()
    } else {
        match (near(left), near(right)) {
            (true, true) => "corridor",
            (false, true) if open(left) => "bifurcation",
            (true, false) if open(right) => "bifurcation",
            (false, true) => "wall at right",
            (true, false) => "wall at left",
            (false, false) => "open space",
        }
        .to_string()
    };
    if near(s[3].min(s[4])) {
        label.push_str("/obstacle front");
    }
    label
}

#[cfg(test)]
mod tests {
    use super::*;

    fn layout() -> PioneerLayout {
        PioneerLayout {
            sonar: 0,
            wheels: 8,
            max_range: 5.0,
            max_speed: 0.5,
        }
    }

    fn z(s: [f64; 8], w: [f64; 2]) -> Vec<f64> {
        s.iter().chain(&w).copied().collect()
    }

    #[test]
    fn the_rule_names_the_situations() {
        let l = layout();
        let go = [0.4, 0.4];
        assert_eq!(
            label_pioneer(&l, &z([1.0, 1.3, 2.0, 5.0, 5.0, 2.0, 1.3, 1.0], go)),
            "corridor"
        );
        assert_eq!(
            label_pioneer(&l, &z([5.0, 5.0, 5.0, 5.0, 5.0, 2.0, 1.3, 1.0], go)),
            "bifurcation"
        );
        assert_eq!(
            label_pioneer(&l, &z([2.5, 2.5, 5.0, 5.0, 5.0, 2.0, 1.3, 1.0], go)),
            "wall at right"
        );
        assert_eq!(
            label_pioneer(&l, &z([1.0, 1.3, 2.0, 5.0, 5.0, 5.0, 2.5, 2.5], go)),
            "wall at left"
        );
        assert_eq!(
            label_pioneer(&l, &z([1.0, 1.3, 2.0, 1.0, 1.0, 2.0, 1.3, 1.0], go)),
            "corridor/obstacle front"
        );
        assert_eq!(label_pioneer(&l, &z([5.0; 8], [0.1, 0.4])), "curve at left");
        assert_eq!(
            label_pioneer(&l, &z([5.0; 8], [0.4, 0.1])),
            "curve at right"
        );
        assert_eq!(label_pioneer(&l, &z([5.0; 8], go)), "open space");
    }

    #[test]
    fn the_layout_is_found_by_dimensions() {
        let regions = vec![
            Region::uniform("wheels", 2, -0.5, 0.5),
            Region::uniform("sonar", 8, 0.1, 5.0),
        ];
        let l = PioneerLayout::detect(&regions).unwrap();
        assert_eq!(
            (l.sonar, l.wheels, l.max_range, l.max_speed),
            (2, 0, 5.0, 0.5)
        );
        assert!(PioneerLayout::detect(&[Region::uniform("x", 3, 0.0, 1.0)]).is_none());
    }
}
