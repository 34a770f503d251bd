//! Where a fault is in a request, and what is wrong there: [`FieldPath`] and [`InputError`].
//!
//! A problem about a request names the place twice, for people (`field`: `ga.population`,
//! `starts[2]`) and for programs (`pointer`, an RFC 6901 JSON Pointer: `/ga/population`,
//! `/starts/2`). Both come from one [`FieldPath`], so they cannot disagree.

use std::borrow::Cow;
use std::fmt;

use super::problem::{ProblemKind, ProblemView};

/// A place in a JSON document: object members and array indices from the root.
#[derive(Clone, Debug, Default, PartialEq, Eq, Hash)]
pub struct FieldPath {
    segments: Vec<Segment>,
}

#[derive(Clone, Debug, PartialEq, Eq, Hash)]
enum Segment {
    Key(Cow<'static, str>),
    Index(usize),
}

impl FieldPath {
    /// The whole document.
    pub(crate) fn root() -> FieldPath {
        FieldPath::default()
    }

    /// The top-level member `key`.
    pub(crate) fn new(key: impl Into<Cow<'static, str>>) -> FieldPath {
        FieldPath::root().key(key)
    }

    /// The member `key` of the object here.
    #[must_use]
    pub(crate) fn key(mut self, key: impl Into<Cow<'static, str>>) -> FieldPath {
        self.segments.push(Segment::Key(key.into()));
        self
    }

    /// The element `index` of the array here.
    #[must_use]
    pub(crate) fn index(mut self, index: usize) -> FieldPath {
        self.segments.push(Segment::Index(index));
        self
    }

    pub(crate) fn is_root(&self) -> bool {
        self.segments.is_empty()
    }

    /// The RFC 6901 JSON Pointer: `/ga/population`, `/starts/2`; empty for the root. A `~` in
    /// a key is written `~0` and a `/` is written `~1`.
    pub fn pointer(&self) -> String {
        let mut pointer = String::new();
        for segment in &self.segments {
            pointer.push('/');
            match segment {
                Segment::Key(key) => pointer.push_str(&key.replace('~', "~0").replace('/', "~1")),
                Segment::Index(index) => pointer.push_str(&index.to_string()),
            }
        }
        pointer
    }
}

impl fmt::Display for FieldPath {
    /// The dotted path: `ga.population`, `starts[2]`, `map.rows[0]`; empty for the root.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (idx, segment) in self.segments.iter().enumerate() {
            match segment {
                Segment::Key(key) if idx == 0 => f.write_str(key)?,
                Segment::Key(key) => write!(f, ".{key}")?,
                Segment::Index(index) => write!(f, "[{index}]")?,
            }
        }
        Ok(())
    }
}

/// Why a request is not a valid mission: the field at fault and what is wrong.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("{detail}")]
pub struct InputError {
    pub path: FieldPath,
    /// The whole message, which names the field (`ga.population: must be ...`).
    pub detail: String,
}

impl InputError {
    /// `problem` at `path`; the detail is `field: problem`.
    pub(crate) fn at(path: FieldPath, problem: impl fmt::Display) -> InputError {
        InputError {
            detail: format!("{}: {problem}", field_name(&path)),
            path,
        }
    }

    /// An error at `path` with a detail of its own, which should name the field.
    pub(crate) fn with_detail(path: FieldPath, detail: impl Into<String>) -> InputError {
        InputError {
            path,
            detail: detail.into(),
        }
    }

    /// The dotted field, e.g. `ga.population`; `body` for the request as a whole.
    pub fn field(&self) -> String {
        field_name(&self.path)
    }

    /// The JSON Pointer into the request, e.g. `/ga/population`.
    pub fn pointer(&self) -> String {
        self.path.pointer()
    }

    /// The `invalid-mission` problem, with `field` and `pointer`.
    pub(crate) fn problem(&self) -> ProblemView {
        ProblemView {
            field: Some(self.field()),
            pointer: Some(self.pointer()),
            ..ProblemKind::InvalidMission.problem(self.detail.clone())
        }
    }
}

fn field_name(path: &FieldPath) -> String {
    if path.is_root() {
        "body".to_owned()
    } else {
        path.to_string()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The field and the pointer of a path.
    fn check(path: FieldPath) -> (String, String) {
        (path.to_string(), path.pointer())
    }

    fn expect(field: &str, pointer: &str) -> (String, String) {
        (field.to_owned(), pointer.to_owned())
    }

    #[test]
    fn a_path_gives_its_field_and_its_pointer() {
        assert_eq!(check(FieldPath::root()), expect("", ""));
        assert_eq!(check(FieldPath::new("uavs")), expect("uavs", "/uavs"));
        assert_eq!(
            check(FieldPath::new("ga").key("population")),
            expect("ga.population", "/ga/population")
        );
        assert_eq!(
            check(FieldPath::new("starts").index(2)),
            expect("starts[2]", "/starts/2")
        );
        assert_eq!(
            check(FieldPath::new("starts").index(2).index(0)),
            expect("starts[2][0]", "/starts/2/0")
        );
        assert_eq!(
            check(FieldPath::new("map").key("rows").index(0)),
            expect("map.rows[0]", "/map/rows/0")
        );
        assert_eq!(check(FieldPath::root().index(1)), expect("[1]", "/1"));
        assert_eq!(check(FieldPath::new("a/b~c")), expect("a/b~c", "/a~1b~0c"));
        assert!(FieldPath::root().is_root() && !FieldPath::new("map").is_root());
    }

    #[test]
    fn an_input_error_names_its_field_in_the_detail_and_the_problem() {
        let err = InputError::at(FieldPath::new("speeds").index(1), "0.3 is not a speed");
        assert_eq!(err.detail, "speeds[1]: 0.3 is not a speed");
        assert_eq!(
            (err.field(), err.pointer()),
            expect("speeds[1]", "/speeds/1")
        );
        let problem = err.problem();
        assert_eq!(problem.problem_type, "urn:gaswarm:problem:invalid-mission");
        assert_eq!(problem.status, 422);
        assert_eq!(problem.detail, err.detail);
        assert_eq!(problem.field.as_deref(), Some("speeds[1]"));
        assert_eq!(problem.pointer.as_deref(), Some("/speeds/1"));
        let whole = InputError::at(FieldPath::root(), "expected an object");
        assert_eq!(whole.detail, "body: expected an object");
        assert_eq!((whole.field(), whole.pointer()), expect("body", ""));
    }
}
