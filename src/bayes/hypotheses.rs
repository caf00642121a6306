//! Each family's hypothesis space, wider than the generator's choices so that the belief is
//! not handed the answer. Built from the visible part of an instance; the hidden part is
//! replaced by every alternative.

use crate::env::Instance;
use crate::env::arm::ArmInstance;
use crate::env::colour::{Mixture, Pigment};
use crate::env::nav::{Dir, Mapping, NavInstance};
use crate::env::paint::PaintInstance;
use crate::env::stack::{BlockColour, StackInstance};

/// Every offset component the arm hypotheses consider (SPEC §3.3's grid, zero included).
pub const OFFSET_GRID: [f64; 11] = [-1.0, -0.5, -0.3, -0.2, -0.1, 0.0, 0.1, 0.2, 0.3, 0.5, 1.0];

/// The eight symmetries of the square as command mappings: identity, the three inversions,
/// the two quarter turns and the two diagonal swaps.
pub const NAV_MAPPINGS: [Mapping; 8] = {
    use Dir::{Backward as B, Forward as F, Left as L, Right as R};
    [
        [F, B, L, R],
        [F, B, R, L],
        [B, F, L, R],
        [B, F, R, L],
        [L, R, B, F],
        [R, L, F, B],
        [R, L, B, F],
        [L, R, F, B],
    ]
};

/// Every permutation of the five pigments (120).
fn permutations() -> Vec<[Pigment; 5]> {
    fn go(rest: &mut Vec<Pigment>, acc: &mut Vec<Pigment>, out: &mut Vec<[Pigment; 5]>) {
        if rest.is_empty() {
            out.push([acc[0], acc[1], acc[2], acc[3], acc[4]]);
            return;
        }
        for i in 0..rest.len() {
            let p = rest.remove(i);
            acc.push(p);
            go(rest, acc, out);
            acc.pop();
            rest.insert(i, p);
        }
    }
    let mut out = Vec::with_capacity(120);
    go(&mut Pigment::ALL.to_vec(), &mut Vec::new(), &mut out);
    out
}

/// A container's possible starting contents: empty, or 1–2 ml of one pigment (11).
fn contaminations() -> Vec<Mixture> {
    let mut out = vec![Mixture::EMPTY];
    for p in Pigment::ALL {
        for ml in 1..=2 {
            out.push(Mixture::of(p, ml));
        }
    }
    out
}

pub fn arm(visible: &ArmInstance) -> Vec<Instance> {
    let mut out = Vec::with_capacity(121);
    for dx in OFFSET_GRID {
        for dy in OFFSET_GRID {
            out.push(Instance::Arm(ArmInstance {
                offset: [dx, dy],
                ..visible.clone()
            }));
        }
    }
    out
}

pub fn nav(visible: &NavInstance) -> Vec<Instance> {
    NAV_MAPPINGS
        .iter()
        .map(|m| {
            Instance::Nav(NavInstance {
                mapping: *m,
                ..visible.clone()
            })
        })
        .collect()
}

pub fn paint(visible: &PaintInstance) -> Vec<Instance> {
    let cont = contaminations();
    let mut out = Vec::with_capacity(120 * cont.len() * cont.len());
    for holds in permutations() {
        for a in &cont {
            for b in &cont {
                out.push(Instance::Paint(PaintInstance {
                    tube_holds: holds,
                    initial: [*a, *b],
                    ..visible.clone()
                }));
            }
        }
    }
    out
}

pub fn stack(visible: &StackInstance) -> Vec<Instance> {
    let seen: Vec<BlockColour> = visible.stacks.iter().flatten().copied().collect();
    std::iter::once(None)
        .chain(
            BlockColour::VOCABULARY
                .into_iter()
                .filter(|c| !seen.contains(c))
                .map(Some),
        )
        .map(|inventory| {
            Instance::Stack(StackInstance {
                inventory,
                ..visible.clone()
            })
        })
        .collect()
}

/// The hypothesis space for an instance of any family.
pub fn space(visible: &Instance) -> Vec<Instance> {
    match visible {
        Instance::Arm(i) => arm(i),
        Instance::Nav(i) => nav(i),
        Instance::Paint(i) => paint(i),
        Instance::Stack(i) => stack(i),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spaces_have_the_stated_sizes() {
        assert_eq!(permutations().len(), 120);
        let mut uniq = permutations();
        uniq.sort_by_key(|p| p.map(|x| x.index()));
        uniq.dedup();
        assert_eq!(uniq.len(), 120);
        assert_eq!(contaminations().len(), 11);
        let mut m = NAV_MAPPINGS.to_vec();
        m.sort_by_key(|p| p.map(|d| d as usize));
        m.dedup();
        assert_eq!(m.len(), 8, "eight distinct symmetries");
        for mapping in NAV_MAPPINGS {
            let mut seen = mapping.map(|d| d as usize);
            seen.sort();
            assert_eq!(seen, [0, 1, 2, 3], "each a permutation");
        }
    }
}
