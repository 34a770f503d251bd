//! A field from a KML document: every `Polygon` (inside `Placemark`s, `MultiGeometry`,
//! `Folder`s and `Document`s) is a parcel, and its `innerBoundaryIs` rings are holes.
//! The XML is read by the `kml` crate.

use std::str::FromStr;

use ::kml::Kml;
use ::kml::types::{Geometry, LinearRing, Polygon as KmlPolygon};

use super::{FieldError, Polygon};
use crate::geo::LatLon;

/// The parcels of a KML document.
///
/// # Errors
/// [`FieldError::Kml`] for text that is not KML, [`FieldError::KmlNoPolygon`] for a document
/// without a polygon.
pub fn parcels(text: &str) -> Result<Vec<Polygon>, FieldError> {
    let kml = Kml::<f64>::from_str(text).map_err(|err| FieldError::Kml {
        problem: err.to_string(),
    })?;
    let mut out = Vec::new();
    collect(&kml, &mut out);
    if out.is_empty() {
        return Err(FieldError::KmlNoPolygon);
    }
    Ok(out)
}

fn collect(kml: &Kml<f64>, out: &mut Vec<Polygon>) {
    match kml {
        Kml::KmlDocument(document) => document.elements.iter().for_each(|e| collect(e, out)),
        Kml::Document { elements, .. } => elements.iter().for_each(|e| collect(e, out)),
        Kml::Folder(folder) => folder.elements.iter().for_each(|e| collect(e, out)),
        Kml::Placemark(placemark) => {
            if let Some(geometry) = &placemark.geometry {
                collect_geometry(geometry, out);
            }
        }
        Kml::Polygon(polygon) => out.push(polygon_of(polygon)),
        Kml::MultiGeometry(multi) => multi
            .geometries
            .iter()
            .for_each(|g| collect_geometry(g, out)),
        _ => {}
    }
}

fn collect_geometry(geometry: &Geometry<f64>, out: &mut Vec<Polygon>) {
    match geometry {
        Geometry::Polygon(polygon) => out.push(polygon_of(polygon)),
        Geometry::MultiGeometry(multi) => multi
            .geometries
            .iter()
            .for_each(|g| collect_geometry(g, out)),
        _ => {}
    }
}

fn polygon_of(polygon: &KmlPolygon<f64>) -> Polygon {
    let ring = |ring: &LinearRing<f64>| {
        ring.coords
            .iter()
            .map(|coord| LatLon {
                lat: coord.y,
                lon: coord.x,
            })
            .collect()
    };
    Polygon {
        exterior: ring(&polygon.outer),
        holes: polygon.inner.iter().map(ring).collect(),
    }
}
