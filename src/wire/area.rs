//! The mission's `"field"` and `"launch"`: a survey area on the Earth ([`FieldSpec`]) as
//! GeoJSON or KML, and launch points; `POST /v1/fields/preview`'s request and answer; and the
//! report of what the field became ([`FieldReportView`]).
//!
//! The GeoJSON is read by the `geojson` crate and the KML by `field::kml`; the rasterising is
//! `crate::field`'s. Faults become [`InputError`]s at `field.boundary`, `field.no_go[i]`,
//! `field.kml`, `field.<setting>` or `launch[i]`.

use serde::{Deserialize, Serialize};

use super::field::{FieldPath, InputError};
use super::geo::{GeoView, LatLonView};
use super::plan::{CellView, cell_view};
use super::request::{CreateJobRequest, PlanInput, present};
use crate::field::{self, FieldError, Layer, Polygon, Rasterised, Rotation, Rule, Shape};
use crate::flight::{DEFAULT_ALTITUDE_M, DEFAULT_SPEED_M_S, Flight};
use crate::geo::{GeoRef, LatLon};
use crate::plan::{Cell, Grid};

/// A field: its boundary (GeoJSON or KML), no-go zones, and how to lay cells over it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FieldSpec {
    /// A GeoJSON Polygon or MultiPolygon, bare, in a Feature or in a FeatureCollection;
    /// holes are no-go zones.
    #[serde(
        default,
        deserialize_with = "present",
        skip_serializing_if = "Option::is_none"
    )]
    pub boundary: Option<serde_json::Value>,
    /// The same field as a KML document, in place of `boundary`.
    #[serde(
        default,
        deserialize_with = "present",
        skip_serializing_if = "Option::is_none"
    )]
    pub kml: Option<String>,
    /// More GeoJSON polygons to keep out of.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub no_go: Vec<serde_json::Value>,
    /// Keep-out distance from every edge of the field and of the no-go zones, in metres.
    #[serde(
        default,
        deserialize_with = "present",
        skip_serializing_if = "Option::is_none"
    )]
    pub margin_m: Option<f64>,
    /// The side of a cell, in metres.
    pub cell_size_m: f64,
    /// The grid's rotation in degrees, or `"auto"`; default 0.
    #[serde(
        default,
        deserialize_with = "present",
        skip_serializing_if = "Option::is_none"
    )]
    pub rotation_deg: Option<RotationView>,
    /// Which cells are free: `centre` (the default) or `cell_clear`.
    #[serde(
        default,
        deserialize_with = "present",
        skip_serializing_if = "Option::is_none"
    )]
    pub rule: Option<RuleView>,
    #[serde(
        default,
        deserialize_with = "present",
        skip_serializing_if = "Option::is_none"
    )]
    pub altitude_m: Option<f64>,
    #[serde(
        default,
        deserialize_with = "present",
        skip_serializing_if = "Option::is_none"
    )]
    pub speed_m_s: Option<f64>,
}

/// A rotation: degrees, or `"auto"`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum RotationView {
    Degrees(f64),
    Auto(AutoView),
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum AutoView {
    Auto,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RuleView {
    Centre,
    CellClear,
}

/// What a field became on its grid; written by the server into an accepted job's request
/// (`derived`) and answered by the preview.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FieldReportView {
    /// The grid's rotation, given or chosen by `"auto"`.
    pub rotation_deg: f64,
    pub height: usize,
    pub width: usize,
    pub free_cells: usize,
    /// Free cells that no launch cell can reach, dropped from the grid.
    pub dropped: DroppedView,
}

/// Cells cut off from every launch point: how many, and where (the first few).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DroppedView {
    pub count: usize,
    pub cells: Vec<CellView>,
    pub positions: Vec<LatLonView>,
}

/// `POST /v1/fields/preview`: a field to rasterise, with its launch points and UAVs.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FieldPreviewRequest {
    pub field: FieldSpec,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub launch: Vec<LatLonView>,
    #[serde(
        default,
        deserialize_with = "present",
        skip_serializing_if = "Option::is_none"
    )]
    pub uavs: Option<usize>,
}

/// The answer of `POST /v1/fields/preview`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FieldPreviewView {
    pub rows: Vec<String>,
    pub geo: GeoView,
    /// The start cell of every UAV (empty without launch points).
    pub starts: Vec<CellView>,
    #[serde(flatten)]
    pub report: FieldReportView,
}

impl FieldSpec {
    /// Lays the grid over the field; see [`crate::field::rasterise`].
    ///
    /// # Errors
    /// An [`InputError`] naming the part of `field` or `launch` at fault.
    pub fn rasterise(
        &self,
        launch: &[LatLonView],
        n_uavs: Option<usize>,
    ) -> Result<Rasterised, InputError> {
        let at = |key: &'static str| FieldPath::new("field").key(key);
        let boundary = match (&self.boundary, &self.kml) {
            (Some(value), None) => polygons_of(value, at("boundary"))?,
            (None, Some(text)) => {
                field::kml::parcels(text).map_err(|err| InputError::at(at("kml"), err))?
            }
            (Some(_), Some(_)) => {
                return Err(InputError::at(
                    FieldPath::new("field"),
                    "give either boundary (GeoJSON) or kml, not both",
                ));
            }
            (None, None) => {
                return Err(InputError::at(
                    FieldPath::new("field"),
                    "give boundary (a GeoJSON Polygon or MultiPolygon) or kml (a KML document)",
                ));
            }
        };
        let no_go = self
            .no_go
            .iter()
            .enumerate()
            .map(|(idx, value)| polygons_of(value, at("no_go").index(idx)))
            .collect::<Result<Vec<_>, _>>()?;
        let shape = Shape { boundary, no_go };
        let settings = field::Settings {
            cell_size_m: self.cell_size_m,
            rotation: match self.rotation_deg {
                None => Rotation::Fixed(0.0),
                Some(RotationView::Degrees(deg)) => Rotation::Fixed(deg),
                Some(RotationView::Auto(AutoView::Auto)) => Rotation::Auto,
            },
            margin_m: self.margin_m.unwrap_or(0.0),
            rule: match self.rule {
                None | Some(RuleView::Centre) => Rule::Centre,
                Some(RuleView::CellClear) => Rule::CellClear,
            },
            altitude_m: self.altitude_m.unwrap_or(DEFAULT_ALTITUDE_M),
            speed_m_s: self.speed_m_s.unwrap_or(DEFAULT_SPEED_M_S),
        };
        let launch: Vec<LatLon> = launch
            .iter()
            .map(|p| LatLon {
                lat: p.lat,
                lon: p.lon,
            })
            .collect();
        let from_kml = self.kml.is_some();
        field::rasterise(&shape, &settings, &launch, n_uavs)
            .map_err(|err| field_error(err, from_kml))
    }
}

/// Where a field fault sits in the request.
fn field_error(err: FieldError, from_kml: bool) -> InputError {
    let field = || FieldPath::new("field");
    let layer = |layer: Layer| match layer {
        Layer::Boundary if from_kml => field().key("kml"),
        Layer::Boundary => field().key("boundary"),
        Layer::NoGo(zone) => field().key("no_go").index(zone),
    };
    let path = match &err {
        FieldError::Setting { name, .. } => field().key(*name),
        FieldError::Empty { layer: l } => layer(*l),
        FieldError::Kml { .. } | FieldError::KmlNoPolygon => field().key("kml"),
        FieldError::TooFewPositions { part, .. }
        | FieldError::NotClosed { part, .. }
        | FieldError::OutOfRange { part, .. }
        | FieldError::NotFinite { part, .. } => layer(part.layer),
        FieldError::Invalid { layer: l, .. } => layer(*l),
        FieldError::TooManyVertices { .. }
        | FieldError::TooLarge { .. }
        | FieldError::NearPole { .. }
        | FieldError::NoFreeCell { .. } => field(),
        FieldError::SmallerThanCell { .. } | FieldError::GridTooLarge { .. } => {
            field().key("cell_size_m")
        }
        FieldError::TooManyLaunchPoints { .. } | FieldError::NoLaunchPoint => {
            FieldPath::new("launch")
        }
        FieldError::LaunchOutOfRange { launch, .. }
        | FieldError::LaunchOutside { launch, .. }
        | FieldError::LaunchFar { launch, .. }
        | FieldError::LaunchInNoGo { launch, .. }
        | FieldError::LaunchNoCell { launch } => FieldPath::new("launch").index(*launch),
    };
    let detail = match &err {
        // The setting's name is the last segment of the path already.
        FieldError::Setting { problem, .. } => problem.clone(),
        other => other.to_string(),
    };
    InputError::at(path, detail)
}

/// The polygons of a GeoJSON value: a Polygon or MultiPolygon geometry, a Feature with one, or
/// a FeatureCollection of them.
fn polygons_of(value: &serde_json::Value, path: FieldPath) -> Result<Vec<Polygon>, InputError> {
    let geojson: geojson::GeoJson = serde_json::from_value(value.clone()).map_err(|err| {
        InputError::at(
            path.clone(),
            format!("not a GeoJSON Polygon, MultiPolygon, Feature or FeatureCollection: {err}"),
        )
    })?;
    let mut out = Vec::new();
    match &geojson {
        geojson::GeoJson::Geometry(geometry) => geometry_polygons(geometry, &path, &mut out)?,
        geojson::GeoJson::Feature(feature) => feature_polygons(feature, &path, &mut out)?,
        geojson::GeoJson::FeatureCollection(collection) => {
            for (idx, feature) in collection.features.iter().enumerate() {
                let path = path.clone().key("features").index(idx);
                feature_polygons(feature, &path, &mut out)?;
            }
        }
    }
    if out.is_empty() {
        return Err(InputError::at(path, "has no polygon"));
    }
    Ok(out)
}

fn feature_polygons(
    feature: &geojson::Feature,
    path: &FieldPath,
    out: &mut Vec<Polygon>,
) -> Result<(), InputError> {
    match &feature.geometry {
        Some(geometry) => geometry_polygons(geometry, &path.clone().key("geometry"), out),
        None => Err(InputError::at(
            path.clone().key("geometry"),
            "a feature of a field needs a Polygon or MultiPolygon geometry",
        )),
    }
}

fn geometry_polygons(
    geometry: &geojson::Geometry,
    path: &FieldPath,
    out: &mut Vec<Polygon>,
) -> Result<(), InputError> {
    let polygon = |rings: &Vec<Vec<geojson::Position>>| {
        let ring = |ring: &Vec<geojson::Position>| -> Vec<LatLon> {
            ring.iter()
                .map(|position| {
                    let xy = position.as_slice();
                    LatLon {
                        lon: xy.first().copied().unwrap_or(f64::NAN),
                        lat: xy.get(1).copied().unwrap_or(f64::NAN),
                    }
                })
                .collect()
        };
        Polygon {
            exterior: rings.first().map(ring).unwrap_or_default(),
            holes: rings.iter().skip(1).map(ring).collect(),
        }
    };
    match &geometry.value {
        geojson::GeometryValue::Polygon { coordinates } => out.push(polygon(coordinates)),
        geojson::GeometryValue::MultiPolygon { coordinates } => {
            out.extend(coordinates.iter().map(polygon))
        }
        other => {
            return Err(InputError::at(
                path.clone(),
                format!(
                    "a field is a Polygon or MultiPolygon, not a {}",
                    other.type_name()
                ),
            ));
        }
    }
    Ok(())
}

impl FieldReportView {
    /// The report of a rasterised field.
    pub fn new(raster: &Rasterised) -> FieldReportView {
        report(
            &raster.grid,
            &raster.geo,
            &raster.dropped,
            raster.rotation_deg,
        )
    }
}

fn report(grid: &Grid, geo: &GeoRef, dropped: &[Cell], rotation_deg: f64) -> FieldReportView {
    let sample: Vec<Cell> = dropped
        .iter()
        .copied()
        .take(field::DROPPED_SAMPLE)
        .collect();
    FieldReportView {
        rotation_deg,
        height: grid.height(),
        width: grid.width(),
        free_cells: grid.n_free(),
        dropped: DroppedView {
            count: dropped.len(),
            cells: sample.iter().copied().map(cell_view).collect(),
            positions: sample
                .iter()
                .map(|&cell| {
                    let p = geo.cell_centre(cell);
                    LatLonView {
                        lat: p.lat,
                        lon: p.lon,
                    }
                })
                .collect(),
        },
    }
}

impl FieldPreviewView {
    pub fn new(raster: &Rasterised) -> FieldPreviewView {
        FieldPreviewView {
            rows: raster.grid.rows(),
            geo: GeoView::from(&raster.geo),
            starts: raster.starts.iter().copied().map(cell_view).collect(),
            report: FieldReportView::new(raster),
        }
    }
}

/// Whether two georeferences agree to well under a millimetre (a stored request's `geo`
/// went through JSON, whose decimal form may differ in the last bit).
fn same_geo(a: &GeoView, b: &GeoView) -> bool {
    let close = |x: f64, y: f64| (x - y).abs() <= 1e-9 * x.abs().max(1.0);
    let close_point = |p: &LatLonView, q: &LatLonView| close(p.lat, q.lat) && close(p.lon, q.lon);
    close_point(&a.origin, &b.origin)
        && close(a.cell_size_m, b.cell_size_m)
        && close(a.rotation_deg, b.rotation_deg)
        && close(
            a.altitude_m.unwrap_or(DEFAULT_ALTITUDE_M),
            b.altitude_m.unwrap_or(DEFAULT_ALTITUDE_M),
        )
        && close(
            a.speed_m_s.unwrap_or(DEFAULT_SPEED_M_S),
            b.speed_m_s.unwrap_or(DEFAULT_SPEED_M_S),
        )
        && match (&a.projection_centre, &b.projection_centre) {
            (Some(p), Some(q)) => close_point(p, q),
            (None, None) => true,
            _ => false,
        }
}

/// The grid, starts, georeference and field report of a request.
pub(super) struct Placed {
    pub grid: Grid,
    pub starts: Vec<Cell>,
    pub geo: Option<GeoRef>,
    pub field: Option<FieldReportView>,
}

impl CreateJobRequest {
    /// The grid, the starts and the georeference: from `field` and `launch` when the request
    /// has a field (then `map`, `starts` and `geo`, when present, must be what the field
    /// gives: an accepted job stores them), else from `map`, `starts` and `geo`.
    pub(super) fn placed(&self, flight: &Flight) -> Result<Placed, InputError> {
        let Some(spec) = &self.field else {
            if !self.launch.is_empty() {
                return Err(InputError::at(
                    FieldPath::new("launch"),
                    "launch points need a field; with map, give starts as cells",
                ));
            }
            if self.derived.is_some() {
                return Err(InputError::at(
                    FieldPath::new("derived"),
                    "is written by the server for a mission with a field",
                ));
            }
            let grid = self.map.grid()?;
            let starts = self
                .starts
                .iter()
                .copied()
                .map(super::plan::cell_from_view)
                .collect();
            let geo = self.flown_geo(flight)?;
            return Ok(Placed {
                grid,
                starts,
                geo,
                field: None,
            });
        };
        let spec = FieldSpec {
            altitude_m: Some(flight.base_altitude_m()),
            speed_m_s: Some(flight.speed_m_s()),
            ..spec.clone()
        };
        let raster = spec.rasterise(&self.launch, Some(self.uavs))?;
        let derived =
            "is derived from field; leave it out (an accepted job shows the derived value)";
        if !self.map.is_empty() && self.map.rows.as_ref() != Some(&raster.grid.rows()) {
            return Err(InputError::at(FieldPath::new("map"), derived));
        }
        let starts: Vec<CellView> = raster.starts.iter().copied().map(cell_view).collect();
        if !self.starts.is_empty() && self.starts != starts {
            return Err(InputError::at(FieldPath::new("starts"), derived));
        }
        if let Some(geo) = &self.geo
            && !same_geo(geo, &GeoView::from(&raster.geo))
        {
            return Err(InputError::at(FieldPath::new("geo"), derived));
        }
        let field = FieldReportView::new(&raster);
        Ok(Placed {
            grid: raster.grid,
            starts: raster.starts,
            geo: Some(raster.geo),
            field: Some(field),
        })
    }

    /// The request as an accepted job stores it: with a field, its derived grid (`map.rows`),
    /// georeference (`geo`), start cells (`starts`) and report (`derived`) filled in, so the
    /// job shows what was planned and the exports need nothing else.
    pub fn with_derived(&self, input: &PlanInput) -> CreateJobRequest {
        let mut request = self.clone();
        if let (Some(_), Some(geo)) = (&self.field, &input.geo) {
            request.map.rows = Some(input.mission.grid().rows());
            request.map.name = None;
            request.starts = input
                .mission
                .starts()
                .iter()
                .copied()
                .map(cell_view)
                .collect();
            request.geo = Some(GeoView::from(geo));
            request.derived = input.field.clone();
        }
        request
    }
}

#[cfg(test)]
mod tests {
    use serde_json::json;

    use super::*;

    fn square(lon: f64, lat: f64, side_deg: f64) -> serde_json::Value {
        json!({ "type": "Polygon", "coordinates": [[
            [lon, lat], [lon + side_deg, lat], [lon + side_deg, lat + side_deg],
            [lon, lat + side_deg], [lon, lat]
        ]] })
    }

    fn mission() -> serde_json::Value {
        json!({
            "field": { "boundary": square(8.54, 47.39, 0.002), "cell_size_m": 10,
                       "no_go": [square(8.5405, 47.3905, 0.0003)] },
            "launch": [{ "lat": 47.3915, "lon": 8.5415 }],
            "uavs": 2
        })
    }

    /// The field and pointer of the error of `json` as a mission.
    fn fault(json: serde_json::Value) -> (String, String) {
        let request: CreateJobRequest = serde_json::from_value(json).unwrap();
        let err = request.to_input().unwrap_err();
        (err.field(), err.pointer())
    }

    #[test]
    fn a_stored_field_mission_is_accepted_again_only_as_derived() {
        let request: CreateJobRequest = serde_json::from_value(mission()).unwrap();
        let input = request.to_input().unwrap();
        let stored = request.with_derived(&input);
        assert!(stored.map.rows.is_some() && stored.geo.is_some());
        assert_eq!(stored.starts.len(), 2);
        let text = serde_json::to_string(&stored).unwrap();
        let again: CreateJobRequest = serde_json::from_str(&text).unwrap();
        let input_again = again.to_input().unwrap();
        assert_eq!(input_again.mission, input.mission);
        assert_eq!(input_again.geo, input.geo);

        let mut tampered: serde_json::Value = serde_json::from_str(&text).unwrap();
        tampered["map"]["rows"][0] = json!("#");
        assert_eq!(fault(tampered).0, "map");
        let mut tampered: serde_json::Value = serde_json::from_str(&text).unwrap();
        tampered["starts"][0] = json!([0, 0]);
        assert_eq!(fault(tampered).0, "starts");
        let mut tampered: serde_json::Value = serde_json::from_str(&text).unwrap();
        tampered["geo"]["origin"]["lat"] = json!(47.0);
        assert_eq!(fault(tampered).0, "geo");
        // A map mission keeps its own members.
        let map_mission =
            json!({ "map": { "rows": ["..."] }, "uavs": 1, "launch": [{ "lat": 1, "lon": 2 }] });
        assert_eq!(fault(map_mission).0, "launch");
        let derived = json!({ "map": { "rows": ["..."] }, "uavs": 1,
                              "derived": stored.derived.clone().unwrap() });
        let derived = serde_json::to_value(derived).unwrap();
        assert_eq!(fault(derived).0, "derived");
    }

    #[test]
    fn field_faults_point_into_the_request() {
        let with = |edit: &dyn Fn(&mut serde_json::Value)| {
            let mut mission = mission();
            edit(&mut mission);
            fault(mission)
        };
        let expect = |field: &str, pointer: &str| (field.to_owned(), pointer.to_owned());
        assert_eq!(
            with(
                &|m| m["field"]["no_go"] = json!([square(8.5405, 47.3905, 0.0003), { "type": "Polygon", "coordinates": [[[8.5, 47.3], [8.6, 47.3], [8.6, 47.4]]] }])
            ),
            expect("field.no_go[1]", "/field/no_go/1")
        );
        assert_eq!(
            with(&|m| m["field"]["boundary"] =
                json!({ "type": "LineString", "coordinates": [[8.5, 47.3], [8.6, 47.3]] })),
            expect("field.boundary", "/field/boundary")
        );
        assert_eq!(
            with(&|m| m["field"]["kml"] = json!("<kml/>")),
            expect("field", "/field")
        );
        assert_eq!(
            with(&|m| m["field"]["margin_m"] = json!(-1)),
            expect("field.margin_m", "/field/margin_m")
        );
        assert_eq!(
            with(&|m| m["launch"] =
                json!([{ "lat": 47.3915, "lon": 8.5415 }, { "lat": 95, "lon": 8.5 }])),
            expect("launch[1]", "/launch/1")
        );
        let rotation: Result<FieldSpec, _> = serde_json::from_value(
            json!({ "boundary": square(8.54, 47.39, 0.002), "cell_size_m": 10, "rotation_deg": "north" }),
        );
        assert!(rotation.is_err());
        let rotation: FieldSpec =
            serde_json::from_value(json!({ "boundary": square(8.54, 47.39, 0.002), "cell_size_m": 10, "rotation_deg": "auto" })).unwrap();
        assert_eq!(
            rotation.rotation_deg,
            Some(RotationView::Auto(AutoView::Auto))
        );
    }
}
