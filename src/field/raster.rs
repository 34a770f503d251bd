//! The grid over a projected field: its [`Layout`], the free-cell mask (a scanline fill per
//! polygon, then the margin and the stricter rule), snapping points to free cells and dropping
//! the cells no start reaches.
//!
//! Here points are in grid units: `x` along the columns and `y` along the rows from the
//! origin corner, so cell `[row, col]` is the unit square at `(col, row)` and its centre is
//! `(col + 0.5, row + 0.5)`.

use std::collections::VecDeque;

use super::{FieldError, Settings, suggested_cell_size};
use crate::plan::Cell;
use crate::plan::grid::MAX_SIDE;

/// A ring in the plane (east, north metres), closed.
type Ring = Vec<(f64, f64)>;

/// Where the grid lies in the plane.
#[derive(Clone, Debug)]
pub(super) struct Layout {
    pub height: usize,
    pub width: usize,
    pub cell_size_m: f64,
    sin: f64,
    cos: f64,
    /// The origin corner in the turned plane.
    u0: f64,
    v0: f64,
    /// The origin corner in the plane.
    pub origin_east: f64,
    pub origin_north: f64,
}

impl Layout {
    /// The smallest grid of `cell_size_m` cells, turned by `rotation_deg`, that covers the
    /// boundary, centred on it.
    pub(super) fn new(
        boundary: &[Vec<Ring>],
        cell_size_m: f64,
        rotation_deg: f64,
    ) -> Result<Layout, FieldError> {
        let (sin, cos) = rotation_deg.to_radians().sin_cos();
        let (mut u_min, mut u_max, mut v_min, mut v_max) = (
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
        );
        for rings in boundary {
            for &(east, north) in &rings[0] {
                let u = east * cos - north * sin;
                let v = east * sin + north * cos;
                u_min = u_min.min(u);
                u_max = u_max.max(u);
                v_min = v_min.min(v);
                v_max = v_max.max(v);
            }
        }
        let (size_u, size_v) = (u_max - u_min, v_max - v_min);
        // A field a whole number of cells wide gets exactly that many: a thousandth of a cell
        // over (edges straight in longitude and latitude bow by millimetres in the plane)
        // is rounding, not a reason for another row of cells whose centres would then lie
        // on the field's edges.
        let width_f = (size_u / cell_size_m - 1e-3).ceil().max(1.0);
        let height_f = (size_v / cell_size_m - 1e-3).ceil().max(1.0);
        if width_f > MAX_SIDE as f64 || height_f > MAX_SIDE as f64 {
            let longest = width_f.max(height_f);
            return Err(FieldError::GridTooLarge {
                height: height_f as usize,
                width: width_f as usize,
                cells: (height_f * width_f) as usize,
                cell_size_m,
                max_side: MAX_SIDE,
                suggested_cell_size_m: suggested_cell_size(
                    cell_size_m,
                    longest / MAX_SIDE as f64 * 1.01,
                ),
            });
        }
        let (width, height) = (width_f as usize, height_f as usize);
        // Centre the field in its grid: the spare part of a cell goes half to each side.
        let u0 = u_min - 0.5 * (width_f * cell_size_m - size_u);
        let v0 = v_max + 0.5 * (height_f * cell_size_m - size_v);
        Ok(Layout {
            height,
            width,
            cell_size_m,
            sin,
            cos,
            u0,
            v0,
            origin_east: v0 * sin + u0 * cos,
            origin_north: v0 * cos - u0 * sin,
        })
    }

    /// A plane point (east, north) in grid units (x along columns, y along rows).
    pub(super) fn to_grid(&self, (east, north): (f64, f64)) -> (f64, f64) {
        let u = east * self.cos - north * self.sin;
        let v = east * self.sin + north * self.cos;
        (
            (u - self.u0) / self.cell_size_m,
            (self.v0 - v) / self.cell_size_m,
        )
    }

    /// A polygon's rings in grid units.
    pub(super) fn polygon_to_grid(&self, rings: &[Ring]) -> Vec<Ring> {
        rings
            .iter()
            .map(|ring| ring.iter().map(|&p| self.to_grid(p)).collect())
            .collect()
    }
}

/// The free cells, row-major: see the module documentation of `field` for the rule.
/// The polygons are in grid units.
pub(super) fn free_mask(
    layout: &Layout,
    boundary: &[Vec<Ring>],
    no_go: &[Vec<Vec<Ring>>],
    settings: &Settings,
) -> Vec<bool> {
    let (height, width) = (layout.height, layout.width);
    let no_go: Vec<&Vec<Ring>> = no_go.iter().flatten().collect();
    let mut inside = vec![false; height * width];
    for rings in boundary {
        fill(rings, height, width, &mut inside);
    }
    let mut blocked = vec![false; height * width];
    for rings in &no_go {
        fill(rings, height, width, &mut blocked);
    }
    let margin = settings.margin_m / layout.cell_size_m;
    if margin > 0.0 {
        let all_rings = boundary.iter().chain(no_go.iter().copied()).flatten();
        for ring in all_rings {
            for pair in ring.windows(2) {
                mark_capsule(pair[0], pair[1], margin, height, width, &mut blocked);
            }
        }
    }
    if settings.rule == super::Rule::CellClear {
        // Every no-go edge, the field's holes included: a cell it crosses is partly inside.
        let holes = boundary.iter().flat_map(|rings| &rings[1..]);
        for ring in no_go.iter().copied().flatten().chain(holes) {
            for pair in ring.windows(2) {
                mark_touched(pair[0], pair[1], height, width, &mut blocked);
            }
        }
    }
    inside
        .into_iter()
        .zip(blocked)
        .map(|(inside, blocked)| inside && !blocked)
        .collect()
}

/// Marks the cells whose centre lies inside the polygon (even-odd over its rings), by one
/// scanline through each row of centres.
fn fill(rings: &[Ring], height: usize, width: usize, out: &mut [bool]) {
    let mut crossings: Vec<Vec<f64>> = vec![Vec::new(); height];
    for ring in rings {
        for pair in ring.windows(2) {
            let ((x1, y1), (x2, y2)) = (pair[0], pair[1]);
            if y1 == y2 {
                continue;
            }
            let (y_lo, y_hi) = (y1.min(y2), y1.max(y2));
            // Rows whose centre line y = row + 0.5 lies in [y_lo, y_hi): half-open, so a
            // vertex on a centre line counts once where the ring passes through it.
            let first = (y_lo - 0.5).ceil().max(0.0);
            let end = (y_hi - 0.5).ceil().min(height as f64);
            let mut row = first;
            while row < end {
                let y = row + 0.5;
                crossings[row as usize].push(x1 + (y - y1) * (x2 - x1) / (y2 - y1));
                row += 1.0;
            }
        }
    }
    for (row, xs) in crossings.iter_mut().enumerate() {
        xs.sort_by(f64::total_cmp);
        for span in xs.chunks_exact(2) {
            let first = (span[0] - 0.5).ceil().max(0.0) as usize;
            let end = ((span[1] - 0.5).ceil().max(0.0) as usize).min(width);
            for col in first..end {
                out[row * width + col] = true;
            }
        }
    }
}

/// Marks the cells whose centre lies within `radius` of the segment from `a` to `b`: the
/// segment's capsule cut by each row's centre line is one interval.
fn mark_capsule(
    a: (f64, f64),
    b: (f64, f64),
    radius: f64,
    height: usize,
    width: usize,
    out: &mut [bool],
) {
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    let length = dx.hypot(dy);
    let first = (a.1.min(b.1) - radius - 0.5).floor().max(0.0);
    let last = (a.1.max(b.1) + radius - 0.5)
        .ceil()
        .min(height as f64 - 1.0);
    let mut row = first;
    while row <= last {
        let y = row + 0.5;
        let mut lo = f64::INFINITY;
        let mut hi = f64::NEG_INFINITY;
        for end in [a, b] {
            let off = y - end.1;
            if off.abs() <= radius {
                let half = (radius * radius - off * off).sqrt();
                lo = lo.min(end.0 - half);
                hi = hi.max(end.0 + half);
            }
        }
        if length > 0.0 {
            let (ux, uy) = (dx / length, dy / length);
            // Along the segment: 0 <= (x - a.x)·ux + (y - a.y)·uy <= length;
            // across it: |-(x - a.x)·uy + (y - a.y)·ux| <= radius.
            let along = interval(ux, (y - a.1) * uy - a.0 * ux, 0.0, length);
            let across = interval(-uy, (y - a.1) * ux + a.0 * uy, -radius, radius);
            if let (Some(along), Some(across)) = (along, across) {
                let (band_lo, band_hi) = (along.0.max(across.0), along.1.min(across.1));
                if band_lo <= band_hi {
                    lo = lo.min(band_lo);
                    hi = hi.max(band_hi);
                }
            }
        }
        if lo <= hi {
            let first_col = (lo - 0.5).ceil().max(0.0);
            let last_col = (hi - 0.5).floor().min(width as f64 - 1.0);
            let mut col = first_col;
            while col <= last_col {
                out[row as usize * width + col as usize] = true;
                col += 1.0;
            }
        }
        row += 1.0;
    }
}

/// The `x` with `lo <= slope·x + offset <= hi`, or `None`; unbounded for a zero slope.
fn interval(slope: f64, offset: f64, lo: f64, hi: f64) -> Option<(f64, f64)> {
    if slope == 0.0 {
        return (lo..=hi)
            .contains(&offset)
            .then_some((f64::NEG_INFINITY, f64::INFINITY));
    }
    let (p, q) = ((lo - offset) / slope, (hi - offset) / slope);
    Some((p.min(q), p.max(q)))
}

/// Marks every cell the segment from `a` to `b` passes through (or touches).
fn mark_touched(a: (f64, f64), b: (f64, f64), height: usize, width: usize, out: &mut [bool]) {
    let first = a.1.min(b.1).floor().max(0.0);
    let last = a.1.max(b.1).floor().min(height as f64 - 1.0);
    let mut row = first;
    while row <= last {
        // The part of the segment within the row's band [row, row + 1].
        let (y_lo, y_hi) = (row.max(a.1.min(b.1)), (row + 1.0).min(a.1.max(b.1)));
        let x_at = |y: f64| {
            if a.1 == b.1 {
                None
            } else {
                Some(a.0 + (y - a.1) * (b.0 - a.0) / (b.1 - a.1))
            }
        };
        let (x_lo, x_hi) = match (x_at(y_lo), x_at(y_hi)) {
            (Some(p), Some(q)) => (p.min(q), p.max(q)),
            _ => (a.0.min(b.0), a.0.max(b.0)),
        };
        let first_col = x_lo.floor().max(0.0);
        let last_col = x_hi.floor().min(width as f64 - 1.0);
        let mut col = first_col;
        while col <= last_col {
            out[row as usize * width + col as usize] = true;
            col += 1.0;
        }
        row += 1.0;
    }
}

/// Whether a point lies inside the polygon (even-odd over its rings, both in the same units).
pub(super) fn inside(rings: &[Ring], point: (f64, f64)) -> bool {
    let mut odd = false;
    for ring in rings {
        for pair in ring.windows(2) {
            let ((x1, y1), (x2, y2)) = (pair[0], pair[1]);
            if (y1 > point.1) != (y2 > point.1) {
                let x = x1 + (point.1 - y1) * (x2 - x1) / (y2 - y1);
                if point.0 < x {
                    odd = !odd;
                }
            }
        }
    }
    odd
}

/// The distance from a point to the nearest edge of the rings.
pub(super) fn distance_to_rings(rings: &[Ring], point: (f64, f64)) -> f64 {
    rings
        .iter()
        .flat_map(|ring| ring.windows(2))
        .map(|pair| segment_distance(pair[0], pair[1], point))
        .fold(f64::INFINITY, f64::min)
}

fn segment_distance(a: (f64, f64), b: (f64, f64), p: (f64, f64)) -> f64 {
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    let length2 = dx * dx + dy * dy;
    let t = if length2 == 0.0 {
        0.0
    } else {
        (((p.0 - a.0) * dx + (p.1 - a.1) * dy) / length2).clamp(0.0, 1.0)
    };
    (p.0 - a.0 - t * dx).hypot(p.1 - a.1 - t * dy)
}

/// The free cell whose centre is nearest a grid point, other than those `taken`.
pub(super) fn nearest_free(
    layout: &Layout,
    free: &[bool],
    point: (f64, f64),
    taken: &[Cell],
) -> Option<Cell> {
    let (height, width) = (layout.height as isize, layout.width as isize);
    let centre_row = (point.1.floor() as isize).clamp(0, height - 1);
    let centre_col = (point.0.floor() as isize).clamp(0, width - 1);
    let mut best: Option<(f64, Cell)> = None;
    for radius in 0..=height.max(width) {
        // Every cell at Chebyshev distance `radius` has its centre at least `radius - 0.5`
        // from any point of the centre cell... plus how far the point lies outside the grid,
        // which the clamp hides; so only stop once nothing nearer can remain.
        if let Some((distance, _)) = best
            && distance < radius as f64 - 0.5
            && (0.0..=width as f64).contains(&point.0)
            && (0.0..=height as f64).contains(&point.1)
        {
            break;
        }
        let mut consider = |row: isize, col: isize| {
            if row < 0 || col < 0 || row >= height || col >= width {
                return;
            }
            let cell = Cell::new(row as usize, col as usize);
            if !free[cell.row * layout.width + cell.col] || taken.contains(&cell) {
                return;
            }
            let distance = (cell.col as f64 + 0.5 - point.0).hypot(cell.row as f64 + 0.5 - point.1);
            if best.is_none_or(|(d, _)| distance < d) {
                best = Some((distance, cell));
            }
        };
        for d in -radius..=radius {
            consider(centre_row - radius, centre_col + d);
            if radius > 0 {
                consider(centre_row + radius, centre_col + d);
            }
        }
        for d in (-radius + 1)..radius {
            consider(centre_row + d, centre_col - radius);
            consider(centre_row + d, centre_col + radius);
        }
    }
    best.map(|(_, cell)| cell)
}

/// Clears the free cells that no source reaches (up, down, left, right moves) and returns
/// them, row-major.
pub(super) fn drop_unreachable(layout: &Layout, free: &mut [bool], sources: &[Cell]) -> Vec<Cell> {
    let (height, width) = (layout.height, layout.width);
    let mut seen = vec![false; height * width];
    let mut queue: VecDeque<usize> = VecDeque::new();
    for cell in sources {
        let idx = cell.row * width + cell.col;
        if !seen[idx] {
            seen[idx] = true;
            queue.push_back(idx);
        }
    }
    while let Some(idx) = queue.pop_front() {
        let (row, col) = (idx / width, idx % width);
        let mut visit = |next: usize| {
            if free[next] && !seen[next] {
                seen[next] = true;
                queue.push_back(next);
            }
        };
        if row > 0 {
            visit(idx - width);
        }
        if row + 1 < height {
            visit(idx + width);
        }
        if col > 0 {
            visit(idx - 1);
        }
        if col + 1 < width {
            visit(idx + 1);
        }
    }
    let mut dropped = Vec::new();
    for idx in 0..free.len() {
        if free[idx] && !seen[idx] {
            free[idx] = false;
            dropped.push(Cell::new(idx / width, idx % width));
        }
    }
    dropped
}
