//! The arm's solver: the fewest moves from the start pose to a target, through waypoints on a
//! lattice, over the true (collision-checked) dynamics.
//!
//! Where the arm goes depends only on the actual targets, never on the offset, so the waypoint
//! graph is the same for every instance and is built once.

use super::kinematics::{Pose, inverse_kinematics, path_is_free};
use nalgebra::Point2;
use std::sync::OnceLock;

/// Spacing of the intermediate waypoints, in tenths (all of them lie on the 0.1 lattice).
const WAYPOINT_SPACING_TENTHS: i32 = 2;
/// Waypoints this close to the edge of the reach are left out: adding and removing an offset
/// in floating point must not push them out of it.
const REACH_MARGIN: f64 = 1e-6;

struct Waypoint {
    at: Point2<f64>,
    pose: Pose,
    /// Moves from the start pose.
    level: u32,
    parent: Option<usize>,
}

/// Waypoints in breadth-first order from the start pose (index 0), so levels never decrease.
struct WaypointGraph {
    waypoints: Vec<Waypoint>,
}

fn graph() -> &'static WaypointGraph {
    static GRAPH: OnceLock<WaypointGraph> = OnceLock::new();
    GRAPH.get_or_init(build_graph)
}

/// A collision-free pose for a gripper position safely inside the reach.
pub fn safe_pose(at: Point2<f64>) -> Option<Pose> {
    let r = at.coords.norm();
    let [near, far] = super::kinematics::REACH;
    if r < near + REACH_MARGIN || r > far - REACH_MARGIN {
        return None;
    }
    inverse_kinematics(at).filter(|p| !p.collides())
}

fn build_graph() -> WaypointGraph {
    let lim = 30 / WAYPOINT_SPACING_TENTHS;
    let mut pending: Vec<(Point2<f64>, Pose)> = Vec::new();
    for i in -lim..=lim {
        for j in -lim..=lim {
            let at = Point2::new(
                f64::from(i * WAYPOINT_SPACING_TENTHS) / 10.0,
                f64::from(j * WAYPOINT_SPACING_TENTHS) / 10.0,
            );
            if let Some(pose) = safe_pose(at) {
                pending.push((at, pose));
            }
        }
    }
    let mut waypoints = vec![Waypoint {
        at: Pose::START.gripper(),
        pose: Pose::START,
        level: 0,
        parent: None,
    }];
    let mut next = 0;
    while next < waypoints.len() {
        let (from, level) = (waypoints[next].pose, waypoints[next].level);
        let mut still_pending = Vec::with_capacity(pending.len());
        for (at, pose) in pending {
            if path_is_free(from, pose) {
                waypoints.push(Waypoint {
                    at,
                    pose,
                    level: level + 1,
                    parent: Some(next),
                });
            } else {
                still_pending.push((at, pose));
            }
        }
        pending = still_pending;
        next += 1;
    }
    WaypointGraph { waypoints }
}

/// The gripper positions of a fewest-move route from the start pose to `target` (the last one),
/// or `None` when no route through the waypoints exists.
pub fn route(target: Point2<f64>) -> Option<Vec<Point2<f64>>> {
    let goal = inverse_kinematics(target).filter(|p| !p.collides())?;
    let g = graph();
    let last = g
        .waypoints
        .iter()
        .position(|w| path_is_free(w.pose, goal))?;
    let mut route = vec![target];
    let mut at = Some(last);
    while let Some(i) = at {
        let w = &g.waypoints[i];
        if w.parent.is_some() {
            route.push(w.at);
        }
        at = w.parent;
    }
    route.reverse();
    Some(route)
}

/// Waypoints in breadth-first order from one target's goal pose: `next` leads towards it.
struct GoalGraph {
    goal: Pose,
    /// (gripper position, pose, index of the next waypoint; `None` means "then the target").
    waypoints: Vec<(Point2<f64>, Pose, Option<usize>)>,
}

fn build_goal_graph(target: Point2<f64>) -> Option<GoalGraph> {
    let goal = inverse_kinematics(target).filter(|p| !p.collides())?;
    // Joint-space interpolation is symmetric, so paths towards the goal are paths from it.
    let mut pending: Vec<(Point2<f64>, Pose)> = graph()
        .waypoints
        .iter()
        .skip(1)
        .map(|w| (w.at, w.pose))
        .collect();
    let mut waypoints: Vec<(Point2<f64>, Pose, Option<usize>)> = Vec::new();
    pending.retain(|&(at, pose)| {
        let direct = path_is_free(pose, goal);
        if direct {
            waypoints.push((at, pose, None));
        }
        !direct
    });
    let mut next = 0;
    while next < waypoints.len() {
        let from = waypoints[next].1;
        let mut still = Vec::with_capacity(pending.len());
        for (at, pose) in pending {
            if path_is_free(pose, from) {
                waypoints.push((at, pose, Some(next)));
            } else {
                still.push((at, pose));
            }
        }
        pending = still;
        next += 1;
    }
    Some(GoalGraph { goal, waypoints })
}

/// The goal graph of `target`, built once per target and kept (targets are few).
fn goal_graph(target: Point2<f64>) -> Option<std::sync::Arc<GoalGraph>> {
    use std::collections::HashMap;
    use std::sync::{Arc, Mutex};
    type Cache = Mutex<HashMap<(i64, i64), Option<Arc<GoalGraph>>>>;
    static CACHE: OnceLock<Cache> = OnceLock::new();
    let key = (
        (target.x * 1000.0).round() as i64,
        (target.y * 1000.0).round() as i64,
    );
    let cache = CACHE.get_or_init(|| Mutex::new(HashMap::new()));
    if let Some(g) = cache.lock().ok().and_then(|c| c.get(&key).cloned()) {
        return g;
    }
    let built = build_goal_graph(target).map(Arc::new);
    if let Ok(mut c) = cache.lock() {
        c.insert(key, built.clone());
    }
    built
}

/// The gripper positions of a fewest-move route from any pose `from` to `target` (the last
/// one), through the same waypoints; `None` when none exists.
pub fn route_from(from: Pose, target: Point2<f64>) -> Option<Vec<Point2<f64>>> {
    let g = goal_graph(target)?;
    if path_is_free(from, g.goal) {
        return Some(vec![target]);
    }
    // Waypoints are in order of distance to the goal: the first one reachable is the best.
    let first = g
        .waypoints
        .iter()
        .position(|&(_, pose, _)| path_is_free(from, pose))?;
    let mut route = Vec::new();
    let mut at = Some(first);
    while let Some(i) = at {
        route.push(g.waypoints[i].0);
        at = g.waypoints[i].2;
    }
    route.push(target);
    Some(route)
}
