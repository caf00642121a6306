//! Candidate probes per family: short action sequences whose answers can tell hypotheses
//! apart. The agent scores them by expected information gain per step.

use crate::env::{Family, TaskId};

/// Points the arm may move to in order to measure where it really goes: on the reachable
/// annulus, away from the obstacle ring.
const ARM_PROBE_POINTS: [[f64; 2]; 8] = [
    [2.0, 0.0],
    [1.5, 0.0],
    [0.0, 1.5],
    [-1.5, 0.0],
    [0.0, -1.5],
    [1.2, 1.2],
    [-1.2, 1.2],
    [1.2, -1.2],
];

/// The candidate probes for `task`.
pub fn candidates(task: TaskId) -> Vec<Vec<String>> {
    let s = |v: &[&str]| v.iter().map(|a| a.to_string()).collect::<Vec<_>>();
    match task.family() {
        Family::Arm => {
            let mut out = vec![s(&["Check"])];
            for [x, y] in ARM_PROBE_POINTS {
                out.push(vec![format!("Move {x:.1} {y:.1}"), "Check".to_string()]);
            }
            out
        }
        Family::Nav => {
            let mut out = vec![s(&["check"])];
            for d in ["forward", "backward", "left", "right"] {
                out.push(vec![d.to_string(), "check".to_string()]);
            }
            out
        }
        Family::Paint => {
            let mut out = vec![s(&["Check A"]), s(&["Check B"])];
            for c in ["A", "B"] {
                for t in ["red", "yellow", "blue", "white", "black"] {
                    out.push(vec![format!("Add {t} to {c}"), format!("Check {c}")]);
                    out.push(vec![
                        format!("Clean {c}"),
                        format!("Add {t} to {c}"),
                        format!("Check {c}"),
                    ]);
                }
            }
            out
        }
        Family::StackSingle | Family::StackMultiple => vec![s(&["check inventory"]), s(&["check"])],
        // A bridged task has no hypotheses to probe.
        Family::Bridge => Vec::new(),
    }
}
