//! The 9 moves of the grid tasks (docs/design.md §6): the 8 neighbours of a cell and "stay", in
//! action order. Core's [`crate::gridworld::GridWorld`] and ibsr-sim's grid task both use
//! this table, so an action index means the same move in both.

/// The 9 moves, in action order: E, NE, N, NW, W, SW, S, SE, stay (`(dx, dy)`, y up).
///
/// ```
/// use ibsr_core::moves::{MOVES, MOVE_NAMES};
/// let north = MOVE_NAMES.iter().position(|&n| n == "N").unwrap();
/// assert_eq!(MOVES[north], (0, 1));
/// ```
pub const MOVES: [(i64, i64); 9] = [
    (1, 0),
    (1, 1),
    (0, 1),
    (-1, 1),
    (-1, 0),
    (-1, -1),
    (0, -1),
    (1, -1),
    (0, 0),
];

/// Names of the moves, in action order.
pub const MOVE_NAMES: [&str; 9] = ["E", "NE", "N", "NW", "W", "SW", "S", "SE", "stay"];

/// The least number of moves from cell `start` to a cell where `is_goal` holds, on a
/// `width × height` grid of cells `[x, y]` where `can_move(cell, (dx, dy))` says whether the
/// move `(dx, dy)` of [`MOVES`] (never "stay") from `cell` can be made (the caller checks
/// that its target is inside the grid and usable). Breadth-first search; `Some(0)` when the
/// start is a goal cell, `None` when no goal cell can be reached.
///
/// ```
/// use ibsr_core::moves::shortest_moves;
/// // An open 4 × 3 grid: diagonal moves make (0, 0) -> (3, 2) three moves.
/// let open = |c: [usize; 2], (dx, dy): (i64, i64)| {
///     let (x, y) = (c[0] as i64 + dx, c[1] as i64 + dy);
///     (0..4).contains(&x) && (0..3).contains(&y)
/// };
/// assert_eq!(shortest_moves(4, 3, [0, 0], |c| c == [3, 2], open), Some(3));
/// assert_eq!(shortest_moves(4, 3, [0, 0], |_| false, open), None);
/// ```
pub fn shortest_moves(
    width: usize,
    height: usize,
    start: [usize; 2],
    is_goal: impl Fn([usize; 2]) -> bool,
    can_move: impl Fn([usize; 2], (i64, i64)) -> bool,
) -> Option<usize> {
    if start[0] >= width || start[1] >= height {
        return None;
    }
    let mut dist = vec![usize::MAX; width * height];
    dist[start[0] + width * start[1]] = 0;
    let mut queue = std::collections::VecDeque::from([start]);
    while let Some(cell) = queue.pop_front() {
        let d = dist[cell[0] + width * cell[1]];
        if is_goal(cell) {
            return Some(d);
        }
        for &(dx, dy) in &MOVES[..8] {
            let (x, y) = (cell[0] as i64 + dx, cell[1] as i64 + dy);
            if x < 0 || y < 0 || x as usize >= width || y as usize >= height {
                continue;
            }
            let next = [x as usize, y as usize];
            let k = next[0] + width * next[1];
            if dist[k] == usize::MAX && can_move(cell, (dx, dy)) {
                dist[k] = d + 1;
                queue.push_back(next);
            }
        }
    }
    None
}
