//! The EPSG registry's units and CRSs, as PROJ's copy of it (`proj.db`) gives them:
//! `data/epsg/units.tsv` and `data/epsg/crs.tsv`, written by `scripts/epsg-table.py`
//! and compared with `proj.db` by `tests/epsg_table.rs`. The GeoTIFF loader looks up
//! here the unit of a ProjectedCSType, GeographicType or VerticalCSType code and the
//! direction of a vertical CRS's axis, rather than in a hand-typed list.

use std::sync::OnceLock;

const UNITS: &str = include_str!("../../data/epsg/units.tsv");
const CRSS: &str = include_str!("../../data/epsg/crs.tsv");

/// An EPSG unit of length or angle.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Unit {
    /// The EPSG code (9001 metre, 9003 US survey foot, 9102 degree, 9105 grad, …).
    pub code: u16,
    /// Whether it measures angles (else lengths).
    pub angle: bool,
    /// Metres per unit (a length), or degrees per unit (an angle).
    pub factor: f64,
    /// The EPSG name ("US survey foot").
    pub name: &'static str,
    /// PROJ's short name ("us-ft"), or "".
    pub short: &'static str,
}

/// What kind of CRS an EPSG code names.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// A projected CRS (ProjectedCSType codes).
    Projected,
    /// A geographic CRS (GeographicType codes).
    Geographic,
    /// A vertical CRS (VerticalCSType codes).
    Vertical,
}

impl Kind {
    /// "projected", "geographic" or "vertical".
    pub fn name(self) -> &'static str {
        match self {
            Kind::Projected => "projected",
            Kind::Geographic => "geographic",
            Kind::Vertical => "vertical",
        }
    }
}

/// An EPSG CRS and the unit of its axes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Crs {
    /// The EPSG code.
    pub code: u16,
    /// Projected, geographic or vertical.
    pub kind: Kind,
    /// The EPSG code of the unit of its horizontal axes (or of its vertical axis).
    pub unit: u16,
    /// For a vertical CRS, whether its axis points down (a depth, not a height).
    pub down: bool,
    /// The EPSG name ("NAD83 / California zone 3 (ftUS)").
    pub name: &'static str,
}

impl Crs {
    /// `EPSG:2227 (NAD83 / California zone 3 (ftUS))`.
    pub fn label(&self) -> String {
        format!("EPSG:{} ({})", self.code, self.name)
    }
}

/// The registry's version, as the tables' first line names it ("v10.076").
pub fn version() -> &'static str {
    UNITS
        .lines()
        .next()
        .and_then(|l| l.split_whitespace().nth(3))
        .unwrap_or("?")
}

fn rows(text: &'static str) -> impl Iterator<Item = Vec<&'static str>> {
    text.lines()
        .filter(|l| !l.starts_with('#') && !l.is_empty())
        .map(|l| l.split('\t').collect())
}

fn units() -> &'static [Unit] {
    static TABLE: OnceLock<Vec<Unit>> = OnceLock::new();
    TABLE.get_or_init(|| {
        rows(UNITS)
            .map(|r| Unit {
                code: r[0].parse().expect("data/epsg/units.tsv: a code"),
                angle: r[1] == "angle",
                factor: r[2].parse().expect("data/epsg/units.tsv: a factor"),
                name: r[3],
                short: r[4],
            })
            .collect()
    })
}

fn crss() -> &'static [Crs] {
    static TABLE: OnceLock<Vec<Crs>> = OnceLock::new();
    TABLE.get_or_init(|| {
        rows(CRSS)
            .map(|r| Crs {
                code: r[0].parse().expect("data/epsg/crs.tsv: a code"),
                kind: match r[1] {
                    "projected" => Kind::Projected,
                    "geographic" => Kind::Geographic,
                    _ => Kind::Vertical,
                },
                unit: r[2].parse().expect("data/epsg/crs.tsv: a unit"),
                down: r[3] == "down",
                name: r[4],
            })
            .collect()
    })
}

/// The EPSG unit `code`, if the registry has one.
pub fn unit(code: u16) -> Option<&'static Unit> {
    let t = units();
    t.binary_search_by_key(&code, |u| u.code)
        .ok()
        .map(|i| &t[i])
}

/// The EPSG CRS `code`, if the registry has one (codes are unique across kinds).
pub fn crs(code: u16) -> Option<&'static Crs> {
    let t = crss();
    t.binary_search_by_key(&code, |c| c.code)
        .ok()
        .map(|i| &t[i])
}

/// The EPSG length unit named `name` (its name or PROJ's short name, any case), if any.
pub fn length_unit_named(name: &str) -> Option<&'static Unit> {
    let n = name.trim();
    units().iter().find(|u| {
        !u.angle && (u.name.eq_ignore_ascii_case(n) || (!u.short.is_empty() && u.short == n))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_tables_are_sorted_and_give_the_registry_s_units() {
        assert!(units().windows(2).all(|w| w[0].code < w[1].code));
        assert!(crss().windows(2).all(|w| w[0].code < w[1].code));
        assert_eq!(unit(9001).map(|u| u.factor), Some(1.0));
        assert_eq!(unit(9105).map(|u| (u.angle, u.factor)), Some((true, 0.9)));
        assert_eq!(unit(9122).map(|u| u.factor), Some(1.0));
        assert!((unit(9003).unwrap().factor - 1200.0 / 3937.0).abs() < 1e-15);
        let ca = crs(2227).unwrap();
        assert_eq!((ca.kind, ca.unit), (Kind::Projected, 9003));
        assert_eq!(
            crs(4807).map(|c| (c.kind, c.unit)),
            Some((Kind::Geographic, 9105))
        );
        assert_eq!(
            crs(5715).map(|c| (c.kind, c.down)),
            Some((Kind::Vertical, true))
        );
        assert_eq!(crs(5703).map(|c| (c.unit, c.down)), Some((9001, false)));
        assert_eq!(crs(1), None);
        assert_eq!(
            length_unit_named("US survey foot").map(|u| u.code),
            Some(9003)
        );
        assert_eq!(length_unit_named("km").map(|u| u.code), Some(9036));
        assert_eq!(length_unit_named("degree"), None);
        assert!(version().starts_with('v'), "{}", version());
    }
}
