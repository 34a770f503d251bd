//! Any bytes into the map parser: an error is fine, a panic is a bug.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(text) = std::str::from_utf8(data)
        && let Ok(grid) = gaswarm::plan::Grid::parse(text)
    {
        assert!(grid.n_free() >= 1);
        assert!(grid.n_free() <= grid.height() * grid.width());
    }
});
