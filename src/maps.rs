//! The built-in maps: the paper's six maps from `maps/`, compiled into the binary so the
//! service and the CLI work from any directory.

use crate::plan::{Grid, ParseError};

/// A built-in map: its name and its file text (comments included).
#[derive(Clone, Copy, Debug)]
pub struct BuiltinMap {
    pub name: &'static str,
    pub text: &'static str,
    /// Proven optimal epochs for 1..=4 UAVs at the default starts under the paper's rules
    /// (`None`: no plan covers the map), from an exact solver.
    pub paper_optimum: [Option<u32>; 4],
    /// The same without the no-re-entry rule (revisits allowed).
    pub revisit_optimum: [u32; 4],
}

pub const BUILTIN: [BuiltinMap; 6] = [
    BuiltinMap {
        name: "map1",
        text: include_str!("../maps/map1.txt"),
        paper_optimum: [Some(48), Some(24), Some(16), Some(12)],
        revisit_optimum: [48, 24, 16, 12],
    },
    BuiltinMap {
        name: "map2",
        text: include_str!("../maps/map2.txt"),
        paper_optimum: [None, Some(13), Some(9), Some(7)],
        revisit_optimum: [23, 11, 7, 5],
    },
    BuiltinMap {
        name: "map3",
        text: include_str!("../maps/map3.txt"),
        paper_optimum: [None, Some(13), Some(9), Some(6)],
        revisit_optimum: [31, 13, 9, 6],
    },
    BuiltinMap {
        name: "map4",
        text: include_str!("../maps/map4.txt"),
        paper_optimum: [None, Some(21), Some(15), Some(11)],
        revisit_optimum: [41, 19, 13, 10],
    },
    BuiltinMap {
        name: "map5",
        text: include_str!("../maps/map5.txt"),
        paper_optimum: [None, None, Some(23), Some(15)],
        revisit_optimum: [57, 29, 19, 14],
    },
    BuiltinMap {
        name: "map6",
        text: include_str!("../maps/map6.txt"),
        paper_optimum: [None, None, None, Some(15)],
        revisit_optimum: [63, 33, 21, 15],
    },
];

/// Finds a built-in map by name.
pub fn builtin(name: &str) -> Option<BuiltinMap> {
    BUILTIN.into_iter().find(|map| map.name == name)
}

impl BuiltinMap {
    /// The parsed grid.
    ///
    /// # Errors
    /// Never for the shipped maps (a test parses them all).
    pub fn grid(&self) -> Result<Grid, ParseError> {
        Grid::parse(self.text)
    }

    /// The comment lines, without their `;`.
    pub fn description(&self) -> String {
        self.text
            .lines()
            .filter_map(|line| line.strip_prefix(';'))
            .map(str::trim)
            .collect::<Vec<_>>()
            .join(" ")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_paper_maps_have_the_paper_sizes() {
        let sizes: Vec<(usize, usize, usize)> = BUILTIN
            .iter()
            .map(|map| {
                let grid = map.grid().unwrap();
                (grid.height(), grid.width(), grid.n_free())
            })
            .collect();
        assert_eq!(
            sizes,
            vec![
                (7, 7, 49),
                (5, 5, 21),
                (6, 6, 28),
                (7, 7, 39),
                (8, 8, 51),
                (9, 9, 60)
            ]
        );
        assert!(builtin("map6").unwrap().description().contains("9x9"));
        assert!(builtin("map7").is_none());
    }
}
