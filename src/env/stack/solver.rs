//! The block-stacking planner: A* over block moves (pick up + place) with an admissible,
//! consistent count of blocks that must still move; returns an optimal action plan.

use super::{BlockColour, StackInstance};
use std::cmp::Reverse;
use std::collections::{BinaryHeap, HashMap};

/// Most stacks and blocks a layout can hold (blocks have distinct vocabulary colours).
const MAX_STACKS: usize = 6;
const MAX_BLOCKS: usize = BlockColour::VOCABULARY.len();
const NONE: u8 = u8::MAX;
/// Nodes expanded before the search gives up.
const EXPANSION_BUDGET: usize = 400_000;

/// Where a moved block comes from or goes to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Place {
    /// 0-based stack index.
    Stack(usize),
    Inventory,
}

/// Stacks (bottom to top) and the inventory, with the hand empty.
#[derive(Clone, Copy, PartialEq, Eq)]
struct Layout {
    stacks: usize,
    cells: [[u8; MAX_BLOCKS]; MAX_STACKS],
    lens: [u8; MAX_STACKS],
    inventory: u8,
}

impl Layout {
    fn top(&self, s: usize) -> Option<u8> {
        let len = self.lens[s] as usize;
        (len > 0).then(|| self.cells[s][len - 1])
    }

    /// The layout as one number: a leading 1, the inventory, then colour codes as nibbles with
    /// stacks separated by 0xF (at most 2 + 10 + 6 nibbles, so it fits).
    fn key(&self) -> u128 {
        let mut k: u128 = 0x10 | u128::from(self.inventory.wrapping_add(1) & 0xF);
        for s in 0..self.stacks {
            for &b in &self.cells[s][..self.lens[s] as usize] {
                k = (k << 4) | u128::from(b + 1);
            }
            k = (k << 4) | 0xF;
        }
        k
    }

    fn take(&mut self, from: Place) -> Option<u8> {
        match from {
            Place::Inventory => {
                let b = self.inventory;
                self.inventory = NONE;
                (b != NONE).then_some(b)
            }
            Place::Stack(s) => {
                let b = self.top(s)?;
                self.lens[s] -= 1;
                Some(b)
            }
        }
    }

    fn put(&mut self, to: Place, b: u8) {
        match to {
            Place::Inventory => self.inventory = b,
            Place::Stack(s) => {
                self.cells[s][self.lens[s] as usize] = b;
                self.lens[s] += 1;
            }
        }
    }
}

/// The target, indexed for the search.
struct Goal {
    /// `Some(blocks)` for each targeted stack.
    stacks: Vec<Option<Vec<u8>>>,
    /// Blocks some target needs.
    needed: [bool; MAX_BLOCKS],
}

impl Goal {
    fn reached(&self, l: &Layout) -> bool {
        self.stacks.iter().enumerate().all(|(s, t)| match t {
            None => true,
            Some(t) => &l.cells[s][..l.lens[s] as usize] == t.as_slice(),
        })
    }

    /// How many blocks must move at least once more. One move changes the count by at most
    /// one (a block's status depends only on the blocks below it and on itself), so the
    /// estimate is consistent.
    fn estimate(&self, l: &Layout) -> u32 {
        let mut count = 0;
        for s in 0..l.stacks {
            let cells = &l.cells[s][..l.lens[s] as usize];
            match &self.stacks[s] {
                Some(t) => {
                    let good = cells.iter().zip(t).take_while(|(a, b)| a == b).count();
                    count += (cells.len() - good) as u32;
                }
                None => {
                    // Everything from the lowest needed block up must move.
                    if let Some(first) = cells.iter().position(|&b| self.needed[b as usize]) {
                        count += (cells.len() - first) as u32;
                    }
                }
            }
        }
        if l.inventory != NONE && self.needed[l.inventory as usize] {
            count += 1;
        }
        count
    }
}

fn code(b: BlockColour) -> u8 {
    b.index() as u8
}

/// The layout and goal of an instance, or `None` when it cannot be searched or solved (too
/// many stacks, a target naming a missing stack, a needed block that exists nowhere).
fn prepare(instance: &StackInstance) -> Option<(Layout, Goal)> {
    let n = instance.stacks.len();
    if n == 0 || n > MAX_STACKS {
        return None;
    }
    let mut layout = Layout {
        stacks: n,
        cells: [[0; MAX_BLOCKS]; MAX_STACKS],
        lens: [0; MAX_STACKS],
        inventory: instance.inventory.map_or(NONE, code),
    };
    let mut present = [false; MAX_BLOCKS];
    if let Some(b) = instance.inventory {
        present[b.index()] = true;
    }
    for (s, stack) in instance.stacks.iter().enumerate() {
        for &b in stack {
            if std::mem::replace(&mut present[b.index()], true) {
                return None; // the same colour twice
            }
            layout.put(Place::Stack(s), code(b));
        }
    }
    let mut goal = Goal {
        stacks: vec![None; n],
        needed: [false; MAX_BLOCKS],
    };
    for t in &instance.targets {
        let slot = goal.stacks.get_mut(t.stack.checked_sub(1)?)?;
        if slot.is_some() {
            return None;
        }
        for &b in &t.blocks {
            if !present[b.index()] || std::mem::replace(&mut goal.needed[b.index()], true) {
                return None;
            }
        }
        *slot = Some(t.blocks.iter().map(|&b| code(b)).collect());
    }
    Some((layout, goal))
}

/// An optimal sequence of moves (pick up from the first place, place on the second), `None`
/// if there is none within the search budget.
pub fn optimal_moves(instance: &StackInstance) -> Option<Vec<(BlockColour, Place, Place)>> {
    let (start, goal) = prepare(instance)?;
    let places: Vec<Place> = (0..start.stacks)
        .map(Place::Stack)
        .chain(std::iter::once(Place::Inventory))
        .collect();
    // Nodes: layout, parent, the move that led here.
    let mut nodes: Vec<(Layout, usize, (u8, Place, Place))> =
        vec![(start, usize::MAX, (0, Place::Inventory, Place::Inventory))];
    let mut best: HashMap<u128, u32> = HashMap::from([(start.key(), 0)]);
    let mut open = BinaryHeap::new();
    // Ordered by estimated total, then by estimate left (deeper first), then by age.
    let h0 = goal.estimate(&start);
    open.push(Reverse((h0, h0, 0usize)));
    let mut expanded = 0;
    while let Some(Reverse((f, h, id))) = open.pop() {
        let g = f - h;
        let layout = nodes[id].0;
        if best.get(&layout.key()).is_some_and(|&b| b < g) {
            continue; // a stale entry
        }
        if goal.reached(&layout) {
            return Some(path(&nodes, id));
        }
        expanded += 1;
        if expanded > EXPANSION_BUDGET {
            return None;
        }
        for &from in &places {
            for &to in &places {
                if from == to || (to == Place::Inventory && layout.inventory != NONE) {
                    continue;
                }
                let mut next = layout;
                let Some(b) = next.take(from) else { continue };
                next.put(to, b);
                let key = next.key();
                if best.get(&key).is_some_and(|&old| old <= g + 1) {
                    continue;
                }
                best.insert(key, g + 1);
                nodes.push((next, id, (b, from, to)));
                let h = goal.estimate(&next);
                open.push(Reverse((g + 1 + h, h, nodes.len() - 1)));
            }
        }
    }
    None
}

fn path(
    nodes: &[(Layout, usize, (u8, Place, Place))],
    mut id: usize,
) -> Vec<(BlockColour, Place, Place)> {
    let mut moves = Vec::new();
    while nodes[id].1 != usize::MAX {
        let (b, from, to) = nodes[id].2;
        // Codes come from `code`, so they index the vocabulary.
        moves.push((BlockColour::VOCABULARY[b as usize], from, to));
        id = nodes[id].1;
    }
    moves.reverse();
    moves
}
