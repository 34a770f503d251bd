//! A picture of the plan as SVG, for people: the grid with its obstacles, each UAV's path in
//! its own colour, start markers, epoch ticks with their numbers, waits, and a legend.
//!
//! Needs no georeference: it draws grid cells, row 0 at the top as in the map text.
//! With one, it adds a north arrow (the grid's up is `rotation_deg` clockwise from north, so
//! north points `rotation_deg` anticlockwise from the picture's up) and a scale bar.
//! Overlapping paths are drawn a few pixels apart so each stays visible; a cell a UAV enters
//! more than once gets one label listing its epochs, not labels drawn over each other.
//!
//! A map of more than `max_detailed_cells` cells (see [`DEFAULT_MAX_DETAILED_CELLS`]) is
//! drawn simplified, so the picture's size follows the plan's runs and turns rather than
//! its cells: the cells as runs along each row (one path per kind of cell), no per-cell
//! titles, epoch ticks, epoch numbers or wait rings, every n-th row and column numbered,
//! and small cells. The routes, starts, ends and legend stay; a note says what was left out.

use super::{ExportError, UavCells, route, uav_colour};
use crate::geo::GeoRef;
use crate::plan::{Cell, Grid};
use crate::wire::PlanView;

/// The side of a cell, in pixels.
const CELL_PX: f64 = 48.0;
/// Room for the column and row numbers.
const MARGIN_PX: f64 = 32.0;
/// Room for the title above the grid.
const TITLE_PX: f64 = 28.0;
/// One legend line per UAV below the grid.
const LEGEND_LINE_PX: f64 = 20.0;
/// How to read the marks.
const LEGEND_NOTE: &str = "Numbers along a path are epochs; a ring marks a wait; a circle marks the start, a square the end.";
/// At most this many epoch numbers per UAV; beyond it every n-th epoch is numbered.
const MAX_EPOCH_LABELS: usize = 40;
/// Room for the north arrow and the scale bar below the legend.
const COMPASS_PX: f64 = 56.0;
/// Maps of more cells than this are drawn simplified by default: 200 x 200, whose detailed
/// picture is about 10 MB.
pub const DEFAULT_MAX_DETAILED_CELLS: usize = 40_000;
/// A simplified picture's grid is about this many pixels along its longer side.
const SIMPLIFIED_GRID_PX: f64 = 4096.0;
/// At most about this many row and column numbers along each side of a simplified picture.
const MAX_AXIS_LABELS: usize = 50;

/// How a picture is drawn: the cell size, and whether each cell gets its own marks.
#[derive(Clone, Copy, Debug)]
struct Layout {
    cell_px: f64,
    detailed: bool,
}

impl Layout {
    fn of(grid: &Grid, max_detailed_cells: usize) -> Layout {
        let cells = grid.height() * grid.width();
        if cells <= max_detailed_cells {
            return Layout {
                cell_px: CELL_PX,
                detailed: true,
            };
        }
        let side = grid.height().max(grid.width()).max(1) as f64;
        Layout {
            cell_px: (SIMPLIFIED_GRID_PX / side).floor().clamp(1.0, CELL_PX),
            detailed: false,
        }
    }
}

/// The plan as an SVG document; simplified (see the module's documentation) when the grid
/// has more than `max_detailed_cells` cells.
///
/// # Errors
/// [`ExportError::EmptyPath`] or [`ExportError::OutsideGrid`] when the plan does not fit
/// `grid`.
pub fn plan_svg(
    plan: &PlanView,
    grid: &Grid,
    geo: Option<&GeoRef>,
    max_detailed_cells: usize,
) -> Result<String, ExportError> {
    let paths = super::uav_paths(plan, grid)?;
    let layout = Layout::of(grid, max_detailed_cells);
    let cell_px = layout.cell_px;
    let grid_width = grid.width() as f64 * cell_px;
    let grid_height = grid.height() as f64 * cell_px;
    let legend_top = TITLE_PX + MARGIN_PX + grid_height + 16.0;
    let notes = if layout.detailed { 1.0 } else { 2.0 };
    let compass_top = legend_top + LEGEND_LINE_PX * (paths.len() as f64 + notes);
    let height = compass_top + if geo.is_some() { COMPASS_PX } else { 0.0 };

    let summary = format!(
        "{} UAVs, {} epochs (lower bound {}), {}",
        plan.paths.len(),
        plan.epochs,
        plan.lower_bound,
        if plan.covered {
            "every free cell covered".to_owned()
        } else {
            format!("{:.1}% covered", plan.coverage * 100.0)
        }
    );
    let heading = format!("gaswarm plan: {summary}");
    // Wide enough for the grid and for the longest text line; sans-serif glyphs average about
    // 0.6 of the font size.
    let text_width = (heading.chars().count() as f64 * 0.62 * 15.0)
        .max(LEGEND_NOTE.chars().count() as f64 * 0.6 * 11.0);
    let width = (MARGIN_PX + grid_width + MARGIN_PX / 2.0)
        .max(MARGIN_PX + text_width + MARGIN_PX / 2.0)
        .ceil();

    let mut svg = String::new();
    let mut line = |text: String| {
        svg.push_str(&text);
        svg.push('\n');
    };
    line(format!(
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{width}" height="{height}" viewBox="0 0 {width} {height}" font-family="sans-serif">"#
    ));
    line(format!("<title>{}</title>", escape(&heading)));
    line(format!(
        r#"<rect class="background" x="0" y="0" width="{width}" height="{height}" fill="white"/>"#
    ));
    line(format!(
        r#"<text class="heading" x="{MARGIN_PX}" y="20" font-size="15" font-weight="bold">{}</text>"#,
        escape(&heading)
    ));

    // The grid, shifted below the title and right of the row numbers.
    let (left, top) = (MARGIN_PX, TITLE_PX + MARGIN_PX);
    line(format!(
        r#"<g class="grid" transform="translate({left} {top})">"#
    ));
    let mut visited = vec![false; grid.height() * grid.width()];
    for path in &paths {
        for &cell in &path.cells {
            visited[grid.index(cell)] = true;
        }
    }
    if layout.detailed {
        draw_cells(&mut line, grid, &visited);
    } else {
        draw_runs(&mut line, grid, &visited, cell_px);
    }
    let label_step = |side: usize| {
        if layout.detailed {
            1
        } else {
            side.div_ceil(MAX_AXIS_LABELS).max(1)
        }
    };
    for col in (0..grid.width()).step_by(label_step(grid.width())) {
        line(format!(
            r##"<text class="col-label" x="{x}" y="-8" font-size="11" text-anchor="middle" fill="#555">{col}</text>"##,
            x = (col as f64 + 0.5) * cell_px
        ));
    }
    for row in (0..grid.height()).step_by(label_step(grid.height())) {
        line(format!(
            r##"<text class="row-label" x="-8" y="{y}" font-size="11" text-anchor="end" dominant-baseline="middle" fill="#555">{row}</text>"##,
            y = (row as f64 + 0.5) * cell_px
        ));
    }
    for path in &paths {
        draw_path(&mut line, path, paths.len(), layout);
    }
    line("</g>".to_owned());

    // The legend.
    for (idx, path) in paths.iter().enumerate() {
        let y = legend_top + idx as f64 * LEGEND_LINE_PX;
        let waits: usize = route(&path.cells).iter().map(|w| w.hold_epochs).sum();
        let moves = path
            .cells
            .windows(2)
            .filter(|pair| pair[0] != pair[1])
            .count();
        line(format!(
            r#"<g class="legend uav-{uav}"><rect x="{MARGIN_PX}" y="{box_y}" width="24" height="6" fill="{colour}"/><text x="{text_x}" y="{y}" font-size="12" dominant-baseline="middle">UAV {uav}: start [{row}, {col}], {moves} moves, {waits} epochs waiting</text></g>"#,
            uav = path.uav,
            box_y = y - 3.0,
            colour = uav_colour(path.uav),
            text_x = MARGIN_PX + 32.0,
            row = path.cells[0].row,
            col = path.cells[0].col,
        ));
    }
    line(format!(
        r##"<text class="legend-note" x="{MARGIN_PX}" y="{y}" font-size="11" fill="#555">{LEGEND_NOTE}</text>"##,
        y = legend_top + paths.len() as f64 * LEGEND_LINE_PX
    ));
    if !layout.detailed {
        line(format!(
            r##"<text class="simplified-note" x="{MARGIN_PX}" y="{y}" font-size="11" fill="#555">Simplified: the map has {cells} cells, more than the {max_detailed_cells} drawn in detail; epoch ticks, numbers and waits are left out (the plan JSON and GeoJSON have every epoch).</text>"##,
            y = legend_top + (paths.len() as f64 + 1.0) * LEGEND_LINE_PX,
            cells = grid.height() * grid.width(),
        ));
    }
    if let Some(geo) = geo {
        draw_compass(&mut line, geo, compass_top, grid_width, cell_px);
    }
    line("</svg>".to_owned());
    Ok(svg)
}

/// The north arrow and a scale bar of a round length, about a quarter of the grid's width.
fn draw_compass(
    line: &mut impl FnMut(String),
    geo: &GeoRef,
    top: f64,
    grid_width: f64,
    cell_px: f64,
) {
    let (cx, cy) = (MARGIN_PX + 12.0, top + 26.0);
    line(format!(
        r##"<g class="north-arrow" transform="rotate({angle:.3} {cx} {cy})"><polygon points="{cx},{tip} {left},{base} {cx},{notch} {right},{base}" fill="#333"/><text x="{cx}" y="{label}" font-size="11" font-weight="bold" text-anchor="middle">N</text></g>"##,
        angle = -geo.rotation_deg(),
        tip = cy - 16.0,
        left = cx - 7.0,
        right = cx + 7.0,
        base = cy + 10.0,
        notch = cy + 4.0,
        label = cy - 19.0,
    ));
    let px_per_m = cell_px / geo.cell_size_m();
    let target_m = (grid_width / 4.0).max(cell_px) / px_per_m;
    let magnitude = 10f64.powf(target_m.log10().floor());
    let length_m = [5.0, 2.0, 1.0]
        .iter()
        .map(|step| step * magnitude)
        .find(|&m| m <= target_m)
        .unwrap_or(magnitude);
    let (x0, y) = (MARGIN_PX + 48.0, top + 30.0);
    let x1 = x0 + length_m * px_per_m;
    let text = if length_m >= 1000.0 {
        format!("{} km", length_m / 1000.0)
    } else {
        format!("{length_m} m")
    };
    line(format!(
        r##"<g class="scale-bar"><path d="M{x0:.1},{top_tick:.1} V{y:.1} H{x1:.1} V{top_tick:.1}" fill="none" stroke="#333" stroke-width="2"/><text x="{mid:.1}" y="{label:.1}" font-size="11" text-anchor="middle">{text}</text></g>"##,
        top_tick = y - 6.0,
        mid = (x0 + x1) / 2.0,
        label = y + 14.0,
    ));
}

/// Draws one UAV: its route as a polyline, a tick and number at each epoch it arrives in a
/// new cell and a ring where it waits (when detailed), a start circle and an end square.
fn draw_path(line: &mut impl FnMut(String), path: &UavCells, n_uavs: usize, layout: Layout) {
    let colour = uav_colour(path.uav);
    let cell_px = layout.cell_px;
    // Spread the UAVs' lines across the cell so overlapping legs stay apart.
    let spread = (cell_px * 0.5 / n_uavs.max(1) as f64).min(6.0);
    let offset = (path.uav as f64 - (n_uavs as f64 - 1.0) / 2.0) * spread;
    let centre = |cell: Cell| {
        (
            (cell.col as f64 + 0.5) * cell_px + offset,
            (cell.row as f64 + 0.5) * cell_px + offset,
        )
    };
    let stroke = if layout.detailed { 3.0 } else { 1.0 };
    let waypoints = route(&path.cells);
    line(format!(r#"<g class="uav uav-{}">"#, path.uav));
    if waypoints.len() > 1 {
        let points: Vec<String> = waypoints
            .iter()
            .map(|w| {
                let (x, y) = centre(w.cell);
                format!("{x:.1},{y:.1}")
            })
            .collect();
        line(format!(
            r#"<polyline class="path" points="{}" fill="none" stroke="{colour}" stroke-width="{stroke}" stroke-linejoin="round" stroke-linecap="round" opacity="0.9"/>"#,
            points.join(" ")
        ));
    }
    if layout.detailed {
        draw_epochs(line, path, &waypoints, centre);
    }
    draw_ends(line, path, &waypoints, centre);
    line("</g>".to_owned());
}

/// The tick and number of each epoch a UAV arrives in a new cell, and a ring where it waits.
fn draw_epochs(
    line: &mut impl FnMut(String),
    path: &UavCells,
    waypoints: &[super::Waypoint],
    centre: impl Fn(Cell) -> (f64, f64),
) {
    let colour = uav_colour(path.uav);
    let arrivals: Vec<(usize, Cell)> = path
        .cells
        .iter()
        .enumerate()
        .skip(1)
        .filter(|&(epoch, cell)| *cell != path.cells[epoch - 1])
        .map(|(epoch, &cell)| (epoch, cell))
        .collect();
    let label_every = arrivals.len().div_ceil(MAX_EPOCH_LABELS).max(1);
    // The labelled epochs of each cell, in first-arrival order: a revisited cell gets one
    // label listing its epochs.
    let mut labels: Vec<(Cell, Vec<usize>)> = Vec::new();
    for (idx, &(epoch, cell)) in arrivals.iter().enumerate() {
        let (x, y) = centre(cell);
        line(format!(
            r#"<circle class="tick" cx="{x:.1}" cy="{y:.1}" r="2.5" fill="{colour}"><title>UAV {uav} at [{row}, {col}], epoch {epoch}</title></circle>"#,
            uav = path.uav,
            row = cell.row,
            col = cell.col,
        ));
        if idx % label_every == 0 || idx + 1 == arrivals.len() {
            match labels.iter_mut().find(|(labelled, _)| *labelled == cell) {
                Some((_, epochs)) => epochs.push(epoch),
                None => labels.push((cell, vec![epoch])),
            }
        }
    }
    for (cell, epochs) in &labels {
        let (x, y) = centre(*cell);
        let text: Vec<String> = epochs.iter().map(usize::to_string).collect();
        line(format!(
            r#"<text class="epoch" x="{tx:.1}" y="{ty:.1}" font-size="9" fill="{colour}">{}</text>"#,
            text.join(","),
            tx = x + 3.0,
            ty = y - 3.0,
        ));
    }
    for waypoint in waypoints.iter().filter(|w| w.hold_epochs > 0) {
        let (x, y) = centre(waypoint.cell);
        line(format!(
            r#"<circle class="wait" cx="{x:.1}" cy="{y:.1}" r="7" fill="none" stroke="{colour}" stroke-width="1.5" stroke-dasharray="2 2"><title>UAV {uav} waits {hold} epochs at [{row}, {col}] from epoch {epoch}</title></circle>"#,
            uav = path.uav,
            hold = waypoint.hold_epochs,
            row = waypoint.cell.row,
            col = waypoint.cell.col,
            epoch = waypoint.epoch,
        ));
    }
}

/// A UAV's start circle with its number, and its end square.
fn draw_ends(
    line: &mut impl FnMut(String),
    path: &UavCells,
    waypoints: &[super::Waypoint],
    centre: impl Fn(Cell) -> (f64, f64),
) {
    let colour = uav_colour(path.uav);
    let end = waypoints[waypoints.len() - 1].cell;
    if waypoints.len() > 1 {
        let (x, y) = centre(end);
        line(format!(
            r#"<rect class="end" x="{x:.1}" y="{y:.1}" width="9" height="9" fill="{colour}" stroke="white" transform="translate(-4.5 -4.5)"><title>UAV {uav} ends at [{row}, {col}]</title></rect>"#,
            uav = path.uav,
            row = end.row,
            col = end.col,
        ));
    }
    let (x, y) = centre(path.cells[0]);
    line(format!(
        r#"<circle class="start" cx="{x:.1}" cy="{y:.1}" r="9" fill="{colour}" stroke="white" stroke-width="1.5"><title>UAV {uav} starts at [{row}, {col}]</title></circle>"#,
        uav = path.uav,
        row = path.cells[0].row,
        col = path.cells[0].col,
    ));
    line(format!(
        r#"<text class="start-label" x="{x:.1}" y="{y:.1}" font-size="10" font-weight="bold" fill="white" text-anchor="middle" dominant-baseline="central">{}</text>"#,
        path.uav
    ));
}

/// Every cell as its own square with a title: for maps drawn in detail.
fn draw_cells(line: &mut impl FnMut(String), grid: &Grid, visited: &[bool]) {
    for row in 0..grid.height() {
        for col in 0..grid.width() {
            let cell = Cell::new(row, col);
            let (class, fill) = cell_kind(grid, visited, cell);
            line(format!(
                r##"<rect class="{class}" x="{x}" y="{y}" width="{CELL_PX}" height="{CELL_PX}" fill="{fill}" stroke="#c8c8c8"><title>[{row}, {col}] {class}</title></rect>"##,
                x = col as f64 * CELL_PX,
                y = row as f64 * CELL_PX,
            ));
        }
    }
}

/// The cells as runs of one kind along each row, one `path` per kind: for large maps, so
/// the drawing grows with the runs, at most about twice the free cells plus the rows.
fn draw_runs(line: &mut impl FnMut(String), grid: &Grid, visited: &[bool], cell_px: f64) {
    let kinds = [
        ("obstacle", "#404040"),
        ("free", "#ffffff"),
        ("unvisited", "#fdd0a2"),
    ];
    let mut shapes: Vec<String> = vec![String::new(); kinds.len()];
    for row in 0..grid.height() {
        let mut col = 0;
        while col < grid.width() {
            let kind = cell_kind(grid, visited, Cell::new(row, col));
            let start = col;
            while col < grid.width() && cell_kind(grid, visited, Cell::new(row, col)) == kind {
                col += 1;
            }
            let idx = kinds.iter().position(|k| *k == kind).unwrap_or(0);
            shapes[idx].push_str(&format!(
                "M{x},{y}h{w}v{cell_px}h-{w}z",
                x = start as f64 * cell_px,
                y = row as f64 * cell_px,
                w = (col - start) as f64 * cell_px,
            ));
        }
    }
    for ((class, fill), d) in kinds.iter().zip(shapes) {
        if !d.is_empty() {
            line(format!(r#"<path class="{class}" d="{d}" fill="{fill}"/>"#));
        }
    }
    line(format!(
        r##"<rect class="grid-outline" x="0" y="0" width="{w}" height="{h}" fill="none" stroke="#c8c8c8"/>"##,
        w = grid.width() as f64 * cell_px,
        h = grid.height() as f64 * cell_px,
    ));
}

/// A cell's class and fill: an obstacle, a free cell some UAV visits, or one none visits.
fn cell_kind(grid: &Grid, visited: &[bool], cell: Cell) -> (&'static str, &'static str) {
    if !grid.is_free(cell) {
        ("obstacle", "#404040")
    } else if visited[grid.index(cell)] {
        ("free", "#ffffff")
    } else {
        ("unvisited", "#fdd0a2")
    }
}

/// Escapes text for XML content and attributes.
fn escape(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for c in text.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            _ => out.push(c),
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::export::tests::{fixture, plan_view};

    /// Parses the SVG and counts elements of `class` (the first class word).
    fn count(svg: &str, class: &str) -> usize {
        let document = roxmltree::Document::parse(svg).unwrap();
        document
            .descendants()
            .filter(|node| {
                node.attribute("class")
                    .is_some_and(|value| value.split(' ').next() == Some(class))
            })
            .count()
    }

    #[test]
    fn draws_the_map_paths_starts_and_epochs() {
        let (grid, plan) = fixture();
        let svg = plan_svg(&plan, &grid, None, DEFAULT_MAX_DETAILED_CELLS).unwrap();
        let document = roxmltree::Document::parse(&svg).unwrap();
        let root = document.root_element();
        assert_eq!(root.tag_name().name(), "svg");
        assert_eq!(
            root.tag_name().namespace(),
            Some("http://www.w3.org/2000/svg")
        );
        assert!(root.attribute("viewBox").is_some());
        assert_eq!(count(&svg, "obstacle"), 1);
        assert_eq!(count(&svg, "free"), 7);
        assert_eq!(count(&svg, "unvisited"), 4);
        // UAV 1 never moves: no line, but a start marker.
        assert_eq!(count(&svg, "path"), 1);
        assert_eq!(count(&svg, "start"), 2);
        assert_eq!(count(&svg, "end"), 1);
        // UAV 0 arrives in a new cell at epochs 1..=5.
        assert_eq!(count(&svg, "tick"), 5);
        assert_eq!(count(&svg, "epoch"), 5);
        assert_eq!(count(&svg, "wait"), 0);
        assert_eq!(count(&svg, "col-label"), 4);
        assert_eq!(count(&svg, "row-label"), 3);
        assert_eq!(count(&svg, "legend"), 2);
        assert!(svg.contains("<title>gaswarm plan: 2 UAVs, 6 epochs"));
        assert!(svg.contains(uav_colour(0)) && svg.contains(uav_colour(1)));
    }

    #[test]
    fn marks_waits() {
        let grid = Grid::parse(crate::export::tests::MAP).unwrap();
        let plan = plan_view(&[&[[0, 0], [0, 1], [0, 1], [0, 2]]]);
        let svg = plan_svg(&plan, &grid, None, DEFAULT_MAX_DETAILED_CELLS).unwrap();
        assert_eq!(count(&svg, "wait"), 1);
        assert!(svg.contains("waits 1 epochs at [0, 1] from epoch 1"));
    }

    #[test]
    fn numbers_only_some_epochs_on_long_paths() {
        let row = ".".repeat(100);
        let grid = Grid::parse(&row).unwrap();
        let cells: Vec<[usize; 2]> = (0..100).map(|col| [0, col]).collect();
        let plan = plan_view(&[&cells]);
        let svg = plan_svg(&plan, &grid, None, DEFAULT_MAX_DETAILED_CELLS).unwrap();
        assert_eq!(count(&svg, "tick"), 99);
        let labels = count(&svg, "epoch");
        assert!(
            (MAX_EPOCH_LABELS / 2..=MAX_EPOCH_LABELS + 1).contains(&labels),
            "{labels}"
        );
    }

    #[test]
    fn a_revisited_cell_gets_one_label_and_geo_adds_north_and_scale() {
        let grid = Grid::parse(crate::export::tests::MAP).unwrap();
        let plan = plan_view(&[&[[0, 0], [0, 1], [0, 2], [0, 1], [0, 0]]]);
        let svg = plan_svg(&plan, &grid, None, DEFAULT_MAX_DETAILED_CELLS).unwrap();
        assert!(svg.contains(">1,3</text>"), "{svg}");
        assert_eq!(count(&svg, "north-arrow"), 0);
        let geo = crate::export::tests::geo(30.0);
        let svg = plan_svg(&plan, &grid, Some(&geo), DEFAULT_MAX_DETAILED_CELLS).unwrap();
        roxmltree::Document::parse(&svg).unwrap();
        assert_eq!(count(&svg, "north-arrow"), 1);
        assert!(svg.contains("rotate(-30.000"), "{svg}");
        // A 4-cell-wide grid of 10 m cells: a quarter is 10 m.
        assert!(svg.contains(">10 m</text>"), "{svg}");
    }

    #[test]
    fn a_map_past_the_detail_cap_is_drawn_as_runs_without_per_cell_marks() {
        // 300 x 300 with a wall down the middle but for one gap; one UAV snakes through the
        // left half row by row, so the right half is unvisited.
        let side = 300;
        let rows: Vec<String> = (0..side)
            .map(|row| {
                (0..side)
                    .map(|col| {
                        if col == side / 2 && row != 0 {
                            '#'
                        } else {
                            '.'
                        }
                    })
                    .collect()
            })
            .collect();
        let grid = Grid::parse(&rows.join("\n")).unwrap();
        let cells: Vec<[usize; 2]> = (0..side)
            .flat_map(|row| {
                let cols: Vec<usize> = if row % 2 == 0 {
                    (0..side / 2).collect()
                } else {
                    (0..side / 2).rev().collect()
                };
                cols.into_iter().map(move |col| [row, col])
            })
            .collect();
        let plan = plan_view(&[&cells]);
        let geo = crate::export::tests::geo(0.0);
        let simple = plan_svg(&plan, &grid, Some(&geo), DEFAULT_MAX_DETAILED_CELLS).unwrap();
        roxmltree::Document::parse(&simple).unwrap();
        assert_eq!(count(&simple, "simplified-note"), 1);
        assert!(simple.contains("the map has 90000 cells, more than the 40000"));
        // One path per kind of cell, no squares per cell, no ticks, numbers or waits.
        assert_eq!(count(&simple, "obstacle"), 1);
        assert_eq!(count(&simple, "free"), 1);
        assert_eq!(count(&simple, "unvisited"), 1);
        assert_eq!(count(&simple, "tick") + count(&simple, "epoch"), 0);
        assert_eq!(count(&simple, "path"), 1);
        assert_eq!(count(&simple, "start") + count(&simple, "end"), 2);
        assert_eq!(
            count(&simple, "north-arrow") + count(&simple, "scale-bar"),
            2
        );
        // Every sixth row and column numbered: at most about 50 per side.
        assert_eq!(count(&simple, "col-label"), 50);
        assert_eq!(count(&simple, "row-label"), 50);
        // The same plan in detail is many times larger.
        let detailed = plan_svg(&plan, &grid, Some(&geo), side * side).unwrap();
        assert_eq!(count(&detailed, "simplified-note"), 0);
        assert_eq!(count(&detailed, "free"), side * side / 2);
        println!(
            "300 x 300: detailed {} bytes, simplified {} bytes",
            detailed.len(),
            simple.len()
        );
        assert!(simple.len() * 10 < detailed.len());
    }

    #[test]
    fn escapes_text() {
        assert_eq!(escape(r#"a<b>&"c""#), "a&lt;b&gt;&amp;&quot;c&quot;");
    }
}
