//! Geometry of the two-link planar arm: the fixed obstacles, forward and inverse kinematics, and
//! the collision test along a move interpolated in joint space.

use nalgebra::{Point2, Vector2};
use std::f64::consts::PI;

/// Lengths of the link from `Joint 0` to `Joint 1` and of the link from `Joint 1` to the gripper.
pub const LINK_LENGTHS: [f64; 2] = [2.0, 1.0];
/// Nearest and farthest reachable distance of the gripper from the origin.
pub const REACH: [f64; 2] = [
    LINK_LENGTHS[0] - LINK_LENGTHS[1],
    LINK_LENGTHS[0] + LINK_LENGTHS[1],
];
/// Radius of every obstacle disc.
pub const OBSTACLE_RADIUS: f64 = 0.5;
/// Centres of the obstacle discs (the paper's ten, the same in every instance).
pub const OBSTACLES: [[f64; 2]; 10] = [
    [0.0, 3.0],
    [2.0, 2.0],
    [-2.0, 2.0],
    [2.5, 1.0],
    [-2.5, 1.0],
    [0.0, -3.0],
    [2.0, -2.0],
    [-2.0, -2.0],
    [2.5, -1.0],
    [-2.5, -1.0],
];
/// Largest joint-angle change between two sampled poses of a move, in radians.
pub const MAX_SAMPLE_STEP: f64 = 0.01;

/// Joint angles: `theta1` of the first link against the x axis, `theta2` of the second link
/// against the first.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pose {
    pub theta1: f64,
    pub theta2: f64,
}

impl Pose {
    /// Both angles 0: the arm stretched along the x axis.
    pub const START: Pose = Pose {
        theta1: 0.0,
        theta2: 0.0,
    };

    /// `Joint 0`, `Joint 1` and the gripper.
    pub fn joints(self) -> [Point2<f64>; 3] {
        let base = Point2::origin();
        let elbow = base + LINK_LENGTHS[0] * direction(self.theta1);
        let gripper = elbow + LINK_LENGTHS[1] * direction(self.theta1 + self.theta2);
        [base, elbow, gripper]
    }

    pub fn gripper(self) -> Point2<f64> {
        self.joints()[2]
    }

    /// The smallest distance from either link to an obstacle centre, minus the radius:
    /// negative exactly when the pose collides.
    pub fn clearance(self) -> f64 {
        // Plain scalars: this is the solver's inner loop and the crate is unoptimised in
        // debug builds, where nalgebra's generic arithmetic is slow.
        let (c1, s1) = (self.theta1.cos(), self.theta1.sin());
        let (c12, s12) = (
            (self.theta1 + self.theta2).cos(),
            (self.theta1 + self.theta2).sin(),
        );
        let (ex, ey) = (LINK_LENGTHS[0] * c1, LINK_LENGTHS[0] * s1);
        let (gx, gy) = (ex + LINK_LENGTHS[1] * c12, ey + LINK_LENGTHS[1] * s12);
        let mut nearest = f64::INFINITY;
        for [ox, oy] in OBSTACLES {
            let d1 = segment_distance_sq([0.0, 0.0], [ex, ey], [ox, oy]);
            let d2 = segment_distance_sq([ex, ey], [gx, gy], [ox, oy]);
            nearest = nearest.min(d1).min(d2);
        }
        nearest.sqrt() - OBSTACLE_RADIUS
    }

    pub fn collides(self) -> bool {
        self.clearance() < 0.0
    }
}

fn direction(angle: f64) -> Vector2<f64> {
    Vector2::new(angle.cos(), angle.sin())
}

/// Squared distance from `p` to the segment from `a` to `b`.
fn segment_distance_sq(a: [f64; 2], b: [f64; 2], p: [f64; 2]) -> f64 {
    let (abx, aby) = (b[0] - a[0], b[1] - a[1]);
    let (apx, apy) = (p[0] - a[0], p[1] - a[1]);
    let len_sq = abx * abx + aby * aby;
    let t = if len_sq > 0.0 {
        ((apx * abx + apy * aby) / len_sq).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let (dx, dy) = (apx - t * abx, apy - t * aby);
    dx * dx + dy * dy
}

/// Distance from `p` to the segment from `a` to `b`.
pub fn distance_to_segment(a: Point2<f64>, b: Point2<f64>, p: Point2<f64>) -> f64 {
    segment_distance_sq([a.x, a.y], [b.x, b.y], [p.x, p.y]).sqrt()
}

/// Whether the gripper can be placed at `p` (its distance from the origin lies in the reach).
pub fn in_reach(p: Point2<f64>) -> bool {
    let r = p.coords.norm();
    (REACH[0]..=REACH[1]).contains(&r)
}

/// The pose that puts the gripper at `p`, elbow solution with sin θ2 ≥ 0, θ1 in (−π, π];
/// `None` when `p` is out of reach.
pub fn inverse_kinematics(p: Point2<f64>) -> Option<Pose> {
    if !in_reach(p) {
        return None;
    }
    let [l1, l2] = LINK_LENGTHS;
    let r_sq = p.coords.norm_squared();
    let theta2 = ((r_sq - l1 * l1 - l2 * l2) / (2.0 * l1 * l2))
        .clamp(-1.0, 1.0)
        .acos();
    let mut theta1 = p.y.atan2(p.x) - (l2 * theta2.sin()).atan2(l1 + l2 * theta2.cos());
    if theta1 <= -PI {
        theta1 += 2.0 * PI;
    } else if theta1 > PI {
        theta1 -= 2.0 * PI;
    }
    Some(Pose { theta1, theta2 })
}

/// Whether the arm can move from `from` to `to` by linear interpolation in joint space, every
/// sampled pose (at most [`MAX_SAMPLE_STEP`] apart, both ends included) free of collision.
///
/// Gives the same answer as testing every sample, but skips samples that cannot collide: between
/// two samples no point of the arm moves farther than `step`, so a pose with clearance `c` proves
/// the next `c / step` samples free.
pub fn path_is_free(from: Pose, to: Pose) -> bool {
    let d1 = to.theta1 - from.theta1;
    let d2 = to.theta2 - from.theta2;
    let samples = (d1.abs().max(d2.abs()) / MAX_SAMPLE_STEP).ceil();
    let n = samples as u64;
    if n == 0 {
        return !to.collides();
    }
    let [l1, l2] = LINK_LENGTHS;
    // Largest displacement of any point of either link between neighbouring samples.
    let step = ((l1 + l2) * d1.abs() + l2 * d2.abs()) / samples;
    let mut i = 0u64;
    while i <= n {
        let t = i as f64 / samples;
        let pose = Pose {
            theta1: from.theta1 + d1 * t,
            theta2: from.theta2 + d2 * t,
        };
        let clearance = pose.clearance();
        if clearance < 0.0 {
            return false;
        }
        // A margin far above rounding error keeps the skip conservative.
        let provably_free = ((clearance - 1e-9) / step).floor();
        i += if provably_free >= 1.0 {
            provably_free as u64 + 1
        } else {
            1
        };
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The plain definition: every sample tested.
    fn path_is_free_every_sample(from: Pose, to: Pose) -> bool {
        let d1 = to.theta1 - from.theta1;
        let d2 = to.theta2 - from.theta2;
        let samples = (d1.abs().max(d2.abs()) / MAX_SAMPLE_STEP).ceil();
        let n = samples as u64;
        (0..=n).all(|i| {
            let t = if n == 0 { 1.0 } else { i as f64 / samples };
            !Pose {
                theta1: from.theta1 + d1 * t,
                theta2: from.theta2 + d2 * t,
            }
            .collides()
        })
    }

    fn at(x: f64, y: f64) -> Pose {
        inverse_kinematics(Point2::new(x, y)).unwrap()
    }

    #[test]
    fn start_pose_is_stretched_along_x() {
        let [j0, j1, g] = Pose::START.joints();
        assert_eq!(
            [j0.x, j0.y, j1.x, j1.y, g.x, g.y],
            [0.0, 0.0, 2.0, 0.0, 3.0, 0.0]
        );
        assert!(!Pose::START.collides());
    }

    #[test]
    fn inverse_kinematics_reaches_the_point_with_the_chosen_elbow() {
        for (x, y) in [
            (2.0, 0.0),
            (1.0, 2.0),
            (-1.5, -1.2),
            (0.0, -2.9),
            (-2.0, 0.0),
        ] {
            let pose = at(x, y);
            let g = pose.gripper();
            assert!((g.x - x).abs() < 1e-9 && (g.y - y).abs() < 1e-9, "{x} {y}");
            assert!(pose.theta2.sin() >= 0.0);
            assert!(pose.theta1 > -PI && pose.theta1 <= PI);
        }
        let elbow = at(2.0, 0.0).joints()[1];
        assert!((elbow.x - 1.75).abs() < 0.005 && (elbow.y + 0.968).abs() < 0.001);
    }

    #[test]
    fn out_of_reach_has_no_pose() {
        assert!(inverse_kinematics(Point2::new(0.5, 0.5)).is_none());
        assert!(inverse_kinematics(Point2::new(3.0, 0.1)).is_none());
        assert!(inverse_kinematics(Point2::new(1.0, 0.0)).is_some());
        assert!(inverse_kinematics(Point2::new(0.0, 3.0)).is_some());
    }

    #[test]
    fn distance_to_segment_clamps_to_the_ends() {
        let (a, b) = (Point2::new(0.0, 0.0), Point2::new(2.0, 0.0));
        assert_eq!(distance_to_segment(a, b, Point2::new(1.0, 1.0)), 1.0);
        assert_eq!(distance_to_segment(a, b, Point2::new(5.0, 4.0)), 5.0);
        assert_eq!(distance_to_segment(a, a, Point2::new(0.0, 2.0)), 2.0);
    }

    #[test]
    fn skipping_samples_changes_no_answer() {
        let mut poses = vec![Pose::START];
        for xi in -30..=30 {
            for yi in -30..=30 {
                if (xi + yi) % 7 != 0 {
                    continue;
                }
                if let Some(p) = inverse_kinematics(Point2::new(xi as f64 / 10.0, yi as f64 / 10.0))
                {
                    poses.push(p);
                }
            }
        }
        let free: Vec<Pose> = poses.into_iter().filter(|p| !p.collides()).collect();
        let (mut blocked, mut tested) = (0, 0);
        for (i, a) in free.iter().enumerate().step_by(5) {
            for b in free.iter().skip(i % 3).step_by(4) {
                let fast = path_is_free(*a, *b);
                assert_eq!(fast, path_is_free_every_sample(*a, *b), "{a:?} -> {b:?}");
                blocked += usize::from(!fast);
                tested += 1;
            }
        }
        assert!(blocked > 0 && blocked < tested, "{blocked} of {tested}");
    }
}
