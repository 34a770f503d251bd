//! Writes every export of a plan into a folder: the I/O behind `gaswarm plan --export DIR`.

use std::path::{Path, PathBuf};

use super::mission::FlownPlan;
use super::{ExportError, geojson, kml, qgc, svg, wpl};
use crate::flight::Flight;

/// Why the exports could not be written.
#[derive(Debug, thiserror::Error)]
pub enum WriteError {
    #[error("cannot write {}: {source}", path.display())]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error(transparent)]
    Export(#[from] ExportError),
}

/// The file name of the SVG picture.
pub const SVG_FILE: &str = "plan.svg";
/// The file name of the GeoJSON FeatureCollection.
pub const GEOJSON_FILE: &str = "plan.geojson";
/// The file name of the KML document.
pub const KML_FILE: &str = "plan.kml";

/// The name of UAV `uav`'s files without extension: `uav-N`, or `uav-N-NAME` when the
/// mission names its vehicle.
pub fn uav_stem(flight: &Flight, uav: usize) -> String {
    match flight.vehicle(uav).and_then(|v| v.name.as_deref()) {
        Some(name) => format!("uav-{uav}-{name}"),
        None => format!("uav-{uav}"),
    }
}

/// The file name of UAV `uav`'s QGroundControl plan.
pub fn plan_file(flight: &Flight, uav: usize) -> String {
    format!("{}.plan", uav_stem(flight, uav))
}

/// The file name of UAV `uav`'s `QGC WPL 110` waypoints.
pub fn waypoints_file(flight: &Flight, uav: usize) -> String {
    format!("{}.waypoints", uav_stem(flight, uav))
}

/// Writes `plan.svg` into `dir` (created if missing) and, with `geo`, also `plan.geojson`,
/// `plan.kml`, `uav-N.plan` and `uav-N.waypoints` for each UAV N; returns the paths written, in that
/// order. Every document is made before the first file is written, so a plan that does not fit
/// the grid leaves the folder untouched.
///
/// # Errors
/// [`WriteError::Export`] when the plan does not fit `grid`; [`WriteError::Io`] naming the
/// file or folder that could not be written.
pub fn write_all(dir: &Path, flown: &FlownPlan<'_>) -> Result<Vec<PathBuf>, WriteError> {
    let (plan, grid, geo) = (flown.plan, flown.grid, flown.geo);
    let mut documents = vec![(
        SVG_FILE.to_owned(),
        svg::plan_svg(plan, grid, geo, svg::DEFAULT_MAX_DETAILED_CELLS)?,
    )];
    if geo.is_some() {
        documents.push((GEOJSON_FILE.to_owned(), geojson::feature_collection(flown)?));
        documents.push((KML_FILE.to_owned(), kml::plan_kml(flown)?));
        for path in &plan.paths {
            documents.push((
                plan_file(flown.flight, path.uav),
                qgc::mission_plan(flown, path.uav)?,
            ));
            documents.push((
                waypoints_file(flown.flight, path.uav),
                wpl::waypoints(flown, path.uav)?,
            ));
        }
    }
    std::fs::create_dir_all(dir).map_err(|source| WriteError::Io {
        path: dir.to_owned(),
        source,
    })?;
    documents
        .into_iter()
        .map(|(name, body)| {
            let path = dir.join(name);
            std::fs::write(&path, body).map_err(|source| WriteError::Io {
                path: path.clone(),
                source,
            })?;
            Ok(path)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::export::tests::{fixture, flown, geo, plan_view};

    fn temp_dir(name: &str) -> PathBuf {
        let dir =
            std::env::temp_dir().join(format!("gaswarm-export-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        dir
    }

    fn names(paths: &[PathBuf]) -> Vec<String> {
        paths
            .iter()
            .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
            .collect()
    }

    #[test]
    fn writes_svg_only_without_geo_and_everything_with_it() {
        let (grid, plan) = fixture();
        let dir = temp_dir("all");
        let flight = Flight::default();
        let written = write_all(&dir, &flown(&plan, &grid, None, &flight)).unwrap();
        assert_eq!(names(&written), ["plan.svg"]);
        let geo = geo(0.0);
        let written =
            write_all(&dir.join("geo"), &flown(&plan, &grid, Some(&geo), &flight)).unwrap();
        assert_eq!(
            names(&written),
            [
                "plan.svg",
                "plan.geojson",
                "plan.kml",
                "uav-0.plan",
                "uav-0.waypoints",
                "uav-1.plan",
                "uav-1.waypoints"
            ]
        );
        for path in &written {
            assert!(!std::fs::read_to_string(path).unwrap().is_empty());
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_bad_plan_writes_nothing() {
        let (grid, _) = fixture();
        let dir = temp_dir("bad");
        let plan = plan_view(&[&[[9, 9]]]);
        let (flight, geo) = (Flight::default(), geo(0.0));
        let err = write_all(&dir, &flown(&plan, &grid, Some(&geo), &flight)).unwrap_err();
        assert!(matches!(
            err,
            WriteError::Export(ExportError::OutsideGrid { .. })
        ));
        assert!(!dir.exists());
    }

    #[test]
    fn names_the_file_it_cannot_write() {
        let (grid, plan) = fixture();
        let dir = temp_dir("blocked");
        std::fs::write(&dir, "a file, not a folder").unwrap();
        let flight = Flight::default();
        let err = write_all(&dir, &flown(&plan, &grid, None, &flight)).unwrap_err();
        assert!(
            err.to_string()
                .starts_with(&format!("cannot write {}", dir.display()))
        );
        std::fs::remove_file(&dir).unwrap();
    }
}
