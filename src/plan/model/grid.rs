//! The cell grid: free cells and obstacles, the map-text parser and its errors.
//!
//! No I/O here: the parser takes text, callers read files.

use std::fmt;

/// The largest accepted height and width of a map, in cells.
pub const MAX_SIDE: usize = 1024;

/// One grid cell, `[row, col]`, row 0 being the first grid line.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct Cell {
    pub row: usize,
    pub col: usize,
}

impl Cell {
    pub const fn new(row: usize, col: usize) -> Self {
        Self { row, col }
    }

    /// Manhattan distance between two cells.
    pub(crate) fn manhattan(self, other: Cell) -> usize {
        self.row.abs_diff(other.row) + self.col.abs_diff(other.col)
    }

    /// Checkerboard colour: 0 or 1.
    pub fn colour(self) -> usize {
        (self.row + self.col) % 2
    }
}

impl fmt::Display for Cell {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "[{}, {}]", self.row, self.col)
    }
}

/// What is wrong with a map text.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum ParseErrorKind {
    #[error("unknown character {0:?} (use '.' for free and '#' for obstacle)")]
    UnknownChar(char),
    #[error("ragged row: {found} cells where the first row has {expected}")]
    Ragged { expected: usize, found: usize },
    #[error("the map is empty: it has no grid row")]
    Empty,
    #[error("the map has no free cell")]
    NoFreeCell,
    #[error("the map is {height} x {width}; at most {max} x {max} is accepted", max = MAX_SIDE)]
    TooLarge { height: usize, width: usize },
}

/// A map parse or validation error: where it is (1-based line and column) and what is wrong.
///
/// For maps given as rows (JSON), `line` is the 1-based row number.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("line {line}, column {column}: {kind}")]
pub struct ParseError {
    pub line: usize,
    pub column: usize,
    pub kind: ParseErrorKind,
}

/// The four moves, in the order used everywhere: up, down, left, right.
const DIRECTIONS: [(isize, isize); 4] = [(-1, 0), (1, 0), (0, -1), (0, 1)];

/// A rectangular grid of free cells and obstacles.
///
/// Invariants: `1 <= height, width <= MAX_SIDE` and at least one cell is free.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Grid {
    height: usize,
    width: usize,
    /// Row-major; `true` for a free cell.
    free: Vec<bool>,
}

impl Grid {
    /// Parses a map text: one grid row per line, `.` free, `#` obstacle,
    /// lines starting with `;` are comments, a trailing `\r` is tolerated,
    /// and blank lines after the last row are ignored.
    ///
    /// # Errors
    /// A [`ParseError`] naming the line, column and fault.
    pub fn parse(text: &str) -> Result<Grid, ParseError> {
        let mut rows = Vec::new();
        for (line_idx, line) in text.split('\n').enumerate() {
            let line = line.strip_suffix('\r').unwrap_or(line);
            if line.starts_with(';') {
                continue;
            }
            rows.push((line_idx + 1, line));
        }
        while rows.last().is_some_and(|(_, line)| line.trim().is_empty()) {
            rows.pop();
        }
        Self::build(&rows)
    }

    /// Builds a grid from rows of `.` and `#` (the JSON form); row `i` is reported as line `i + 1`.
    ///
    /// # Errors
    /// A [`ParseError`] naming the row, column and fault.
    pub fn from_rows<S: AsRef<str>>(rows: &[S]) -> Result<Grid, ParseError> {
        let rows: Vec<(usize, &str)> = rows
            .iter()
            .enumerate()
            .map(|(idx, row)| (idx + 1, row.as_ref()))
            .collect();
        Self::build(&rows)
    }

    /// Builds a grid from a free-cell mask (row-major).
    ///
    /// # Errors
    /// The same size and no-free-cell errors as [`Grid::parse`], at line 1, column 1.
    pub fn from_mask(height: usize, width: usize, free: Vec<bool>) -> Result<Grid, ParseError> {
        assert_eq!(
            free.len(),
            height * width,
            "mask size must be height * width"
        );
        let at_start = |kind| ParseError {
            line: 1,
            column: 1,
            kind,
        };
        if height == 0 || width == 0 {
            return Err(at_start(ParseErrorKind::Empty));
        }
        if height > MAX_SIDE || width > MAX_SIDE {
            return Err(at_start(ParseErrorKind::TooLarge { height, width }));
        }
        if !free.iter().any(|&is_free| is_free) {
            return Err(at_start(ParseErrorKind::NoFreeCell));
        }
        Ok(Grid {
            height,
            width,
            free,
        })
    }

    fn build(rows: &[(usize, &str)]) -> Result<Grid, ParseError> {
        let Some(&(first_line, first_row)) = rows.first() else {
            return Err(ParseError {
                line: 1,
                column: 1,
                kind: ParseErrorKind::Empty,
            });
        };
        let width = first_row.chars().count();
        if width == 0 {
            return Err(ParseError {
                line: first_line,
                column: 1,
                kind: ParseErrorKind::Empty,
            });
        }
        if rows.len() > MAX_SIDE || width > MAX_SIDE {
            return Err(ParseError {
                line: first_line,
                column: 1,
                kind: ParseErrorKind::TooLarge {
                    height: rows.len(),
                    width,
                },
            });
        }
        let mut free = Vec::with_capacity(rows.len() * width);
        for &(line, row) in rows {
            let mut found = 0;
            for (col_idx, ch) in row.chars().enumerate() {
                match ch {
                    '.' => free.push(true),
                    '#' => free.push(false),
                    other => {
                        return Err(ParseError {
                            line,
                            column: col_idx + 1,
                            kind: ParseErrorKind::UnknownChar(other),
                        });
                    }
                }
                found += 1;
                if found > width {
                    break;
                }
            }
            if found != width {
                return Err(ParseError {
                    line,
                    column: found.min(width) + 1,
                    kind: ParseErrorKind::Ragged {
                        expected: width,
                        found: row.chars().count(),
                    },
                });
            }
        }
        if !free.iter().any(|&is_free| is_free) {
            return Err(ParseError {
                line: first_line,
                column: 1,
                kind: ParseErrorKind::NoFreeCell,
            });
        }
        Ok(Grid {
            height: rows.len(),
            width,
            free,
        })
    }

    pub fn height(&self) -> usize {
        self.height
    }

    pub fn width(&self) -> usize {
        self.width
    }

    /// Whether `cell` is inside the grid.
    pub fn contains(&self, cell: Cell) -> bool {
        cell.row < self.height && cell.col < self.width
    }

    /// Whether `cell` is inside the grid and free.
    pub fn is_free(&self, cell: Cell) -> bool {
        self.contains(cell) && self.free[cell.row * self.width + cell.col]
    }

    /// Row-major index of a cell inside the grid.
    pub fn index(&self, cell: Cell) -> usize {
        debug_assert!(self.contains(cell));
        cell.row * self.width + cell.col
    }

    /// The cell at a row-major index.
    pub fn cell(&self, index: usize) -> Cell {
        Cell::new(index / self.width, index % self.width)
    }

    /// Number of free cells.
    pub fn n_free(&self) -> usize {
        self.free.iter().filter(|&&is_free| is_free).count()
    }

    /// Free cells in row-major order.
    pub fn free_cells(&self) -> impl Iterator<Item = Cell> + '_ {
        (0..self.free.len())
            .filter(|&idx| self.free[idx])
            .map(|idx| self.cell(idx))
    }

    /// Free neighbours of a cell in the order up, down, left, right.
    pub(crate) fn neighbours(&self, cell: Cell) -> impl Iterator<Item = Cell> + '_ {
        DIRECTIONS.iter().filter_map(move |&(d_row, d_col)| {
            let row = cell.row.checked_add_signed(d_row)?;
            let col = cell.col.checked_add_signed(d_col)?;
            let next = Cell::new(row, col);
            self.is_free(next).then_some(next)
        })
    }

    /// The map text (rows of `.` and `#`, one per line), without comments.
    pub fn to_text(&self) -> String {
        let mut text = String::with_capacity((self.width + 1) * self.height);
        for row in self.rows() {
            text.push_str(&row);
            text.push('\n');
        }
        text
    }

    /// The rows as strings of `.` and `#`.
    pub fn rows(&self) -> Vec<String> {
        self.free
            .chunks(self.width)
            .map(|row| row.iter().map(|&f| if f { '.' } else { '#' }).collect())
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn check_err(text: &str, line: usize, column: usize, kind: ParseErrorKind) {
        let err = Grid::parse(text).unwrap_err();
        assert_eq!(err, ParseError { line, column, kind }, "for {text:?}");
    }

    #[test]
    fn parses_comments_crlf_and_trailing_blank_lines() {
        let grid = Grid::parse("; a comment\r\n..#\r\n...\r\n\n").unwrap();
        assert_eq!((grid.height(), grid.width(), grid.n_free()), (2, 3, 5));
        assert!(!grid.is_free(Cell::new(0, 2)));
        assert!(grid.is_free(Cell::new(1, 2)));
        assert!(!grid.is_free(Cell::new(2, 0)));
        assert_eq!(grid.to_text(), "..#\n...\n");
    }

    #[test]
    fn parse_errors_name_line_and_column() {
        check_err("; c\n..\n.x\n", 3, 2, ParseErrorKind::UnknownChar('x'));
        check_err(
            "...\n..\n",
            2,
            3,
            ParseErrorKind::Ragged {
                expected: 3,
                found: 2,
            },
        );
        check_err(
            "..\n...\n",
            2,
            3,
            ParseErrorKind::Ragged {
                expected: 2,
                found: 3,
            },
        );
        check_err("; only comments\n", 1, 1, ParseErrorKind::Empty);
        check_err("", 1, 1, ParseErrorKind::Empty);
        check_err("##\n##\n", 1, 1, ParseErrorKind::NoFreeCell);
        check_err(
            "..\n\n..\n",
            2,
            1,
            ParseErrorKind::Ragged {
                expected: 2,
                found: 0,
            },
        );
        let wide = ".".repeat(MAX_SIDE + 1);
        check_err(
            &wide,
            1,
            1,
            ParseErrorKind::TooLarge {
                height: 1,
                width: MAX_SIDE + 1,
            },
        );
    }

    #[test]
    fn error_message_is_readable() {
        let err = Grid::parse("..\n.?\n").unwrap_err();
        assert_eq!(
            err.to_string(),
            "line 2, column 2: unknown character '?' (use '.' for free and '#' for obstacle)"
        );
    }

    #[test]
    fn neighbours_are_up_down_left_right_and_skip_obstacles() {
        let grid = Grid::parse("...\n.#.\n...\n").unwrap();
        let around = |r, c| grid.neighbours(Cell::new(r, c)).collect::<Vec<_>>();
        assert_eq!(around(0, 1), vec![Cell::new(0, 0), Cell::new(0, 2)]);
        assert_eq!(around(0, 0), vec![Cell::new(1, 0), Cell::new(0, 1)]);
        assert_eq!(around(1, 0), vec![Cell::new(0, 0), Cell::new(2, 0)]);
    }
}
