//! The mission's `"geo"` object: [`GeoView`], converted to and from a validated [`GeoRef`].

use serde::{Deserialize, Serialize};

use super::field::{FieldPath, InputError};
use crate::geo::{GeoError, GeoField, GeoRef, LatLon};

/// The mission's `"geo"` object: where the grid lies on Earth and how it is flown.
///
/// See [`crate::geo`] for the meaning of each field and the accepted ranges; the values are
/// checked when converting into a [`GeoRef`] with `TryFrom`, and a problem names the field.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GeoView {
    /// The outer north-west corner of cell `[0, 0]` (before rotation), WGS 84 degrees.
    pub origin: LatLonView,
    /// The side of a cell, in metres.
    pub cell_size_m: f64,
    /// The azimuth of the grid's "up" (decreasing rows), clockwise from true north, in degrees.
    /// Default [`GeoView::DEFAULT_ROTATION_DEG`].
    #[serde(default = "GeoView::default_rotation_deg")]
    pub rotation_deg: f64,
    /// Flight altitude above home, in metres (the older place of `flight.altitude_m`).
    /// Default [`GeoView::DEFAULT_ALTITUDE_M`].
    #[serde(
        default,
        deserialize_with = "super::request::present",
        skip_serializing_if = "Option::is_none"
    )]
    pub altitude_m: Option<f64>,
    /// Ground speed, in metres per second; an epoch lasts `cell_size_m / speed_m_s` seconds
    /// (the older place of `flight.speed_m_s`). Default [`GeoView::DEFAULT_SPEED_M_S`].
    #[serde(
        default,
        deserialize_with = "super::request::present",
        skip_serializing_if = "Option::is_none"
    )]
    pub speed_m_s: Option<f64>,
    /// The centre of the geodesic frame the grid is placed in (a grid derived from a field
    /// has one); without it, the tangent plane at the origin.
    #[serde(
        default,
        deserialize_with = "super::request::present",
        skip_serializing_if = "Option::is_none"
    )]
    pub projection_centre: Option<LatLonView>,
}

/// A WGS 84 position in degrees.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LatLonView {
    pub lat: f64,
    pub lon: f64,
}

impl GeoView {
    /// The default rotation: 0, so rows run south and columns east.
    pub const DEFAULT_ROTATION_DEG: f64 = 0.0;
    /// The default flight altitude, [`crate::flight::DEFAULT_ALTITUDE_M`].
    pub const DEFAULT_ALTITUDE_M: f64 = crate::flight::DEFAULT_ALTITUDE_M;
    /// The default ground speed, [`crate::flight::DEFAULT_SPEED_M_S`].
    pub const DEFAULT_SPEED_M_S: f64 = crate::flight::DEFAULT_SPEED_M_S;

    fn default_rotation_deg() -> f64 {
        Self::DEFAULT_ROTATION_DEG
    }
}

impl TryFrom<&GeoView> for GeoRef {
    type Error = GeoError;

    fn try_from(view: &GeoView) -> Result<GeoRef, GeoError> {
        let geo = GeoRef::new(
            LatLon {
                lat: view.origin.lat,
                lon: view.origin.lon,
            },
            view.cell_size_m,
            view.rotation_deg,
            view.altitude_m.unwrap_or(GeoView::DEFAULT_ALTITUDE_M),
            view.speed_m_s.unwrap_or(GeoView::DEFAULT_SPEED_M_S),
        )?;
        match view.projection_centre {
            Some(centre) => geo.with_centre(LatLon {
                lat: centre.lat,
                lon: centre.lon,
            }),
            None => Ok(geo),
        }
    }
}

impl TryFrom<GeoView> for GeoRef {
    type Error = GeoError;

    fn try_from(view: GeoView) -> Result<GeoRef, GeoError> {
        GeoRef::try_from(&view)
    }
}

impl From<&GeoRef> for GeoView {
    /// The normalised form: `rotation_deg` in [0, 360).
    fn from(geo: &GeoRef) -> GeoView {
        GeoView {
            origin: LatLonView {
                lat: geo.origin().lat,
                lon: geo.origin().lon,
            },
            cell_size_m: geo.cell_size_m(),
            rotation_deg: geo.rotation_deg(),
            altitude_m: Some(geo.altitude_m()),
            speed_m_s: Some(geo.speed_m_s()),
            projection_centre: geo.centre().map(|centre| LatLonView {
                lat: centre.lat,
                lon: centre.lon,
            }),
        }
    }
}

/// The georeference of a request's `"geo"`, with a problem naming the field (`geo.origin.lat`,
/// pointer `/geo/origin/lat`).
pub(super) fn geo_ref(view: &GeoView) -> Result<GeoRef, InputError> {
    // The message of a `GeoError` already names its field (`geo.origin.lat is 91; ...`).
    GeoRef::try_from(view)
        .map_err(|err| InputError::with_detail(geo_field_path(err.field()), err.to_string()))
}

/// Where a georeference field sits in a mission request.
fn geo_field_path(field: GeoField) -> FieldPath {
    let geo = FieldPath::new("geo");
    match field {
        GeoField::OriginLat => geo.key("origin").key("lat"),
        GeoField::OriginLon => geo.key("origin").key("lon"),
        GeoField::CellSize => geo.key("cell_size_m"),
        GeoField::Rotation => geo.key("rotation_deg"),
        GeoField::Altitude => geo.key("altitude_m"),
        GeoField::Speed => geo.key("speed_m_s"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_geo_field_sits_where_geo_names_it() {
        let fields = [
            GeoField::OriginLat,
            GeoField::OriginLon,
            GeoField::CellSize,
            GeoField::Rotation,
            GeoField::Altitude,
            GeoField::Speed,
        ];
        for field in fields {
            let path = geo_field_path(field);
            assert_eq!(path.pointer(), field.pointer());
            assert_eq!(path.to_string(), field.to_string());
        }
    }

    /// Parses a `"geo"` object and converts it; `Err` carries the field at fault, or `None`
    /// for JSON that does not deserialize.
    fn check(json: &str) -> Result<GeoRef, Option<GeoField>> {
        let view: GeoView = serde_json::from_str(json).map_err(|_| None)?;
        GeoRef::try_from(&view).map_err(|err| Some(err.field()))
    }

    #[test]
    fn geo_view_defaults_and_round_trip() {
        let geo = check(r#"{"origin": {"lat": 47.39, "lon": 8.54}, "cell_size_m": 10}"#).unwrap();
        assert_eq!(geo.rotation_deg(), 0.0);
        assert_eq!(geo.altitude_m(), GeoView::DEFAULT_ALTITUDE_M);
        assert_eq!(geo.speed_m_s(), GeoView::DEFAULT_SPEED_M_S);
        let view = GeoView::from(&geo);
        let json = serde_json::to_string(&view).unwrap();
        assert_eq!(
            json,
            r#"{"origin":{"lat":47.39,"lon":8.54},"cell_size_m":10.0,"rotation_deg":0.0,"altitude_m":30.0,"speed_m_s":5.0}"#
        );
        assert_eq!(GeoRef::try_from(view).unwrap(), geo);
    }

    #[test]
    fn geo_view_rejects_unknown_fields_and_bad_values() {
        assert_eq!(
            check(r#"{"origin": {"lat": 1, "lon": 2}, "cell_size_m": 10, "alt": 3}"#).err(),
            Some(None)
        );
        assert_eq!(
            check(r#"{"origin": {"lat": 1, "lon": 2, "h": 0}, "cell_size_m": 10}"#).err(),
            Some(None)
        );
        assert_eq!(
            check(r#"{"origin": {"lat": 1, "lon": 2}}"#).err(),
            Some(None)
        );
        assert_eq!(
            check(r#"{"origin": {"lat": 100, "lon": 2}, "cell_size_m": 10}"#).err(),
            Some(Some(GeoField::OriginLat))
        );
        assert_eq!(
            check(r#"{"origin": {"lat": 1, "lon": 2}, "cell_size_m": 10, "speed_m_s": -1}"#).err(),
            Some(Some(GeoField::Speed))
        );
        let rotated =
            check(r#"{"origin": {"lat": 1, "lon": 2}, "cell_size_m": 10, "rotation_deg": -45}"#)
                .unwrap();
        assert_eq!(rotated.rotation_deg(), 315.0);
    }
}
